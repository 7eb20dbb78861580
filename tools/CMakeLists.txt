# The palsim command line: thin mains over the libraries.
add_executable(palsim palsim.cpp camera_command.cpp render_command.cpp generate_command.cpp bag_command.cpp eval_command.cpp eval_vio_command.cpp vio_command.cpp vio_run.cpp
                      vio_config.cpp vins_config.cpp cli_files.cpp experiment_command.cpp)
target_link_libraries(palsim PRIVATE palsim_build_flags palsim_camera palsim_io palsim_sequence palsim_rosbag_io palsim_scenes palsim_trajectories palsim_vio_frontend palsim_vio_estimator palsim_eval opencv_imgproc opencv_imgcodecs CLI11::CLI11
                      nlohmann_json::nlohmann_json)
target_compile_definitions(palsim PRIVATE PALSIM_VERSION="${PROJECT_VERSION}"
                           PALSIM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
