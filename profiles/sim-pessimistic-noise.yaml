# Kalibr's default corner noise of 1 px on simulated data with 0.3 px corners
# (profiles/scenarios/noise-0.3px.yaml): the noise levels estimated from the data
# (estimation.estimate_noise, on by default) replace the profile's for the sigmas.
#   vical study --scenario profiles/scenarios/noise-0.3px.yaml --trials 20 --profile profiles/sim-pessimistic-noise.yaml
schema_version: 1
model:
  imu_model: basic
  effects: [time-offset]
estimation:
  reprojection_sigma_px: 1.0
  estimate_noise: true
