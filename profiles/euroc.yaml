# The bundled real dataset: EuRoC's imu_april sequence (ADIS16448 + MT9V034), corners detected
# beforehand. Everything is initialised from data; these are the defaults written out.
#   vical calibrate --profile profiles/euroc.yaml --out out/euroc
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
solver:
  max_iterations: 50
  num_threads: 2
