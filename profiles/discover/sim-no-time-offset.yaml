# Model discovery from the basic model without a time offset (the clocks are assumed to agree), for
# profiles/scenarios/effects/time-offset.yaml; corners have the simulated 0.5 px noise.
schema_version: 1
model:
  imu_model: basic
  camera_error: corner
  effects: []
estimation:
  reprojection_sigma_px: 0.5
