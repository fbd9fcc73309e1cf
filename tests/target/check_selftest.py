#!/usr/bin/env python3
"""ctest driver: boots the Cortex-M7 selftest image under QEMU mps2-an500 and checks its report:
exit status 0 via semihosting SYS_EXIT_EXTENDED, every PASS line present (FPU enabled in CPACR,
IEEE binary64 bit patterns, 10 SysTick 200 Hz interrupts), and the SysTick time stamp against the
-icount instruction clock: a loop of 2n+1 instructions must take (2n+1) * 2^S / 40 ticks (+-2).
Also checks with objdump that the image really contains double-precision FPU instructions.
Usage: check_selftest.py SELFTEST_ELF OBJDUMP"""
import re
import subprocess
import sys

import m7


def main(argv):
    elf, objdump = argv[1], argv[2]
    fails = []
    rc, out = m7.run_qemu(elf, ["selftest"], timeout_s=60)
    print(out.strip())
    if rc != 0:
        fails.append("exit status %d (expected 0)" % rc)
    for what in ["CPACR", "sqrt(2)", "1/3", "0.1*3", "1+2^-40", "sin(1)", "200 Hz SysTick interrupts 10"]:
        if not re.search(r"^PASS .*" + re.escape(what), out, re.M):
            fails.append("no PASS line for " + what)
    if "SELFTEST PASS" not in out:
        fails.append("no SELFTEST PASS")
    m = re.search(r"STAMP empty (\d+) loop_instructions (\d+) ticks (\d+)", out)
    if not m:
        fails.append("no STAMP line")
    else:
        n_instr, ticks = int(m.group(2)), int(m.group(3))
        expect = n_instr / m7.INSTR_PER_TICK
        print("stamp: %d instructions -> %d ticks, expected %.1f" % (n_instr, ticks, expect))
        if abs(ticks - expect) > 2 + 8 / m7.INSTR_PER_TICK:  # call/return and the stamp reads
            fails.append("SysTick stamp %d ticks for %d instructions, expected %.1f" %
                         (ticks, n_instr, expect))
    dis = subprocess.run([objdump, "-d", elf], stdout=subprocess.PIPE, check=True).stdout.decode()
    for insn in ["vsqrt.f64", "vdiv.f64", "vmul.f64"]:
        if insn not in dis:
            fails.append("image has no %s instruction (double-precision FPU not used)" % insn)
    for f in fails:
        print("FAIL", f)
    return 1 if fails else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
