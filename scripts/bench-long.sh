#!/usr/bin/env bash
# Long recordings: the 2013 paper's scenario (profiles/scenarios/paper-2013.yaml: 200 Hz IMU, 20 Hz
# camera, corners) simulated for 1, 2, 5, 10 and 20 minutes and calibrated end to end, one after the
# other in one invocation. Prints per length the wall time and peak resident memory of
# `vical calibrate` (/usr/bin/time), the time of each stage (results.json), both per minute of
# recording, the least-squares line through them and the ratio of the 20- to the 5-minute time.
# Usage: scripts/bench-long.sh [MINUTES...]   (default 1 2 5 10 20)
set -euo pipefail
cd "$(dirname "$0")/.."
vical=${VICAL:-build/app/vical}  # VICAL: another binary (e.g. a copy, while the build changes)
minutes=("$@")
[ ${#minutes[@]} -eq 0 ] && minutes=(1 2 5 10 20)
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
for m in "${minutes[@]}"; do
  "$vical" simulate --scenario profiles/scenarios/paper-2013.yaml --duration $((m * 60)) --out "$out/sim-$m" > /dev/null
  /usr/bin/time -f "%e %M" -o "$out/time-$m" "$vical" calibrate --data "$out/sim-$m" --out "$out/res-$m" --quiet \
    > /dev/null 2> "$out/err-$m" || { echo "bench-long: $m min failed:"; tail -3 "$out/err-$m"; exit 1; }
  read -r wall rss_kb < "$out/time-$m"
  echo "$m $wall $rss_kb" >> "$out/all"
  echo "$m min: $wall s, $((rss_kb / 1024)) MiB peak"
done
python3 - "$out" <<'PY'
import json, sys
out = sys.argv[1]
rows = [l.split() for l in open(out + "/all")]
print("\nminutes  wall[s]  s/min  peak[MiB]  MiB/min  stages [s]")
xs, ts, ms = [], [], []
for m, wall, rss in rows:
    m, wall, rss = int(m), float(wall), int(rss) / 1024
    r = json.load(open(f"{out}/res-{m}/results.json"))
    stages = ", ".join(f"{k} {v:.1f}" for k, v in r["timing_s"].items() if k != "total" and v >= 0.05)
    print(f"{m:7d} {wall:8.1f} {wall / m:6.2f} {rss:10.0f} {rss / m:8.1f}  {stages}")
    xs.append(m); ts.append(wall); ms.append(rss)
def fit(x, y):
    n = len(x); mx = sum(x) / n; my = sum(y) / n
    b = sum((a - mx) * (c - my) for a, c in zip(x, y)) / sum((a - mx) ** 2 for a in x)
    return my - b * mx, b
if len(xs) >= 2:
    a, b = fit(xs, ts); c, d = fit(xs, ms)
    print(f"\nlinear fit: time = {a:.1f} s + {b:.2f} s/min; peak = {c:.0f} MiB + {d:.1f} MiB/min")
    worst = max(abs(t - (a + b * x)) / t for x, t in zip(xs, ts))
    print(f"largest deviation of a time from the line: {100 * worst:.0f} %")
if 5 in xs and 20 in xs:
    print(f"20 min / 5 min time: {ts[xs.index(20)] / ts[xs.index(5)]:.2f} (target <= 4.8); 20 min peak {ms[xs.index(20)]:.0f} MiB (target < 2048)")
PY
