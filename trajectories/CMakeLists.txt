# Continuous-time trajectories, motion generators, trajectory files and metrics (Eigen; yaml-cpp for
# the specs; Ceres for the spline fit). Depends on nothing else of palsim.
# Shared between several authors: add your own files to SOURCES, keep the others.
palsim_add_library(palsim_trajectories
  SOURCES trajectory_io.cpp metrics.cpp spline.cpp fit.cpp motion_generator.cpp trajectory_spec.cpp
  PUBLIC_DEPS Eigen3::Eigen yaml-cpp
  PRIVATE_DEPS Ceres::ceres)
