# Sequence generation: where lens models, renderer, trajectories and IMU meet.
palsim_add_library(palsim_sequence
  SOURCES config.cpp strict_yaml.cpp imu_stream.cpp dataset_writer.cpp generator.cpp lfvio_config.cpp
  PUBLIC_DEPS palsim_camera palsim_render palsim_io palsim_imu palsim_trajectories palsim_scenes yaml-cpp
  PRIVATE_DEPS palsim_rosbag_io)
