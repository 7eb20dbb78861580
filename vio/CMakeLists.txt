# The in-tree VIO: one folder per stage, one library target each (DESIGN.md §7).
add_subdirectory(geometry)
add_subdirectory(imu)
add_subdirectory(init)
add_subdirectory(frontend)
add_subdirectory(backend)
add_subdirectory(estimator)
