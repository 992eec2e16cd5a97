#!/usr/bin/env bash
# EuRoC end to end with this build's vical against a pinned older commit's (default de9796a, the
# issue-16 baseline), the two alternated in one invocation so that the machine's load falls on both
# alike. The older commit is built once into build-baseline/<commit>/ from a git worktree (ccache).
# Prints every run, the median wall time and peak RSS of each, their ratio, and the printed
# estimates of both (T_cam_imu, time offset, sigmas) where they differ.
# Usage: scripts/bench-baseline.sh [RUNS] [COMMIT] [DATA]   (default 5, de9796a, ../shared/data/euroc-imu-april)
# NEW_PROFILE=FILE gives this build's runs a profile (e.g. profiles/euroc-assumed-noise.yaml: the
# model de9796a computes, without the noise re-weighting added since). COMMAND=compare runs
# `vical compare` on the dataset instead of `calibrate`; COMMAND=study runs `vical study --scenario
# SCENARIO --trials TRIALS` (default profiles/scenarios/paper-2013.yaml, 4 trials; DATA unused, the
# printed estimates not compared: the simulator has changed since).
set -euo pipefail
cd "$(dirname "$0")/.."
runs=${1:-5}
commit=${2:-de9796a}
data=${3:-../shared/data/euroc-imu-april}
[ -d "$data" ] || { echo "bench-baseline: no dataset at $data" >&2; exit 2; }
command=${COMMAND:-calibrate}
case $command in
  calibrate | compare) cmd_args=(--data "$data" --quiet) ;;
  study) cmd_args=(--scenario "${SCENARIO:-profiles/scenarios/paper-2013.yaml}" --trials "${TRIALS:-4}") ;;
  *) echo "bench-baseline: COMMAND must be calibrate, compare or study" >&2; exit 2 ;;
esac
new=build/app/vical
[ -x "$new" ] || { echo "bench-baseline: build vical first (scripts/build.sh)" >&2; exit 2; }
base_dir=build-baseline/$commit
base=$base_dir/build/app/vical
if [ ! -x "$base" ]; then
  [ -d "$base_dir" ] || git worktree add --detach "$base_dir" "$commit" > /dev/null
  (cd "$base_dir" && export CCACHE_BASEDIR="$PWD" CCACHE_NOHASHDIR=1 &&
    cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release > /dev/null && cmake --build build -j "$(nproc)" --target vical > /dev/null)
fi
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
echo "new:  $(git rev-parse --short HEAD)$(git diff --quiet HEAD -- core plugins app || echo ' (with uncommitted changes)')"
echo "base: $commit"
echo "command: vical $command ${cmd_args[*]}"
new_args=()
[ -n "${NEW_PROFILE:-}" ] && new_args=(--profile "$NEW_PROFILE") && echo "new runs with --profile $NEW_PROFILE"
for v in new base; do  # warm: files in the page cache, detections cached in each output folder
  bin=$new; args=("${new_args[@]}"); [ $v = base ] && bin=$base && args=()
  "$bin" "$command" "${cmd_args[@]}" --out "$out/$v" "${args[@]}" > /dev/null 2>&1
done
for r in $(seq 1 "$runs"); do
  for v in new base; do
    bin=$new; args=("${new_args[@]}"); [ $v = base ] && bin=$base && args=()
    /usr/bin/time -f "%e %M" -o "$out/time" "$bin" "$command" "${cmd_args[@]}" --out "$out/$v" "${args[@]}" > "$out/$v.txt" 2> /dev/null
    read -r wall rss_kb < "$out/time"
    echo "run $r $v: $wall s, $((rss_kb / 1024)) MiB"
    echo "$v $wall $rss_kb" >> "$out/all"
  done
done
python3 - "$out/all" <<'PY'
import sys, statistics, collections
t = collections.defaultdict(list); m = collections.defaultdict(list)
for line in open(sys.argv[1]):
    n, w, r = line.split(); t[n].append(float(w)); m[n].append(int(r) / 1024)
for n in ("new", "base"):
    print(f"{n:5s} median {statistics.median(t[n]):6.2f} s  peak {max(m[n]):6.0f} MiB")
print(f"speed-up (base / new, medians): {statistics.median(t['base']) / statistics.median(t['new']):.2f}")
print(f"per run (base / new): " + " ".join(f"{b / a:.2f}" for a, b in zip(t['new'], t['base'])))
PY
[ "$command" = study ] && exit 0
for v in new base; do
  if [ "$command" = compare ]; then  # every model's printed estimates, from its summary
    for m in basic intrinsic size-effect; do
      echo "$m:"; sed -n '/^T_cam_imu/,/^gravity_target/p' "$out/$v/$m/summary.txt" 2> /dev/null
    done > "$out/$v.result"
  else
    sed -n '/^T_cam_imu/,/^gravity_target/p' "$out/$v.txt" > "$out/$v.result"
  fi
  [ -s "$out/$v.result" ] || echo "bench-baseline: no printed estimates found in the $v run's output" >&2
done
cmp -s "$out/new.result" "$out/base.result" && echo "printed estimates: identical" ||
  { echo "printed estimates differ (new <, base >):"; diff "$out/new.result" "$out/base.result" || true; }
