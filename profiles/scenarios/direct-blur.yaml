# The direct camera error's recording (issue 13): checkerboard-blur.yaml's camera and motion, 12 s
# with two rests of 1.2 s (frames without motion blur, two views), 3 ms of exposure, 0.7 px of
# defocus, vignetting and 2 grey levels of noise; its light falling off across the image is left
# out (it is fixed to the camera, where the direct error's light lives on the target).
#   vical simulate --scenario profiles/scenarios/direct-blur.yaml --out /tmp/direct
#   vical calibrate --profile profiles/sim-direct.yaml --data /tmp/direct --out /tmp/direct-out
schema_version: 1
duration_s: 12
seed: 2100
imu:
  rate_hz: 200
  model: basic
  gyroscope_noise_density: 1.7e-4       # rad/s/sqrt(Hz)
  accelerometer_noise_density: 2.0e-3   # m/s^2/sqrt(Hz)
  gyroscope_random_walk: 1.9e-5         # rad/s^2/sqrt(Hz)
  accelerometer_random_walk: 3.0e-3     # m/s^3/sqrt(Hz)
  gyro_bias: [0.004, -0.002, 0.003]
  accel_bias: [0.08, -0.05, 0.04]
camera:
  rate_hz: 20
  camera_model: pinhole
  intrinsics: [458.654, 457.296, 367.215, 248.375]
  distortion_model: radtan
  distortion_coeffs: [-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05]
  resolution: [752, 480]
  pixel_noise_px: 0.3
  render_images: true
  exposure_s: 0.003
  render_blur_px: 0.7
  render_supersampling: 3
  render_noise: 2.0
  render_vignetting: 0.25
target:
  target_type: checkerboard
  targetRows: 6
  targetCols: 7
  rowSpacingMeters: 0.07
  colSpacingMeters: 0.07
truth:
  T_cam_imu:
    - [ 0.0148655429818, -0.999880929698,   0.00414029679422, -0.0216401454975]
    - [ 0.999557249008,   0.0149672133247,  0.025715529948,   -0.064676986768]
    - [-0.0257744366974,  0.00375618835797, 0.999660727178,    0.00981073058949]
    - [ 0.0, 0.0, 0.0, 1.0]
  timeshift_cam_imu: [0.0055]
  gravity_target: [0.0, 9.80655, 0.0]
trajectory:
  distance_m: 0.95
  translation_amplitude_m: [0.14, 0.12, 0.12]
  rotation_amplitude_deg: [28, 28, 40]
  frequencies_hz: [0.31, 0.62, 0.97]
  seed: 21
  vary_per_trial: true
  rests: [[1.5, 1.2], [6.0, 1.2]]   # the rig held still twice: the PSF's static frames
