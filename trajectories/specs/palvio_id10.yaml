# ID10-like: hardest, fastest rotation (yaw-rate peak 2.3 rad/s, 1.5 m/s)
type: palvio_motion
duration_s: 50
seed: 1010
max_speed_mps: 1.5
max_accel_mps2: 2.0
yaw_rate_peak_radps: 2.3
max_tilt_deg: 12
start_still_s: 1.0
