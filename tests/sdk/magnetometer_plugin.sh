#!/usr/bin/env bash
# The sensor-plugin SDK end to end: vical installed into a prefix of its own (cmake --install),
# the magnetometer plugin's folder (examples/magnetometer) copied alone and built as a project of
# its own against that prefix (find_package(vical)), its unit tests run, and the plugin loaded from
# the plugin path by the installed vical: listed by `vical plugins`, a simulated 9-axis recording
# calibrated (its parameters with sigmas in results.json and the report), a 20-trial study with
# every magnetometer parameter within 4 sigma in every trial, a model comparison with it, and a
# discovery that names the soft iron the starting model leaves out; then
# the template folder (examples/sensor-template) built as it is and calibrated beside it; and the
# stream read from a bag written by ROS's own rosbag and from an LCM log to the folder's result.
# Usage: magnetometer_plugin.sh BUILD_DIR SOURCE_DIR WORK_DIR
set -euo pipefail
build=$1 src=$2 work=$3
rm -rf "$work"
mkdir -p "$work"
# The guide's worked example is this plugin's source: every block docs/sensor-plugins.md quotes
# ("<!-- from: FILE -->" before it) must appear in FILE as it is.
python3 - "$src" <<'PY'
import re, sys, os
src = sys.argv[1]
guide = open(os.path.join(src, "docs/sensor-plugins.md")).read()
blocks = re.findall(r"<!-- from: (\S+) -->\n```[a-z]*\n(.*?)```", guide, re.S)
assert len(blocks) >= 6, len(blocks)
for path, code in blocks:
    text = open(os.path.join(src, path)).read()
    assert code in text, "docs/sensor-plugins.md quotes %s, which no longer has:\n%s" % (path, code)
print("guide: %d quoted blocks, each in its file as it is" % len(blocks))
PY
cmake --install "$build" --prefix "$work/prefix" >/dev/null
# The plugin's sources alone: nothing else of vical's source tree is reachable from its folder.
cp -r "$src/examples/magnetometer" "$work/magnetometer"
cmake -S "$work/magnetometer" -B "$work/build" -G Ninja -DCMAKE_PREFIX_PATH="$work/prefix" >/dev/null
cmake --build "$work/build" >/dev/null
"$work/build/magnetometer_test" --gtest_brief=1
vical="$work/prefix/bin/vical"
plugins=(--plugin-path "$work/build/plugins")

"$vical" plugins "${plugins[@]}" | grep -E "^sensor +magnetometer .*libvical_magnetometer.so" ||
  { echo "FAIL: vical plugins does not list the magnetometer"; exit 1; }
"$vical" simulate "${plugins[@]}" --scenario "$work/magnetometer/nine-axis.yaml" --out "$work/device" >/dev/null
"$vical" calibrate "${plugins[@]}" --data "$work/device" --profile "$work/magnetometer/profile.yaml" --out "$work/cal" --quiet
python3 - "$work/cal/results.json" "$work/device/truth.json" <<'PY'
import json, sys
r, t = json.load(open(sys.argv[1])), json.load(open(sys.argv[2]))
s = r["sensors"]["mag0"]
assert s["type"] == "magnetometer" and s["origin"].endswith("libvical_magnetometer.so"), s
assert s["samples_used"] > 0.95 * s["samples_total"], s
assert sorted(s["effects"]) == ["mag-alignment", "mag-hard-iron", "mag-soft-iron"], s["effects"]
p = {x["name"]: x for x in r["parameters"]}
for leaf in ["time_offset", "B_target", "hard_iron", "soft_iron", "R_mag_imu"]:
    assert "mag0." + leaf in p, leaf
truth = t["sensors"]["mag0"]["truth"]
for leaf in ["hard_iron", "B_target"]:
    est, sig = p["mag0." + leaf]["value"], p["mag0." + leaf]["sigma"]
    for e, g, x in zip(est, sig, truth[leaf]):
        assert abs(e - x) <= 4 * g, (leaf, e, x, g)
