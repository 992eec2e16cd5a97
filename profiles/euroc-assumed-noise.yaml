# EuRoC as profiles/euroc.yaml, with the noise levels of the profile and imu.yaml kept (no
# re-weighting from the data) and no frame rejected after the fit (both added since de9796a): what
# de9796a computes (the issue-16 baseline: scripts/bench-baseline.sh compares with it under this
# profile; with `vical compare` the size-effect model would otherwise reject one frame and refit).
#   vical calibrate --profile profiles/euroc-assumed-noise.yaml --out out/euroc-assumed-noise
schema_version: 1
data:
  source: asl
  path: ../../shared/data/euroc-imu-april
  camera: cam0
model:
  imu_model: basic
  camera_error: corner
  effects: [time-offset]
estimation:
  pose_spline: {order: 6, knots_per_second: 100}
  bias_spline: {order: 4, knots_per_second: 10}
  timeshift_padding_s: 0.03
  reprojection_sigma_px: 1.0
  estimate_noise: false
solver:
  max_iterations: 50
  num_threads: 2
validation:
  max_frame_rms_ratio: 0
