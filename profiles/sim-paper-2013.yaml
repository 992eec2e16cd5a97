# Calibrates the datasets of scenarios/paper-2013.yaml as the 2013 paper's simulation does:
# starting from zero translation and a rotation 3.1 deg off the truth (the time offset comes from
# the cross-correlation of angular rates). The corner noise of the scenario is 0.5 px.
#   vical simulate --scenario profiles/scenarios/paper-2013.yaml --out /tmp/sim
#   vical calibrate --profile profiles/sim-paper-2013.yaml --data /tmp/sim --out /tmp/sim-out
#   vical study --scenario profiles/scenarios/paper-2013.yaml --profile profiles/sim-paper-2013.yaml --trials 100
schema_version: 1
model:
  imu_model: basic
  camera_error: corner
  effects: [time-offset]
estimation:
  pose_spline: {order: 6, knots_per_second: 100}
  bias_spline: {order: 4, knots_per_second: 10}
  timeshift_padding_s: 0.03
  reprojection_sigma_px: 0.5
init:
  T_cam_imu:
    - [-0.999000241643, 0.020590189749, -0.039680741963, 0.0]
    - [-0.019390479721, -0.999350157068, -0.030385405445, 0.0]
    - [-0.040280596977, -0.029585598760, 0.998750302054, 0.0]
    - [0.0, 0.0, 0.0, 1.0]
