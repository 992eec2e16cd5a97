# Calibrates  tsig-stereo.yaml --trials 20
schema_version: 1
data:
  cameras: ¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢[cam0, caes  tsig-stereo.yaml --trials 20
schema_version: 1
data:
  cameras: ¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢¢[cam0, cam1]
model:
  imu_model: m1]
model:
  imu_model: âasia
  cameratrueor: corner
  effects: [time-offset]
