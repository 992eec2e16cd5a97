# Discovery's starting model for the 9-axis device: the magnetometer's hard iron and alignment
# modelled, its soft iron not (nine-axis.yaml has it): `vical discover` must name mag-soft-iron.
schema_version: 1
model:
  imu_model: basic
  effects: [time-offset, mag-hard-iron, mag-alignment]
