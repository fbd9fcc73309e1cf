#!/usr/bin/env python3
"""The reference attitude of the Jacobians (calib::ReferenceAttitude, calibration-model.md section
5) in the firmware's self-calibration. Laboratory copy of the stable-bias scenario: prior = truth (a
calibrated start, the situation of a second boot) and accelerometer white noise 4 ug/sqrt(Hz) (the
noise-driven systematic of F/H at a noisy attitude grows with it); `rins-emu montecarlo --passes 1`
over 10 seeds, once as the firmware decides (a boot that starts from a calibrated set, here the
non-zero [prior], uses the reference attitude from its start) and once with the Jacobians at the
strapdown attitude ([filter] reference_attitude_tau_s = 0). Asserted: the rule (calibration.json of
one run each: reference_attitude_from_pass 1 and 0), and RMS(error/sigma) of gyro.scale.x and
accel.scale.y below 2 in both (measured 0.91 / 0.90 with the reference, 1.05 / 0.93 without: with
the encoder regressors the firmware's filter stays consistent at the strapdown attitude too, where
the earlier host pipeline reached 5.9).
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


def reference_from_pass(path, tag):
    out = os.path.join(work, f"cal_{tag}")
    subprocess.run([emu, "calibrate", "--scenario", path, "--out", out, "--quiet"], check=True)
    f = json.load(open(os.path.join(out, "calibration.json")))["filter"]
    return f["reference_attitude_from_pass"], f["start"]


rule_ref = reference_from_pass(lab_path, "ref")
rule_noref = reference_from_pass(noref_path, "noref")
with_ref = rms_scale_factors(lab_path, "ref")
without = rms_scale_factors(noref_path, "noref")
print(f"reference_attitude_from_pass / start: default {rule_ref}, tau 0 {rule_noref}")
print(f"gyro.scale.x / accel.scale.y RMS(e/s): reference attitude {with_ref[0]:.2f} / {with_ref[1]:.2f}, "
      f"strapdown attitude {without[0]:.2f} / {without[1]:.2f}")
ok = (rule_ref == (1, "calibrated") and rule_noref == (0, "calibrated") and max(with_ref) < 2.0 and
      max(without) < 2.0)
sys.exit(0 if ok else 1)
