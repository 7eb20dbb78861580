# ID01-like: slow walk, gentle turns (yaw-rate peak 0.6 rad/s, 0.5 m/s)
type: palvio_motion
duration_s: 70
seed: 101
max_speed_mps: 0.5
max_accel_mps2: 0.8
yaw_rate_peak_radps: 0.6
max_tilt_deg: 5
start_still_s: 1.0
