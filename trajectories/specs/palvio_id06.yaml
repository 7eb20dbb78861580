# ID06-like: brisk walk, quicker turns (yaw-rate peak 1.6 rad/s, 1.0 m/s)
type: palvio_motion
duration_s: 60
seed: 606
max_speed_mps: 1.0
max_accel_mps2: 1.5
yaw_rate_peak_radps: 1.6
max_tilt_deg: 8
start_still_s: 1.0
