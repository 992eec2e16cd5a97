#!/usr/bin/env bash
# A real Slurm cluster (CTest: cluster.slurm): munged, slurmctld and slurmd of Debian's slurm-wlm
# started for a single-node cluster on this machine (configuration and state in WORK_DIR, stopped
# at the end). A simulated fleet of 12 rigs, two of them off (rig-wrong-extrinsic: its camera 1 cm
# off along x; rig-axis-displacement: its y and z accelerometers displaced by about 1 cm), is
# submitted as examples/cluster/slurm/submit.sh does: a job array of 4 `vical batch --shard` tasks
# and the dependent merge. The merged fleet table must equal that of the unsharded `vical batch`
# run byte for byte, and exactly the two rigs must be flagged, each with its parameter.
#
# usage: slurm_test.sh VICAL SOURCE_DIR WORK_DIR     exit 77 (skipped) where the daemons cannot start
set -euo pipefail
vical=$(realpath "$1") src=$(realpath "$2") work=$3
skip() { echo "cluster.slurm: skipped: $*"; exit 77; }
for b in munged slurmctld slurmd sbatch squeue sinfo; do
  command -v "$b" >/dev/null || [ -x "/usr/sbin/$b" ] || skip "$b not installed (scripts/install-deps.sh cluster)"
done
[ "$(id -u)" -eq 0 ] || skip "needs root (slurmd runs the jobs as their user, munged as munge)"
rm -rf "$work" && mkdir -p "$work"/{state,spool,log,munge-key,munge-run,munge-lib}
work=$(realpath "$work")
chmod 755 "$work"

# munge with its own key and socket; the cluster's configuration points at them.
dd if=/dev/urandom of="$work/munge-key/munge.key" bs=1024 count=1 2>/dev/null
chown -R munge:munge "$work/munge-key" "$work/munge-run" "$work/munge-lib"
chmod 700 "$work/munge-key" "$work/munge-lib" && chmod 400 "$work/munge-key/munge.key" && chmod 755 "$work/munge-run"
stop() {
  for p in slurmd slurmctld; do [ -f "$work/$p.pid" ] && kill "$(cat "$work/$p.pid")" 2>/dev/null || true; done
  [ -f "$work/munge-run/munged.pid" ] && kill "$(cat "$work/munge-run/munged.pid")" 2>/dev/null || true
}
trap stop EXIT
runuser -u munge -- /usr/sbin/munged --key-file="$work/munge-key/munge.key" --socket="$work/munge-run/munge.socket" \
  --pid-file="$work/munge-run/munged.pid" --log-file="$work/munge-lib/munged.log" --seed-file="$work/munge-lib/seed" ||
  skip "munged did not start: $(tail -1 "$work/munge-lib/munged.log" 2>/dev/null)"
host=$(hostname)
mem=$(awk '/MemTotal/{print int($2 / 1024 * 0.8)}' /proc/meminfo)
cat > "$work/slurm.conf" <<CONF
ClusterName=vicaltest
SlurmctldHost=$host
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$work/munge-run/munge.socket
SlurmctldPort=16817
SlurmdPort=16818
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/log/slurmctld.log
SlurmdLogFile=$work/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
MpiDefault=none
NodeName=$host CPUs=$(nproc) RealMemory=$mem State=UNKNOWN
PartitionName=test Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF="$work/slurm.conf"
/usr/sbin/slurmctld -f "$SLURM_CONF" || skip "slurmctld did not start: $(tail -1 "$work/log/slurmctld.log" 2>/dev/null)"
/usr/sbin/slurmd -f "$SLURM_CONF" || skip "slurmd did not start: $(tail -1 "$work/log/slurmd.log" 2>/dev/null)"
for i in $(seq 30); do sinfo -h -o %T 2>/dev/null | grep -q idle && break; sleep 1; done
sinfo -h -o %T | grep -q idle || skip "the node did not become idle: $(sinfo 2>&1 | tail -1)"
echo "cluster.slurm: single-node cluster up ($(slurmctld -V))"

