# Calibration file formats (camodocal yaml, Kalibr camchain yaml, OCamCalib txt), the mask PNG and
# the EuRoC / ASL sequence-folder reader.
# OpenCV and yaml-cpp stay private: calibration_io.h exposes only palsim types, Eigen and the STL.
palsim_add_library(palsim_io
  SOURCES calibration_io.cpp camodocal_yaml.cpp euroc.cpp kalibr_yaml.cpp ocamcalib_txt.cpp
  PUBLIC_DEPS palsim_camera
  PRIVATE_DEPS opencv_core opencv_imgcodecs yaml-cpp)
