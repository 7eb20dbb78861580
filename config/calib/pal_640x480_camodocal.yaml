%YAML:1.0
---
# The built-in PAL (pal_camodocal.yaml) at half resolution, 640x480: the same lens on a sensor with
# pixels twice as large. Scaling pixels by s = 1/2 about the image corner (pixel centres at
# (k + 0.5) s - 0.5) maps the camodocal polynomial as p_i -> p_i s^(1 - i), the inverse polynomial
# as inv_i -> s inv_i and the centre as c -> (c + 0.5) s - 0.5, so every ray lands on the pixel
# scaled from its full-resolution one. Used for short CI sequences and fast experiments.
model_type: scaramuzza
camera_name: pal_640x480
image_width: 640
image_height: 480
poly_parameters:
   p0: -1.222619500e+02
   p1: 0.000000000e+00
   p2: 3.497220000e-03
   p3: -7.031080000e-06
   p4: 3.580772000e-08
inv_poly_parameters:
   p0: 188.422782500
   p1: 123.373252000
   p2: 9.517593500
   p3: 11.920248500
   p4: 9.495971500
   p5: 3.033126500
   p6: 0.780193500
   p7: 2.927140000
   p8: 1.729160000
   p9: -0.997583000
   p10: -0.754632000
   p11: 0.544807000
   p12: 0.670122500
   p13: 0.127661500
   p14: 0.000000000
   p15: 0.000000000
   p16: 0.000000000
   p17: 0.000000000
   p18: 0.000000000
   p19: 0.000000000
affine_parameters:
   ac: 1.000000
   ad: 0.000000
   ae: 0.000000
   cx: 322.303895500
   cy: 242.762586000
center_x: 322.303895500
center_y: 242.762586000
min_r: 80
max_r: 250
