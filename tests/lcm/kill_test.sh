#!/usr/bin/env bash
# A killed ingest (SIGKILL: no clean-up at all) leaves its log intact and readable up to about the
# last second, and the next run calibrates from it.
# Usage: kill_test.sh VICAL SOURCE_DIR WORK_DIR
set -euo pipefail
vical="$1"; src="$2"; work="$3"
rm -rf "$work"; mkdir -p "$work"; cd "$work"
"$vical" simulate --scenario "$src/profiles/scenarios/paper-2013.yaml" --duration 40 --out sim > /dev/null
"$vical" publish --data sim --to-log sim.lcmlog --quiet > /dev/null
cat > ingest.yaml <<YAML
schema_version: 1
data: {camchain: sim/camchain.yaml, imu: sim/imu.yaml, target: sim/target.yaml}
estimation: {reprojection_sigma_px: 0.5}
ingest: {estimate_every_s: 1000}
YAML
# LCM's file:// provider replays the log at real time; the ingest records it as it arrives.
"$vical" ingest --profile ingest.yaml --url "file://$work/sim.lcmlog?speed=1" --out run --quiet > ingest.out 2>&1 &
pid=$!
for _ in $(seq 100); do grep -q "listening" ingest.out 2>/dev/null && break; sleep 0.1; done
grep -q "listening" ingest.out || { echo "FAIL: ingest did not start"; cat ingest.out; exit 1; }
sleep 10
kill -9 "$pid"
wait "$pid" 2>/dev/null || true
info=$("$vical" log-info run/recording.lcmlog)
echo "$info"
imu=$(echo "$info" | awk '$1 == "imu0" {print $2}')
# 10 s at 200 Hz since the subscription: at most about the last second may be missing.
if [ "$imu" -lt 1800 ] || [ "$imu" -gt 2100 ]; then
  echo "FAIL: $imu IMU messages in the log of an ingest killed 10 s after it started (expected 1800-2100)"
  exit 1
fi
"$vical" calibrate --data run/recording.lcmlog --profile ingest.yaml --out cal --quiet > cal.out
grep -q '"timeshift_cam_imu"' cal/results.json
# Ctrl-C (SIGINT) instead: the ingest stops, calibrates from what it recorded and writes its results.
"$vical" ingest --profile ingest.yaml --url "file://$work/sim.lcmlog?speed=1" --out run2 --quiet > ingest2.out 2>&1 &
pid=$!
for _ in $(seq 100); do grep -q "listening" ingest2.out 2>/dev/null && break; sleep 0.1; done
sleep 8
kill -INT "$pid"
wait "$pid" || { echo "FAIL: ingest stopped by SIGINT exited with an error"; cat ingest2.out; exit 1; }
grep -q '"stop_reason": "interrupted"' run2/ingest.json || { echo "FAIL: ingest.json lacks the stop reason"; exit 1; }
grep -q '"timeshift_cam_imu"' run2/results.json
echo "PASS: $imu IMU messages survived the kill; calibrated from the log: $(grep 'translation sigma' cal/summary.txt)"
echo "PASS: stopped by SIGINT after 8 s and calibrated: $(grep 'translation sigma' run2/summary.txt)"
