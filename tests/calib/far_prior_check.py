#!/usr/bin/env python3
"""Issue 5 must-show 5: priors far off still converge. The Table 2 scenario with every gyro and
accelerometer scale-factor error at +-1000 ppm (the prior stays nominal: zero), Kw 3.3 against a
zero prior as in Table 2; `rins-emu calibrate --passes 2` must end consistent and accurate.

Usage: far_prior_check.py RINS_EMU paper-table2.toml WORKDIR
Measured (2026-12-17): worst |e/s| 1.80 (accel.quad.y), scale errors <= 0.15 ppm, 0 gated.
"""
import json
import os
import re
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from calibration_files import normalized_errors  # noqa: E402

FAR_PPM = {"gyro.scale.x": 1000.0, "gyro.scale.y": -1000.0, "gyro.scale.z": 1000.0,
           "accel.scale.x": -1000.0, "accel.scale.y": 1000.0, "accel.scale.z": -1000.0}


def main():
    emu, base, work = sys.argv[1:4]
    text = open(base).read()
    for key, ppm in FAR_PPM.items():
        text, n = re.subn(r'^"%s" = [-0-9.eE+]+' % re.escape(key), '"%s" = %.1f' % (key, ppm), text,
                          flags=re.M)
        if n != 1:
            sys.exit(f"far_prior_check: {key} not found once in the [truth] of {base}")
    scen = os.path.join(work, "far-prior.toml")
    open(scen, "w").write(text)
    out = os.path.join(work, "out")
    subprocess.run([emu, "calibrate", "--scenario", scen, "--out", out, "--passes", "2", "--quiet"], check=True)
    z, filt = normalized_errors(out)
    cal = json.load(open(os.path.join(out, "calibration.json")))["parameters"]
    tru = json.load(open(os.path.join(out, "truth.json")))["parameters"]
    err = {k: cal[k]["value"] - tru[k]["value"] for k in list(FAR_PPM) + ["accel.kw." + ax for ax in "xyz"]}
    failures = []
    if filt["gated"] != 0 or filt["recoveries"] != 0:
        failures.append(f"gated {filt['gated']}, recoveries {filt['recoveries']} (expected none)")
    worst = max(z, key=lambda k: abs(z[k]))
    if abs(z[worst]) > 3.0:
        failures.append(f"{worst} {z[worst]:+.2f} sigma (limit 3)")
    # The issue-5 targets of the groups the far-off errors are in.
    for key, e in err.items():
        limit, unit = (3.0, "ppm") if key in FAR_PPM else (0.006, "(m/s^2)/(rad/s)")
        if abs(e) > limit:
            failures.append(f"{key} error {e:+.3g} {unit} (target {limit})")
    scale_err = max(abs(err[k]) for k in FAR_PPM)
    print(f"far prior (+-1000 ppm scale factors, Kw prior 0): worst {worst} {z[worst]:+.2f} sigma, "
          f"largest scale error {scale_err:.3f} ppm, gated {filt['gated']}")
    if failures:
        print("FAIL: " + "; ".join(failures))
        sys.exit(1)


if __name__ == "__main__":
    main()
