#!/usr/bin/env bash
# Installs vical's build and test dependencies from Debian 12 packages.
# Idempotent: packages already present are skipped by apt; safe to run again.
#
# Usage: scripts/install-deps.sh [core|gui|lcm|fuzz|all]...   (default: core)
#   core  compiler, CMake, Ninja, ccache, Eigen, Ceres + SuiteSparse, yaml-cpp, OpenCV, AprilTag,
#         ROS1 bag storage and sensor_msgs (Debian's, no ROS installation), GoogleTest/GoogleMock,
#         Google Benchmark, CLI11 (command-line parsing), nlohmann-json (reading JSON), Python 3
#         (the tests that check JSON files with it) and ROS's Python rosbag and sensor_msgs (the SDK
#         test writes a bag with them, a writer that is not vical's)
#   gui   Qt 5, VTK 9 with its Qt module, Xvfb (for VICAL_GUI=ON and UI tests)
#   lcm   LCM library, lcm-gen, GLib (needed by lcm.pc), iproute2 (the multicast test's namespace)
#   fuzz  clang 14 with its runtime (libFuzzer, AddressSanitizer, UndefinedBehaviorSanitizer)
#   cluster  Slurm (slurm-wlm: slurmctld, slurmd, sbatch) and munge, for the cluster test
#         (tests/cluster/slurm_test.sh starts a single-node cluster of its own)
#   report  Debian's Chromium (headless: the report's browser test, `vical report --pdf`), Node.js
#         and npm, and the test's browser driver from the npm registry (tests/browser, playwright-core
#         pinned in its package-lock.json; no browser download)
set -euo pipefail

core=(build-essential cmake ninja-build pkg-config ccache libeigen3-dev libceres-dev
      libsuitesparse-dev libopencv-dev libpng-dev libjpeg62-turbo-dev libyaml-cpp-dev libapriltag-dev librosbag-storage-dev
      libsensor-msgs-dev libroscpp-core-dev libgtest-dev libgmock-dev libbenchmark-dev libcli11-dev
      nlohmann-json3-dev python3 python3-rosbag python3-sensor-msgs)
gui=(qtbase5-dev libqt5opengl5-dev libgl-dev libvtk9-dev libvtk9-qt-dev xvfb xauth)
lcm=(liblcm-dev liblcm-bin libglib2.0-dev iproute2)
fuzz=(clang-14 libclang-rt-14-dev)
cluster=(slurm-wlm munge)
report=(chromium fonts-dejavu-core fonts-liberation)
# Node.js and npm come with the machine where it has them (Debian's packages otherwise).
command -v node >/dev/null && command -v npm >/dev/null || report+=(nodejs npm)

groups=("$@")
[ ${#groups[@]} -eq 0 ] && groups=(core)
pkgs=()
for g in "${groups[@]}"; do
  case "$g" in
    core) pkgs+=("${core[@]}") ;;
    gui) pkgs+=("${gui[@]}") ;;
    lcm) pkgs+=("${lcm[@]}") ;;
    fuzz) pkgs+=("${fuzz[@]}") ;;
    cluster) pkgs+=("${cluster[@]}") ;;
    report) pkgs+=("${report[@]}") ;;
    all) pkgs+=("${core[@]}" "${gui[@]}" "${lcm[@]}" "${fuzz[@]}" "${report[@]}" "${cluster[@]}") ;;
    *) echo "install-deps: unknown group '$g' (known: core, gui, lcm, fuzz, report, cluster, all)" >&2; exit 2 ;;
  esac
done

missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#pkgs[@]} packages already installed"
else
  echo "install-deps: installing ${#missing[@]} packages: ${missing[*]}"
  SUDO=""
  [ "$(id -u)" -ne 0 ] && SUDO=sudo
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

# The browser test's driver, exactly as package-lock.json pins it (npm ci skips nothing it has).
for g in "${groups[@]}"; do
  if [ "$g" = report ] || [ "$g" = all ]; then
    browser="$(dirname "$0")/../tests/browser"
    if [ ! -d "$browser/node_modules/playwright-core" ]; then
      echo "install-deps: npm ci in tests/browser (playwright-core, the driver only)"
      (cd "$browser" && npm ci --no-audit --no-fund --loglevel=error)
    fi
  fi
done
