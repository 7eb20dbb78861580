# vio/imu: IMU pre-integration (midpoint rule, exact discrete covariance, bias Jacobians) and its
# Ceres factor. Ceres is public: ImuFactor derives from ceres::SizedCostFunction.
palsim_add_library(palsim_vio_imu
  SOURCES preintegration.cpp imu_factor.cpp
  PUBLIC_DEPS Eigen3::Eigen Ceres::ceres)
