# Calibrates the rig of scenarios/rig-stereo-two-imus.yaml jointly: both cameras with their own
# T_cam_imu and time offsets, imu0 as the reference, imu1 with its mount T_i_b, clock and the
# size-effect model (scales, misalignments and axis displacements estimated).
#   vical simulate --scenario profiles/scenarios/rig-stereo-two-imus.yaml --out /tmp/rig2
#   vical calibrate --profile profiles/sim-rig-two-imus.yaml --data /tmp/rig2 --out /tmp/rig2-out
#   vical study --scenario profiles/scenarios/rig-stereo-two-imus.yaml --profile profiles/sim-rig-two-imus.yaml --trials 20
schema_version: 1
data:
  cameras: [cam0, cam1]
  imus: [imu0, imu1]
model:
  imu_model: basic
  camera_error: corner
  effects: [time-offset]
  imus:
    imu1:
      imu_model: size-effect
      effects: [accel-scale-misalignment, gyro-scale-misalignment, accel-axis-displacement]
