# The size-effect IMU model with every effect estimated, for the simulated devices of
# scenarios/nav-grade-multi-sensor.yaml and scenarios/consumer-single-chip.yaml:
#   vical simulate --scenario profiles/scenarios/nav-grade-multi-sensor.yaml --out /tmp/nav
#   vical calibrate --profile profiles/sim-size-effect.yaml --data /tmp/nav --out /tmp/nav-out
schema_version: 1
model:
  imu_model: size-effect
  camera_error: corner
  effects: [time-offset, accel-scale-misalignment, gyro-scale-misalignment, gyro-accel-rotation,
            g-sensitivity, accel-axis-displacement]
estimation:
  reprojection_sigma_px: 0.5
