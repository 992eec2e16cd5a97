# The matching model for scenarios/effects/gyro-accel-rotation.yaml: only that effect (and the time offset)
# is estimated.
#   vical study --scenario profiles/scenarios/effects/gyro-accel-rotation.yaml --profile profiles/effects/gyro-accel-rotation.yaml --trials 50
schema_version: 1
model:
  imu_model: intrinsic
  camera_error: corner
  effects: [time-offset, gyro-accel-rotation]
estimation:
  reprojection_sigma_px: 0.5
