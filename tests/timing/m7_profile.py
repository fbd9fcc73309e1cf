#!/usr/bin/env python3
"""Instructions per function of the Cortex-M7 replay image under QEMU (the per-stage figures of
check_budget.py do not split a stage). QEMU logs every translation block at translation (-d in_asm:
its instructions) and every execution (-d exec,nochain: its start and symbol); the executed blocks'
instructions are summed per symbol. The log grows ~100 MB per second of recording: use a short one.
Usage: m7_profile.py GEN ELF WORKDIR [SECONDS [TOP]]   (default 1 s, top 30; per frame = / frames)"""
import collections
import os
import re
import subprocess
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "target"))
import m7  # noqa: E402

TRACE = re.compile(r"Trace \d+: (0x[0-9a-f]+) \[[^\]]*\] ?(.*)")


def profile(log_path):
    size, per = {}, collections.Counter()
    pending, count, in_block = None, 0, False
    with open(log_path, errors="replace") as log:
        for line in log:
            if line.startswith("IN:"):
                in_block, count = True, 0
            elif in_block:
                if line.startswith("0x"):
                    count += 1
                elif not line.strip():
                    in_block, pending = False, count
            elif line.startswith("Trace"):
                m = TRACE.match(line)
                if not m:
                    continue
                if pending is not None:  # the block translated just before its first execution
                    size[m.group(1)], pending = pending, None
                per[m.group(2).strip()] += size.get(m.group(1), 0)
    return per


def main(argv):
    gen, elf, work = (os.path.abspath(a) for a in argv[1:4])
    seconds = argv[4] if len(argv) > 4 else "1.0"
    top = int(argv[5]) if len(argv) > 5 else 30
    m7.ensure_dir(work)
    subprocess.run([gen, "s.rec", "t.txt", seconds], check=True, cwd=work, stdout=subprocess.DEVNULL)
    log = os.path.join(work, "qemu.log")
    cmd = ["qemu-system-arm", "-machine", "mps2-an500", "-cpu", "cortex-m7", "-nographic", "-monitor", "none",
           "-serial", "none", "-semihosting-config", "enable=on,target=native,arg=replay,arg=s.rec,arg=out.bin",
           "-icount", "shift=%d,sleep=off" % m7.ICOUNT_SHIFT, "-d", "exec,nochain,in_asm", "-D", log,
           "-kernel", os.path.abspath(elf)]
    subprocess.run(cmd, check=True, cwd=work, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    per = profile(log)
    frames = round(float(seconds) * 4000)
    total = sum(per.values())
    print("%d instructions, %d frames" % (total, frames))
    for name, n in per.most_common(top):
        print("%12d %8.1f per frame  %s" % (n, n / frames, name))
    os.remove(log)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
