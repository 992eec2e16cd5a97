#!/usr/bin/env bash
# The workbench tests' data, made with the headless runner (so the workbench is tested on what
# `vical compare` and `vical discover` write, not on files of its own): a simulated size-effect
# device with a hidden gyroscope scale/misalignment (profiles/scenarios/effects/two-effects.yaml),
# its model comparison and its discovery run; and where ../shared/data has EuRoC's imu_april, its
# comparison and discovery too (the screenshots of real data). And a short recording of rendered
# images (the checkerboard-blur scenario, 4 s) with its `vical detect --overlays 10` output (the
# coverage panel).
# Usage: make_fixture.sh VICAL SOURCE_DIR OUT
set -euo pipefail
vical=$1 src=$2 out=$3
rm -rf "$out"
mkdir -p "$out"
"$vical" simulate --scenario "$src/profiles/scenarios/effects/two-effects.yaml" --out "$out/device" >/dev/null
"$vical" compare --data "$out/device" --out "$out/compare" --quiet >/dev/null
"$vical" discover --data "$out/device" --out "$out/discover" --quiet >/dev/null
sed 's/^duration_s: .*/duration_s: 4/' "$src/profiles/scenarios/checkerboard-blur.yaml" > "$out/rendered.yaml"
"$vical" simulate --scenario "$out/rendered.yaml" --out "$out/rendered" >/dev/null
"$vical" detect --data "$out/rendered" --out "$out/rendered-detect" --overlays 10 --quiet >/dev/null
euroc="$src/../shared/data/euroc-imu-april"
if [ -d "$euroc" ]; then
  "$vical" compare --profile "$src/profiles/euroc.yaml" --out "$out/euroc-compare" --quiet >/dev/null
  "$vical" discover --profile "$src/profiles/euroc.yaml" --out "$out/euroc-discover" --quiet >/dev/null
  "$vical" detect --profile "$src/profiles/euroc.yaml" --out "$out/euroc-detect" --quiet >/dev/null
else
  echo "make_fixture: $euroc absent: no EuRoC comparison (its screenshots are skipped)"
fi
echo "workbench fixture written to $out"
