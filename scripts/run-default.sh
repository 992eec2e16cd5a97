#!/usr/bin/env bash
# The main job on the default dataset: installs dependencies, builds, and calibrates EuRoC's
# imu_april sequence from ../shared/data. Where that folder is absent it simulates the bundled
# scenario (profiles/scenarios/paper-2013.yaml) and calibrates that instead. Prints where the
# results went.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh core
scripts/build.sh
if [ -d ../shared/data/euroc-imu-april ]; then
  build/app/vical calibrate --profile profiles/euroc.yaml --out out/euroc
else
  echo "run-default: ../shared/data/euroc-imu-april not found; calibrating the bundled simulation instead"
  build/app/vical simulate --scenario profiles/scenarios/paper-2013.yaml --out out/sim-paper-2013/data
  build/app/vical calibrate --profile profiles/sim-paper-2013.yaml --data out/sim-paper-2013/data \
    --out out/sim-paper-2013/result
fi
