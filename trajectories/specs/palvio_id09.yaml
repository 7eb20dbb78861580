# ID09-like: hard, fast rotation (yaw-rate peak 2.1 rad/s, 1.4 m/s)
type: palvio_motion
duration_s: 55
seed: 909
max_speed_mps: 1.4
max_accel_mps2: 2.0
yaw_rate_peak_radps: 2.1
max_tilt_deg: 10
start_still_s: 1.0
