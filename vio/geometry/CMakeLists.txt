# vio/geometry: relative and absolute pose on unit bearings, triangulation, tangent bases, parallax.
# OpenGV (minimal solvers and its sample-consensus loop) stays private: the headers expose only
# Eigen and the STL.
palsim_add_library(palsim_vio_geometry
  SOURCES bearing.cpp geometry_internal.cpp epnp_bearings.cpp relative_pose.cpp absolute_pose.cpp
          triangulation.cpp
  PUBLIC_DEPS Eigen3::Eigen
  PRIVATE_DEPS opengv)
