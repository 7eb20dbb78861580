# The demo sequence (tools/demo.sh): the default sequence (palvio_default.yaml) with 1 sample per
# pixel, so that the demo renders in about a minute on 2 cores; shortened with --duration.
# Every key is optional (the defaults are shown); unknown keys are errors.
name: palvio_room_demo
seed: 1                         # master seed: IMU noise, sensor noise, sub-pixel jitter

scene:
  path: builtin:palvio_room     # or a .gltf / .glb file (relative to this file)
  room_seed: 1
  room_texture_size: 2048

calibration: builtin:pal        # or a camodocal / Kalibr / OCamCalib file

rig:
  # T_body_cam, row-major 4x4 (EuRoC's T_BS): the camera looks up, turned 180 deg about z, 3 cm above the IMU.
  T_body_cam: [-1, 0, 0, 0,
               0, -1, 0, 0,
               0, 0, 1, 0.03,
               0, 0, 0, 1]
  td_s: -0.008                  # t_imu = t_image + td (PALVIO's camera lags its IMU by about 8 ms)

trajectory: builtin:palvio_id05 # a spec in trajectories/specs/ (or a file, or an inline spec mapping)

imu:
  rate_hz: 200
  g_mps2: 9.81007               # PALVIO's
  noise:                        # Kalibr / EuRoC units; or `vins: {acc_n, gyr_n, acc_w, gyr_w}`
    gyroscope_noise_density: 1.6968e-4      # rad/s/sqrt(Hz)
    gyroscope_random_walk: 1.9393e-5        # rad/s^2/sqrt(Hz)
    accelerometer_noise_density: 2.0e-3     # m/s^2/sqrt(Hz)
    accelerometer_random_walk: 3.0e-3       # m/s^3/sqrt(Hz)

camera:
  rate_hz: 30
  spp: 1
  exposure_s: 0                 # > 0: motion blur over this exposure
  line_delay_ns: 0              # > 0: rolling shutter
  write_depth: true
  sensor:
    gamma: 2.2
    read_noise_dn: 1.0
    electrons_per_dn: 20        # shot noise
