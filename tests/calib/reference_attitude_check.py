#!/usr/bin/env python3
"""The reference attitude of the Jacobians (calib::ReferenceAttitude, calibration-results.md section
2e) is what makes the gyro x scale factor consistent. Laboratory copy of the stable-bias scenario:
prior = truth (a calibrated start, the situation of a second pass) and accelerometer white noise
4 ug/sqrt(Hz) (the systematic grows with the noise); `rins-emu montecarlo --passes 1` over 10 seeds,
once as the runner decides by default (a pass that starts from a calibrated set, here the non-zero
[prior], uses the reference attitude from its start) and once with the Jacobians at the strapdown
attitude (a copy of the lab scenario with [filter] reference_attitude_tau_s = 0). With the default RMS(error/sigma) of gyro.scale.x must be consistent
(< 2; measured 1.0 over 10 runs), without the reference the filter is overconfident (> 3; measured
5.9), so the check fails if the reference, or the rule that turns it on for a calibrated start, is lost.
Both runs are the firmware's self-calibration on the emulated board (rins-emu montecarlo).
Usage: reference_attitude_check.py RINS_EMU STABLE_BIAS_SCENARIO WORKDIR"""
import json
import os
import re
import subprocess
import sys

emu, scenario, work = sys.argv[1:4]
text = open(scenario).read()
truth = re.search(r"^\[truth\]\n(.*?)^\[prior\][^\n]*\n", text, re.S | re.M)
if not truth:
    sys.exit(f"{scenario}: no [truth] section followed by [prior]")
lab = text.replace(truth.group(0), truth.group(0) + truth.group(1), 1)  # prior = truth
lab, n = re.subn(r'^"accel\.vrw" = .*$', '"accel.vrw" = 4.0', lab, flags=re.M)
if n != 1:
    sys.exit(f"{scenario}: no accel.vrw key")
if re.search(r"^\[filter\]", lab, re.M):
    sys.exit(f"{scenario}: already has a [filter] table")
lab_path = os.path.join(work, "lab.toml")
open(lab_path, "w").write(lab)
noref_path = os.path.join(work, "lab_noref.toml")
open(noref_path, "w").write(lab + "\n[filter]\nreference_attitude_tau_s = 0.0\n")


def rms_scale_factors(path, tag):
    out = os.path.join(work, f"mc_{tag}.json")
    subprocess.run([emu, "montecarlo", "--scenario", path, "--runs", "10", "--jobs", "2", "--passes", "1",
                    "--json", out], check=True, stdout=subprocess.DEVNULL)
    p = json.load(open(out))["parameters"]
    return p["gyro.scale.x"]["rms_normalized_error"], p["accel.scale.y"]["rms_normalized_error"]


with_ref = rms_scale_factors(lab_path, "ref")
without = rms_scale_factors(noref_path, "noref")
print(f"gyro.scale.x / accel.scale.y RMS(e/s): reference attitude {with_ref[0]:.2f} / {with_ref[1]:.2f}, "
      f"strapdown attitude {without[0]:.2f} / {without[1]:.2f}")
ok = with_ref[0] < 2.0 and with_ref[1] < 2.0 and without[0] > 3.0
sys.exit(0 if ok else 1)
