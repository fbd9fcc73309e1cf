#!/usr/bin/env python3
"""The firmware calibrates itself: app::Firmware with app::SelfCalibration (the 43-state filter inside
the 200 Hz loop, gimbal kinematics from the encoders) on the emulated board, `rins-emu run`.

A. Consistency from a stored set. The Table 2 scenario with a [prior] = truth + run-to-run
   repeatability offsets (10 ppm scale, 5 arcsec, 0.01 deg/h, 20 ug, Kw 0.01, ...: what the board
   has stored from an earlier calibration), seeds 1-10, one pass each: every parameter's RMS(e/s)
   <= 1.6 (a single pass from nominal parameters reaches 5.2: the git history of docs/calibration-results.md),
   the mean of the 28 RMS(e/s) in [0.7, 1.2] (measured 0.98), every single |e/s| < 4 (measured
   2.63); the lever-arm sums likewise; calibration.json says start
   "calibrated", reference_attitude_from_pass 1; the parameter store was written.
B. The procedure on a new board: run 1 from nominal parameters and an empty flash image stores its
   set; run 2 (other noise seed) boots with it ("stored parameters loaded"), starts "calibrated",
   and every parameter is within 4 sigma of truth, the lever sums too.
C. Faults on the board during the path (A's seed 1 again with --inject: dropped frames, corrupt
   and torn frames, a repeated frame, invalid FOG samples, encoders stale for 0.2 s in a rotation):
   each is counted where it is handled (reader, front end, the plug-in's encoder fallbacks), the
   calibration completes and is stored, and no estimate moves by more than 0.3 sigma from the
   clean run (measured 0.08). A malformed --inject exits 2.
Usage: selfcal_check.py RINS_EMU PAPER_TABLE2_SCENARIO WORKDIR"""
import json
import math
import os
import re
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "calib"))
from calibration_files import normalized_errors  # noqa: E402

emu, scenario, work = sys.argv[1:4]
text = open(scenario).read()
m = re.search(r"^\[truth\]\n(.*?)^\[prior\][^\n]*\n", text, re.S | re.M)
if not m:
    sys.exit(f"{scenario}: no [truth] section followed by [prior]")
OFFSET = {"gyro.bias": 0.01, "gyro.scale": 10, "gyro.misalign": 5, "accel.bias": 20, "accel.scale": 10,
          "accel.misalign": 5, "accel.quad": 2, "accel.kw": 0.01, "lever.outer": 2, "lever.inner": 1,
          "timing.accel_lag": 0.02}
prior, sign = [], 1.0
for line in m.group(1).splitlines():
    kv = re.match(r'"([^"]+)" = ([-0-9.eE+]+)', line)
    if not kv:
        continue
    key, val = kv.group(1), float(kv.group(2))
    group = key if key.startswith("timing") else key.rsplit(".", 1)[0]
    prior.append(f'"{key}" = {val + sign * OFFSET[group]:.9g}')
    sign = -sign
stored = text.replace(m.group(0), m.group(0) + "\n".join(prior) + "\n", 1)
stored_path = os.path.join(work, "stored.toml")
open(stored_path, "w").write(stored)


def run(scn, out, seed, flash=None, inject=None):
    cmd = [emu, "run", "--scenario", scn, "--out", out, "--seed", str(seed), "--passes", "1", "--quiet"]
    if flash:
        cmd += ["--flash", flash]
    if inject:
        cmd += ["--inject", inject]
    # Injected board faults are damaged input: the run completes and exits 3 (docs/interfaces.md).
    want = 3 if inject else 0
    rc = subprocess.run(cmd).returncode
    if rc != want:
        raise SystemExit(f"{' '.join(cmd)}: exit {rc}, expected {want}")
    z, filt = normalized_errors(out)
    counters = json.load(open(os.path.join(out, "counters.json")))
    log = open(os.path.join(out, "log.txt")).read()
    return z, filt, counters["loop"]["param_saves"], log


fail = []
with ThreadPoolExecutor(2) as ex:
    runs = list(ex.map(lambda s: run(stored_path, os.path.join(work, f"a{s}"), s), range(1, 11)))
keys = list(runs[0][0].keys())
rms = {k: math.sqrt(sum(r[0][k] ** 2 for r in runs) / len(runs)) for k in keys}
stat = [k for k in keys if not k.startswith("lever.")]
worst = max(abs(r[0][k]) for r in runs for k in keys)
mean_rms = sum(rms[k] for k in stat) / len(stat)
print(f"A: 10 runs from a stored set: RMS(e/s) {min(rms[k] for k in stat):.2f}-{max(rms[k] for k in stat):.2f}, "
      f"mean {mean_rms:.2f}; lever sums {', '.join(f'{rms[k]:.2f}' for k in keys if k.startswith('lever.'))}; "
      f"worst |e/s| {worst:.2f}")
