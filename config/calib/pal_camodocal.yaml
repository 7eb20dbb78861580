%YAML:1.0
---
# palsim's built-in panoramic annular lens: the PAL camera of the LF-VIO paper (PALVIO dataset,
# upward camera), 360 deg x 38..117 deg, in the camodocal / VINS-Mono / LF-VIO Scaramuzza format.
# The annular mask (center_x, center_y, min_r, max_r, LF-VIO's keys) sets the valid band:
# 160 px and 500 px from the centre are 38.1 deg and 116.8 deg from the optical axis.
model_type: scaramuzza
camera_name: pal
image_width: 1280
image_height: 960
poly_parameters:
   p0: -2.445239e+02
   p1: 0.000000e+00
   p2: 1.748610e-03
   p3: -1.757770e-06
   p4: 4.475965e-09
inv_poly_parameters:
   p0: 376.845565
   p1: 246.746504
   p2: 19.035187
   p3: 23.840497
   p4: 18.991943
   p5: 6.066253
   p6: 1.560387
   p7: 5.854280
   p8: 3.458320
   p9: -1.995166
   p10: -1.509264
   p11: 1.089614
   p12: 1.340245
   p13: 0.255323
   p14: 0.0
   p15: 0.0
   p16: 0.0
   p17: 0.0
   p18: 0.0
   p19: 0.0
affine_parameters:
   ac: 1.000000
   ad: 0.000000
   ae: 0.000000
   cx: 645.107791
   cy: 486.025172
center_x: 645.107791
center_y: 486.025172
min_r: 160
max_r: 500
