# ID07-like: fast rotation (yaw-rate peak 1.8 rad/s, 1.1 m/s)
type: palvio_motion
duration_s: 60
seed: 707
max_speed_mps: 1.1
max_accel_mps2: 1.5
yaw_rate_peak_radps: 1.8
max_tilt_deg: 8
start_still_s: 1.0
