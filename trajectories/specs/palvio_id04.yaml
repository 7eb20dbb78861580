# ID04-like: medium pace and rotation (yaw-rate peak 1.2 rad/s, 0.8 m/s)
type: palvio_motion
duration_s: 65
seed: 404
max_speed_mps: 0.8
max_accel_mps2: 1.2
yaw_rate_peak_radps: 1.2
max_tilt_deg: 7
start_still_s: 1.0
