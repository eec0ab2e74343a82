# TUM RGB-D freiburg1 Kinect (published calibration); the same as the preset
# "freiburg1". Images are not undistorted; depth PNGs are 5000 per metre.
width: 640
height: 480
fx: 517.3
fy: 516.5
cx: 318.6
cy: 255.3
distortion: [0.2624, -0.9531, -0.0054, 0.0026, 1.1633]
depth_units_per_metre: 5000
