# The VIO pipeline: front end, initialization, sliding window with marginalization.
palsim_add_library(palsim_vio_estimator
  SOURCES estimator.cpp sequence_vio.cpp
  PUBLIC_DEPS palsim_vio_frontend palsim_vio_imu palsim_vio_init palsim_vio_backend palsim_camera palsim_io
              opencv_core Threads::Threads
  PRIVATE_DEPS palsim_vio_geometry Ceres::ceres opencv_imgcodecs)
