#!/usr/bin/env python3
"""The residual check of the self-calibration (docs/calibration-model.md section 12) end to end,
through `rins-emu calibrate`, on a shortened Table 2 path (the first 4 stages, 60 s initial rest,
one boot): 720 s of data per run.

  sway:  scenarios/paper-table2-sway.toml shortened, SEEDS seeds: every run rejected, assumption
         "stationary base", the dominant axis E (0.5 deg sway at 7 s) with its period within 15 %
         of 7 s, and the warning line on stderr; `rins-emu run` (seed 1) reports the result but
         neither applies nor stores it (counters.json: selfcal rejected_results 1, no parameter save).
  still: scenarios/paper-table2.toml shortened, SEEDS seeds: no run rejected (the false-alarm
         figure over more seeds: docs/calibration-results.md section 9); `run` stores the result.

Usage: residual_check_runs.py RINS_EMU SCENARIO_DIR WORKDIR sway|still [--seeds N] [--jobs J]
"""
import argparse
import concurrent.futures
import json
import os
import re
import subprocess
import sys

SHORT_STAGES = ('stages = [ { axis = "outer", angle_deg = 90 }, { axis = "inner", angle_deg = 90 }, '
                '{ axis = "outer", angle_deg = 180 }, { axis = "inner", angle_deg = 180 } ]')


def shorten(src, dst):
    s = open(src).read()
    s, n = re.subn(r"stages = \[.*?\n\]", SHORT_STAGES, s, flags=re.S)
    assert n == 1, "no [path] stages table in " + src
    s = s.replace("initial_static_s = 180", "initial_static_s = 60")
    open(dst, "w").write(s)


def run(emu, scenario, work, seed):
    out = os.path.join(work, "seed%d" % seed)
    p = subprocess.run([emu, "calibrate", "--scenario", scenario, "--seed", str(seed), "--passes", "1", "--quiet",
                        "--out", out], capture_output=True, text=True, check=True)
    return json.load(open(os.path.join(out, "calibration.json")))["residual_check"], p.stderr


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("emu")
    ap.add_argument("scenario_dir")
    ap.add_argument("work")
    ap.add_argument("mode", choices=["sway", "still"])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--jobs", type=int, default=2)
    a = ap.parse_args()
    src = os.path.join(a.scenario_dir, "paper-table2-sway.toml" if a.mode == "sway" else "paper-table2.toml")
    sc = os.path.join(a.work, "short.toml")
    shorten(src, sc)
    with concurrent.futures.ThreadPoolExecutor(max_workers=a.jobs) as ex:
        res = list(ex.map(lambda s: run(a.emu, sc, a.work, s), range(1, a.seeds + 1)))
    bad = 0
    for seed, (rc, err) in enumerate(res, start=1):
        rate = rc["base_rate_at_rest"]
        line = "seed %d: rejected %s (%s), nis_max %.3g (bound %.3g), base rate RMS E/N/U %.3g/%.3g/%.3g deg/s " \
               "(bound %.2g), period E/N/U %.1f/%.1f/%.1f s" % (
                   seed, rc["rejected"], rc["assumption"] or "-", rc["innovations"]["nis_max"],
                   rc["innovations"]["nis_max_bound"], rate["rms"]["E"], rate["rms"]["N"], rate["rms"]["U"],
                   rate["bound"], rate["period_s"]["E"], rate["period_s"]["N"], rate["period_s"]["U"])
        if a.mode == "sway":
            ok = (rc["rejected"] and rc["assumption"] == "stationary base" and rate["available"]
                  and max(rate["rms"], key=rate["rms"].get) == "E"
                  and abs(rate["period_s"]["E"] - 7.0) < 0.15 * 7.0
                  and "residual check rejects the stationary base" in err)
        else:
            ok = not rc["rejected"] and rate["available"] and "residual check" not in err
        print(line + ("" if ok else "  FAIL"))
        bad += 0 if ok else 1
    out = os.path.join(a.work, "run1")
    subprocess.run([a.emu, "run", "--scenario", sc, "--seed", "1", "--passes", "1", "--quiet", "--out", out],
                   capture_output=True, text=True, check=True)
    cnt = json.load(open(os.path.join(out, "counters.json")))
    saves, rejected = cnt["loop"]["param_saves"], cnt["selfcal"]["rejected_results"]
    stored_ok = (saves == 0 and rejected == 1) if a.mode == "sway" else (saves == 1 and rejected == 0)
    stored_ok = stored_ok and cnt["selfcal"]["finished"] and os.path.exists(os.path.join(out, "calibration.json"))
    print("run seed 1: parameter saves %d, rejected results %d%s" % (saves, rejected, "" if stored_ok else "  FAIL"))
    bad += 0 if stored_ok else 1
    print("%s: %d seeds, %d failures" % (a.mode, len(res), bad))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
