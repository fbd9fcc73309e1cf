#!/usr/bin/env python3
"""Exit statuses of `rins-emu hil` and `rins-emu montecarlo` on damaged or bad input
(docs/interfaces.md section 1: 2 bad input, one line naming it; 3 completed on damaged input).

Usage: tool_exit_status.py RINS_EMU SCENARIO WORKDIR

hil --recording R --clock free runs the board through R and ends with it: a clean recording exits 0,
one with a duplicated block 3 (the warning line names the reader faults), one with a damaged header 2.
montecarlo refuses, before any run, a scenario the firmware cannot run (other frame rates, zero
length, no rotation path) and a malformed one with exit 2.
"""
import os
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import damage_corpus as dc  # noqa: E402

DURATION_S = "20"


def check(fails, what, cmd, expect, detect):
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=240)
    lines = [l for l in p.stderr.splitlines() if l.startswith("rins-emu:")]
    print(f"{what}: exit {p.returncode}: {lines[-1] if lines else ''}")
    if p.returncode != expect:
        fails.append(f"{what}: exit {p.returncode}, expected {expect}; stderr: {p.stderr.strip()}")
    elif expect != 0 and (len(lines) != 1 or detect not in lines[0]):
        fails.append(f"{what}: expected one 'rins-emu:' line naming '{detect}'; stderr: {p.stderr.strip()}")
    elif expect == 0 and lines:
        fails.append(f"{what}: expected no 'rins-emu:' line; stderr: {p.stderr.strip()}")


def main():
    emu, scenario, work = sys.argv[1:4]
    os.makedirs(work, exist_ok=True)
    clean_path = os.path.join(work, "clean.rec")
    subprocess.run([emu, "generate", "--scenario", scenario, "--out", clean_path, "--duration-s", DURATION_S,
                    "--seed", "3", "--quiet"], check=True)
    clean = open(clean_path, "rb").read()
    variants = {"dup": dc.apply("dup_block", 100, 1, 0, "0", clean),
                "header": dc.apply("hdr_u32", 28, 0, 0, "3", clean)}  # nav_rate_hz 3 Hz
    for name, data in variants.items():
        with open(os.path.join(work, name + ".rec"), "wb") as f:
            f.write(data)
    fails = []
    hil = [emu, "hil", "--scenario", scenario, "--listen", "127.0.0.1:0", "--clock", "free", "--recording"]
    check(fails, "hil clean recording", hil + [clean_path], 0, "")
    check(fails, "hil duplicated block", hil + [os.path.join(work, "dup.rec")], 3, "damaged input: ")
    check(fails, "hil damaged header", hil + [os.path.join(work, "header.rec")], 2, "header.rec")

    def scen(name, text):
        path = os.path.join(work, name + ".toml")
        with open(path, "w") as f:
            f.write('schema = "rins-scenario/1"\n[site]\nlatitude_deg = 28.2\nlongitude_deg = 113.0\nheight_m = 50.0\n' + text)
        return path
    mc = [emu, "montecarlo", "--runs", "2", "--quiet", "--json", os.path.join(work, "mc.json"), "--scenario"]
    rates = scen("rates", "[board]\nframe_rate_hz = 2000\nnav_rate_hz = 100\n")
    check(fails, "montecarlo other frame rates", mc + [rates], 2, "rates.toml")
    zero = scen("zero", "[timeline]\ncoarse_alignment_s = 0\nfine_alignment_s = 0\n[path]\ninitial_static_s = 0\nstages = []\n")
    check(fails, "montecarlo zero length", mc + [zero], 2, "zero.toml")
    nopath = scen("nopath", "[path]\nstages = []\n")
    check(fails, "montecarlo no rotation path", mc + [nopath], 2, "nopath.toml")
    bad = scen("bad", "[timeline]\ncoarse_alignment_s = \"long\"\n")
    check(fails, "montecarlo malformed scenario", mc + [bad], 2, "bad.toml")
    if os.path.exists(os.path.join(work, "mc.json")):
        fails.append("montecarlo wrote mc.json for bad input")
    for f in fails:
        print("FAIL " + f)
    sys.exit(1 if fails else 0)


if __name__ == "__main__":
    main()