d = p["mag0.time_offset"]
assert abs(d["value"][0] - truth["time_offset"]) <= 4 * d["sigma"][0], d
norm = s["residuals"]["mag0.magnetometer"]["normalized_rms"]
assert 0.9 < norm < 1.1, norm  # the simulated noise is the configured one
print("calibration: mag0 within 4 sigma of the truth (hard iron, field, clock), normalised rms %.3f" % norm)
PY
grep -q "mag0.hard_iron" "$work/cal/report.html" || { echo "FAIL: the report does not show mag0.hard_iron"; exit 1; }
grep -q "Sensor mag0 (magnetometer)" "$work/cal/report.html" && grep -q "mag0.magnetometer: whitened residuals" "$work/cal/report.html" ||
  { echo "FAIL: the report has no section with the magnetometer's residuals"; exit 1; }

# The workbench, where it was built: the comparison panel's parameter table has a row per estimated
# parameter component, the magnetometer's included, and a plot section of the stream's residuals.
if [ -x "$work/prefix/bin/vical-gui" ]; then
  QT_QPA_PLATFORM=offscreen "$work/prefix/bin/vical-gui" "${plugins[@]}" --open "$work/cal" --panel comparison \
    --screenshot "$work/cal-comparison.png" >/dev/null 2>&1
  python3 - "$work/cal/results.json" "$work/cal-comparison.png.json" <<'PY'
import json, sys
r, shown = json.load(open(sys.argv[1])), json.load(open(sys.argv[2]))
components = sum(len(p["sigma"]) for p in r["parameters"])
assert shown["error"] == "" and shown["parameter_rows"] == components, (shown, components)
print("workbench: %d parameter rows, %d of them the magnetometer's" %
      (components, sum(len(p["sigma"]) for p in r["parameters"] if p["name"].startswith("mag0."))))
assert "Sensor mag0 (magnetometer)" in shown["sections"], shown["sections"]
PY
  QT_QPA_PLATFORM=offscreen "$work/prefix/bin/vical-gui" "${plugins[@]}" --open "$work/cal" --panel comparison \
    --section "Sensor mag0 (magnetometer)" --screenshot "$work/cal-mag0.png" >/dev/null 2>&1
  python3 -c 'import json, sys; s = json.load(open(sys.argv[1])); assert s["plot_names"] == ["mag0.magnetometer-residuals"], s
print("workbench: the magnetometer section draws", s["plot_names"])' "$work/cal-mag0.png.json"
fi

"$vical" study "${plugins[@]}" --scenario "$work/magnetometer/nine-axis.yaml" --profile "$work/magnetometer/profile.yaml" \
  --trials 20 --out "$work/study" >/dev/null 2>&1
python3 - "$work/study/study.json" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
assert s["failures"] == 0, s["failures"]
rows = [p for p in s["parameters"] if p["name"].startswith("mag0.")]
names = {p["name"].split("[")[0] for p in rows}
assert names == {"mag0.time_offset", "mag0.B_target", "mag0.hard_iron", "mag0.soft_iron", "mag0.R_mag_imu"}, names
assert len(rows) == 1 + 3 + 3 + 5 + 3, len(rows)
for p in rows:
    assert p["n"] == 20 and p["within_4_sigma"] == 1, p
z2 = [p["mean_squared_z"] for p in rows]
print("study: %d magnetometer quantities within 4 sigma in all 20 trials, mean z^2 %.2f-%.2f" % (len(rows), min(z2), max(z2)))
PY

"$vical" compare "${plugins[@]}" --data "$work/device" --profile "$work/magnetometer/profile.yaml" --models basic,intrinsic \
  --out "$work/compare" --quiet
python3 - "$work/compare/comparison.json" <<'PY'
import json, sys
c = json.load(open(sys.argv[1]))
assert len(c["models"]) == 2
for m in c["models"]:
    assert any(p["name"] == "mag0.hard_iron" for p in m["parameters"]), m["imu_model"]
print("compare: both models carry the magnetometer's parameters")
PY
# Discovery on the recording with the soft iron left out of the starting model names it, and only it.
"$vical" discover "${plugins[@]}" --data "$work/device" --profile "$work/magnetometer/discover-profile.yaml" \
  --out "$work/discover" --quiet >/dev/null
