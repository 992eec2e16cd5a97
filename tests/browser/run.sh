#!/usr/bin/env bash
# The report in a real browser (CTest: browser.report). Makes the output folders of calibrate,
# compare and discover on EuRoC (../shared/data/euroc-imu-april; where it is absent, on a short
# simulated recording), of detect and of calibrate-cameras (euroc-cam-april where present), of a simulated rig, opens each report.html in Debian's headless Chromium
# (report_test.mjs: no console errors, every plot drawn, every number shown equal to its JSON file)
# and saves full-page screenshots. Then shows that those checks fail: a copy of the calibration
# report with one number changed and one plot emptied must be refused with both named.
#
# usage: run.sh VICAL SOURCE_DIR WORK_DIR        exit 77 (skipped) without chromium or the driver
set -euo pipefail
vical=$1 src=$2 work=$3
here="$src/tests/browser"
chromium=$(command -v chromium || true)
if [ -z "$chromium" ] || ! command -v node >/dev/null || [ ! -d "$here/node_modules/playwright-core" ]; then
  echo "browser.report: skipped: needs chromium, node and tests/browser/node_modules (scripts/install-deps.sh report)"
  exit 77
fi
rm -rf "$work" && mkdir -p "$work"
data="$src/../shared/data/euroc-imu-april"
if [ ! -d "$data" ]; then
  echo "browser.report: ../shared/data/euroc-imu-april absent: reports of a simulated 30-s recording instead"
  data="$work/sim"
  "$vical" simulate --scenario "$src/profiles/scenarios/paper-2013.yaml" --out "$data" --duration 30 >/dev/null
fi
"$vical" calibrate --data "$data" --out "$work/calibrate" --quiet >/dev/null
"$vical" compare --data "$data" --out "$work/compare" --quiet >/dev/null
"$vical" discover --data "$data" --out "$work/discover" --quiet >/dev/null
"$vical" detect --data "$data" --out "$work/detect" --quiet >/dev/null
# Camera calibration: the real stereo sequence, or the cameras of the recording above.
camdata="$src/../shared/data/euroc-cam-april"
[ -d "$camdata" ] || camdata="$data"
"$vical" calibrate-cameras --data "$camdata" --out "$work/calibrate-cameras" --quiet >/dev/null 2>&1
# A fleet of two (the recording above twice): the fleet page of vical batch's merge.
printf 'schema_version: 1\ndatasets:\n  - {path: %s, name: rig-a}\n  - {path: %s, name: rig-b}\n' "$data" "$data" > "$work/fleet.yaml"
"$vical" batch --manifest "$work/fleet.yaml" --out "$work/fleet" --jobs 2 --quiet >/dev/null
# A small Monte Carlo study: 3 trials of a 20-s version of the 2013 paper's scenario.
sed 's/^duration_s:.*/duration_s: 20/' "$src/profiles/scenarios/paper-2013.yaml" > "$work/scenario-20s.yaml"
"$vical" study --scenario "$work/scenario-20s.yaml" --trials 3 --out "$work/study" >/dev/null
# A rig: two cameras and two IMUs (15 s of the simulated rig), every camera's and IMU's table.
"$vical" simulate --scenario "$src/profiles/scenarios/rig-stereo-two-imus.yaml" --duration 15 --out "$work/rig-data" >/dev/null
"$vical" calibrate --data "$work/rig-data" --profile "$src/profiles/sim-rig-two-imus.yaml" --out "$work/rig" --quiet >/dev/null
node "$here/report_test.mjs" --chromium "$chromium" --shots "$work/screenshots" --min-plots 3 \
  "$work/calibrate" "$work/compare" "$work/discover" "$work/detect" "$work/calibrate-cameras" "$work/fleet" "$work/study" \
  "$work/rig"

# vical report draws the same page again from the files, and prints it to PDF.
cp "$work/calibrate/report.html" "$work/calibrate-first.html"
"$vical" report "$work/calibrate" --pdf >/dev/null
# (but for the footer naming the writer: vical report names its version and commit)
cmp -s <(grep -v 'id="generator"' "$work/calibrate-first.html") <(grep -v 'id="generator"' "$work/calibrate/report.html") ||
  { echo "browser.report: vical report drew another page than calibrate wrote"; exit 1; }
head -c 5 "$work/calibrate/report.pdf" | grep -q '%PDF-' || { echo "browser.report: report.pdf is not a PDF"; exit 1; }
pdf_bytes=$(stat -c %s "$work/calibrate/report.pdf")
[ "$pdf_bytes" -gt 100000 ] || { echo "browser.report: report.pdf has only $pdf_bytes bytes"; exit 1; }
echo "browser.report: vical report drew the same page; report.pdf has $pdf_bytes bytes"

# The checks can fail: one number changed, one plot emptied.
cp -r "$work/calibrate" "$work/damaged"
python3 - "$work/damaged/report.html" <<'PY'
import re, sys
p = sys.argv[1]
s = open(p).read()
# The first number of the summary, shown one unit in its last digit higher.
m = re.search(r'(<span class="num" data-json="(/T_cam_imu/0/3)"[^>]*>)([-0-9.e+]+)(</span>)', s)
text = m.group(3)
digits = len(text.split('.')[1]) if '.' in text else 0
bumped = ('%.' + str(digits) + 'f') % (float(text) + 10 ** -digits)
s = s[:m.start(3)] + bumped + s[m.end(3):]
# Every curve, point and band of the gyroscope's x residual plot removed.
a = s.index('data-plot="gyroscope-residual-x"')
b = s.index('</svg>', a)
plot = re.sub(r'<(path|polygon)[^>]*/>', '', s[a:b])
s = s[:a] + plot + s[b:]
open(p, 'w').write(s)
PY
if node "$here/report_test.mjs" --chromium "$chromium" --shots "$work/screenshots-damaged" "$work/damaged" \
     > "$work/damaged.log" 2>&1; then
  echo "browser.report: the damaged report passed the checks:"; cat "$work/damaged.log"; exit 1
fi
grep -q "results.json/T_cam_imu/0/3: shown" "$work/damaged.log" || { echo "changed number not found:"; cat "$work/damaged.log"; exit 1; }
grep -q "plot gyroscope-residual-x: blank" "$work/damaged.log" || { echo "emptied plot not found:"; cat "$work/damaged.log"; exit 1; }
echo "browser.report: the damaged copy was refused, naming the changed number and the empty plot"
