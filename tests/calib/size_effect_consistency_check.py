#!/usr/bin/env python3
"""Issue 14 part 2: Table 2 with each accelerometer at its own point (scenarios/paper-table2-size.toml,
offsets of 1-6 cm), the model paper-size (docs/calibration-model.md section 10), RUNS seeds, 2 boots:
every one of the 34 parameters except the two individual lever arms (only their sum reaches the
data) has RMS(error/sigma) in [0.6, 1.6]; the lever sums and the six size-effect parameters, whose
sigmas are conservative (docs/calibration-results.md section 7), at most 1.6; and every size-effect
RMS error below 0.5 mm.

Usage: size_effect_consistency_check.py RINS_EMU paper-table2-size.toml WORKDIR [RUNS]
"""
import json
import os
import subprocess
import sys


def main():
    emu, scenario, work = sys.argv[1:4]
    runs = int(sys.argv[4]) if len(sys.argv) > 4 else 30
    out = os.path.join(work, "montecarlo.json")
    subprocess.run([emu, "montecarlo", "--scenario", scenario, "--model", "paper-size", "--runs", str(runs),
                    "--jobs", "2", "--passes", "2", "--json", out, "--quiet"], check=True)
    mc = json.load(open(out))
    bad = 0
    for name, row in list(mc["parameters"].items()) + list(mc["derived"].items()):
        rms = row["rms_normalized_error"]
        if name.startswith("lever.outer") or name.startswith("lever.inner"):
            continue
        lo = 0.0 if name.startswith("lever.total") or name.startswith("size.") else 0.6
        ok = lo <= rms <= 1.6
        if name.startswith("size.") and not row["rms_error"] < 0.5:
            ok = False
        print("%-20s rms(e/s) %.3f rms error %.4g %s %s" % (name, rms, row["rms_error"], row["unit"],
                                                           "" if ok else "FAIL"))
        bad += 0 if ok else 1
    print("%d runs, %d failures" % (runs, bad))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
