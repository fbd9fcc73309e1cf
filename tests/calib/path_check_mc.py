#!/usr/bin/env python3
"""rins-emu path-check against a Monte Carlo of the same scenario (rins-emu montecarlo, 2 boots: the
last boot linearises at the calibrated set, path-check at the truth): for every estimated parameter
and lever sum the predicted sigma is within 20 % of the filter's mean reported sigma, and the
empirical RMS error over the runs is within [0.6, 1.4] x the predicted sigma (a loose band: 30 runs
scatter an RMS by ~13 % at 1 sigma, and docs/calibration-results.md lists the conservative ones).
Usage: path_check_mc.py RINS_EMU SCENARIO RUNS WORKDIR"""
import json
import subprocess
import sys

emu, scenario, runs, work = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4]
subprocess.run([emu, "path-check", "--scenario", scenario, "--json", f"{work}/pc.json", "--quiet"], check=True)
subprocess.run([emu, "montecarlo", "--scenario", scenario, "--runs", str(runs), "--jobs", "2", "--passes", "2",
                "--json", f"{work}/mc.json"], check=True, stdout=subprocess.DEVNULL)
pc = json.load(open(f"{work}/pc.json"))
mc = json.load(open(f"{work}/mc.json"))
bad = n = 0
print(f"{'parameter':18s} {'predicted':>11s} {'mean sigma':>11s} {'rms error':>11s} {'pred/mean':>9s} {'rms/pred':>8s}")
for sec in ("parameters", "derived"):
    for name, p in pc[sec].items():
        if not p["checked"]:
            continue
        m = mc[sec][name]
        r1, r2 = p["sigma"] / m["mean_sigma"], m["rms_error"] / p["sigma"]
        ok = abs(r1 - 1.0) <= 0.2 and 0.6 <= r2 <= 1.4
        print(f"{name:18s} {p['sigma']:11.4g} {m['mean_sigma']:11.4g} {m['rms_error']:11.4g} {r1:9.3f} {r2:8.3f}"
              f"{'' if ok else '  FAIL'}")
        n += 1
        bad += 0 if ok else 1
print(f"{n} parameters and lever sums over {runs} runs: {bad} outside the bounds")
sys.exit(1 if bad or n != 31 else 0)
