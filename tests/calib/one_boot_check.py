#!/usr/bin/env python3
"""One boot from nominal parameters (a new board, one rotation path): the firmware relinearises its
filter at half the path (docs/calibration-model.md section 8) and the result is consistent.

A. Table 2 with `[filter] relinearise_fraction = 0.5` (scenarios/paper-table2-one-boot.toml; zero
   prior against 600 ppm, 10 arcmin, 800 ug, Kw 3), `rins-emu calibrate --passes 1`,
   seeds 1-10: every parameter and lever sum RMS(err/sigma) in [0.3, 1.6] (10 runs of a consistent
   filter: about [0.57, 1.43] at 95 %; measured 0.37-1.45: Kw.y is conservative here, 0.52 over
   30 seeds), no single |err/sigma| beyond 4 (measured 2.95);
   calibration.json: start "nominal", relinearised_at_path_s 900 (half of 1800 s), no nominal-start
   warning. Without the relinearisation (scenarios/paper-table2.toml, the default
   relinearise_fraction 0) the same seeds reach RMS(err/sigma) 5-6 (docs/calibration-results.md
   section 4).
B. The default (scenarios/paper-table2.toml), seed 1: relinearised_at_path_s null and the
   nominal-start warning in calibration.json (what a user is told when the estimates are not to be
   trusted).
C. Two boots (`--passes 2`) of A's scenario: the second starts from the stored set and does not
   relinearise.
D. `rins-emu path-check --one-boot` predicts A's sigmas: within 5 % of the mean reported sigma of
   seeds 1-10 for every parameter and lever sum (measured within 0.02 %), relinearised at 900 s; the
   full-path prediction (two boots) is smaller for every one (gyro scale factors ~3x).
Usage: one_boot_check.py RINS_EMU ONE_BOOT_SCENARIO PAPER_TABLE2_SCENARIO WORKDIR"""
import json
import math
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from calibration_files import normalized_errors  # noqa: E402

SEEDS = range(1, 11)


def calibrate(emu, scen, out, seed, passes):
    subprocess.run([emu, "calibrate", "--scenario", scen, "--out", out, "--seed", str(seed), "--passes",
                    str(passes), "--quiet"], check=True, stdout=subprocess.DEVNULL)
    return out


def main():
    emu, scen, default_scen, work = sys.argv[1:5]
    fail = []
    with ThreadPoolExecutor(max_workers=2) as ex:
        outs = list(ex.map(lambda s: calibrate(emu, scen, os.path.join(work, f"s{s}"), s, 1), SEEDS))
    zs = []
    sig = {}  # reported sigmas per parameter and lever sum, for D
    for out in outs:
        z, filt = normalized_errors(out)
        cal = json.load(open(os.path.join(out, "calibration.json")))
        for block in ("parameters", "derived"):
            for k, v in cal[block].items():
                sig.setdefault(k, []).append(v["sigma"])
        at = filt["relinearised_at_path_s"]
        if filt["start"] != "nominal" or at is None or abs(at - 900.0) > 0.01:
            fail.append(f"A: {out}: start {filt['start']}, relinearised_at_path_s {filt['relinearised_at_path_s']}"
                        " (expected nominal, 900)")
        if any("nominal" in w for w in cal["warnings"]):
            fail.append(f"A: {out}: nominal-start warning after a relinearised boot")
        zs.append(z)
    rms = {k: math.sqrt(sum(z[k] ** 2 for z in zs) / len(zs)) for k in zs[0]}
    worst = max(((abs(z[k]), k) for z in zs for k in z))
    lo, hi = min(rms, key=rms.get), max(rms, key=rms.get)
    print(f"A: one boot from nominal, seeds 1-10: RMS(e/s) {rms[lo]:.2f} ({lo}) .. {rms[hi]:.2f} ({hi}); "
          f"largest |e/s| {worst[0]:.2f} ({worst[1]})")
    for k, v in rms.items():
        if not 0.3 <= v <= 1.6:
            fail.append(f"A: {k} RMS(e/s) {v:.2f} outside [0.3, 1.6]")
    if worst[0] > 4.0:
        fail.append(f"A: {worst[1]} |e/s| {worst[0]:.2f} > 4")

    cal = json.load(open(os.path.join(calibrate(emu, default_scen, os.path.join(work, "off"), 1, 1),
                                      "calibration.json")))
    if cal["filter"]["relinearised_at_path_s"] is not None or not any("nominal" in w for w in cal["warnings"]):
        fail.append(f"B: the default: relinearised_at_path_s {cal['filter']['relinearised_at_path_s']}, "
                    f"warnings {cal['warnings']}")
    print(f"B: the default, relinearise_fraction 0: relinearised_at_path_s {cal['filter']['relinearised_at_path_s']}, "
          f"{len(cal['warnings'])} warning(s)")

    cal = json.load(open(os.path.join(calibrate(emu, scen, os.path.join(work, "two"), 1, 2), "calibration.json")))
    f = cal["filter"]
    print(f"C: two boots: passes {f['passes']}, last boot relinearised_at_path_s {f['relinearised_at_path_s']}")
    if f["passes"] != 2 or f["relinearised_at_path_s"] is not None or cal["warnings"]:
        fail.append(f"C: passes {f['passes']}, relinearised_at_path_s {f['relinearised_at_path_s']}, "
                    f"warnings {cal['warnings']}")
    pc = {}
    for mode in ("one", "full"):
        cmd = [emu, "path-check", "--scenario", scen, "--json", "-"] + (["--one-boot"] if mode == "one" else [])
        j = json.loads(subprocess.run(cmd, check=True, capture_output=True, text=True).stdout)
        pc[mode] = j
    at = pc["one"]["relinearised_at_path_s"]
    if at is None or abs(at - 900.0) > 0.01 or pc["full"]["relinearised_at_path_s"] is not None:
        fail.append(f"D: relinearised_at_path_s {pc['one']['relinearised_at_path_s']} / "
                    f"{pc['full']['relinearised_at_path_s']} (expected 900 / null)")
    worst_dev = (0.0, "")
    for block in ("parameters", "derived"):
        for k, e in pc["one"][block].items():
            if k.startswith("lever.outer") or k.startswith("lever.inner") or not e["estimated"] or k not in sig:
                continue
            mean = sum(sig[k]) / len(sig[k])
            dev = abs(e["sigma"] / mean - 1.0)
            worst_dev = max(worst_dev, (dev, k))
            if dev > 0.05:
                fail.append(f"D: {k} predicted sigma {e['sigma']:.4g}, mean reported {mean:.4g}")
            full = pc["full"][block][k]["sigma"]
            if not full < e["sigma"]:
                fail.append(f"D: {k} full-path sigma {full:.4g} not below the one-boot {e['sigma']:.4g}")
    print(f"D: path-check --one-boot against the reported sigmas: worst {100 * worst_dev[0]:.2f} % ({worst_dev[1]})")
    if fail:
        print("FAIL: " + "; ".join(fail))
        sys.exit(1)


if __name__ == "__main__":
    main()
