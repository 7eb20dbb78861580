# ID08-like: fast rotation and pace (yaw-rate peak 2.0 rad/s, 1.2 m/s)
type: palvio_motion
duration_s: 55
seed: 808
max_speed_mps: 1.2
max_accel_mps2: 1.8
yaw_rate_peak_radps: 2.0
max_tilt_deg: 10
start_still_s: 1.0
