# Model discovery on the simulated scenarios of profiles/scenarios/effects/: start from the basic
# model with a time offset; corners have the simulated 0.5 px noise.
#   vical discover --data <simulated dataset> --profile profiles/discover/sim.yaml --out O
schema_version: 1
model:
  imu_model: basic
  camera_error: corner
  effects: [time-offset]
estimation:
  reprojection_sigma_px: 0.5