# The fleet: 10 ordinary rigs (one scenario, each its own noise), one camera 1 cm off, one with
# displaced accelerometers. All calibrated with the size-effect model, one solver thread each.
fleet="$work/fleet"
mkdir -p "$fleet"
none="$src/profiles/scenarios/effects/none.yaml"
for i in $(seq 0 9); do
  "$vical" simulate --scenario "$none" --trial "$i" --out "$fleet/rig-$(printf %02d "$i")" >/dev/null
done
sed 's/\[-1.0, 0.0, 0.0,  0.103\]/[-1.0, 0.0, 0.0,  0.113]/' "$none" > "$work/wrong-extrinsic.yaml"
grep -q 0.113 "$work/wrong-extrinsic.yaml" || { echo "cluster.slurm: could not make the wrong-extrinsic scenario"; exit 1; }
"$vical" simulate --scenario "$work/wrong-extrinsic.yaml" --trial 10 --out "$fleet/rig-wrong-extrinsic" >/dev/null
"$vical" simulate --scenario "$src/profiles/scenarios/effects/accel-axis-displacement.yaml" --trial 11 \
  --out "$fleet/rig-axis-displacement" >/dev/null
cat > "$fleet/profile.yaml" <<YAML
schema_version: 1
model:
  imu_model: size-effect
  effects: [time-offset, accel-axis-displacement]
estimation:
  reprojection_sigma_px: 0.5
solver:
  num_threads: 1
YAML
cat > "$fleet/fleet.yaml" <<YAML
schema_version: 1
run: calibrate
profile: profile.yaml
datasets:
  - rig-*
YAML

# The reference: the unsharded batch on this machine.
"$vical" batch --manifest "$fleet/fleet.yaml" --out "$work/local" --jobs 2 --quiet || [ $? -eq 4 ]
# The cluster: 4 shards and the merge, as a user submits them.
submitted=$(VICAL="$vical" "$src/examples/cluster/slurm/submit.sh" "$fleet/fleet.yaml" "$work/slurm" 4)
echo "cluster.slurm: $submitted"
for i in $(seq 600); do
  [ -z "$(squeue -h 2>/dev/null)" ] && break
  sleep 1
done
[ -z "$(squeue -h)" ] || { echo "cluster.slurm: jobs still queued after 10 min:"; squeue; exit 1; }
[ -f "$work/slurm/fleet.json" ] || {
  echo "cluster.slurm: the merge job wrote no fleet.json"; cat "$work/slurm/"*.log 2>/dev/null | tail -20; exit 1; }
for i in 0 1 2 3; do
  [ -f "$work/slurm/batch-shard-$i-of-4.json" ] || { echo "cluster.slurm: shard $i did not run"; exit 1; }
done
cmp "$work/local/fleet.json" "$work/slurm/fleet.json" ||
  { echo "cluster.slurm: the merged fleet table differs from the unsharded batch's"; exit 1; }
cmp "$work/local/fleet.csv" "$work/slurm/fleet.csv" || { echo "cluster.slurm: fleet.csv differs"; exit 1; }
python3 - "$work/slurm/fleet.json" <<'PY'
import json, sys
fleet = json.load(open(sys.argv[1]))
flagged = {r["name"]: sorted({f["parameter"].split("[")[0] for f in r["flags"]}) for r in fleet["rigs"] if r["flags"]}
assert all(r["status"] == "ok" for r in fleet["rigs"]), [r for r in fleet["rigs"] if r["status"] != "ok"]
assert set(flagged) == {"rig-wrong-extrinsic", "rig-axis-displacement"}, flagged
assert "T_cam_imu.translation" in flagged["rig-wrong-extrinsic"], flagged
assert set(flagged["rig-axis-displacement"]) <= {"imu.ry_i", "imu.rz_i"}, flagged
print("cluster.slurm: 12 rigs merged from 4 shards equal the unsharded table; flagged:", flagged)
PY
