#!/usr/bin/env bash
# Installs dependencies, builds everything and runs the full test suite with CTest.
# Tests that need ../shared/data skip with a message when it is absent. Then every fuzz harness runs
# for 30 s (scripts/fuzz.sh: clang, libFuzzer, ASan + UBSan); a defect found fails the run.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh core gui lcm report cluster
# The desktop workbench (ui/) is built and tested too: its tests run offscreen and under xvfb-run.
scripts/build.sh -DVICAL_GUI=ON
command -v ccache >/dev/null && ccache -s | grep -E "Hits|Misses|hit rate" || true
(cd build && ctest --output-on-failure -j "$(nproc 2>/dev/null || echo 2)")
scripts/fuzz.sh --seconds "${VICAL_FUZZ_SECONDS:-30}"
