# eval/: scoring plain outputs of any estimator against a sequence's exact ground truth. Knows no
# estimator (never vio/); reads sequences back through sim/io and sim/sequence, range maps through
# render/ (only render/ includes OpenEXR). OpenCV stays private (overlay images).
palsim_add_library(palsim_eval
  SOURCES sequence_truth.cpp track_csv.cpp track_score.cpp track_overlay.cpp eval_internal.cpp
  PUBLIC_DEPS palsim_sequence palsim_io palsim_camera palsim_trajectories Eigen3::Eigen
  PRIVATE_DEPS palsim_render opencv_core opencv_imgproc opencv_imgcodecs)
