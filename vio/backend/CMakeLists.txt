# The sliding window's factors: tangent-plane bearing factor, marginalization prior.
palsim_add_library(palsim_vio_backend
  SOURCES marginalization.cpp visual_factor.cpp
  PUBLIC_DEPS Eigen3::Eigen Ceres::ceres)
