# The matching model for scenarios/effects/g-sensitivity.yaml: only that effect (and the time offset)
# is estimated.
#   vical study --scenario profiles/scenarios/effects/g-sensitivity.yaml --profile profiles/effects/g-sensitivity.yaml --trials 50
schema_version: 1
model:
  imu_model: intrinsic
  camera_error: corner
  effects: [time-offset, g-sensitivity]
estimation:
  reprojection_sigma_px: 0.5
