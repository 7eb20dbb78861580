# The Embree ray caster. Only render/*.cpp include Embree and OpenEXR; nothing here includes sim/.
palsim_add_library(palsim_render
  SOURCES renderer.cpp gray_packet.cpp image_io.cpp
  PUBLIC_DEPS palsim_scenes
  PRIVATE_DEPS embree OpenEXR::OpenEXR TBB::tbb opencv_core opencv_imgproc opencv_imgcodecs)
# The gray packet kernel: no fused multiply-adds (its AVX-512 and portable versions must agree bit
# for bit), and no FP-trap or errno semantics, so that the portable loops vectorize.
set_source_files_properties(gray_packet.cpp PROPERTIES COMPILE_OPTIONS "-ffp-contract=off;-fno-math-errno;-fno-trapping-math")
# The sensor stage uses the same float functions (fast_math.h): no contraction there either, so that
# a build with -march=native gives the same frames.
set_source_files_properties(renderer.cpp PROPERTIES COMPILE_OPTIONS "-ffp-contract=off")