for k in keys:
    if rms[k] > 1.6:
        fail.append(f"A: {k} RMS(e/s) {rms[k]:.2f} > 1.6")
if not 0.7 <= mean_rms <= 1.2:
    fail.append(f"A: mean RMS(e/s) {mean_rms:.2f} outside [0.7, 1.2]")
if worst >= 4.0:
    fail.append(f"A: a single |e/s| of {worst:.2f}")
for z, filt, saves, _ in runs:
    if filt["start"] != "calibrated" or filt["reference_attitude_from_pass"] != 1 or saves != 1:
        fail.append(f"A: start {filt['start']}, reference from pass {filt['reference_attitude_from_pass']}, "
                    f"{saves} parameter saves")
        break

flash = os.path.join(work, "board.img")
if os.path.exists(flash):
    os.remove(flash)
z1, f1, s1, log1 = run(scenario, os.path.join(work, "b1"), 1, flash)
z2, f2, s2, log2 = run(scenario, os.path.join(work, "b2"), 1001, flash)
w1, w2 = max(abs(v) for v in z1.values()), max(abs(v) for v in z2.values())
print(f"B: run 1 from nominal: start {f1['start']}, worst |e/s| {w1:.2f}; run 2 from the stored set: "
      f"start {f2['start']}, worst |e/s| {w2:.2f}")
if f1["start"] != "nominal" or "stored parameters absent" not in log1 or s1 != 1:
    fail.append("B: run 1 did not start from nominal parameters or did not store its set")
if f2["start"] != "calibrated" or "stored parameters loaded" not in log2:
    fail.append("B: run 2 did not boot with the stored set")
if w2 >= 4.0:
    fail.append(f"B: run 2 has a parameter {w2:.2f} sigma off")
INJECT = ("drop@481+1,drop@483.2+3,corrupt@700.5+2,torn@900.3,repeat@1000.1,fog-invalid@1200.7+2,"
          "stale-encoder@752+800")
c_dir = os.path.join(work, "c1")
run(stored_path, c_dir, 1, inject=INJECT)
clean = json.load(open(os.path.join(work, "a1", "calibration.json")))["parameters"]
faulty = json.load(open(os.path.join(c_dir, "calibration.json")))["parameters"]
shift = max(abs(faulty[k]["value"] - clean[k]["value"]) / clean[k]["sigma"] for k in clean if not k.startswith("lever."))
cnt = json.load(open(os.path.join(c_dir, "counters.json")))
rd, fe, sc = cnt["reader"], cnt["front_end"], cnt["selfcal"]
print(f"C: faults counted: missing {rd['missing']}, bad_check {rd['bad_check']}, torn_recovered "
      f"{rd['torn_recovered']}, repeats {rd['repeats']}, bridged cycles {fe['bridged_cycles']}, FOG invalid "
      f"{fe['fog_invalid_samples']}, encoder stale samples {fe['encoder_stale_samples']}, plug-in encoder fallbacks "
      f"{sc['encoder_fallbacks']}; largest shift from the clean run {shift:.3f} sigma")
counted = (rd["missing"] >= 4 and rd["bad_check"] >= 2 and rd["torn_recovered"] >= 1 and rd["repeats"] >= 1 and
           fe["bridged_cycles"] >= 1 and fe["fog_invalid_samples"] >= 2 and fe["encoder_stale_samples"] >= 700 and
           sc["encoder_fallbacks"] >= 30)
if not counted:
    fail.append("C: a fault was not counted")
if not sc["finished"] or cnt["loop"]["param_saves"] != 1:
    fail.append("C: the self-calibration did not complete and store under faults")
if shift >= 0.3:
    fail.append(f"C: an estimate moved {shift:.2f} sigma under the faults")
bad = subprocess.run([emu, "run", "--scenario", stored_path, "--out", os.path.join(work, "c2"), "--inject", "drop@x",
                      "--quiet"], stderr=subprocess.PIPE, text=True)
if bad.returncode != 2 or "--inject" not in bad.stderr:
    fail.append(f"C: a malformed --inject gave exit {bad.returncode}: {bad.stderr.strip()}")

for f in fail:
    print("FAIL " + f)
sys.exit(1 if fail else 0)
