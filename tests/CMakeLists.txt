include(GoogleTest)

# Lens models: typed suite over every model, the built-in PAL calibration, OpenCV references.
set(_camera_tests camera/camera_models_test.cpp camera/pal_calibration_test.cpp)
palsim_add_test(camera_tests SOURCES ${_camera_tests} DEPS palsim_camera palsim_io)

find_package(OpenCV REQUIRED COMPONENTS core calib3d ccalib)
palsim_add_test(opencv_reference_tests SOURCES camera/opencv_reference_test.cpp
                DEPS palsim_camera opencv_core opencv_calib3d opencv_ccalib)

palsim_add_test(io_tests SOURCES io/calibration_io_test.cpp DEPS palsim_io)

# EuRoC / ASL folder reader; one case reads a folder made by `palsim generate` (PALSIM_BIN).
palsim_add_test(euroc_tests SOURCES io/euroc_test.cpp DEPS palsim_io)
add_dependencies(euroc_tests palsim)

palsim_add_test(cli_tests SOURCES cli/camera_cli_test.cpp DEPS palsim_io nlohmann_json::nlohmann_json)
add_dependencies(cli_tests palsim)

# Module layering of DESIGN (README "Layout"): checked on every run, not by memory.
add_test(NAME layering COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/layering_test.sh ${PROJECT_SOURCE_DIR})
add_test(NAME layering_selftest COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/layering_selftest.sh)

# Scenes: glTF loader, textures, the built-in room.
palsim_add_test(scenes_tests SOURCES scenes/gltf_loader_test.cpp scenes/texture_test.cpp
                scenes/palvio_room_test.cpp DEPS palsim_scenes nlohmann_json::nlohmann_json)

# Renderer: geometry exactness against the lens models, determinism.
palsim_add_test(render_tests SOURCES render/render_geometry_test.cpp render/gray_packet_test.cpp
                DEPS palsim_render palsim_sequence palsim_io TBB::tbb)

# Trajectory files and metrics (ATE / RPE known answers); `palsim eval` through the real binary.
palsim_add_test(metrics_tests SOURCES trajectories/trajectory_io_test.cpp trajectories/metrics_test.cpp
                DEPS palsim_trajectories)
palsim_add_test(eval_cli_tests SOURCES cli/eval_cli_test.cpp DEPS palsim_trajectories nlohmann_json::nlohmann_json)
add_dependencies(eval_cli_tests palsim)

# Sequences: kinematic and photometric consistency, dataset files, determinism, resume, slices, configs.
palsim_add_test(sequence_tests SOURCES sequence/sequence_test.cpp
                DEPS palsim_sequence opencv_core opencv_imgcodecs)

# Trajectories: spline derivatives and continuity, the spline fit, the PALVIO-like generator, specs.
palsim_add_test(trajectories_tests SOURCES trajectories/spline_test.cpp trajectories/fit_test.cpp
                trajectories/motion_generator_test.cpp trajectories/trajectory_spec_test.cpp
                DEPS palsim_trajectories)

# IMU model: noise statistics, each term, determinism, specific force, VINS conversion, Allan fit.
palsim_add_test(imu_tests SOURCES imu/imu_model_test.cpp imu/random_test.cpp imu/allan_test.cpp
                DEPS palsim_imu)
palsim_add_test(generate_cli_tests SOURCES cli/generate_cli_test.cpp)
add_dependencies(generate_cli_tests palsim)

# ROS1 bag and LF-VIO config of a sequence, read back with the rosbag API and OpenCV FileStorage.
palsim_add_test(bag_tests SOURCES sequence/bag_test.cpp DEPS palsim_rosbag_io palsim_rosbag opencv_core opencv_imgcodecs)
set_target_properties(bag_tests PROPERTIES CXX_STANDARD 17)  # ROS1 message headers are not C++20
add_dependencies(bag_tests palsim)
# SequenceBagReader: palsim's own bags (none / lz4 / bz2) read back bit for bit; hand-made bags for
# encodings, padded steps, out-of-order stamps, wrong topics and types, truncated and non-bag files.
palsim_add_test(bag_reader_tests SOURCES sequence/bag_reader_test.cpp
                DEPS palsim_rosbag_io palsim_rosbag opencv_core opencv_imgcodecs opencv_imgproc Threads::Threads)
set_target_properties(bag_reader_tests PROPERTIES CXX_STANDARD 17)  # writes ROS1 messages itself

# VIO front end on a rendered half-resolution PAL sequence: band, separation, determinism, gyro seed.
palsim_add_test(vio_frontend_tests SOURCES vio/frontend_test.cpp
                DEPS palsim_vio_frontend palsim_sequence palsim_io opencv_core opencv_imgcodecs)

