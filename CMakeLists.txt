cmake_minimum_required(VERSION 3.22)
project(palsim VERSION 0.1.0 LANGUAGES CXX)

# Every folder is one library target (see README "Layout"); targets are declared through
# palsim_add_library() in cmake/palsim.cmake so that flags and dependencies stay explicit.
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(PALSIM_WERROR "Treat compiler warnings as errors (on in CI)" OFF)
option(PALSIM_BUILD_TESTS "Build the GoogleTest suites" ON)

include(cmake/palsim.cmake)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Threads REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs calib3d video features2d)
find_package(yaml-cpp REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(TinyGLTF REQUIRED)
find_package(embree 3 REQUIRED)
find_package(OpenEXR REQUIRED)
find_package(TBB REQUIRED)
find_package(Ceres REQUIRED)
find_package(opengv REQUIRED)  # bearing-vector geometry (vio/ only)
# ROS1 bag writing without a ROS install tree (Debian's librosbag-storage-dev). Its pkg-config file
# requires pluginlib, which ships none, so the library itself is found directly.
find_package(PkgConfig REQUIRED)
pkg_check_modules(ROS_SERIALIZATION REQUIRED IMPORTED_TARGET roscpp_serialization rostime cpp_common roslz4 console_bridge)
find_library(ROSBAG_STORAGE_LIBRARY rosbag_storage REQUIRED)
find_package(Boost REQUIRED COMPONENTS filesystem)
# rosbag/bag.h includes pluginlib, which uses ROS 2 pieces (class_loader, rcpputils, rcutils,
# ament_index_cpp); Debian
# nests those headers one level deeper (/usr/include/<pkg>/<pkg>/...).
add_library(palsim_rosbag INTERFACE)
foreach(_pkg pluginlib class_loader rcpputils rcutils ament_index_cpp)
  find_path(_dir_${_pkg} ${_pkg} PATHS /usr/include/${_pkg} NO_DEFAULT_PATH REQUIRED)
  target_include_directories(palsim_rosbag SYSTEM INTERFACE ${_dir_${_pkg}})
endforeach()
target_link_libraries(palsim_rosbag INTERFACE ${ROSBAG_STORAGE_LIBRARY} PkgConfig::ROS_SERIALIZATION Boost::filesystem)

add_subdirectory(scenes)
add_subdirectory(render)
add_subdirectory(trajectories)
add_subdirectory(sim)
add_subdirectory(vio)
add_subdirectory(eval)
add_subdirectory(tools)

if(PALSIM_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
