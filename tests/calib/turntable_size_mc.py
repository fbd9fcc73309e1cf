#!/usr/bin/env python3
"""Issue 14: an emulated 19-position three-axis-turntable file with paper-grade white noise and each
accelerometer at its own point (scenarios/turntable-19pos-size.toml, offsets 1-6 cm), calibrated from
its 100 Hz increment log with the model paper-size (docs/calibration-results.md section 10).

Per seed: `rins-emu export --increments --seed S`, then `rins-emu calibrate --imu-csv --model
paper-size --passes 2` with scenarios/turntable-19pos-log.toml (noise from the data). Errors against
the scenario's [truth] (no bias instability: the constants are the truth; K2, Kw, lag 0), the lever
sum against the common point c of the offsets, the six size-effect parameters against
calib::size_effect_from_offsets (docs/calibration-model.md section 10). Prints RMS(error/sigma) per
parameter; exit 1 when one lies outside [LO, HI] (the individual lever arms are not checked: only
their sum reaches the data).

Usage: turntable_size_mc.py RINS_EMU SCENARIO LOG_SCENARIO WORKDIR [--seeds N] [--jobs J] [--lo LO] [--hi HI]
       [--json OUT] [--upper-only PREFIX,...] [--max-mm MM]
"""
import argparse
import concurrent.futures
import json
import math
import os
import subprocess
import sys
import tomllib


def size_truth(offsets_m):
    """c and the six (xy, xz, yx, yz, zx, zy) in mm from the three offsets (m)."""
    d = [[1000.0 * v for v in o] for o in offsets_m]
    c = [d[0][0], d[1][1], d[2][2]]
    six = [d[0][1] - c[1], d[0][2] - c[2], d[1][0] - c[0], d[1][2] - c[2], d[2][0] - c[0], d[2][1] - c[1]]
    return c, six


def one_seed(emu, scenario, log_scenario, work, seed):
    d = os.path.join(work, "seed%d" % seed)
    os.makedirs(d, exist_ok=True)
    csv = os.path.join(d, "tt.csv")
    subprocess.run([emu, "export", "--increments", "--scenario", scenario, "--rate-hz", "100", "--seed", str(seed),
                    "--out", csv], check=True, stderr=subprocess.DEVNULL)
    subprocess.run([emu, "calibrate", "--scenario", log_scenario, "--imu-csv", csv, "--model", "paper-size",
                    "--passes", "2", "--quiet", "--out", d], check=True, stderr=subprocess.DEVNULL)
    cal = json.load(open(os.path.join(d, "calibration.json")))
    os.remove(csv)
    return cal


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("emu")
    ap.add_argument("scenario")
    ap.add_argument("log_scenario")
    ap.add_argument("work")
    ap.add_argument("--seeds", type=int, default=30)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--lo", type=float, default=0.6)
    ap.add_argument("--hi", type=float, default=1.6)
    ap.add_argument("--json", default="")
    # Rows (name prefixes) whose sigma is known to be conservative: only RMS(e/s) <= HI is required
    # of them, and for size.* and lever.total.* an RMS error below --max-mm.
    ap.add_argument("--upper-only", default="")
    ap.add_argument("--max-mm", type=float, default=0.5)
    a = ap.parse_args()
    sc = tomllib.load(open(a.scenario, "rb"))
    truth = dict(sc.get("truth", {}))
    c, six = size_truth(sc["imu"]["accel_offsets_m"])
    lever = [truth.get("lever.outer." + x, 0.0) + truth.get("lever.inner." + x, 0.0) + c[i]
             for i, x in enumerate("xyz")]
    with concurrent.futures.ThreadPoolExecutor(max_workers=a.jobs) as ex:
        cals = list(ex.map(lambda s: one_seed(a.emu, a.scenario, a.log_scenario, a.work, s), range(1, a.seeds + 1)))
    rows = {}
    for cal in cals:
        items = [(k, v, truth.get(k, 0.0)) for k, v in cal["parameters"].items()
                 if not (k.startswith("lever.outer") or k.startswith("lever.inner"))]
        for i, x in enumerate("xyz"):
            items.append(("lever.total." + x, cal["derived"]["lever.total." + x], lever[i]))
        for k, n in enumerate(["xy", "xz", "yx", "yz", "zx", "zy"]):
            items.append(("size." + n, cal["derived"]["size." + n], six[k]))
        for name, v, t in items:
            e = v["value"] - t
            rows.setdefault(name, {"unit": v["unit"], "e2": 0.0, "s": 0.0, "n2": 0.0, "n": 0.0})
            r = rows[name]
            r["e2"] += e * e
            r["s"] += v["sigma"]
            r["n2"] += (e / v["sigma"]) ** 2
            r["n"] += e / v["sigma"]
    n = float(len(cals))
    bad = 0
    out = {}
    print("%-20s %-16s %12s %12s %9s %9s" % ("parameter", "unit", "rms_error", "mean_sigma", "rms(e/s)", "mean(e/s)"))
    upper_only = [p for p in a.upper_only.split(",") if p]
    for name, r in rows.items():
        rms_n = math.sqrt(r["n2"] / n)
        if any(name.startswith(p) for p in upper_only):
            ok = rms_n <= a.hi and (r["unit"] != "mm" or math.sqrt(r["e2"] / n) < a.max_mm)
        else:
            ok = a.lo <= rms_n <= a.hi
        bad += 0 if ok else 1
        out[name] = {"unit": r["unit"], "rms_error": math.sqrt(r["e2"] / n), "mean_sigma": r["s"] / n,
                     "rms_normalized_error": rms_n, "mean_normalized_error": r["n"] / n}
        print("%-20s %-16s %12.4g %12.4g %9.3f %9.3f %s" % (name, r["unit"], math.sqrt(r["e2"] / n), r["s"] / n, rms_n,
                                                           r["n"] / n, "" if ok else "OUT"))
    rejected = sum(1 for cal in cals if cal["residual_check"]["rejected"])
    gated = sum(cal["filter"]["gated"] for cal in cals)
    print("%d seeds, %d outside [%g, %g], %d gated scalars, residual check rejected %d runs"
          % (len(cals), bad, a.lo, a.hi, gated, rejected))
    if a.json:
        with open(a.json, "w") as f:
            json.dump({"seeds": len(cals), "parameters": out, "gated": gated, "residual_rejected": rejected}, f, indent=2)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
