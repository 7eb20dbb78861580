# ID02-like: slow walk, calm turns (yaw-rate peak 0.8 rad/s, 0.6 m/s)
type: palvio_motion
duration_s: 70
seed: 202
max_speed_mps: 0.6
max_accel_mps2: 0.8
yaw_rate_peak_radps: 0.8
max_tilt_deg: 6
start_still_s: 1.0
