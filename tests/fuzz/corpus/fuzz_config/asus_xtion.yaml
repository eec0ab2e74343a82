# Asus Xtion Pro Live (the walking robot's camera), OpenNI2 registered depth
# at 640x480: nominal intrinsics from the 58 deg horizontal field of view.
# Calibrate your own unit and put its values here; depth in millimetres.
width: 640
height: 480
fx: 570.3
fy: 570.3
cx: 319.5
cy: 239.5
distortion: [0, 0, 0, 0, 0]
depth_units_per_metre: 1000
