# IMU measurement model: noise, biases, scale/misalignment, saturation, quantization; Allan deviation.
palsim_add_library(palsim_imu
  SOURCES imu_model.cpp allan.cpp
  PUBLIC_DEPS Eigen3::Eigen)
