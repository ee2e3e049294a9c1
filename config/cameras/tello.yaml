# The DJI Tello's forward camera at its stream size, 960x720 (ROS camera_info layout).
# Published by clydemcqueen/tello_ros (BSD-3-Clause); the numbers
# are the calibration's, this file is hybridmap's. `hybridmap ... --calib tello` uses it.
image_width: 960
image_height: 720
camera_name: tello
camera_matrix:
  rows: 3
  cols: 3
  data: [921.17, 0.0, 459.90, 0.0, 919.02, 351.24, 0.0, 0.0, 1.0]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [-0.033458, 0.105152, 0.001256, -0.006647, 0.0]
