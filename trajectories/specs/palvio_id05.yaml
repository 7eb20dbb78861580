# ID05-like: medium pace and rotation (yaw-rate peak 1.4 rad/s, 0.9 m/s)
type: palvio_motion
duration_s: 60
seed: 505
max_speed_mps: 0.9
max_accel_mps2: 1.2
yaw_rate_peak_radps: 1.4
max_tilt_deg: 8
start_still_s: 1.0
