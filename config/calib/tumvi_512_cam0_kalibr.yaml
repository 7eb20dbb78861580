# TUM-VI's cam0 (the 512x512 exports, dso/camchain.yaml of every sequence) as a Kalibr camchain:
# pinhole + equidistant = Kannala-Brandt, about 190 deg diagonal. The camera only: palsim's rig
# (sequence config `rig:`) sets T_body_cam and td, so TUM-VI's T_cam_imu is left out here.
cam0:
  camera_model: pinhole
  intrinsics: [190.97847715128717, 190.9733070521226, 254.93170605935475, 256.8974428996504]
  distortion_model: equidistant
  distortion_coeffs: [0.0034823894022493434, 0.0007150348452162257, -0.0020532361418706202, 0.00020293673591811182]
  resolution: [512, 512]
  rostopic: /cam0/image_raw
