# ROS1 bag writing, inspection and reading (rosbag_storage). Built as C++17: ROS1's generated message
# headers use std::allocator<void>::rebind, removed in C++20. Its headers expose only Eigen, OpenCV
# core (bag_reader.h's cv::Mat) and the STL.
palsim_add_library(palsim_rosbag_io
  SOURCES rosbag_io.cpp bag_reader.cpp
  PUBLIC_DEPS Eigen3::Eigen opencv_core
  PRIVATE_DEPS palsim_rosbag opencv_imgcodecs opencv_imgproc)
set_target_properties(palsim_rosbag_io PROPERTIES CXX_STANDARD 17)
