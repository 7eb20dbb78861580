# The Embree ray caster. Only render/*.cpp include Embree and OpenEXR; nothing here includes sim/.
palsim_add_library(palsim_render
  SOURCES renderer.cpp image_io.cpp
  PUBLIC_DEPS palsim_scenes
  PRIVATE_DEPS embree OpenEXR::OpenEXR TBB::tbb opencv_core opencv_imgproc opencv_imgcodecs)
