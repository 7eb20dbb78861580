# ROS1 bag writing and inspection (rosbag_storage). Built as C++17: ROS1's generated message headers
# use std::allocator<void>::rebind, removed in C++20. Its header exposes only Eigen and the STL.
palsim_add_library(palsim_rosbag_io
  SOURCES rosbag_io.cpp
  PUBLIC_DEPS Eigen3::Eigen
  PRIVATE_DEPS palsim_rosbag opencv_core opencv_imgcodecs)
set_target_properties(palsim_rosbag_io PROPERTIES CXX_STANDARD 17)
