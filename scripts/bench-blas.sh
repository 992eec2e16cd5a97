#!/usr/bin/env bash
# The BLAS/LAPACK behind CHOLMOD on one EuRoC calibration: ATLAS, OpenBLAS (pthreads, its default
# threads and one thread) and the reference BLAS, each selected per process with LD_LIBRARY_PATH,
# the variants alternated in one invocation so that the machine's load falls on all alike.
# Prints every run, then per variant the median wall time, peak RSS and the ratio to ATLAS.
# Usage: scripts/bench-blas.sh [DATA] [RUNS]   (default ../shared/data/euroc-imu-april, 3)
set -euo pipefail
cd "$(dirname "$0")/.."
data=${1:-../shared/data/euroc-imu-april}
runs=${2:-3}
vical=build/app/vical
lib=/usr/lib/x86_64-linux-gnu
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
variants=()
[ -e $lib/atlas/libblas.so.3 ] && variants+=("atlas|$lib/atlas|")
[ -e $lib/openblas-pthread/libblas.so.3 ] && variants+=("openblas|$lib/openblas-pthread|" "openblas-1-thread|$lib/openblas-pthread|1")
[ -e $lib/blas/libblas.so.3 ] && variants+=("reference|$lib/blas:$lib/lapack|")
[ ${#variants[@]} -ge 2 ] || { echo "bench-blas: fewer than two BLAS implementations installed" >&2; exit 2; }
for v in "${variants[@]}"; do
  IFS='|' read -r name path threads <<< "$v"
  echo "$name: $(LD_LIBRARY_PATH=$path ldd $vical | grep -E 'libblas|liblapack' | awk '{print $3}' | tr '\n' ' ')"
done
"$vical" calibrate --data "$data" --out "$out/warm" --quiet > /dev/null 2>&1  # detections cached, files in the page cache
for r in $(seq 1 "$runs"); do
  for v in "${variants[@]}"; do
    IFS='|' read -r name path threads <<< "$v"
    rm -rf "$out/$name"; cp -r "$out/warm" "$out/$name"  # the same cached detections
    /usr/bin/time -f "%e %M" -o "$out/time" env LD_LIBRARY_PATH="$path" ${threads:+OPENBLAS_NUM_THREADS=$threads} \
      "$vical" calibrate --data "$data" --out "$out/$name" --quiet > "$out/$name.txt" 2>/dev/null
    read -r wall rss_kb < "$out/time"
    echo "run $r $name: $wall s, $((rss_kb / 1024)) MiB"
    echo "$name $wall $rss_kb" >> "$out/all"
    sed -n '/^T_cam_imu/,/^solver:/p' "$out/$name.txt" | grep -v '^solver:' > "$out/$name.result"  # the estimates
  done
done
python3 - "$out/all" <<'PY'
import sys, statistics, collections
t = collections.OrderedDict(); m = collections.defaultdict(list)
for line in open(sys.argv[1]):
    n, w, r = line.split(); t.setdefault(n, []).append(float(w)); m[n].append(int(r) / 1024)
ref = statistics.median(t['atlas']) if 'atlas' in t else None
for n, w in t.items():
    med = statistics.median(w)
    print(f"{n:18s} median {med:6.2f} s  peak {max(m[n]):6.0f} MiB" + (f"  ratio to atlas {med / ref:.2f}" if ref else ""))
PY
for v in "${variants[@]}"; do
  IFS='|' read -r name _ _ <<< "$v"
  cmp -s "$out/atlas.result" "$out/$name.result" || { echo "note: $name prints other digits than atlas:"; diff "$out/atlas.result" "$out/$name.result" || true; }
done