# vio/geometry: relative / absolute pose, triangulation, tangent basis, parallax on unit bearings
# (z < 0 included); palsim_io for the built-in PAL calibration that sets the test noise.
palsim_add_test(vio_geometry_tests SOURCES vio/geometry_test.cpp DEPS palsim_vio_geometry palsim_io)

# vio/init: SfM on bearings + visual-inertial alignment against the exact truth of a synthetic
# window (trajectories/ spline, sim/imu at 200 Hz, vio/imu pre-integration); z < 0 scenes, failures,
# determinism, options.
palsim_add_test(vio_init_tests SOURCES vio/init_test.cpp
                DEPS palsim_vio_init palsim_vio_geometry palsim_vio_imu palsim_imu palsim_trajectories)
# Timing at front-end sizes (run by hand; not a ctest).
find_package(benchmark QUIET)
if(benchmark_FOUND)
  add_executable(vio_geometry_benchmark vio/geometry_benchmark.cpp)
  set_target_properties(vio_geometry_benchmark PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  target_include_directories(vio_geometry_benchmark PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(vio_geometry_benchmark PRIVATE palsim_build_flags palsim_vio_geometry benchmark::benchmark)
endif()

# vio/imu: pre-integration against a noise-free palsim trajectory (second-order convergence), bias and
# factor Jacobians against numeric twins, covariance against Monte Carlo streams of the IMU simulator.
palsim_add_test(vio_imu_tests SOURCES vio/imu_test.cpp
                DEPS palsim_vio_imu palsim_imu palsim_trajectories)
if(benchmark_FOUND)
  add_executable(vio_imu_benchmark vio/imu_benchmark.cpp)
  set_target_properties(vio_imu_benchmark PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  target_include_directories(vio_imu_benchmark PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(vio_imu_benchmark PRIVATE palsim_build_flags palsim_vio_imu benchmark::benchmark)
endif()

# eval: ground truth of feature tracks (world points from range maps, true pixels, occlusion, depth
# edges) against an independent route (TUM poses, calibration, exact rays cast by the renderer);
# track files, scores, overlays.
palsim_add_test(eval_tests SOURCES eval/track_truth_test.cpp
                DEPS palsim_eval palsim_render palsim_scenes palsim_sequence palsim_io palsim_trajectories
                     opencv_core opencv_imgcodecs)
# `palsim vio track` and `palsim vio` through the real binary: scored line, re-scoring its own file, overlays,
# band, errors; TUM-VI's layout (16-bit PNGs, dso/) against palsim's, Kalibr imu yaml noise.
palsim_add_test(vio_cli_tests SOURCES cli/vio_cli_test.cpp DEPS opencv_core opencv_imgcodecs)
add_dependencies(vio_cli_tests palsim)

# palsim experiment: a small sweep and Table II end to end, the collector bit for bit, a killed
# experiment resuming, the jobs file through GNU parallel.
palsim_add_test(experiment_cli_tests SOURCES cli/experiment_cli_test.cpp DEPS nlohmann_json::nlohmann_json)
add_dependencies(experiment_cli_tests palsim)

# vio/backend: marginalization prior (exact on linear problems, consistent on the pose manifold) and the
# tangent-plane bearing factor (zero at truth, the angle, the time offset, Jacobians vs numeric).
palsim_add_test(vio_backend_tests SOURCES vio/backend_test.cpp DEPS palsim_vio_backend)

# eval/vio_report: the VIO run report against an analytic truth with known perturbations (scale,
# roll, biases, world offset, late start, failure); located errors of bad run files; atomic folder
# (also when the plotting script fails).
palsim_add_test(vio_report_tests SOURCES eval/vio_report_test.cpp DEPS palsim_eval palsim_trajectories)
# tools/plots/palsim_plots.py (matplotlib) through eval/plot.h: every picture from a scored report JSON
# and the band sweep from a CSV, byte-identical reruns, located errors; fails when matplotlib is missing.
palsim_add_test(plot_script_tests SOURCES eval/plot_script_test.cpp DEPS palsim_eval palsim_trajectories)

# The VIO end to end on a short rendered sequence: bounds against ground truth, determinism over
# thread counts, and broken conventions (td sign, T_body_cam inverted, gravity sign) shown to fail.
palsim_add_test(vio_estimator_tests SOURCES vio/estimator_test.cpp
                DEPS palsim_vio_estimator palsim_sequence palsim_io palsim_trajectories opencv_core)
