# ID03-like: slow walk, steady turns (yaw-rate peak 1.0 rad/s, 0.7 m/s)
type: palvio_motion
duration_s: 65
seed: 303
max_speed_mps: 0.7
max_accel_mps2: 1.0
yaw_rate_peak_radps: 1.0
max_tilt_deg: 6
start_still_s: 1.0
