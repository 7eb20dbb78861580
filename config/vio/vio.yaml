# palsim vio configuration (palsim vio --config FILE). Every key is optional; unknown keys are errors.
# Angles in degrees unless the key says _rad; times in seconds; lengths in metres.

# Front end (vio/frontend): detection in the band, KLT on the raw image, RANSAC on bearings.
frontend:
  # features tracked at most (LF-VIO's max_cnt)
  max_features: 200
  # detect when at least this many features are missing
  detect_min_missing: 10
  # angular non-maximum suppression between features [deg]
  min_separation_deg: 6.0
  # valid band [min, max] in degrees from the optical axis; null = the calibration's
  band_deg: null
  # shi_tomasi or fast
  detector: shi_tomasi
  # Shi-Tomasi: keep scores >= this times the frame's best
  quality_level: 0.01
  # Shi-Tomasi: absolute floor of the score
  min_eigenvalue: 0.0
  # FAST: intensity difference [DN]
  fast_threshold: 20
  # distance of features from the band's edge [px]; -1 = ref_patch_half_px + 2
  edge_margin_px: -1
  # corners are scored on tiles of this size that have free pixels [px]
  tile_px: 32
  # pyramid level corners are scored on (0 = full resolution)
  detect_level: 2
  # CLAHE before tracking and detection
  equalize: false
  # KLT window, odd [px]
  klt_window_px: 15
  # KLT pyramid levels above the base
  klt_levels: 2
  # KLT iterations per level
  klt_max_iterations: 10
  # KLT convergence [px]
  klt_epsilon: 0.01
  # forward-backward check [px]
  fb_max_px: 1.0
  # reference-patch refinement half size [px]; 0 = off
  ref_patch_half_px: 8
  # reference-patch refinement iterations
  ref_max_iterations: 10
  # refinement stops below this step [px]
  ref_step_px: 0.01
  # below this correlation with the reference patch a track ends
  ref_min_zncc: 0.9
  # refinement moving further from KLT ends the track [px]
  ref_max_correction_px: 1.0
  # RANSAC on bearings: Sampson angle threshold [deg]
  ransac_threshold_deg: 0.08
  # further RANSACs over these many frames back
  ransac_window_frames: [3, 8, 16]
  # three-view depth consistency [sigmas]; 0 = off
  depth_check_sigma: 5.0
  # pairs with less parallax give no depth [deg]
  depth_check_min_parallax_deg: 1.0
  # the tracker's bearing noise, for its depth check [deg]
  bearing_noise_deg: 0.02
  # fewer matched tracks: no RANSAC
  ransac_min_points: 12
  # seed KLT with the gyro rotation
  predict_with_gyro: true
  # RANSAC seed
  seed: 1

# Initialization (vio/init): SfM on bearings, then visual-inertial alignment.
init:
  # mean rotation-compensated parallax of the SfM pair [deg]
  min_parallax_deg: 2.0
  # features common to the SfM pair
  min_common_features: 30
  # two-view RANSAC threshold and BA outlier limit [deg]
  ransac_threshold_deg: 0.5
  # PnP RANSAC threshold [deg]
  pnp_threshold_deg: 1.0
  # points need this ray angle [deg]
  min_triangulation_parallax_deg: 0.5
  # points the pair must triangulate
  min_sfm_points: 20
  # PnP inliers a frame needs
  min_pnp_inliers: 15
  # RANSAC seed
  seed: 1
  # bearing noise for the SfM bundle adjustment [rad]
  bearing_sigma_rad: 0.00034906585039886593
  # Huber corner of the BA residual [sigmas]
  huber_sigmas: 3.0
  # BA iterations (a count, never a time)
  ba_max_iterations: 50
  # reject the alignment when | |g| - g_norm | exceeds this [m/s^2]
  max_g_norm_error: 0.2
  # reject the alignment when its scale's relative standard deviation exceeds this
  max_scale_rel_sigma: 0.02

# IMU noise (continuous time, Kalibr / EuRoC sensor.yaml units) and gravity.
imu:
  # use the sequence's IMU noise when it has one (a folder's mav0/imu0/sensor.yaml, else a Kalibr imu yaml beside its Kalibr camchain; a bag's LF-VIO / VINS config keys, else that imu yaml; --imu-calib always wins)
  noise_from_sequence: true
  # accelerometer noise density [m/s^2/sqrt(Hz)]
  acc_n: 0.002
  # gyroscope noise density [rad/s/sqrt(Hz)]
  gyr_n: 0.00016968
  # accelerometer bias random walk [m/s^3/sqrt(Hz)]
  acc_w: 0.003
  # gyroscope bias random walk [rad/s^2/sqrt(Hz)]
  gyr_w: 1.9393e-05
  # |g| [m/s^2] (also used by the initialization)
  g_norm: 9.81
  # gyroscope range [rad/s]: samples at it are clipped (0 = not known)
  gyro_saturation_radps: 0.0
  # accelerometer range [m/s^2] (0 = not known)
  accel_saturation_mps2: 0.0
  # an IMU interval with clipped samples weighs this times its information
  saturated_imu_weight: 1e-04

# Sliding window (vio/backend, vio/estimator).
window:
  # keyframes in the window (plus the newest frame)
  window_size: 10
  # at most this many frames a second to the back end, VINS's freq rule (0 = all)
  backend_rate_hz: 0.0
  # rotation-compensated mean parallax that makes a keyframe [deg]
  keyframe_parallax_deg: 1.0
  # fewer common features also make a keyframe
  keyframe_min_common: 50
  # before initialization keyframes are also this far apart in time [s]
  init_keyframe_spacing_s: 0.1
  # bearing noise that whitens the visual factor [deg]
  bearing_sigma_deg: 0.02
  # Cauchy loss scale [sigmas]
  loss_scale_sigma: 2.0
  # solver iterations per frame (a count, never a time)
  max_iterations: 2
  # solver iterations of the first solve after an initialization
  init_max_iterations: 8
  # re-integrate an IMU interval when the gyro bias moved it this far [rad]
  repropagate_threshold_rad: 0.001
  # new landmarks need this ray angle [deg]
  triangulation_min_parallax_deg: 1.0
  # observations off by more after a solve remove their landmark [deg]
  outlier_threshold_deg: 0.3
  # landmarks nearer are removed [m]
  min_depth_m: 0.1
  # landmarks farther are removed [m]
  max_depth_m: 200.0

# Failure detection: beyond these the window is reset and initialization starts again.
failure:
  # |b_a| [m/s^2]
  max_acc_bias: 2.0
  # |b_g| [rad/s]
  max_gyro_bias: 0.5
  # |v| [m/s]
  max_speed: 20.0
  # position change in one frame [m]
  max_jump_m: 1.0
  # orientation change beyond the IMU's prediction in one frame [deg]
  max_jump_deg: 30.0
  # landmarks with a depth in the window
  min_landmarks: 10

# Online calibration (an LF-VIO / VINS config given as --calib sets these from its estimate_td and
# estimate_extrinsic: 1 = estimate_extrinsic, 2 = calibrate_extrinsic_rotation).
online:
  # estimate the camera-IMU time offset (td a state of the window)
  estimate_td: false
  # the estimate stays within this of the calibration's td [s]
  max_td_change_s: 0.05
  # refine T_body_cam (rotation and translation) in the window
  estimate_extrinsic: false
  # no extrinsic given: R_body_cam from paired rotations before initializing, then refined
  calibrate_extrinsic_rotation: false
  # initialize once the paired-rotation system's second-smallest singular value reaches this
  extrinsic_rotation_min_excitation: 0.25
