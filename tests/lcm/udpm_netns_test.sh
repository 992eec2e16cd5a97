#!/usr/bin/env bash
# The stream test over real UDP multicast: publisher and ingest as separate processes inside a
# private network namespace with a loopback multicast route (outside one, multicast would leave the
# machine). The log must hold every published message and calibrate exactly like the folder.
# Usage: udpm_netns_test.sh VICAL SOURCE_DIR WORK_DIR; exits 77 (skipped) without namespaces.
set -euo pipefail
vical="$1"; src="$2"; work="$3"
if ! unshare -n true 2>/dev/null || ! command -v ip > /dev/null; then
  echo "SKIP: no private network namespace here (needs root, unshare and iproute2)"
  exit 77
fi
rm -rf "$work"; mkdir -p "$work"; cd "$work"
"$vical" simulate --scenario "$src/profiles/scenarios/paper-2013.yaml" --duration 12 --out sim > /dev/null
url='udpm://239.255.76.67:7667?ttl=0'
cat > ingest.yaml <<YAML
schema_version: 1
data: {camchain: sim/camchain.yaml, imu: sim/imu.yaml, target: sim/target.yaml}
estimation: {reprojection_sigma_px: 0.5}
ingest: {url: "$url", estimate_every_s: 4, min_data_s: 4}
YAML
unshare -n bash -c "
  set -e
  ip link set lo up
  ip link set lo multicast on
  ip route add 224.0.0.0/4 dev lo
  '$vical' ingest --profile ingest.yaml --out run --duration 17 --quiet > ingest.out 2>&1 &
  pid=\$!
  for _ in \$(seq 100); do grep -q listening ingest.out 2>/dev/null && break; sleep 0.1; done
  '$vical' publish --data sim --url '$url' --speed 1 --quiet > publish.out
  wait \$pid
"
cat publish.out
info=$("$vical" log-info run/recording.lcmlog)
echo "$info"
imu_pub=$(awk '{print $2}' publish.out); corners_pub=$(awk '{print $5 + $7}' publish.out)
imu_log=$(echo "$info" | awk '$1 == "imu0" {print $2}'); cam_log=$(echo "$info" | awk '$1 == "cam0" {print $2}')
if [ "$imu_pub" != "$imu_log" ] || [ "$corners_pub" != "$cam_log" ]; then
  echo "FAIL: published $imu_pub IMU / $corners_pub camera messages, the log holds $imu_log / $cam_log"
  exit 1
fi
"$vical" calibrate --data sim --profile ingest.yaml --out folder --quiet > /dev/null
a=$(grep -A4 '^T_cam_imu' folder/summary.txt; grep '^timeshift' folder/summary.txt)
b=$(grep -A4 '^T_cam_imu' run/summary.txt; grep '^timeshift' run/summary.txt)
if [ "$a" != "$b" ]; then
  echo "FAIL: the calibration from the multicast log differs from the folder's"
  echo "$a"; echo "$b"
  exit 1
fi
grep -q "last live sigmas" ingest.out || { echo "FAIL: no live sigmas during the ingest"; cat ingest.out; exit 1; }
echo "PASS: $imu_log IMU and $cam_log camera messages over multicast, the folder's calibration:"
echo "$b"
grep -A1 "last live sigmas" ingest.out
