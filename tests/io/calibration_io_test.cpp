// Calibration file formats: the built-in PAL file, round trips of every (format, model) pair, the
// OCamCalib conversion checked against OCamCalib's own formulas, malformed files, detection and the
// mask PNG.
#include "sim/io/calibration_io.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <numbers>
#include <optional>
#include <random>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

namespace palsim::io {
namespace {

namespace fs = std::filesystem;
using camera::Camera;

constexpr double kDegPerRad = 180.0 / std::numbers::pi;
const std::string kBuiltInPal = PALSIM_SOURCE_DIR "/config/calib/pal_camodocal.yaml";

// The example calib_results.txt of the brief (OCamCalib's layout, a real PAL calibration).
const char* const kOcamExample =
    "#polynomial coefficients for the DIRECT mapping function (ocam_model.ss in MATLAB). These are "
    "used by cam2world\n"
    "\n"
    "5 -2.463506e+02 0.000000e+00 1.872966e-03 -2.284953e-06 5.082365e-09 \n"
    "\n"
    "#polynomial coefficients for the inverse mapping function (ocam_model.invpol in MATLAB). These "
    "are used by world2cam\n"
    "\n"
    "14 376.943961 246.867309 17.112154 20.656636 19.342198 6.661639 0.101614 5.635293 4.316109 "
    "-1.987921 -1.951446 0.989571 1.198098 0.280377 \n"
    "\n"
    "#center: \"row\" and \"column\", starting from 0 (C convention)\n"
    "\n"
    "485.978236 645.104835\n"
    "\n"
    "#affine parameters \"c\", \"d\", \"e\"\n"
    "\n"
    "1.000045 0.000016 -0.000022\n"
    "\n"
    "#image size: \"height\" and \"width\"\n"
    "\n"
    "960 1280\n";

// The same numbers, for computing OCamCalib's lift in the test itself.
struct OcamNumbers {
  std::vector<double> poly = {-2.463506e+02, 0.000000e+00, 1.872966e-03, -2.284953e-06, 5.082365e-09};
  double xc = 485.978236, yc = 645.104835;  // row, column
  double c = 1.000045, d = 0.000016, e = -0.000022;
  int height = 960, width = 1280;
};

// OCamCalib's cam2world for pixel (row, col), then mapped to our camera frame (X = y, Y = x, Z = -z).
Eigen::Vector3d ocamLiftInOurFrame(const OcamNumbers& o, double row, double col) {
  const double invdet = 1.0 / (o.c - o.d * o.e);
  const double xp = invdet * ((row - o.xc) - o.d * (col - o.yc));
  const double yp = invdet * (-o.e * (row - o.xc) + o.c * (col - o.yc));
  const double r = std::hypot(xp, yp);
  double z = 0;
  for (int i = static_cast<int>(o.poly.size()) - 1; i >= 0; --i) z = z * r + o.poly[i];
  return Eigen::Vector3d(yp, xp, -z).normalized();
}

double angleRad(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

// ----------------------------------------------------------------------------- fixtures

class CalibrationIoTest : public testing::Test {
 protected:
  void SetUp() override {
    std::random_device rd;
    std::ostringstream name;
    name << "palsim_io_test_" << ::getpid() << "_" << std::hex << rd() << rd();
    dir_ = fs::temp_directory_path() / name.str();
    fs::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }

  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  std::string writeText(const std::string& name, const std::string& text) const {
    const std::string p = path(name);
    std::ofstream(p, std::ios::binary) << text;
    return p;
  }

  fs::path dir_;
};

std::string readText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// Replaces the one occurrence of `from` (the test fails if there is none).
std::string replaceOnce(std::string text, const std::string& from, const std::string& to) {
  const size_t pos = text.find(from);
  EXPECT_NE(pos, std::string::npos) << "'" << from << "' not in the text";
  if (pos != std::string::npos) text.replace(pos, from.size(), to);
  return text;
}

// Runs `f`, expects a CalibrationError whose message contains every one of `needles`.
void expectCalibrationError(const std::function<void()>& f, const std::vector<std::string>& needles) {
  try {
    f();
    ADD_FAILURE() << "no CalibrationError thrown";
  } catch (const CalibrationError& e) {
    const std::string what = e.what();
    for (const auto& n : needles)
      EXPECT_NE(what.find(n), std::string::npos) << "'" << n << "' not in: " << what;
  }
}

// One camera of each model, with realistic parameters for a 1280x960 sensor.
std::vector<std::pair<std::string, Camera>> sampleCameras() {
  using Vec = Eigen::VectorXd;
  std::vector<std::pair<std::string, Camera>> cams;
  {
    // The built-in PAL without its mask band: formats without a mask carry no band.
    Camera pal = readCalibration(kBuiltInPal).camera;
    pal.setBand(0, pal.thetaLimitRad());
    cams.emplace_back("pal", pal);
  }
  {
    Vec poly(5), inv(0);
    poly << -250.125, 0.0, 1.9e-3, -2.1e-06, 4.7e-09;
    cams.emplace_back("scaramuzza_skewed", Camera(camera::ScaramuzzaCamera<double>(
                                               1280, 960, poly, inv, 0.9995, 3.1e-4, -2.7e-4, 641.3, 479.9)));
  }
  {
    Eigen::Matrix<double, 9, 1> p;
    p << 1.1, -0.21, 0.043, 1.2e-4, -2.3e-4, 700.5, 701.25, 640.4, 480.6;
    cams.emplace_back("mei", Camera(camera::MeiCamera<double>(1280, 960, p)));
  }
  {
    Eigen::Matrix<double, 8, 1> p;
    p << 380.1, 381.3, 639.7, 479.2, 0.012, -0.0051, 0.0011, -0.00023;
    cams.emplace_back("kannala_brandt", Camera(camera::KannalaBrandtCamera<double>(1280, 960, p)));
  }
  {
    Eigen::Matrix<double, 6, 1> p;
    p << 350.25, 351.5, 640.125, 480.75, -0.21, 0.61;
    cams.emplace_back("double_sphere", Camera(camera::DoubleSphereCamera<double>(1280, 960, p)));
  }
  {
    Eigen::Matrix<double, 6, 1> p;
    p << 460.5, 461.75, 639.5, 480.25, 0.63, 1.07;
    cams.emplace_back("eucm", Camera(camera::EucmCamera<double>(1280, 960, p)));
  }
  {
    Eigen::Matrix<double, 8, 1> p;
    p << 500.5, 501.25, 640.3, 479.7, -0.21, 0.047, 1.3e-3, -5.1e-4;
    cams.emplace_back("pinhole", Camera(camera::PinholeRadtanCamera<double>(1280, 960, p)));
  }
  return cams;
}

// Largest pixel distance between the two cameras' projections over a grid of rays in both model
// domains; also counts the rays compared and fails if only one camera can project a ray.
double maxProjectionDifferencePx(const Camera& a, const Camera& b, int* compared) {
  const double theta_end = 0.999 * std::min(a.thetaLimitRad(), b.thetaLimitRad());
  double max_diff = 0;
  *compared = 0;
  for (int i = 0; i <= 60; ++i) {
    const double theta = theta_end * i / 60.0;
    for (int k = 0; k < 36; ++k) {
      const double phi = 2 * std::numbers::pi * k / 36.0;
      const Eigen::Vector3d ray(std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi),
                                std::cos(theta));
      Eigen::Vector2d pa, pb;
      a.project(ray, &pa);
      b.project(ray, &pb);
      EXPECT_EQ(pa.allFinite(), pb.allFinite()) << "theta " << theta * kDegPerRad << " deg";
      if (!pa.allFinite() || !pb.allFinite()) continue;
      max_diff = std::max(max_diff, (pa - pb).norm());
      ++*compared;
    }
  }
  return max_diff;
}

// Same model, size and band; parameters equal to rel_tol (0 = bit-exact); projections to px_tol.
void expectSameCamera(const Camera& expected, const Camera& actual, double rel_tol, double px_tol) {
  ASSERT_EQ(expected.modelName(), actual.modelName());
  EXPECT_EQ(expected.width(), actual.width());
  EXPECT_EQ(expected.height(), actual.height());
  const std::vector<double> pe = expected.params(), pa = actual.params();
  ASSERT_EQ(pe.size(), pa.size());
  const auto names = expected.paramNames();
  for (size_t i = 0; i < pe.size(); ++i) {
    if (rel_tol == 0) {
      EXPECT_EQ(pe[i], pa[i]) << names[i];
    } else {
      EXPECT_NEAR(pe[i], pa[i], rel_tol * std::max(1.0, std::abs(pe[i]))) << names[i];
    }
  }
  EXPECT_NEAR(expected.thetaMinRad(), actual.thetaMinRad(), 1e-9);
  EXPECT_NEAR(expected.thetaMaxRad(), actual.thetaMaxRad(), 1e-9);
  int compared = 0;
  EXPECT_LE(maxProjectionDifferencePx(expected, actual, &compared), px_tol);
  EXPECT_GT(compared, 1000);
}

Eigen::Matrix4d sampleTCamImu() {
  Eigen::Matrix4d T;
  T << 0.0148655429818, -0.999880929698, 0.00414029679422, -0.0216401454975,  //
      0.999557249008, 0.0149672133247, 0.025715529948, -0.064676986768,       //
      -0.0257744366974, 0.00375618835797, 0.999660727178, 0.00981073058949,   //
      0.0, 0.0, 0.0, 1.0;
  return T;
}

// ----------------------------------------------------------------------------- built-in file

TEST_F(CalibrationIoTest, ReadsTheBuiltInPalCalibration) {
  EXPECT_EQ(detectFormat(kBuiltInPal), CalibrationFormat::kCamodocalYaml);
  const Calibration calib = readCalibration(kBuiltInPal);
  EXPECT_EQ(calib.camera.modelName(), "scaramuzza");
  EXPECT_EQ(calib.camera_name, "pal");
  EXPECT_EQ(calib.camera.width(), 1280);
  EXPECT_EQ(calib.camera.height(), 960);
  ASSERT_TRUE(calib.mask.has_value());
  EXPECT_EQ(calib.mask->center_x, 645.107791);
  EXPECT_EQ(calib.mask->center_y, 486.025172);
  EXPECT_EQ(calib.mask->min_r, 160);
  EXPECT_EQ(calib.mask->max_r, 500);
  EXPECT_NEAR(calib.camera.thetaMinRad() * kDegPerRad, 38.1, 0.1);
  EXPECT_NEAR(calib.camera.thetaMaxRad() * kDegPerRad, 116.8, 0.1);
  const auto& m = std::get<camera::ScaramuzzaCamera<double>>(calib.camera.model());
  EXPECT_EQ(m.poly().size(), 5);
  EXPECT_EQ(m.poly()(0), -2.445239e+02);
  EXPECT_EQ(m.invPoly().size(), 14);  // p14..p19 are zero padding
  EXPECT_EQ(m.c(), 1.0);
  EXPECT_EQ(m.cx(), 645.107791);
  EXPECT_EQ(m.cy(), 486.025172);
  std::printf("[ measure  ] built-in PAL band [%.4f, %.4f] deg\n", calib.camera.thetaMinRad() * kDegPerRad,
              calib.camera.thetaMaxRad() * kDegPerRad);
}

// The band from the mask keeps every valid pixel inside the annulus, also for a mask whose centre
// is off the principal point and a skewed affine matrix (the band then is narrower than the ring).
TEST_F(CalibrationIoTest, AnnularMaskBandKeepsValidPixelsInsideTheAnnulus) {
  for (const auto& [name, cam0] : sampleCameras()) {
    if (name != "pal" && name != "scaramuzza_skewed") continue;
    SCOPED_TRACE(name);
    Camera cam = cam0;
    const AnnularMask mask{647.5, 483.0, 170.0, 480.0};
    applyAnnularMask(&cam, mask);
    const camera::MaskImage image = cam.mask();
    long valid = 0, outside = 0;
    for (int v = 0; v < image.height; ++v) {
      for (int u = 0; u < image.width; ++u) {
        if (!image.at(u, v)) continue;
        ++valid;
        const double r = std::hypot(u - mask.center_x, v - mask.center_y);
        if (r < mask.min_r || r > mask.max_r) ++outside;
      }
    }
    EXPECT_EQ(outside, 0);
    EXPECT_GT(valid, 500000);  // most of the annulus inside the image stays valid
  }
}

TEST_F(CalibrationIoTest, AnnularMaskRejectsBadMasks) {
  Camera cam = readCalibration(kBuiltInPal).camera;
  expectCalibrationError([&] { applyAnnularMask(&cam, {640, 480, 300, 300}); }, {"max_r > min_r"});
  expectCalibrationError([&] { applyAnnularMask(&cam, {640, 480, -1, 300}); }, {"min_r >= 0"});
  expectCalibrationError([&] { applyAnnularMask(&cam, {640, 480, std::nan(""), 300}); }, {"finite"});
  expectCalibrationError([&] { applyAnnularMask(nullptr, {640, 480, 100, 300}); }, {"camera"});
}

// An LF-VIO / VINS estimator config: the camera keys among many others, OpenCV matrices included.
TEST_F(CalibrationIoTest, ReadsAnEstimatorConfig) {
  const std::string config =
      "%YAML:1.0\n"
      "\n"
      "#common parameters\n"
      "imu_topic: \"/imu0\"\n"
      "image_topic: \"/camera/image_raw\"\n"
      "output_path: \"/tmp/lfvio_output/\"\n"
      "\n"
      "#camera calibration\n"
      "model_type: SCARAMUZZA\n"
      "camera_name: camera\n"
      "image_width: 1280\n"
      "image_height: 960\n"
      "poly_parameters:\n   p0: -2.445239e+02\n   p1: 0.0\n   p2: 1.748610e-03\n   p3: -1.757770e-06\n"
      "   p4: 4.475965e-09\n"
      "inv_poly_parameters:\n   p0: 376.845565\n   p1: 246.746504\n   p2: 19.035187\n"
      "affine_parameters:\n   ac: 1.0\n   ad: 0.0\n   ae: 0.0\n   cx: 645.107791\n   cy: 486.025172\n"
      "center_x: 645.107791\ncenter_y: 486.025172\nmax_r: 500\nmin_r: 160\n"
      "\n"
      "# Extrinsic parameter between IMU and Camera.\n"
      "estimate_extrinsic: 0\n"
      "extrinsicRotation: !!opencv-matrix\n"
      "   rows: 3\n   cols: 3\n   dt: d\n   data: [0, -1, 0,\n           1, 0, 0,\n           0, 0, 1]\n"
      "extrinsicTranslation: !!opencv-matrix\n"
      "   rows: 3\n   cols: 1\n   dt: d\n   data: [0.01, 0.02, 0.03]\n"
      "max_cnt: 150\nmin_dist: 30\nfreq: 10\nF_threshold: 1.0\nshow_track: 1\nequalize: 1\nfisheye: 0\n"
      "acc_n: 0.08\ngyr_n: 0.004\ng_norm: 9.81007\n"
      "td: 0.0\nestimate_td: 0\nrolling_shutter: 0\n";
  const std::string p = writeText("lfvio_config.yaml", config);
  EXPECT_EQ(detectFormat(p), CalibrationFormat::kCamodocalYaml);
  const Calibration calib = readCalibration(p);
  EXPECT_EQ(calib.camera.modelName(), "scaramuzza");
  EXPECT_EQ(calib.camera_name, "camera");
  ASSERT_TRUE(calib.mask.has_value());
  const Calibration builtin = readCalibration(kBuiltInPal);
  EXPECT_NEAR(calib.camera.thetaMinRad(), builtin.camera.thetaMinRad(), 1e-12);
  EXPECT_NEAR(calib.camera.thetaMaxRad(), builtin.camera.thetaMaxRad(), 1e-12);
  EXPECT_EQ(std::get<camera::ScaramuzzaCamera<double>>(calib.camera.model()).invPoly().size(), 3);
}

// A hand-written camodocal file without the "%YAML:1.0" line (cv::FileStorage needs it; we add it).
TEST_F(CalibrationIoTest, ReadsCamodocalWithoutYamlDirective) {
  const std::string p =
      writeText("kb.yaml",
                "model_type: kannala_brandt\ncamera_name: fisheye\nimage_width: 1280\n"
                "image_height: 1024\nprojection_parameters:\n   k2: 0.018\n   k3: -2.8e-4\n"
                "   k4: -1.36e-3\n   k5: -1.99e-4\n   mu: 256.9\n   mv: 257.2\n   u0: 609.3\n"
                "   v0: 521.1\n");
  EXPECT_EQ(detectFormat(p), CalibrationFormat::kCamodocalYaml);
  const Calibration calib = readCalibration(p);
  EXPECT_EQ(calib.camera.modelName(), "kannala_brandt");
  // camodocal's k2..k5 are our k1..k4.
  const std::vector<double> expected = {256.9, 257.2, 609.3, 521.1, 0.018, -2.8e-4, -1.36e-3, -1.99e-4};
  EXPECT_EQ(calib.camera.params(), expected);
  EXPECT_FALSE(calib.mask.has_value());
}

TEST_F(CalibrationIoTest, ReadsCamodocalMeiAndPinholeInCamodocalOrder) {
  const std::string mei =
      writeText("mei.yaml",
                "%YAML:1.0\n---\nmodel_type: MEI\ncamera_name: omni\nimage_width: 752\n"
                "image_height: 480\nmirror_parameters:\n   xi: 1.5\n"
                "distortion_parameters:\n   k1: -0.1\n   k2: 0.02\n   p1: 1e-4\n   p2: -2e-4\n"
                "projection_parameters:\n   gamma1: 800.5\n   gamma2: 801.5\n   u0: 376.1\n"
                "   v0: 240.2\n");
  EXPECT_EQ(readCalibration(mei).camera.params(),
            (std::vector<double>{1.5, -0.1, 0.02, 1e-4, -2e-4, 800.5, 801.5, 376.1, 240.2}));
  const std::string pinhole =
      writeText("pinhole.yaml",
                "%YAML:1.0\n---\nmodel_type: PINHOLE\ncamera_name: cam0\nimage_width: 752\n"
                "image_height: 480\ndistortion_parameters:\n   k1: -0.28\n   k2: 0.074\n"
                "   p1: 1.9e-4\n   p2: 1.8e-5\nprojection_parameters:\n   fx: 461.6\n"
                "   fy: 460.3\n   cx: 363.0\n   cy: 248.1\n");
  EXPECT_EQ(readCalibration(pinhole).camera.params(),
            (std::vector<double>{461.6, 460.3, 363.0, 248.1, -0.28, 0.074, 1.9e-4, 1.8e-5}));
}

// ----------------------------------------------------------------------------- round trips

TEST_F(CalibrationIoTest, CamodocalRoundTripIsBitExact) {
  for (const auto& [name, cam] : sampleCameras()) {
    SCOPED_TRACE(name);
    Calibration calib;
    calib.camera = cam;
    calib.camera_name = "cam \"" + name + "\": a\\b";  // quoting and escapes survive
    const std::string p = path(name + ".yaml");
    if (name == "double_sphere" || name == "eucm") {
      expectCalibrationError([&] { writeCamodocalYaml(calib, p); }, {p, "camodocal", name});
      EXPECT_FALSE(fs::exists(p));
      EXPECT_FALSE(fs::exists(p + ".tmp"));
      continue;
    }
    writeCamodocalYaml(calib, p);
    EXPECT_FALSE(fs::exists(p + ".tmp"));
    EXPECT_EQ(detectFormat(p), CalibrationFormat::kCamodocalYaml);
    const Calibration back = readCalibration(p);
    EXPECT_EQ(back.camera_name, calib.camera_name);
    EXPECT_FALSE(back.mask.has_value());
    expectSameCamera(cam, back.camera, 0.0, 0.0);
    if (const auto* m = std::get_if<camera::ScaramuzzaCamera<double>>(&cam.model())) {
      const auto& mb = std::get<camera::ScaramuzzaCamera<double>>(back.camera.model());
      EXPECT_EQ(m->invPoly(), mb.invPoly());
    }
  }
}

TEST_F(CalibrationIoTest, CamodocalRoundTripKeepsTheMaskAndBand) {
  const Calibration calib = readCalibration(kBuiltInPal);
  const std::string p = path("pal.yaml");
  writeCamodocalYaml(calib, p);
  const Calibration back = readCalibration(p);
  ASSERT_TRUE(back.mask.has_value());
  EXPECT_EQ(back.mask->center_x, calib.mask->center_x);
  EXPECT_EQ(back.mask->center_y, calib.mask->center_y);
  EXPECT_EQ(back.mask->min_r, calib.mask->min_r);
  EXPECT_EQ(back.mask->max_r, calib.mask->max_r);
  EXPECT_EQ(back.camera.thetaMinRad(), calib.camera.thetaMinRad());
  EXPECT_EQ(back.camera.thetaMaxRad(), calib.camera.thetaMaxRad());
  expectSameCamera(calib.camera, back.camera, 0.0, 0.0);
  // Writing again gives the same bytes (the writer is deterministic), replacing the old file.
  const std::string first = readText(p);
  writeCamodocalYaml(back, p);
  EXPECT_EQ(readText(p), first);
}

TEST_F(CalibrationIoTest, KalibrRoundTripIsBitExact) {
  for (const auto& [name, cam] : sampleCameras()) {
    SCOPED_TRACE(name);
    Calibration calib;
    calib.camera = cam;
    calib.rostopic = "/" + name + "/image_raw";
    calib.T_cam_imu = sampleTCamImu();
    const std::string p = path(name + "_camchain.yaml");
    if (name == "pal" || name == "scaramuzza_skewed") {
      expectCalibrationError([&] { writeKalibrYaml(calib, p); }, {p, "Kalibr", "scaramuzza"});
      EXPECT_FALSE(fs::exists(p));
      continue;
    }
    writeKalibrYaml(calib, p, "cam1");
    EXPECT_FALSE(fs::exists(p + ".tmp"));
    EXPECT_EQ(detectFormat(p), CalibrationFormat::kKalibrYaml);
    const Calibration back = readKalibrYaml(p, "cam1");
    EXPECT_EQ(back.camera_name, "cam1");
    EXPECT_EQ(back.rostopic, calib.rostopic);
    ASSERT_TRUE(back.T_cam_imu.has_value());
    EXPECT_EQ(*back.T_cam_imu, *calib.T_cam_imu);
    expectSameCamera(cam, back.camera, 0.0, 0.0);
    // Through the generic API the cam key comes from camera_name.
    const std::string p2 = path(name + "_generic.yaml");
    writeCalibration(back, p2, CalibrationFormat::kKalibrYaml);
    expectSameCamera(cam, readKalibrYaml(p2, "cam1").camera, 0.0, 0.0);
  }
}

TEST_F(CalibrationIoTest, OcamCalibRoundTrip) {
  for (const auto& [name, cam] : sampleCameras()) {
    SCOPED_TRACE(name);
    Calibration calib;
    calib.camera = cam;
    const std::string p = path(name + "_calib_results.txt");
    if (name != "pal" && name != "scaramuzza_skewed") {
      expectCalibrationError([&] { writeOcamCalibTxt(calib, p); }, {p, "OCamCalib", "Scaramuzza"});
      continue;
    }
    writeOcamCalibTxt(calib, p);
    EXPECT_FALSE(fs::exists(p + ".tmp"));
    EXPECT_EQ(detectFormat(p), CalibrationFormat::kOcamCalibTxt);
    const Calibration back = readCalibration(p);
    // The format needs a conversion (1/c, c^(1-i)): equal to rounding, not bit-exact.
    expectSameCamera(cam, back.camera, 1e-12, 1e-9);
    const auto& m = std::get<camera::ScaramuzzaCamera<double>>(cam.model());
    const auto& mb = std::get<camera::ScaramuzzaCamera<double>>(back.camera.model());
    ASSERT_EQ(m.invPoly().size(), mb.invPoly().size());
    for (int i = 0; i < m.invPoly().size(); ++i) {
      EXPECT_NEAR(m.invPoly()(i), mb.invPoly()(i), 1e-12 * std::max(1.0, std::abs(m.invPoly()(i))));
    }
  }
}

// ----------------------------------------------------------------------------- OCamCalib convention

TEST_F(CalibrationIoTest, OcamCalibConversionMatchesOcamCalibFormulas) {
  const std::string p = writeText("calib_results.txt", kOcamExample);
  EXPECT_EQ(detectFormat(p), CalibrationFormat::kOcamCalibTxt);
  const Calibration calib = readCalibration(p);
  ASSERT_EQ(calib.camera.modelName(), "scaramuzza");
  EXPECT_EQ(calib.camera.width(), 1280);
  EXPECT_EQ(calib.camera.height(), 960);
  EXPECT_FALSE(calib.mask.has_value());
  const OcamNumbers o;

  // Lift: our camera's unproject against OCamCalib's cam2world in our frame, over the image.
  double max_angle_rad = 0;
  int compared = 0;
  for (int row = 0; row < o.height; row += 20) {
    for (int col = 0; col < o.width; col += 20) {
      Eigen::Vector3d bearing;
      calib.camera.unproject(Eigen::Vector2d(col, row), &bearing);
      if (std::hypot(row - o.xc, col - o.yc) < 550) {
        ASSERT_TRUE(bearing.allFinite()) << col << " " << row;
      }
      if (!bearing.allFinite()) continue;
      max_angle_rad = std::max(max_angle_rad, angleRad(bearing, ocamLiftInOurFrame(o, row, col)));
      ++compared;
    }
  }
  EXPECT_GT(compared, 2500);
  EXPECT_LT(max_angle_rad, 1e-9);

  // Projection: OCamCalib rays at radius 500 px land back on their pixel through our camera, but
  // not through a camera that copied c, d, e across (only swapping the centre).
  const auto& m = std::get<camera::ScaramuzzaCamera<double>>(calib.camera.model());
  Eigen::VectorXd poly(5);
  for (int i = 0; i < 5; ++i) poly(i) = o.poly[i];
  const Camera shortcut(camera::ScaramuzzaCamera<double>(o.width, o.height, poly, Eigen::VectorXd(), o.c, o.d,
                                                         o.e, o.yc, o.xc));
  double max_exact_px = 0, max_shortcut_px = 0;
  for (int k = 0; k < 360; ++k) {
    const double phi = 2 * std::numbers::pi * k / 360.0;
    const double col = o.yc + 500 * std::cos(phi), row = o.xc + 500 * std::sin(phi);
    const Eigen::Vector3d ray = ocamLiftInOurFrame(o, row, col);
    Eigen::Vector2d px_exact, px_shortcut;
    calib.camera.project(ray, &px_exact);
    shortcut.project(ray, &px_shortcut);
    ASSERT_TRUE(px_exact.allFinite() && px_shortcut.allFinite());
    max_exact_px = std::max(max_exact_px, (px_exact - Eigen::Vector2d(col, row)).norm());
    max_shortcut_px = std::max(max_shortcut_px, (px_shortcut - Eigen::Vector2d(col, row)).norm());
  }
  EXPECT_LT(max_exact_px, 1e-7);
  EXPECT_GT(max_shortcut_px, 0.01);
  std::printf(
      "[ measure  ] OCamCalib lift vs ours: max %.3g rad over %d pixels; at r = 500 px: exact %.3g px, "
      "shortcut %.4f px\n",
      max_angle_rad, compared, max_exact_px, max_shortcut_px);

  // The numbers of the conversion itself.
  EXPECT_NEAR(m.c(), 1 / o.c, 1e-15);
  EXPECT_NEAR(m.d(), o.e / o.c, 1e-15);
  EXPECT_NEAR(m.e(), o.d / o.c, 1e-15);
  EXPECT_EQ(m.cx(), o.yc);
  EXPECT_EQ(m.cy(), o.xc);
  for (int i = 0; i < 5; ++i)
    EXPECT_NEAR(m.poly()(i), o.poly[i] * std::pow(o.c, 1 - i), 1e-15 * std::abs(o.poly[i]));
  EXPECT_EQ(m.invPoly().size(), 14);
  EXPECT_NEAR(m.invPoly()(0), 376.943961 * o.c, 1e-12);
}

TEST_F(CalibrationIoTest, OcamCalibToCamodocalAndBack) {
  const std::string txt = writeText("calib_results.txt", kOcamExample);
  const Calibration from_ocam = readCalibration(txt);
  // OCamCalib -> camodocal -> read: bit-exact (camodocal needs no conversion).
  const std::string yaml = path("converted.yaml");
  writeCamodocalYaml(from_ocam, yaml);
  const Calibration from_yaml = readCalibration(yaml);
  expectSameCamera(from_ocam.camera, from_yaml.camera, 0.0, 0.0);
  // ... -> OCamCalib again: the original numbers come back (to rounding).
  const std::string txt2 = path("calib_results_again.txt");
  writeOcamCalibTxt(from_yaml, txt2);
  std::istringstream in(readText(txt2));
  std::vector<std::vector<double>> lines;
  for (std::string line; std::getline(in, line);) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream tokens(line);
    lines.emplace_back();
    for (double v; tokens >> v;) lines.back().push_back(v);
  }
  ASSERT_EQ(lines.size(), 5u);
  const OcamNumbers o;
  ASSERT_EQ(lines[0].size(), 6u);
  for (int i = 0; i < 5; ++i)
    EXPECT_NEAR(lines[0][i + 1], o.poly[i], 1e-14 * std::abs(o.poly[i])) << "a" << i;
  ASSERT_EQ(lines[1].size(), 15u);
  EXPECT_NEAR(lines[1][1], 376.943961, 1e-12);
  EXPECT_NEAR(lines[1][14], 0.280377, 1e-14);
  EXPECT_EQ(lines[2], (std::vector<double>{o.xc, o.yc}));
  EXPECT_NEAR(lines[3][0], o.c, 1e-15);
  EXPECT_NEAR(lines[3][1], o.d, 1e-18);
  EXPECT_NEAR(lines[3][2], o.e, 1e-18);
  EXPECT_EQ(lines[4], (std::vector<double>{960, 1280}));
}

// ----------------------------------------------------------------------------- Kalibr specifics

TEST_F(CalibrationIoTest, ReadsKalibrCamchain) {
  const std::string p = writeText("camchain-imucam.yaml",
                                  "cam0:\n"
                                  "  T_cam_imu:\n"
                                  "  - [0.0, -1.0, 0.0, 0.01]\n"
                                  "  - [1.0, 0.0, 0.0, 0.02]\n"
                                  "  - [0.0, 0.0, 1.0, 0.03]\n"
                                  "  - [0.0, 0.0, 0.0, 1.0]\n"
                                  "  cam_overlaps: [1]\n"
                                  "  camera_model: omni\n"
                                  "  distortion_coeffs: [-0.2, 0.05, 0.0001, -0.0002]\n"
                                  "  distortion_model: radtan\n"
                                  "  intrinsics: [1.1, 700.0, 701.0, 640.5, 480.5]\n"
                                  "  resolution: [1280, 960]\n"
                                  "  rostopic: /cam0/image_raw\n"
                                  "  timeshift_cam_imu: 0.001\n"
                                  "cam1:\n"
                                  "  camera_model: ds\n"
                                  "  intrinsics: [-0.2, 0.6, 350, 351, 640, 480]\n"
                                  "  distortion_model: none\n"
                                  "  distortion_coeffs: []\n"
                                  "  resolution: [1280, 960]\n"
                                  "cam2:\n"
                                  "  camera_model: eucm\n"
                                  "  intrinsics: [0.6, 1.1, 460, 461, 640, 480]\n"
                                  "  distortion_model: none\n"
                                  "  resolution: [1280, 960]\n"
                                  "cam3:\n"
                                  "  camera_model: pinhole\n"
                                  "  intrinsics: [380, 381, 640, 480]\n"
                                  "  distortion_model: equidistant\n"
                                  "  distortion_coeffs: [0.01, -0.005, 0.001, -0.0002]\n"
                                  "  resolution: [1280, 960]\n"
                                  "cam4:\n"
                                  "  camera_model: omni\n"
                                  "  intrinsics: [0.9, 300, 301, 640, 480]\n"
                                  "  distortion_model: none\n"
                                  "  distortion_coeffs: []\n"
                                  "  resolution: [1280, 960]\n"
                                  "cam5:\n"
                                  "  camera_model: pinhole\n"
                                  "  intrinsics: [500, 501, 640, 480]\n"
                                  "  distortion_model: none\n"
                                  "  distortion_coeffs: []\n"
                                  "  resolution: [1280, 960]\n");
  EXPECT_EQ(detectFormat(p), CalibrationFormat::kKalibrYaml);
  const Calibration c0 = readCalibration(p);  // cam0 by default
  EXPECT_EQ(c0.camera_name, "cam0");
  EXPECT_EQ(c0.camera.modelName(), "mei");
  EXPECT_EQ(c0.camera.params(),
            (std::vector<double>{1.1, -0.2, 0.05, 0.0001, -0.0002, 700, 701, 640.5, 480.5}));
  EXPECT_EQ(c0.rostopic, "/cam0/image_raw");
  ASSERT_TRUE(c0.T_cam_imu.has_value());
  EXPECT_EQ((*c0.T_cam_imu)(0, 1), -1.0);
  EXPECT_EQ((*c0.T_cam_imu)(2, 3), 0.03);
  const Calibration c1 = readKalibrYaml(p, "cam1");
  EXPECT_EQ(c1.camera.modelName(), "double_sphere");
  EXPECT_EQ(c1.camera.params(), (std::vector<double>{350, 351, 640, 480, -0.2, 0.6}));
  EXPECT_FALSE(c1.T_cam_imu.has_value());
  EXPECT_TRUE(c1.rostopic.empty());
  const Calibration c2 = readKalibrYaml(p, "cam2");
  EXPECT_EQ(c2.camera.modelName(), "eucm");
  EXPECT_EQ(c2.camera.params(), (std::vector<double>{460, 461, 640, 480, 0.6, 1.1}));
  const Calibration c3 = readKalibrYaml(p, "cam3");
  EXPECT_EQ(c3.camera.modelName(), "kannala_brandt");
  EXPECT_EQ(c3.camera.params(), (std::vector<double>{380, 381, 640, 480, 0.01, -0.005, 0.001, -0.0002}));
  const Calibration c4 = readKalibrYaml(p, "cam4");
  EXPECT_EQ(c4.camera.modelName(), "mei");
  EXPECT_EQ(c4.camera.params(), (std::vector<double>{0.9, 0, 0, 0, 0, 300, 301, 640, 480}));
  const Calibration c5 = readKalibrYaml(p, "cam5");
  EXPECT_EQ(c5.camera.modelName(), "pinhole");
  EXPECT_EQ(c5.camera.params(), (std::vector<double>{500, 501, 640, 480, 0, 0, 0, 0}));
  expectCalibrationError([&] { readKalibrYaml(p, "cam7"); }, {p, "cam7", "cam0, cam1"});
}

// ----------------------------------------------------------------------------- malformed input

class MalformedCamodocalTest : public CalibrationIoTest {
 protected:
  // The built-in file with one edit; expects a CalibrationError naming the file and the needles.
  void expectError(const std::string& name, const std::string& from, const std::string& to,
                   const std::vector<std::string>& needles) {
    SCOPED_TRACE(name);
    const std::string p = writeText(name + ".yaml", replaceOnce(readText(kBuiltInPal), from, to));
    std::vector<std::string> all = needles;
    all.push_back(p);
    expectCalibrationError([&] { readCamodocalYaml(p); }, all);
    expectCalibrationError([&] { readCalibration(p); }, all);
  }
};

TEST_F(MalformedCamodocalTest, NamesTheFileAndTheKey) {
  const std::string poly_block =
      "poly_parameters:\n   p0: -2.445239e+02\n   p1: 0.000000e+00\n   p2: 1.748610e-03\n"
      "   p3: -1.757770e-06\n   p4: 4.475965e-09\n";
  expectError("missing_poly", poly_block, "", {"'poly_parameters'", "missing"});
  expectError("missing_p3", "   p3: -1.757770e-06\n", "", {"'poly_parameters.p3'", "missing"});
  expectError("string_number", "   p2: 1.748610e-03\n", "   p2: abc\n",
              {"'poly_parameters.p2'", "expected a number", "'abc'"});
  expectError("unknown_model", "model_type: scaramuzza", "model_type: fisheye_foo",
              {"'model_type'", "fisheye_foo", "SCARAMUZZA, MEI, KANNALA_BRANDT, PINHOLE"});
  expectError("partial_mask", "max_r: 500", "", {"max_r", "center_x, center_y, min_r"});
  expectError("missing_width", "image_width: 1280\n", "", {"'image_width'", "missing"});
  expectError("zero_width", "image_width: 1280\n", "image_width: 0\n", {"'image_width'", "> 0"});
  expectError("real_width", "image_width: 1280\n", "image_width: 1280.5\n", {"'image_width'", "integer"});
  expectError("positive_a0", "   p0: -2.445239e+02\n", "   p0: 2.445239e+02\n",
              {"'poly_parameters.p0'", "a0 < 0"});
  expectError("singular_affine", "   ac: 1.000000\n", "   ac: 0.0\n", {"affine_parameters.ac", "invertible"});
  expectError("poly_p5", "   p4: 4.475965e-09\n", "   p4: 4.475965e-09\n   p5: 1e-12\n",
              {"'poly_parameters.p5'", "p0..p4"});
  expectError("inv_poly_gap", "   p3: 23.840497\n", "", {"'inv_poly_parameters.p3'", "missing"});
  expectError("nan", "   cx: 645.107791\n", "   cx: .nan\n", {"'affine_parameters.cx'", "finite"});
  expectError("syntax", "image_height: 960\n", "image_height: [960\n", {"line", "malformed YAML"});
  expectError("mask_inside_out", "min_r: 160", "min_r: 600", {"min_r", "max_r > min_r"});
  expectError("not_a_map", "affine_parameters:\n", "affine_parameters: 3\naffine_parameters_old:\n",
              {"'affine_parameters'", "mapping"});
}

TEST_F(CalibrationIoTest, CamodocalModelChecks) {
  const std::string mei_text =
      "%YAML:1.0\n---\nmodel_type: mei\ncamera_name: c\nimage_width: 752\nimage_height: 480\n"
      "mirror_parameters:\n   xi: XI\ndistortion_parameters:\n   k1: 0\n   k2: 0\n   p1: 0\n   p2: 0\n"
      "projection_parameters:\n   gamma1: G1\n   gamma2: 800\n   u0: 376\n   v0: 240\n";
  const std::string neg_xi =
      writeText("neg_xi.yaml", replaceOnce(replaceOnce(mei_text, "XI", "-0.5"), "G1", "800"));
  expectCalibrationError([&] { readCalibration(neg_xi); }, {neg_xi, "'mirror_parameters.xi'", "xi >= 0"});
  const std::string neg_gamma =
      writeText("neg_gamma.yaml", replaceOnce(replaceOnce(mei_text, "XI", "1.2"), "G1", "-800"));
  expectCalibrationError([&] { readCalibration(neg_gamma); },
                         {neg_gamma, "'projection_parameters.gamma1'", "gamma1 > 0"});
  const std::string missing_mirror =
      writeText("missing_mirror.yaml", replaceOnce(replaceOnce(replaceOnce(mei_text, "XI", "1"), "G1", "800"),
                                                   "mirror_parameters:\n   xi: 1\n", ""));
  expectCalibrationError([&] { readCalibration(missing_mirror); }, {missing_mirror, "'mirror_parameters'"});
}

TEST_F(CalibrationIoTest, MalformedKalibrNamesTheFileAndTheKey) {
  const std::string good =
      "cam0:\n  camera_model: omni\n  intrinsics: [1.1, 700.0, 701.0, 640.5, 480.5]\n"
      "  distortion_model: radtan\n  distortion_coeffs: [-0.2, 0.05, 0.0001, -0.0002]\n"
      "  resolution: [1280, 960]\n";
  ASSERT_NO_THROW(readKalibrYaml(writeText("good.yaml", good)));
  struct Case {
    std::string name, from, to;
    std::vector<std::string> needles;
  };
  const std::vector<Case> cases = {
      {"short_intrinsics",
       "[1.1, 700.0, 701.0, 640.5, 480.5]",
       "[1.1, 700.0, 701.0, 640.5]",
       {"'cam0.intrinsics'", "expected 5 numbers", "[xi, fu, fv, pu, pv]", "found 4"}},
      {"syntax", "[1280, 960]", "[1280, 960", {"line 7, column 1", "YAML syntax error"}},
      {"unsupported", "distortion_model: radtan", "distortion_model: equidistant", {"omni+equidistant"}},
      {"long_distortion",
       "[-0.2, 0.05, 0.0001, -0.0002]",
       "[-0.2, 0.05, 0.0001, -0.0002, 0.1]",
       {"'cam0.distortion_coeffs'", "expected 4", "found 5"}},
      {"string_number", "701.0", "abc", {"'cam0.intrinsics[2]'", "expected a number", "'abc'"}},
      {"missing_resolution", "  resolution: [1280, 960]\n", "", {"'cam0.resolution'", "missing"}},
      {"real_resolution", "[1280, 960]", "[1280.5, 960]", {"'cam0.resolution[0]'", "integer"}},
      {"neg_xi", "[1.1, 700.0", "[-1.1, 700.0", {"'cam0.intrinsics[0]'", "(xi, line 3)", "xi >= 0"}},
      {"missing_model", "  camera_model: omni\n", "", {"'cam0.camera_model'", "missing"}},
      {"cam_key", "cam0:", "cam1:", {"'cam0'", "missing", "cam1"}},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    const std::string p = writeText(c.name + ".yaml", replaceOnce(good, c.from, c.to));
    std::vector<std::string> needles = c.needles;
    needles.push_back(p);
    expectCalibrationError([&] { readKalibrYaml(p); }, needles);
  }
  const std::string ds =
      writeText("ds_alpha.yaml",
                "cam0:\n  camera_model: ds\n  intrinsics: [-0.2, 1.6, 350, 351, 640, 480]\n"
                "  distortion_model: none\n  distortion_coeffs: []\n  resolution: [1280, 960]\n");
  expectCalibrationError([&] { readKalibrYaml(ds); }, {ds, "'cam0.intrinsics[1]'", "alpha in [0, 1]"});
  const std::string eucm =
      writeText("eucm_beta.yaml",
                "cam0:\n  camera_model: eucm\n  intrinsics: [0.6, -1, 460, 461, 640, 480]\n"
                "  distortion_model: none\n  resolution: [1280, 960]\n");
  expectCalibrationError([&] { readKalibrYaml(eucm); }, {eucm, "'cam0.intrinsics[1]'", "beta > 0"});
}

TEST_F(CalibrationIoTest, MalformedOcamCalibNamesTheFileAndTheLine) {
  const std::string text = kOcamExample;
  // Truncated after the centre: the affine parameters are missing.
  const std::string truncated = writeText("truncated.txt", text.substr(0, text.find("#affine")));
  expectCalibrationError([&] { readOcamCalibTxt(truncated); }, {truncated, "affine parameters", "truncated"});
  // readCalibration has to detect the format first: the OCamCalib reason is in its message.
  expectCalibrationError([&] { readCalibration(truncated); },
                         {truncated, "affine parameters", "unknown calibration"});
  const std::string few =
      writeText("few.txt", text.substr(0, text.find("14 376")) + "14 376.943961 246.867309 17.112154\n" +
                               text.substr(text.find("\n", text.find("14 376")) + 1));
  expectCalibrationError(
      [&] { readOcamCalibTxt(few); },
      {few, "line 7", "inverse polynomial 'M i0 .. i(M-1)'", "with 14 numbers", "found 3"});
  const std::string nan_text =
      writeText("nonnumber.txt", replaceOnce(text, "1.000045 0.000016", "1.000045 x16"));
  expectCalibrationError([&] { readOcamCalibTxt(nan_text); }, {nan_text, "line 15", "affine", "'x16'"});
  const std::string center =
      writeText("center.txt", replaceOnce(text, "485.978236 645.104835", "485.978236"));
  expectCalibrationError([&] { readOcamCalibTxt(center); }, {center, "line 11", "centre", "found 1"});
  const std::string extra = writeText("extra.txt", text + "1 2 3\n");
  expectCalibrationError([&] { readOcamCalibTxt(extra); }, {extra, "line 20", "unexpected data"});
  const std::string neg_c =
      writeText("neg_c.txt", replaceOnce(text, "1.000045 0.000016", "-1.000045 0.000016"));
  expectCalibrationError([&] { readOcamCalibTxt(neg_c); }, {neg_c, "line 15", "c > 0"});
  const std::string pos_a0 = writeText("pos_a0.txt", replaceOnce(text, "5 -2.463506e+02", "5 2.463506e+02"));
  expectCalibrationError([&] { readOcamCalibTxt(pos_a0); }, {pos_a0, "line 3", "(a0)", "a0 < 0"});
  const std::string zero_size = writeText("zero_size.txt", replaceOnce(text, "960 1280", "0 1280"));
  expectCalibrationError([&] { readOcamCalibTxt(zero_size); }, {zero_size, "line 19", "height", "> 0"});
}

// Kalibr's imu yaml in its two forms (flat: the imu.yaml given to Kalibr, TUM-VI's
// dso/imu_config.yaml; nested under imu0: kalibr_calibrate_imu_camera's output, palsim's
// calib/kalibr_imu.yaml, OpenVINS's %YAML:1.0 one), values bit-exact; EuRoC's imu0/sensor.yaml.
TEST_F(CalibrationIoTest, ReadsKalibrImuYamlInBothForms) {
  const std::string flat = writeText("imu_config.yaml",
                                     "rostopic: /imu0\nupdate_rate: 200.0  # Hz\n\n"
                                     "#accelerometer_noise_density: 0.0014     # m/s^1.5\n"
                                     "accelerometer_noise_density: 0.0028     # m/s^1.5\n"
                                     "accelerometer_random_walk:   0.00086    # m/s^2.5\n"
                                     "gyroscope_noise_density:     0.00016    # rad/s^0.5\n"
                                     "gyroscope_random_walk:       0.000022   # rad/s^1.5\n");
  // What was read, field by field: acc_n, acc_w, gyr_n, gyr_w, rostopic, update_rate, key prefix.
  const auto expectRead = [](const std::optional<ImuNoiseYaml>& y, const std::vector<double>& noise,
                             const std::string& topic, std::optional<double> rate, const std::string& prefix) {
    ASSERT_TRUE(y.has_value());
    EXPECT_EQ((std::vector<double>{y->accelerometer_noise_density, y->accelerometer_random_walk,
                                   y->gyroscope_noise_density, y->gyroscope_random_walk}),
              noise);
    EXPECT_EQ(y->rostopic, topic);
    EXPECT_EQ(y->update_rate_hz, rate);
    EXPECT_EQ(y->key_prefix, prefix);
  };
  expectRead(readImuNoiseYaml(flat), {0.0028, 0.00086, 0.00016, 0.000022}, "/imu0", 200.0, "");

  const std::string nested = writeText(
      "imu.yaml",
      "%YAML:1.0 # need to specify the file type at the top!\n\nimu0:\n  T_i_b:\n    - [1.0, 0.0, 0.0, 0.0]\n"
      "    - [0.0, 1.0, 0.0, 0.0]\n    - [0.0, 0.0, 1.0, 0.0]\n    - [0.0, 0.0, 0.0, 1.0]\n"
      "  accelerometer_noise_density: 2.0000e-3\n  accelerometer_random_walk: 3.0000e-3\n"
      "  gyroscope_noise_density: 1.6968e-04\n  gyroscope_random_walk: 1.9393e-05\n"
      "  model: calibrated\n  rostopic: /snappy_imu\n  time_offset: 0.0\n  update_rate: 1000.0\n");
  expectRead(readImuNoiseYaml(nested), {2.0e-3, 3.0e-3, 1.6968e-04, 1.9393e-05}, "/snappy_imu", 1000.0, "imu0.");

  // EuRoC's imu0/sensor.yaml: the same four keys, no topic, no update_rate (rate_hz is EuRoC's).
  const std::string euroc = writeText(
      "sensor.yaml",
      "#Default imu sensor yaml file\nsensor_type: imu\ncomment: VI-Sensor IMU (ADIS16448)\n\nT_BS:\n  cols: 4\n"
      "  rows: 4\n  data: [1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0]\n"
      "rate_hz: 200\n\ngyroscope_noise_density: 1.6968e-04     # [ rad / s / sqrt(Hz) ]\n"
      "gyroscope_random_walk: 1.9393e-05       # [ rad / s^2 / sqrt(Hz) ]\n"
      "accelerometer_noise_density: 2.0000e-3  # [ m / s^2 / sqrt(Hz) ]\n"
      "accelerometer_random_walk: 3.0000e-3    # [ m / s^3 / sqrt(Hz) ]\n");
  expectRead(readImuNoiseYaml(euroc, /*require_noise=*/false), {2.0e-3, 3.0e-3, 1.6968e-04, 1.9393e-05}, "",
             std::nullopt, "");
  // A file without the noise keys is no source when they are not required.
  EXPECT_FALSE(readImuNoiseYaml(writeText("no_noise.yaml", "sensor_type: imu\nrate_hz: 200\n"), false));
}

TEST_F(CalibrationIoTest, MalformedKalibrImuYamlNamesTheFileAndTheKey) {
  const std::string good =
      "imu0:\n  accelerometer_noise_density: 0.002\n  accelerometer_random_walk: 0.003\n"
      "  gyroscope_noise_density: 0.00017\n  gyroscope_random_walk: 2.0e-5\n  rostopic: /imu0\n"
      "  update_rate: 200.0\n";
  const std::string p = path("bad_imu.yaml");
  const std::vector<std::pair<std::string, std::vector<std::string>>> cases = {
      {replaceOnce(good, "  gyroscope_random_walk: 2.0e-5\n", ""),
       {p + ": key 'imu0.gyroscope_random_walk': missing, expected a Kalibr imu yaml"}},
      {replaceOnce(good, "0.00017", "fast"),
       {p + ": key 'imu0.gyroscope_noise_density' (line 4): expected a number, found 'fast'"}},
      {replaceOnce(good, "0.003", "-0.003"),
       {p + ": key 'imu0.accelerometer_random_walk' (line 3): expected a noise density or random walk >= 0",
        "found '-0.003'"}},
      {replaceOnce(good, "0.002", ".nan"), {p + ": key 'imu0.accelerometer_noise_density' (line 2): expected a finite number"}},
      {replaceOnce(good, "200.0", "0"), {p + ": key 'imu0.update_rate' (line 7): expected a rate > 0 [Hz], found '0'"}},
      {replaceOnce(good, "/imu0", "[a, b]"), {p + ": key 'imu0.rostopic' (line 6): expected a string"}},
      {"imu0: 5\n", {p + ": key 'imu0' (line 1): expected a mapping, found '5'"}},
      {"- 1\n- 2\n", {p + ": expected a Kalibr imu yaml"}},
      {"imu0: {accelerometer_noise_density: [1\n", {p + ": line ", "YAML syntax error"}},
  };
  for (const auto& [text, needles] : cases) {
    writeText("bad_imu.yaml", text);
    expectCalibrationError([&] { readImuNoiseYaml(p); }, needles);
  }
  expectCalibrationError([&] { readImuNoiseYaml(path("missing_imu.yaml")); }, {path("missing_imu.yaml"), "cannot open"});
}

TEST_F(CalibrationIoTest, NonexistentFile) {
  const std::string p = path("does_not_exist.yaml");
  expectCalibrationError([&] { readCalibration(p); }, {p, "cannot open"});
  expectCalibrationError([&] { detectFormat(p); }, {p, "cannot open"});
  expectCalibrationError([&] { readCamodocalYaml(p); }, {p, "cannot open"});
  expectCalibrationError([&] { readKalibrYaml(p); }, {p, "cannot open"});
  expectCalibrationError([&] { readOcamCalibTxt(p); }, {p, "cannot open"});
  expectCalibrationError([&] { readCalibration(dir_.string()); }, {dir_.string(), "directory"});
}

TEST_F(CalibrationIoTest, WriteToAMissingDirectoryFailsCleanly) {
  const Calibration calib = readCalibration(kBuiltInPal);
  const std::string p = path("no_such_dir/out.yaml");
  expectCalibrationError([&] { writeCamodocalYaml(calib, p); }, {p, "cannot create"});
}

// A failed write (here: a model the format cannot hold) leaves an existing file untouched.
TEST_F(CalibrationIoTest, FailedWriteLeavesTheOldFile) {
  const std::string p = writeText("keep.yaml", "old content\n");
  Eigen::Matrix<double, 6, 1> ds;
  ds << 350, 351, 640, 480, -0.2, 0.6;
  Calibration calib;
  calib.camera = Camera(camera::DoubleSphereCamera<double>(1280, 960, ds));
  EXPECT_THROW(writeCamodocalYaml(calib, p), CalibrationError);
  EXPECT_THROW(writeOcamCalibTxt(calib, p), CalibrationError);
  EXPECT_EQ(readText(p), "old content\n");
  EXPECT_FALSE(fs::exists(p + ".tmp"));
}

// ----------------------------------------------------------------------------- detection

TEST_F(CalibrationIoTest, DetectsEachFormat) {
  EXPECT_EQ(detectFormat(kBuiltInPal), CalibrationFormat::kCamodocalYaml);
  EXPECT_EQ(detectFormat(writeText("calib_results.txt", kOcamExample)), CalibrationFormat::kOcamCalibTxt);
  // By content, not by name.
  EXPECT_EQ(detectFormat(writeText("ocam.yaml", kOcamExample)), CalibrationFormat::kOcamCalibTxt);
  EXPECT_EQ(detectFormat(writeText("kalibr.txt",
                                   "cam0:\n  camera_model: pinhole\n  intrinsics: [500, 501, 640, 480]\n"
                                   "  distortion_model: radtan\n  distortion_coeffs: [0, 0, 0, 0]\n"
                                   "  resolution: [1280, 960]\n")),
            CalibrationFormat::kKalibrYaml);
  // Kalibr with a YAML 1.2 directive that OpenCV does not read.
  EXPECT_EQ(detectFormat(writeText(
                "kalibr12.yaml",
                "%YAML 1.2\n---\ncam0:\n  camera_model: pinhole\n  intrinsics: [500, 501, 640, 480]\n"
                "  distortion_model: none\n  distortion_coeffs: []\n  resolution: [1280, 960]\n")),
            CalibrationFormat::kKalibrYaml);
  const std::string other = writeText("other.yaml", "%YAML:1.0\n---\nfoo: 1\nbar: [1, 2]\n");
  expectCalibrationError([&] { detectFormat(other); }, {other, "unknown calibration format"});
  const std::string garbage = writeText("garbage.bin", std::string("\x89PNG\r\n\x1a\n\0\0\0", 11));
  expectCalibrationError([&] { detectFormat(garbage); }, {garbage, "unknown calibration format"});
  const std::string broken = writeText("broken.yaml", "%YAML:1.0\n---\nmodel_type: MEI\nfoo: [1, 2\n");
  expectCalibrationError([&] { detectFormat(broken); }, {broken, "malformed YAML"});
  EXPECT_EQ(formatName(CalibrationFormat::kKalibrYaml), "kalibr_yaml");
}

TEST_F(CalibrationIoTest, WriteCalibrationDispatches) {
  const Calibration pal = readCalibration(kBuiltInPal);
  for (const auto format : {CalibrationFormat::kCamodocalYaml, CalibrationFormat::kOcamCalibTxt}) {
    const std::string p = path("dispatch_" + formatName(format));
    writeCalibration(pal, p, format);
    EXPECT_EQ(detectFormat(p), format);
  }
  expectCalibrationError([&] { writeCalibration(pal, path("k.yaml"), CalibrationFormat::kKalibrYaml); },
                         {"Kalibr", "scaramuzza"});
}

// ----------------------------------------------------------------------------- mask PNG

TEST_F(CalibrationIoTest, WritesAMaskPng) {
  const Calibration pal = readCalibration(kBuiltInPal);
  const camera::MaskImage mask = pal.camera.mask();
  const std::string p = path("mask.png");
  writeMaskPng(mask, p);
  EXPECT_FALSE(fs::exists(p + ".tmp"));
  const std::string png = readText(p);
  ASSERT_GT(png.size(), 33u);
  EXPECT_EQ(png.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
  // IHDR: width and height, big endian, at bytes 16..23; bit depth 8, colour type 0 (gray).
  auto be32 = [&](size_t at) {
    uint32_t v = 0;
    for (size_t i = 0; i < 4; ++i) v = (v << 8) | static_cast<unsigned char>(png[at + i]);
    return v;
  };
  EXPECT_EQ(png.substr(12, 4), "IHDR");
  EXPECT_EQ(be32(16), 1280u);
  EXPECT_EQ(be32(20), 960u);
  EXPECT_EQ(png[24], 8);
  EXPECT_EQ(png[25], 0);
  camera::MaskImage bad = mask;
  bad.data.pop_back();
  expectCalibrationError([&] { writeMaskPng(bad, path("bad.png")); }, {"bad.png", "1280x960"});
}

}  // namespace
}  // namespace palsim::io
