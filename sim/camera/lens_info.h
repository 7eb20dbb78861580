// The lens table a user studying a camera looks at first: band, radii, resolution in px/deg and the
// share of the image on the negative plane. Printed by `palsim camera info`.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "sim/camera/camera.h"

namespace palsim::camera {

/// Resolution at one angle theta from the axis, averaged over azimuth.
struct RingResolution {
  double theta_deg = 0;
  double radius_px = 0;           ///< mean distance of the ring's pixels from the principal point
  double radial_px_per_deg = 0;   ///< pixels per degree along the meridian (theta direction)
  double tangential_px_per_deg = 0;  ///< pixels per degree of arc across the meridian
  double azimuthal_px_per_deg = 0;   ///< pixels per degree of azimuth (= radius * pi / 180 for a
                                     ///< radially symmetric lens; the figure the LF-VIO paper quotes)
};

struct LensInfo {
  std::string model;
  std::vector<std::string> param_names;
  std::vector<double> params;
  int width = 0, height = 0;
  double theta_min_deg = 0, theta_max_deg = 0;  ///< valid band
  double theta_limit_deg = 0;                   ///< end of the model's domain
  double principal_u = 0, principal_v = 0;      ///< pixel of the optical axis (model math)
  RingResolution inner, outer;                  ///< at the band edges (= the mask radii)
  std::optional<double> radius_at_90deg_px;     ///< empty if 90 deg is outside the model domain
  long valid_pixels = 0;
  double negative_plane_share = 0;  ///< share of valid pixels whose bearing has z < 0
};

/// Computes the table. Rings are sampled at 360 azimuths; theta values outside the model domain
/// give zeros in their ring.
LensInfo computeLensInfo(const Camera& camera);

/// Mean radius (from the principal point) and resolution of the ring at theta.
RingResolution ringResolution(const Camera& camera, double theta_rad);

}  // namespace palsim::camera
