# Sequence generation: where lens models, renderer, trajectories and IMU meet.
add_library(palsim_sequence INTERFACE)
target_include_directories(palsim_sequence INTERFACE ${PROJECT_SOURCE_DIR})
target_link_libraries(palsim_sequence INTERFACE palsim_camera palsim_render)