python3 - "$work/discover/discovery.json" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
assert d["causes"] == ["mag-soft-iron"], d["causes"]
first = d["steps"][0]["candidates"][0]
assert first["effect"] == "mag-soft-iron" and first["dof"] == 5, first
print("discover: causes %s (statistic %.0f on %d dof at step 1)" % (d["causes"], first["statistic"], first["dof"]))
PY

# The template folder builds as it is, and its sensor calibrates beside the magnetometer.
cp -r "$src/examples/sensor-template" "$work/template"
cmake -S "$work/template" -B "$work/template-build" -G Ninja -DCMAKE_PREFIX_PATH="$work/prefix" >/dev/null
cmake --build "$work/template-build" >/dev/null
both=(--plugin-path "$work/build/plugins:$work/template-build/plugins")
"$vical" plugins "${both[@]}" | grep -qE "^sensor +altimeter " || { echo "FAIL: the template's sensor is not listed"; exit 1; }
cp "$work/magnetometer/nine-axis.yaml" "$work/two-sensors.yaml"
cat >> "$work/two-sensors.yaml" <<'YAML'
  - type: altimeter
    rate_hz: 50
    config: {noise_density: 0.02}
    truth: {h0: 412.0}
YAML
"$vical" simulate "${both[@]}" --scenario "$work/two-sensors.yaml" --out "$work/two" >/dev/null
"$vical" calibrate "${both[@]}" --data "$work/two" --profile "$work/magnetometer/profile.yaml" --out "$work/two-cal" --quiet
python3 - "$work/two-cal/results.json" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
assert set(r["sensors"]) == {"mag0", "alt0"}, list(r["sensors"])
p = {x["name"]: x for x in r["parameters"]}
h0 = p["alt0.h0"]
assert abs(h0["value"][0] - 412.0) <= 4 * h0["sigma"][0], h0
assert "alt0.time_offset" not in p  # held by the template: not estimated, not listed
s = r["sensors"]["alt0"]
assert s["samples_used"] > 0.95 * s["samples_total"], s
print("template: alt0.h0 %.4f +- %.4f m (truth 412), %d samples" % (h0["value"][0], h0["sigma"][0], s["samples_used"]))
PY
# The stream through the other data sources: a short rendered recording (images, so a bag holds
# the camera) calibrated from its ASL folder, from a bag and from an LCM log, to the same
# magnetometer parameters. The bag's /mag0 (sensor_msgs/MagneticField, tesla) is written by ROS's
# own Python rosbag (Debian's python3-rosbag), not by vical; the plugin decodes it.
sed -e 's/^duration_s: 40/duration_s: 12/' -e 's/^  pixel_noise_px: 0.5/&\n  render_images: true/' \
  "$work/magnetometer/nine-axis.yaml" > "$work/rendered.yaml"
"$vical" simulate "${plugins[@]}" --scenario "$work/rendered.yaml" --out "$work/rendered" >/dev/null
"$vical" calibrate "${plugins[@]}" --data "$work/rendered" --profile "$work/magnetometer/profile.yaml" --out "$work/r-asl" --quiet >/dev/null
mkdir -p "$work/bag"
"$vical" convert --data "$work/rendered" --to-bag "$work/bag/rendered.bag" --quiet >/dev/null
cp "$work"/rendered/{camchain,imu,target}.yaml "$work/bag/"
cp "$work/rendered/mav0/mag0/sensor.yaml" "$work/bag/mag0.yaml"
/usr/bin/python3 - "$work/rendered/mav0/mag0/data.csv" "$work/bag/rendered.bag" <<'PY'
import csv, sys
import rosbag, rospy
from sensor_msgs.msg import MagneticField
n = 0
with rosbag.Bag(sys.argv[2], "a") as bag:
    for row in csv.reader(open(sys.argv[1])):
        if row[0].startswith("#"):
            continue
        m = MagneticField()
        m.header.stamp = rospy.Time(nsecs=int(row[0]))
        m.header.frame_id = "mag0"
        m.magnetic_field.x, m.magnetic_field.y, m.magnetic_field.z = (float(v) * 1e-6 for v in row[1:4])
        bag.write("/mag0", m, m.header.stamp)
        n += 1
