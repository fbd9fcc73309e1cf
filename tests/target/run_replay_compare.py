#!/usr/bin/env python3
"""ctest driver: generate a recording, run the host build and the Cortex-M7 image (QEMU) of the
replay on it, compare (compare_results.py).
Usage: run_replay_compare.py SCENARIO_GEN HOST_REPLAY HOST_CONTROL M7_ELF WORKDIR DURATION_S
                             [CORRUPT_FRAME]
HOST_CONTROL: the SSE2 host build (compare_results.py --control), "-" for none.
SCENARIO_GEN "emu:RINS_EMU:SCENARIO.toml:SCENARIO_GEN" makes the recording with `rins-emu generate`
instead (DURATION_S is then ignored; no truth file) and the firmware configuration (site, timeline)
from the scenario's [site] and [timeline] with `SCENARIO_GEN --config-static` (a static scenario: its
[path] must have no stages).
M7_ELF "-" runs the host build only (twice: the runs must be identical) with the truth checks; that
variant needs no cross toolchain and runs in the sanitizer build too."""
import os
import subprocess
import sys
import time

import compare_results
import m7

try:
    import tomllib
except ImportError:  # Python < 3.11
    tomllib = None


def static_config(gen, scenario, out):
    """The ReplayConfig of a static rins-emu scenario (site, timeline; no rotation path)."""
    if tomllib is None:
        raise SystemExit("FAIL: Python 3.11 (tomllib) needed to read " + scenario)
    with open(scenario, "rb") as f:
        sc = tomllib.load(f)
    if sc.get("path", {}).get("stages"):
        raise SystemExit("FAIL: %s has rotation stages; only static scenarios are supported" % scenario)
    site, tl = sc["site"], sc["timeline"]
    subprocess.run([gen, "--config-static", str(site["latitude_deg"]), str(site["longitude_deg"]),
                    str(site.get("height_m", 0.0)), str(tl["coarse_alignment_s"]),
                    str(tl["fine_alignment_s"]), out], check=True)


def main(argv):
    gen, host, control, elf, work, duration = argv[1:7]
    corrupt = argv[7] if len(argv) > 7 else None
    m7.ensure_dir(work)
    rec = os.path.join(work, "scenario.rec")
    truth = os.path.join(work, "truth.txt")
    host_out = os.path.join(work, "host.bin")
    m7_out = os.path.join(work, "m7.bin")
    for f in (host_out, m7_out):
        if os.path.exists(f):
            os.remove(f)
    cfg = []
    if gen.startswith("emu:"):
        _, emu, scenario, tgen = gen.split(":", 3)
        subprocess.run([emu, "generate", "--scenario", scenario, "--out", rec, "--quiet"], check=True)
        cfg = [os.path.join(work, "config.bin")]
        static_config(tgen, scenario, cfg[0])
        truth = "-"
    else:
        subprocess.run([gen, rec, truth, duration] + ([corrupt] if corrupt else []), check=True)
    subprocess.run([host, rec, host_out] + cfg, check=True)
    ctl_out = os.path.join(work, "control.bin")
    if control != "-":
        subprocess.run([control, rec, ctl_out] + cfg, check=True)
    t0 = time.time()
    if elf == "-":
        rc = subprocess.run([host, rec, m7_out] + cfg, check=False).returncode
    else:
        rc, out = m7.run_qemu(elf, ["replay", rec, m7_out] + cfg, cwd=work)
        print(out.strip())
        print("qemu: exit %d after %.1f s" % (rc, time.time() - t0))
    if rc != 0:
        print("FAIL: the Cortex-M7 replay exited with %d" % rc)
        return 1
    args = ["compare", host_out, m7_out, truth]
    if corrupt:
        args += ["--bad-frames", "1"]
    if control != "-":
        args += ["--control", ctl_out]
    return compare_results.main(args)


if __name__ == "__main__":
    sys.exit(main(sys.argv))
