#!/usr/bin/env bash
# Builds the libFuzzer harnesses (preset "fuzz": clang 14, ASan + UBSan, build-fuzz/) and runs each
# for a bounded time, two at a time. Seeds: fuzz/seeds/<harness>/, the inputs of defects found
# (fuzz/regressions/<harness>/), the repository's profiles and, where ../shared/data exists,
# excerpts of its real files (copied into build-fuzz/corpus/, never into the repository).
# The corpus grows across runs in build-fuzz/corpus/<harness>/.
#
# Usage: scripts/fuzz.sh [--seconds N] [--jobs K] [--no-build] [HARNESS...]   (default: 30 s, 2, all)
# Prints per harness: executions, executions per second, coverage (libFuzzer's cov and ft), and
# writes the table to build-fuzz/fuzz-report.txt. Exit 1 when a harness found a defect: its input
# is in build-fuzz/crashes/<harness>/ (make it a regression: copy it to fuzz/regressions/<harness>/
# and fix the reader; vical_fuzz_replay runs it in CTest).
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=30 jobs=2 build=1 harnesses=()
while [ $# -gt 0 ]; do
  case "$1" in
    --seconds) seconds="$2"; shift 2 ;;
    --jobs) jobs="$2"; shift 2 ;;
    --no-build) build=0; shift ;;
    -h|--help) sed -n '2,13p' "$0"; exit 0 ;;
    -*) echo "fuzz.sh: unknown option $1" >&2; exit 2 ;;
    *) harnesses+=("$1"); shift ;;
  esac
done

if [ "$build" = 1 ]; then
  scripts/install-deps.sh core lcm fuzz
  export CCACHE_BASEDIR="$PWD" CCACHE_NOHASHDIR=1
  cmake --preset fuzz >/dev/null
  cmake --build --preset fuzz -j "$(nproc 2>/dev/null || echo 2)"
fi
[ ${#harnesses[@]} -eq 0 ] && { read -r -a harnesses < <(tr ';' ' ' < build-fuzz/fuzz_harnesses.txt) || true; }

shared=../shared/data
corpus=build-fuzz/corpus
mkdir -p "$corpus" build-fuzz/crashes build-fuzz/logs
seed() {  # seed HARNESS FILE [LINES]: a copy (or the first LINES lines) of FILE in the corpus
  local h="$1" f="$2" lines="${3:-}"
  [ -f "$f" ] || return 0
  local name
  name="shared-$(echo "$f" | tr '/' '_')"
  if [ -n "$lines" ]; then head -n "$lines" "$f" > "$corpus/$h/$name"; else cp "$f" "$corpus/$h/$name"; fi
}
for h in "${harnesses[@]}"; do
  mkdir -p "$corpus/$h" "build-fuzz/crashes/$h"
  for d in "fuzz/seeds/$h" "fuzz/regressions/$h"; do
    [ -d "$d" ] && find "$d" -type f -exec cp {} "$corpus/$h/" \;
  done
done
[ -d "$corpus/profile" ] && find profiles -name '*.yaml' -exec cp {} "$corpus/profile/" \;
if [ -d "$shared" ]; then
  [ -d "$corpus/asl_imu_csv" ] && seed asl_imu_csv "$shared/euroc-imu-april/mav0/imu0/data.csv" 400
  [ -d "$corpus/asl_image_list_csv" ] && seed asl_image_list_csv "$shared/euroc-imu-april/mav0/cam0/data.csv" 100
  if [ -d "$corpus/asl_corners_csv" ]; then
    seed asl_corners_csv "$shared/euroc-imu-april/mav0/cam0/corners.csv" 800
    seed asl_corners_csv "$shared/euroc-cam-april/mav0/cam1/corners.csv"
  fi
  for f in "$shared"/*/camchain.yaml; do [ -d "$corpus/kalibr_camchain" ] && seed kalibr_camchain "$f"; done
  for f in "$shared"/*/imu.yaml; do [ -d "$corpus/kalibr_imu" ] && seed kalibr_imu "$f"; done
  for f in "$shared"/*/target.yaml; do [ -d "$corpus/kalibr_target" ] && seed kalibr_target "$f"; done
  if [ -d "$corpus/image_detect" ]; then
    for f in "$shared"/images/aprilgrid/euroc_0.png "$shared"/images/checkerboard/*left01.jpg \
             "$shared"/images/aprilgrid/tumvi_16bit_0.png; do seed image_detect "$f"; done
  fi
else
  echo "fuzz.sh: $shared absent: seeds from the repository only"
fi

dict_of() {
  case "$1" in
    asl_*) echo fuzz/dict/csv.dict ;;
    kalibr_*|profile|batch_manifest) echo fuzz/dict/yaml.dict ;;
    image_detect|image_decode) echo fuzz/dict/image.dict ;;
    lcm_*) echo fuzz/dict/lcm.dict ;;
    rosbag) echo fuzz/dict/rosbag.dict ;;
  esac
}
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1:allocator_may_return_null=0"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
run_one() {
  local h="$1" log="build-fuzz/logs/$1.log"
  local dict_arg=() d
  d=$(dict_of "$h")
  [ -n "$d" ] && dict_arg=("-dict=$d")
  # -rss_limit_mb: an input that makes a reader hold 2 GB is a defect (a recording claims sizes it
  # does not have); -timeout: one input taking 30 s is one too.
  "build-fuzz/fuzz/fuzz_$h" "${dict_arg[@]}" -max_total_time="$seconds" -rss_limit_mb=2048 -timeout=30 \
    -print_final_stats=1 -artifact_prefix="build-fuzz/crashes/$h/" "$corpus/$h" > "$log" 2>&1 || true
}
export -f run_one dict_of
export seconds corpus
printf '%s\n' "${harnesses[@]}" | xargs -P "$jobs" -I{} bash -c 'run_one {}'

report=build-fuzz/fuzz-report.txt
failed=0
# Not a pipeline: `failed` must be set in this shell (a `{ ...; } | tee` runs in a subshell, and a
# defect found then passed unnoticed).
{
  printf '%-20s %8s %12s %10s %8s %8s %7s  %s\n' harness seconds executions exec/s cov ft corpus defects
  for h in "${harnesses[@]}"; do
    log="build-fuzz/logs/$h.log"
    execs=$(grep -oE 'stat::number_of_executed_units: *[0-9]+' "$log" | awk '{print $2}' | tail -1 || true)
    rate=$(grep -oE 'stat::average_exec_per_sec: *[0-9]+' "$log" | awk '{print $2}' | tail -1 || true)
    cov=$(grep -oE 'cov: [0-9]+' "$log" | tail -1 | awk '{print $2}' || true)
    ft=$(grep -oE 'ft: [0-9]+' "$log" | tail -1 | awk '{print $2}' || true)
    files=$(find "$corpus/$h" -type f | wc -l)
    crashes=$(find "build-fuzz/crashes/$h" -type f | wc -l)
    [ "$crashes" -gt 0 ] && failed=1
    [ -z "$execs" ] && failed=1
    printf '%-20s %8s %12s %10s %8s %8s %7s  %s\n' "$h" "$seconds" "${execs:-?}" "${rate:-?}" "${cov:-?}" "${ft:-?}" \
      "$files" "$([ "$crashes" -gt 0 ] && echo "$crashes in build-fuzz/crashes/$h" || echo none)"
  done
} > "$report"
cat "$report"
if [ "$failed" = 1 ]; then
  echo "fuzz.sh: a harness found a defect or did not run; see build-fuzz/logs/ and build-fuzz/crashes/" >&2
  exit 1
fi
