# Calibrating a 9-axis device with the magnetometer plugin: the camera and IMU as usual, and the
# magnetometer's hard iron, soft iron and alignment (its field and clock offset always).
schema_version: 1
model:
  imu_model: basic
  effects: [time-offset, mag-hard-iron, mag-soft-iron, mag-alignment]
