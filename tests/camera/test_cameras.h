// Wide-angle test instances of every lens model. Each sees past 90 deg where its math allows, so the
// typed suite covers the negative plane.
#pragma once

#include "sim/camera/camera.h"

namespace palsim::camera {

template <typename S>
ScaramuzzaCamera<S> makeTestScaramuzza() {
  // The LF-VIO PAL polynomial with a small affine distortion, so that the affine terms are exercised.
    typename ScaramuzzaCamera<S>::VecX poly(5);
    poly << S(-2.445239e+02), S(0), S(1.748610e-03), S(-1.757770e-06), S(4.475965e-09);
    return ScaramuzzaCamera<S>(1280, 960, poly, {}, S(1.0003), S(2e-4), S(-3e-4), S(645.107791), S(486.025172));
}

template <typename S>
MeiCamera<S> makeTestMei() {
  // Catadioptric-like: xi > 1, domain to acos(-1/xi) = 146 deg.
    typename MeiCamera<S>::ParamVector p;
    p << S(1.2), S(-0.2), S(0.02), S(1e-4), S(-2e-4), S(300), S(301), S(400.3), S(399.7);
    return MeiCamera<S>(800, 800, p);
}

template <typename S>
KannalaBrandtCamera<S> makeTestKannalaBrandt() {
    typename KannalaBrandtCamera<S>::ParamVector p;
    p << S(190), S(190.5), S(400.2), S(399.8), S(0.02), S(-0.004), S(0.0006), S(-0.00004);
    return KannalaBrandtCamera<S>(800, 800, p);
}

template <typename S>
DoubleSphereCamera<S> makeTestDoubleSphere() {
    typename DoubleSphereCamera<S>::ParamVector p;
    p << S(250), S(251), S(400.5), S(399.5), S(-0.2), S(0.6);
    return DoubleSphereCamera<S>(800, 800, p);
}

template <typename S>
EucmCamera<S> makeTestEucm() {
    typename EucmCamera<S>::ParamVector p;
    p << S(250), S(251), S(400.5), S(399.5), S(0.6), S(1.1);
    return EucmCamera<S>(800, 800, p);
}

template <typename S>
PinholeRadtanCamera<S> makeTestPinholeRadtan() {
  // EuRoC-like.
    typename PinholeRadtanCamera<S>::ParamVector p;
    p << S(458.654), S(457.296), S(367.215), S(248.375), S(-0.28340811), S(0.07395907), S(0.00019359),
        S(1.76187114e-05);
    return PinholeRadtanCamera<S>(752, 480, p);
}

template <class M>
struct TestCamera;

// make(): the camera in double; makeFloat(): the same camera in float.
#define PALSIM_TEST_CAMERA(Model, factory)                     \
  template <>                                                  \
  struct TestCamera<Model<double>> {                           \
    static Model<double> make() { return factory<double>(); }  \
    static Model<float> makeFloat() { return factory<float>(); } \
  };
PALSIM_TEST_CAMERA(ScaramuzzaCamera, makeTestScaramuzza)
PALSIM_TEST_CAMERA(MeiCamera, makeTestMei)
PALSIM_TEST_CAMERA(KannalaBrandtCamera, makeTestKannalaBrandt)
PALSIM_TEST_CAMERA(DoubleSphereCamera, makeTestDoubleSphere)
PALSIM_TEST_CAMERA(EucmCamera, makeTestEucm)
PALSIM_TEST_CAMERA(PinholeRadtanCamera, makeTestPinholeRadtan)
#undef PALSIM_TEST_CAMERA

}  // namespace palsim::camera
