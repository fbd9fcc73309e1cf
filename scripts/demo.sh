#!/usr/bin/env bash
# The README demo: install what is missing, build the host preset, run the emulated online
# self-calibration on the paper's Table 2 scenario and print a Table-2 style comparison
# (parameter, truth, estimate, error, sigma, and the paper's proposed-method error).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/deps.sh
cmake --preset host >/dev/null
cmake --build --preset host --target rins-emu
out=out/demo
# Two boots of the emulated board (the firmware on it, docs/architecture.md): the second boot
# self-calibrates from the set the first one stored, with the same wide prior sigmas (no information
# counted twice); see docs/calibration-model.md section 8.
build/bin/rins-emu calibrate --scenario scenarios/paper-table2.toml --out "$out" --passes 2
python3 - "$out" <<'PY'
import json, sys
d = sys.argv[1]
cal = json.load(open(d + "/calibration.json"))
tru = json.load(open(d + "/truth.json"))
# Zhang et al. (Sensors 2022, 22, 8136) Table 2: |proposed - reference| (Zhang et al., Sensors 2022, 22, 8136)
paper = {
  "gyro.bias.x": 0.0013, "gyro.bias.y": 0.0003, "gyro.bias.z": 0.0009,
  "gyro.scale.x": 3.4, "gyro.scale.y": 4.7, "gyro.scale.z": 6.6,
  "gyro.misalign.yx": 10.0, "gyro.misalign.zx": 6.4, "gyro.misalign.zy": 31.6,
  "accel.bias.x": 0.48, "accel.bias.y": 0.16, "accel.bias.z": 0.40,
  "accel.scale.x": 6.5, "accel.scale.y": 2.9, "accel.scale.z": 6.3,
  "accel.misalign.xy": 17.9, "accel.misalign.xz": 10.1, "accel.misalign.yx": 1.4,
  "accel.misalign.yz": 0.4, "accel.misalign.zx": 2.0, "accel.misalign.zy": 8.2,
  "accel.kw.x": 0.003, "accel.kw.y": 0.012, "accel.kw.z": 0.009,
}
print(f"model {cal['model']}, {cal['duration_s']:.0f} s of data")
print(f"{'parameter':20s} {'unit':16s} {'truth':>12s} {'estimate':>12s} {'error':>10s} {'sigma':>10s} {'err/sig':>8s} {'paper err':>10s}")
for name, p in cal["parameters"].items():
    t = tru["parameters"][name]["value"]
    e = p["value"] - t
    s = p["sigma"]
    pe = paper.get(name)
    print(f"{name:20s} {p['unit']:16s} {t:12.5g} {p['value']:12.5g} {e:10.4g} {s:10.4g} "
          f"{(e / s if s > 0 else float('nan')):8.2f} {('' if pe is None else f'{pe:.4g}'):>10s}")
for k, v in cal.get("derived", {}).items():
    axis = k.split(".")[-1]
    t = tru["parameters"]["lever.outer." + axis]["value"] + tru["parameters"]["lever.inner." + axis]["value"]
    print(f"{k:20s} {v['unit']:16s} {t:12.5g} {v['value']:12.5g} {v['value'] - t:10.4g} {v['sigma']:10.4g}")
PY
