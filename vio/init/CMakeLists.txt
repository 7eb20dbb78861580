# vio/init: vision-only SfM on unit bearings + visual-inertial alignment (gyro bias, gravity, scale,
# velocities) over one window. Ceres (the bundle adjustment) and vio/geometry stay private: the
# headers expose Eigen, the STL and the pre-integration type of the input.
palsim_add_library(palsim_vio_init
  SOURCES sfm.cpp vi_alignment.cpp initializer.cpp
  PUBLIC_DEPS Eigen3::Eigen palsim_vio_imu
  PRIVATE_DEPS palsim_vio_geometry Ceres::ceres)
