# Calibrates the stereo rig of scenarios/rig-stereo.yaml jointly: both cameras, each with its own
# T_cam_imu and time offset, everything initialised from the data.
#   vical simulate --scenario profiles/scenarios/rig-stereo.yaml --out /tmp/rig
#   vical calibrate --profile profiles/sim-rig-stereo.yaml --data /tmp/rig --out /tmp/rig-out
#   vical study --scenario profiles/scenarios/rig-stereo.yaml --profile profiles/sim-rig-stereo.yaml --trials 20
schema_version: 1
data:
  cameras: [cam0, cam1]
model:
  imu_model: basic
  camera_error: corner
  effects: [time-offset]
