# The matching model for scenarios/effects/accel-scale-misalignment.yaml: only that effect (and the time offset)
# is estimated.
#   vical study --scenario profiles/scenarios/effects/accel-scale-misalignment.yaml --profile profiles/effects/accel-scale-misalignment.yaml --trials 50
schema_version: 1
model:
  imu_model: intrinsic
  camera_error: corner
  effects: [time-offset, accel-scale-misalignment]
estimation:
  reprojection_sigma_px: 0.5
