#!/usr/bin/env python3
"""Monte Carlo of the firmware's own self-calibration (app::SelfCalibration in app::Firmware):
`rins-emu run` over noise seeds, RMS and mean of error/sigma per parameter and of the lever-arm sums
(docs/calibration-results.md section 2f).

Usage: firmware_montecarlo.py [--emu build/bin/rins-emu] --scenario S.toml [--runs 30] [--seed 1]
                              [--jobs 2] [--two-runs] [--work DIR]
--two-runs: per seed a new board (empty flash image) runs once from the scenario's [prior] and
stores its set, then runs again (noise seed + 1000) booting with it; both runs are reported.
"""
import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor


def normalized_errors(out_dir):
    """error/sigma per parameter (the six individual lever arms replaced by the three sums) of one
    run's DIR/calibration.json against DIR/truth.json, and calibration.json's "filter" block."""
    c = json.load(open(os.path.join(out_dir, "calibration.json")))
    t = json.load(open(os.path.join(out_dir, "truth.json")))["parameters"]
    z = {k: (v["value"] - t[k]["value"]) / v["sigma"] for k, v in c["parameters"].items()
         if not k.startswith("lever.")}
    for k, v in c["derived"].items():
        ax = k.rsplit(".", 1)[1]
        z[k] = (v["value"] - t["lever.outer." + ax]["value"] - t["lever.inner." + ax]["value"]) / v["sigma"]
    return z, c["filter"]


def report(title, zs):
    keys = list(zs[0][0].keys())
    stat = [k for k in keys if not k.startswith("lever.")]
    rms = {k: math.sqrt(sum(z[0][k] ** 2 for z in zs) / len(zs)) for k in keys}
    mean = {k: sum(z[0][k] for z in zs) / len(zs) for k in keys}
    n_in = sum(1 for k in stat if 0.6 <= rms[k] <= 1.6)
    print(f"{title} (start {zs[0][1]['start']}), {len(zs)} runs: {n_in} of {len(stat)} RMS(e/s) in [0.6, 1.6], "
          f"range {min(rms[k] for k in stat):.2f}-{max(rms[k] for k in stat):.2f}")
    print(f"  {'parameter':<20} {'rms(e/s)':>9} {'mean(e/s)':>10}")
    for k in keys:
        print(f"  {k:<20} {rms[k]:9.3f} {mean[k]:+10.3f}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--emu", default=os.path.join("build", "bin", "rins-emu"))
    ap.add_argument("--scenario", required=True)
    ap.add_argument("--runs", type=int, default=30)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--two-runs", action="store_true")
    ap.add_argument("--work")
    a = ap.parse_args()
    if a.runs < 2:
        sys.exit("--runs: at least 2")
    work = a.work or tempfile.mkdtemp(prefix="rins_fwmc_")

    def run(seed, out, flash=None):
        cmd = [a.emu, "run", "--scenario", a.scenario, "--out", out, "--seed", str(seed), "--quiet"]
        if flash:
            cmd += ["--flash", flash]
        subprocess.run(cmd, check=True)
        if not os.path.exists(os.path.join(out, "calibration.json")):
            sys.exit(f"{out}: the self-calibration did not complete (see log.txt)")
        return normalized_errors(out)

    def one(seed):
        if not a.two_runs:
            return [run(seed, os.path.join(work, f"s{seed}"))]
        flash = os.path.join(work, f"board{seed}.img")
        if os.path.exists(flash):
            os.remove(flash)
        return [run(seed, os.path.join(work, f"s{seed}_1"), flash),
                run(seed + 1000, os.path.join(work, f"s{seed}_2"), flash)]

    with ThreadPoolExecutor(max(1, a.jobs)) as ex:
        res = list(ex.map(one, range(a.seed, a.seed + a.runs)))
    report("run 1" if a.two_runs else "firmware self-calibration", [r[0] for r in res])
    if a.two_runs:
        report("run 2, from run 1's stored set", [r[1] for r in res])
    print(f"outputs in {work}")


if __name__ == "__main__":
    main()
