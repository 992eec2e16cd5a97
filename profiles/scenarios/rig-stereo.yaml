# A stereo rig (issue 14): two global-shutter cameras 11 cm apart, the second turned by about 1.1
# degrees and exposing 1.5 ms after the first on the same timestamps (its own time offset), one ideal
# IMU. 30 s, 200 Hz IMU, 20 Hz cameras, 0.5 px corners. Calibrate both with data.cameras: [cam0, cam1].
schema_version: 1
duration_s: 30
seed: 14000
imu:
  rate_hz: 200
  model: basic
  gyroscope_noise_density: 8.7e-5       # rad/s/sqrt(Hz)
  accelerometer_noise_density: 4.8e-4   # m/s^2/sqrt(Hz)
  gyroscope_random_walk: 1.0e-5         # rad/s^2/sqrt(Hz)
  accelerometer_random_walk: 1.0e-4     # m/s^3/sqrt(Hz)
  gyro_bias: [0.002, -0.001, 0.003]
  accel_bias: [0.05, -0.03, 0.02]
camera:
  rate_hz: 20
  camera_model: pinhole
  intrinsics: [460.0, 460.0, 376.0, 240.0]
  distortion_model: equidistant
  distortion_coeffs: [-0.01, 0.005, -0.002, 0.0005]
  resolution: [752, 480]
  pixel_noise_px: 0.5
more_cameras:
  - T_cam_imu:   # cam1 = T_cam1_cam0 T_cam0_imu, T_cam1_cam0 = (Exp([0.01, -0.015, 0.008]), [-0.110, 0.001, -0.0005])
      - [-0.99985550,  0.00807448, -0.01495903, -0.00674418]
      - [-0.00792448, -0.99991800, -0.01005935, -0.01308195]
      - [-0.01503903, -0.00993935,  0.99983751, -0.00909845]
      - [ 0.0,         0.0,         0.0,         1.0]
    intrinsics: [462.0, 461.0, 380.0, 236.0]
    distortion_coeffs: [-0.012, 0.006, -0.001, 0.0003]
    timeshift_from_first_s: 0.0015
target:
  target_type: aprilgrid
  tagRows: 6
  tagCols: 6
  tagSize: 0.088
  tagSpacing: 0.3
truth:
  T_cam_imu:
    - [-1.0, 0.0, 0.0,  0.103]
    - [ 0.0,-1.0, 0.0, -0.015]
    - [ 0.0, 0.0, 1.0, -0.010]
    - [ 0.0, 0.0, 0.0,  1.0]
  timeshift_cam_imu: 0.004
  gravity_target: [0.0, 9.80655, 0.0]
trajectory:
  distance_m: 0.9
  translation_amplitude_m: [0.07, 0.06, 0.05]
  rotation_amplitude_deg: [26, 26, 17]
  frequencies_hz: [0.19, 0.43, 0.71]
  seed: 7
