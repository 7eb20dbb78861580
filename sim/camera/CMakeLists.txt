palsim_add_library(palsim_camera
  SOURCES scaramuzza.cpp mei.cpp kannala_brandt.cpp double_sphere.cpp eucm.cpp pinhole_radtan.cpp
          camera.cpp lens_info.cpp ray_table.cpp
  PUBLIC_DEPS Eigen3::Eigen Threads::Threads)