print("bag: %d sensor_msgs/MagneticField messages on /mag0 written by ROS's rosbag" % n)
PY
"$vical" calibrate "${plugins[@]}" --data "$work/bag/rendered.bag" --profile "$work/magnetometer/profile.yaml" --out "$work/r-bag" --quiet >/dev/null
same_mag0='
import json, sys
a, b = (json.load(open(f)) for f in sys.argv[1:3])
pa, pb = ({x["name"]: x for x in r["parameters"]} for r in (a, b))
assert a["sensors"]["mag0"]["samples_used"] == b["sensors"]["mag0"]["samples_used"] > 1000
worst = 0
for k in pa:
    if k.startswith("mag0."):
        for x, y, s in zip(pa[k]["value"], pb[k]["value"], pa[k]["sigma"]):
            if s > 0: worst = max(worst, abs(x - y) / s)
assert worst < 1e-6, worst  # the same samples (a tesla round trip apart): the same estimate
print("%s: mag0 as from the ASL folder, largest difference %.1e sigma" % (sys.argv[3], worst))
'
python3 -c "$same_mag0" "$work/r-asl/results.json" "$work/r-bag/results.json" bag
# A topic of another type, and a sensor whose plugin decodes no ROS type, are refused by name.
printf 'schema_version: 1\ndata:\n  topics: {mag0: /imu0}\n' > "$work/wrong-topic.yaml"
if "$vical" calibrate "${plugins[@]}" --data "$work/bag/rendered.bag" --profile "$work/wrong-topic.yaml" --out "$work/r-wrong" --quiet \
     2> "$work/wrong.err" >/dev/null; then echo "FAIL: a mag0 topic of sensor_msgs/Imu was read"; exit 1; fi
grep -q "topic '/imu0' holds sensor_msgs/Imu, expected sensor_msgs/MagneticField" "$work/wrong.err" ||
  { cat "$work/wrong.err"; echo "FAIL: the wrong topic type is not named"; exit 1; }
printf 'sensor_type: altimeter\nnoise_density: 0.02\nupdate_rate: 50\n' > "$work/bag/alt0.yaml"
if "$vical" calibrate "${both[@]}" --data "$work/bag/rendered.bag" --profile "$work/magnetometer/profile.yaml" --out "$work/r-alt" --quiet \
     2> "$work/alt.err" >/dev/null; then echo "FAIL: an altimeter stream was read from a bag"; exit 1; fi
grep -q "alt0.yaml: sensor 'altimeter' reads no bag topics" "$work/alt.err" ||
  { cat "$work/alt.err"; echo "FAIL: the sensor without a bag decoder is not named"; exit 1; }
rm "$work/bag/alt0.yaml"
# The LCM log, where vical was built with LCM: `vical publish` sends mag0 as vical_lcm.sensor_t.
if "$vical" publish --help >/dev/null 2>&1; then
  mkdir -p "$work/log"
  samples=$(($(wc -l < "$work/rendered/mav0/mag0/data.csv") - 1))
  "$vical" publish "${plugins[@]}" --data "$work/rendered" --to-log "$work/log/rendered.lcmlog" --speed 0 --quiet > "$work/publish.out"
  grep -q ", $samples sensor samples" "$work/publish.out" || { cat "$work/publish.out"; echo "FAIL: publish did not send mag0's $samples samples"; exit 1; }
  cp "$work"/rendered/{camchain,imu,target}.yaml "$work/log/"
  cp "$work/rendered/mav0/mag0/sensor.yaml" "$work/log/mag0.yaml"
  "$vical" calibrate "${plugins[@]}" --data "$work/log/rendered.lcmlog" --profile "$work/magnetometer/profile.yaml" --out "$work/r-log" --quiet >/dev/null
  python3 -c "$same_mag0" "$work/r-asl/results.json" "$work/r-log/results.json" "LCM log"
fi

echo "sdk: the magnetometer plugin built out of tree, loaded and calibrated"
