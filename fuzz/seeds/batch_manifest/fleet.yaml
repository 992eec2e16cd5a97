schema_version: 1
run: calibrate
profile: p.yaml
datasets:
  - rig-0001
  - {path: rig-2, name: two, profile: q.yaml}
