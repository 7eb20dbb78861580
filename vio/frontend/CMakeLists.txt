# The front end: detection in the valid band, pyramidal KLT on the raw image, RANSAC on bearings.
palsim_add_library(palsim_vio_frontend
  SOURCES tracker.cpp sequence_frontend.cpp
  PUBLIC_DEPS palsim_camera palsim_io opencv_core opencv_imgproc
  PRIVATE_DEPS palsim_vio_geometry opencv_video opencv_features2d opencv_imgcodecs)
