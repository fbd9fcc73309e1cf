#!/usr/bin/env python3
"""Second timing signal: the host build of the replay (app::Firmware on the replay board) under
valgrind's callgrind (instructions executed per function, inclusive) against the Cortex-M7 image's
per-stage counts under QEMU -icount, on the same recording (the whole scenario: alignment, path,
self-calibration, navigation). x86-64 and Thumb-2 instruction counts differ (SSE2 scalar double vs
FPv5, addressing modes, the host's SSE2-free Eigen here), so only the order of magnitude must agree:
every part's host/target ratio in [0.4, 2.5]. A stage whose probes were misplaced, or a target build
that silently fell back to soft-float, fails this.
Usage: callgrind_vs_qemu.py GEN HOST_REPLAY M7_ELF WORKDIR"""
import os
import re
import subprocess
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "target"))
import m7  # noqa: E402

# part -> (host functions whose inclusive costs add up to it, target stages that add up to it)
PARTS = {
    "isr": (["rins::app::Firmware::on_cycle_irq()"], ["isr"]),
    "input": (["rins::io::EmifLatchReader::poll()", "rins::io::FrontEnd::process("], ["input"]),
    "processor": (["rins::app::CycleProcessor::process("],
                  ["comp", "mode_work", "selfcal_isr", "output"]),
    "selfcal_isr": (["rins::app::SelfCalibration::on_cycle("], ["selfcal_isr"]),
    "background": (["rins::app::Firmware::background()"], ["background"]),
}


def main(argv):
    gen, host, elf, work = argv[1:5]
    m7.ensure_dir(work)
    rec, truth = os.path.join(work, "s.rec"), os.path.join(work, "t.txt")
    subprocess.run([gen, rec, truth], check=True)
    cg = os.path.join(work, "callgrind.out")
    subprocess.run(["valgrind", "--tool=callgrind", "--callgrind-out-file=" + cg, host, rec,
                    os.path.join(work, "host.bin")], check=True, stdout=subprocess.DEVNULL,
                   stderr=subprocess.DEVNULL)
    ann = subprocess.run(["callgrind_annotate", "--inclusive=yes", "--threshold=100", cg],
                         stdout=subprocess.PIPE, check=True).stdout.decode()
    host_ir = {}
    for line in ann.splitlines():
        m = re.match(r"\s*([\d,]+) \([^)]*\)\s+[^:\s]*:(.*)$", line)
        if not m:
            continue
        for part, (fns, _) in PARTS.items():
            for fn in fns:
                if m.group(2).startswith(fn) and (part, fn) not in host_ir:
                    host_ir[(part, fn)] = int(m.group(1).replace(",", ""))
    m7_out = os.path.join(work, "m7.bin")
    rc, con = m7.run_qemu(elf, ["replay", rec, m7_out], cwd=work)
    if rc != 0:
        print(con)
        return 1
    _, s = m7.read_results(m7_out)
    fails = []
    print("%-13s %14s %14s %7s" % ("part", "host Ir", "M7 instr", "ratio"))
    for part, (fns, stages) in PARTS.items():
        t = sum(m7.ticks_to_instructions(s["stages"][st]["total_ticks"]) for st in stages)
        missing = [fn for fn in fns if (part, fn) not in host_ir]
        if missing:
            fails.append("no callgrind entry for " + ", ".join(missing))
            continue
        h = sum(host_ir[(part, fn)] for fn in fns)
        r = h / t if t > 0 else float("inf")
        print("%-13s %14d %14.0f %7.2f" % (part, h, t, r))
        if not 0.4 <= r <= 2.5:
            fails.append("%s: host/target instruction ratio %.2f outside [0.4, 2.5]" % (part, r))
    for f in fails:
        print("FAIL", f)
    return 1 if fails else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
