#!/usr/bin/env python3
"""Alignment on a swaying base, Monte Carlo through `rins-emu align --json` (docs/nav.md 4.4).

Per seed: latitude U(30, 60) deg, base heading U(-180, 180) deg, true gyro/accel biases drawn from the
fine alignment's priors (0.01 deg/h, 50 ug; uncompensated: the prior set is zero), paper-grade noise,
a known lever arm, the sway table below with random phases. Three runs on the same sensors:
sway, the same base without sway, and sway from a calibrated start (prior = truth biases).
Checks: RMS(err/sigma) of roll, pitch, heading in [lo, hi]; |heading(sway) - heading(still)| <= 0.02 deg;
|heading error| <= 0.05 deg from the calibrated start in every run. Exit 1 on a failed check.
"""
import argparse
import concurrent.futures
import json
import math
import os
import random
import subprocess
import sys
import tempfile

SWAY = {  # the sway table of the figures (docs/nav.md 4.4)
    "sway_amplitude_deg": [0.5, 0.3, 0.2],
    "sway_period_s": [7.0, 9.0, 13.0],
    "vibration_amplitude_m": [5e-5, 5e-5, 3e-5],
    "vibration_period_s": [0.5, 0.7, 0.3],
}
RANDOM = {"random_angle_sigma_deg": 0.02, "random_angle_tau_s": 2.0,
          "random_displacement_sigma_m": 5e-5, "random_displacement_tau_s": 0.5}
LEVER_MM = (50.0, -40.0, 80.0)


def scenario(seed, sway, calibrated, random_parts):
    r = random.Random(1000 + seed)
    lat = r.uniform(30.0, 60.0)
    heading = r.uniform(-180.0, 180.0)
    bg = [r.gauss(0.0, 0.01) for _ in range(3)]   # deg/h
    ba = [r.gauss(0.0, 50.0) for _ in range(3)]   # ug
    phases = [r.uniform(-180.0, 180.0) for _ in range(6)]
    lines = ['schema = "rins-scenario/1"', f"seed = {seed + 1}",
             "[site]", f"latitude_deg = {lat!r}", "longitude_deg = 10.0", "height_m = 50.0",
             "[timeline]", "coarse_alignment_s = 120", "fine_alignment_s = 180",
             "[path]", "stages = []", "initial_static_s = 10",
             "[board]", f"base_heading_deg = {heading!r}",
             "[alignment]", "zero_velocity_sigma_mps = 1e-3"]
    truth = [f'"gyro.bias.{a}" = {v!r}' for a, v in zip("xyz", bg)]
    truth += [f'"accel.bias.{a}" = {v!r}' for a, v in zip("xyz", ba)]
    lever = [f'"lever.outer.{a}" = {v!r}' for a, v in zip("xyz", LEVER_MM)]
    lines += ["[truth]"] + truth + lever
    lines += ["[prior]"] + (truth if calibrated else []) + lever
    if sway:
        lines.append("[base_motion]")
        for k, v in SWAY.items():
            lines.append(f"{k} = {v!r}")
        lines.append(f"sway_phase_deg = {phases[:3]!r}")
        lines.append(f"vibration_phase_deg = {phases[3:]!r}")
        if random_parts:
            for k, v in RANDOM.items():
                lines.append(f"{k} = {v!r}")
    return "\n".join(lines) + "\n"


def align(emu, text, tmp, name):
    path = os.path.join(tmp, name + ".toml")
    with open(path, "w") as f:
        f.write(text)
    out = subprocess.run([emu, "align", "--scenario", path, "--json"], check=True, capture_output=True, text=True)
    return json.loads(out.stdout)


def one(emu, seed, tmp, random_parts):
    res = {}
    for name, sway, cal in (("sway", True, False), ("still", False, False), ("cal", True, True)):
        res[name] = align(emu, scenario(seed, sway, cal, random_parts), tmp, f"s{seed}-{name}")
    return seed, res


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rins-emu", required=True)
    ap.add_argument("--seeds", type=int, default=30)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--no-random", action="store_true", help="deterministic sway and vibration only (fast test)")
    ap.add_argument("--nees-lo", type=float, default=0.7)
    ap.add_argument("--nees-hi", type=float, default=1.4)
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp, concurrent.futures.ThreadPoolExecutor(a.jobs) as ex:
        runs = sorted(ex.map(lambda s: one(a.rins_emu, s, tmp, not a.no_random), range(a.seeds)))
    ok = True
    axes = ("roll", "pitch", "heading")
    z = {ax: [] for ax in axes}
    dmax = cmax = 0.0
    for seed, r in runs:
        for ax in axes:
            z[ax].append(r["sway"][ax]["error_deg"] / r["sway"][ax]["sigma_deg"])
        d = abs(r["sway"]["heading"]["error_deg"] - r["still"]["heading"]["error_deg"])
        c = abs(r["cal"]["heading"]["error_deg"])
        dmax, cmax = max(dmax, d), max(cmax, c)
        print(f"seed {seed:2d}: heading err sway {r['sway']['heading']['error_deg']:+.5f} still "
              f"{r['still']['heading']['error_deg']:+.5f} (sigma {r['sway']['heading']['sigma_deg']:.5f}) "
              f"calibrated {r['cal']['heading']['error_deg']:+.5f} deg; tilt err {r['sway']['roll']['error_deg']:+.5f} "
              f"{r['sway']['pitch']['error_deg']:+.5f} deg")
    for ax in axes:
        rms = math.sqrt(sum(v * v for v in z[ax]) / len(z[ax]))
        good = a.nees_lo <= rms <= a.nees_hi
        ok &= good
        print(f"RMS(err/sigma) {ax}: {rms:.3f} (bounds [{a.nees_lo}, {a.nees_hi}]) {'ok' if good else 'FAIL'}")
    print(f"max |heading(sway) - heading(still)| = {dmax:.5f} deg (<= 0.02) {'ok' if dmax <= 0.02 else 'FAIL'}")
    print(f"max |heading error| from a calibrated start = {cmax:.5f} deg (<= 0.05) {'ok' if cmax <= 0.05 else 'FAIL'}")
    ok &= dmax <= 0.02 and cmax <= 0.05
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
