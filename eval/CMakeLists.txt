# eval/: scoring plain outputs of any estimator against a sequence's exact ground truth. Knows no
# estimator (never vio/); reads sequences back through sim/io and sim/sequence, range maps through
# render/ (only render/ includes OpenEXR). OpenCV stays private (the track overlay images); the
# report pictures are drawn by the plotting script the caller hands in (plot.h: Python with
# matplotlib, run as a process, no link dependency); nlohmann_json for the reports' JSON.
palsim_add_library(palsim_eval
  SOURCES sequence_truth.cpp track_csv.cpp track_score.cpp track_overlay.cpp eval_internal.cpp
          sequence_files.cpp plot.cpp trajectory_report.cpp vio_report.cpp vio_report_plots.cpp
  PUBLIC_DEPS palsim_sequence palsim_io palsim_camera palsim_trajectories Eigen3::Eigen
              nlohmann_json::nlohmann_json
  PRIVATE_DEPS palsim_render yaml-cpp opencv_core opencv_imgproc opencv_imgcodecs)
