// Small building blocks on unit bearing vectors: the tangent-plane basis used by every residual on
// the sphere, the angle between two directions, and the rotation-compensated parallax.
//
// A bearing f is a unit 3-vector in a camera frame (+z = optical axis). It may point behind the image
// plane (f.z < 0, the "negative plane" of a PAL or a wide fisheye) or lie on it (f.z = 0); nothing
// here divides by f.z or treats +z specially.
#pragma once

#include <Eigen/Core>

namespace palsim::vio {

/// An orthonormal basis of the plane tangent to the unit sphere at f, as the rows b1, b2 of a 2x3
/// matrix: b1·f = b2·f = 0, |b1| = |b2| = 1, b1·b2 = 0 and b1 × b2 = f (right-handed (b1, b2, f)).
///
/// Construction (Householder): H = I - 2 v vᵀ / vᵀv is the reflection that swaps the pole -e_z and f
/// (v = f + e_z); b1 = H e_x, b2 = H e_y. Closed form with k = 1 / (1 + f.z):
///   b1 = (1 - k f.x², -k f.x f.y, -f.x),  b2 = (-k f.x f.y, 1 - k f.y², -f.y).
/// At f = +z this is (e_x, e_y), the image axes. It is smooth (analytic) for every f with
/// f.z >= -0.9, i.e. up to 154 deg from the optical axis — across the equator f.z = 0 where a PAL
/// holds many of its features, and over the whole band of every lens palsim models. Below that
/// (near -z, where 1 + f.z -> 0) the reflection about +z is used instead (v = f - e_z, rows swapped
/// to keep b1 × b2 = f), so the basis is well conditioned for every unit f; it jumps once, on the
/// circle f.z = -0.9.
///
/// f: any non-zero 3-vector (it is normalized first); the result depends only on its direction.
Eigen::Matrix<double, 2, 3> tangentBasis(const Eigen::Vector3d& f);

/// The angle between two non-zero 3-vectors in [0, pi] radians, as atan2(|a × b|, a·b): accurate
/// near 0 and near pi (where acos of a dot product loses half the digits) and never NaN.
double angleRad(const Eigen::Vector3d& a, const Eigen::Vector3d& b);

/// Rotation-compensated parallax between two observations of one point, in [0, pi] radians: the
/// angle between f_j and R_j_i f_i, i.e. acos(f_j · R_j_i f_i) computed as angleRad (never NaN).
///
/// f_i: bearing in camera frame i; f_j: bearing in camera frame j; R_j_i rotates frame-i vectors into
/// frame j (v_j = R_j_i v_i). Zero for a pure rotation (f_j = R_j_i f_i), whatever the rotation.
double parallaxRad(const Eigen::Vector3d& f_i, const Eigen::Vector3d& f_j, const Eigen::Matrix3d& R_j_i);

}  // namespace palsim::vio
