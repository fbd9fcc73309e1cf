#!/usr/bin/env python3
"""rins-emu montecarlo must report what the individual runs give: its per-parameter RMS and mean of
error/sigma over seeds S, S+1 equal those computed from `rins-emu calibrate --seed S` and `--seed S+1`
(calibration.json against truth.json, the run's truth: for the biases the bias at the end of the
run), and the same for the observable lever-arm sums (calibration.json "derived", truth = outer + inner
arm). Usage: montecarlo_check.py RINS_EMU SCENARIO WORKDIR"""
import json
import math
import subprocess
import sys

emu, scenario, work = sys.argv[1:4]
seed0, runs = 7, 2
subprocess.run([emu, "montecarlo", "--scenario", scenario, "--runs", str(runs), "--jobs", "2",
                "--seed", str(seed0), "--json", f"{work}/mc.json"], check=True, stdout=subprocess.DEVNULL)
mc_json = json.load(open(f"{work}/mc.json"))
mc = dict(mc_json["parameters"], **mc_json["derived"])
z = {}
for k in range(runs):
    out = f"{work}/run{k}"
    subprocess.run([emu, "calibrate", "--scenario", scenario, "--seed", str(seed0 + k), "--out", out],
                   check=True, stdout=subprocess.DEVNULL)
    cal = json.load(open(f"{out}/calibration.json"))["parameters"]
    tru = json.load(open(f"{out}/truth.json"))["parameters"]
    for name, p in cal.items():
        z.setdefault(name, []).append((p["value"] - tru[name]["value"]) / p["sigma"])
    derived = json.load(open(f"{out}/calibration.json"))["derived"]
    for ax in "xyz":
        d = derived[f"lever.total.{ax}"]
        t = tru[f"lever.outer.{ax}"]["value"] + tru[f"lever.inner.{ax}"]["value"]
        z.setdefault(f"lever.total.{ax}", []).append((d["value"] - t) / d["sigma"])
bad = 0
for name, zs in z.items():
    rms = math.sqrt(sum(v * v for v in zs) / runs)
    mean = sum(zs) / runs
    m = mc[name]
    for what, ref, got in (("rms", rms, m["rms_normalized_error"]), ("mean", mean, m["mean_normalized_error"])):
        if abs(got - ref) > 1e-9 * max(1.0, abs(ref)):
            print(f"FAIL {name} {what}(e/s): montecarlo {got:.12g}, calibrate runs {ref:.12g}")
            bad += 1
print(f"{len(z)} parameters compared over seeds {seed0}..{seed0 + runs - 1}: {bad} mismatches")
sys.exit(1 if bad or len(z) != 37 else 0)
