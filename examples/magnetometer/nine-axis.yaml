# A 9-axis device (accelerometer, gyroscope, magnetometer: the MPU9150 class of the 2017 paper)
# waved in front of an AprilGrid for 40 s: the 2013 paper's camera and IMU, and a 100 Hz
# magnetometer with the AK8975's axis assignment (x_mag = y_imu, y_mag = x_imu, z_mag = -z_imu)
# given to the estimator, a further 2 deg of misalignment in the truth, hard and soft iron and a
# 12 ms clock offset. The earth's field is Zurich's (48 uT, inclined 63 deg).
schema_version: 1
duration_s: 40
seed: 4100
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
  timeshift_cam_imu: [0.004]
  gravity_target: [0.0, 9.80655, 0.0]
trajectory:
  distance_m: 0.9
  translation_amplitude_m: [0.07, 0.06, 0.05]
  rotation_amplitude_deg: [40, 40, 35]
  frequencies_hz: [0.19, 0.43, 0.71]
  seed: 7
  vary_per_trial: true
sensors:
  - type: magnetometer
    rate_hz: 100
    config:                  # what the estimator is told (mav0/mag0/sensor.yaml)
      noise_density: 0.05    # uT/sqrt(Hz): 0.5 uT per sample at 100 Hz
      R_mag_imu: [[0, 1, 0], [1, 0, 0], [0, 0, -1]]
    truth:                   # what the samples are simulated with
      B_target: [21.8, 42.7, -3.1]
      hard_iron: [12.0, -7.5, 20.0]
      soft_iron: [[1.06, 0.03, -0.02], [0.03, 0.95, 0.04], [-0.02, 0.04, 0.99]]
      R_mag_imu:
        - [-0.030142356520, 0.999437571481, 0.014696225914]
        - [0.999350082600, 0.029842394643, 0.020219888462]
        - [0.019769945647, 0.015296149668, -0.999687539712]
      time_offset: 0.012     # s: t_imu = t_mag + time_offset
