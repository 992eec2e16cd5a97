# The matching model for scenarios/effects/accel-axis-displacement.yaml: only that effect (and the time offset)
# is estimated.
#   vical study --scenario profiles/scenarios/effects/accel-axis-displacement.yaml --profile profiles/effects/accel-axis-displacement.yaml --trials 50
schema_version: 1
model:
  imu_model: size-effect
  camera_error: corner
  effects: [time-offset, accel-axis-displacement]
estimation:
  reprojection_sigma_px: 0.5
