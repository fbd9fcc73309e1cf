"""Helpers of the Cortex-M7 target tests (tests/target, tests/timing): run an image under QEMU's
mps2-an500 with semihosting and a deterministic instruction clock, read the replay's binary records.

Clock: with `-icount shift=S,sleep=off` QEMU advances its virtual clock by exactly 2**S ns per
executed guest instruction, independent of the host's speed. The image's time stamps are SysTick ticks
of the 25 MHz CPU clock (40 ns), so instructions = ticks * 40 / 2**S. S = 6 (64 ns per instruction)
makes one tick 0.625 instructions: the counts are resolved to better than one instruction.
"""
import os
import struct
import subprocess

ICOUNT_SHIFT = 6
SYSCLK_HZ = 25_000_000
NS_PER_TICK = 1e9 / SYSCLK_HZ
INSTR_PER_TICK = NS_PER_TICK / (1 << ICOUNT_SHIFT)

STAGES = ["input", "comp", "mode_work", "selfcal_isr", "output", "isr", "background", "cycle"]
MODES = ["boot", "coarse", "fine", "selfcal", "nav", "fault"]
CALIB_FMT = "<8s 4I 34d 34d"
CALIB_SIZE = struct.calcsize(CALIB_FMT)
RESULT_FMT = "<4I d 4d 3d 3d 3d"
RESULT_SIZE = struct.calcsize(RESULT_FMT)
SUMMARY_HEAD_FMT = "<8s 17I 6I I"
SUMMARY_FIELDS = ["cycles", "frames", "bad_frames", "rejected_cycles", "stamp_overhead_ticks",
                  "stack_peak_bytes", "final_mode", "mode_changes", "selfcal_runs", "selfcal_finished",
                  "param_saves", "stages_done", "path_fault", "output_records", "motion_acks",
                  "overrun_late", "catchup_cycles"]
STAGE_FMT = "<2I Q"


def run_qemu(elf, semihost_args, timeout_s=600, cwd=None, shift=ICOUNT_SHIFT):
    """Runs elf; returns (exit status, semihosting console text)."""
    cfg = "enable=on,target=native"
    for a in semihost_args:
        if "," in a:
            raise ValueError("semihosting argument may not contain ',': " + a)
        cfg += ",arg=" + a
    cmd = ["qemu-system-arm", "-machine", "mps2-an500", "-cpu", "cortex-m7", "-nographic",
           "-monitor", "none", "-serial", "none", "-semihosting-config", cfg,
           "-icount", "shift=%d,sleep=off" % shift, "-kernel", os.path.abspath(elf)]
    p = subprocess.run(cmd, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                       timeout=timeout_s, check=False)
    return p.returncode, p.stdout.decode("utf-8", "replace")


def read_results(path):
    """Returns (list of result tuples, summary dict) of a replay output file. The summary has the
    calibration record under "calib" (None if the run did not write it), the per-mode per-stage
    timing under "modes" (mode -> stage -> worst_ticks / worst_at / total_ticks, and "cycles"), and
    per stage over all modes under "stages"."""
    data = open(path, "rb").read()
    head = struct.calcsize(SUMMARY_HEAD_FMT)
    stage = struct.calcsize(STAGE_FMT)
    sum_size = head + stage * len(STAGES) * len(MODES)
    calib = None
    body = len(data) - sum_size
    if body >= CALIB_SIZE and (body - CALIB_SIZE) % RESULT_SIZE == 0 and \
            data[body - CALIB_SIZE:body - CALIB_SIZE + 8] == b"RINSCAL1":
        c = struct.unpack_from(CALIB_FMT, data, body - CALIB_SIZE)
        calib = {"epochs": c[1], "updates": c[2], "gated": c[3], "recoveries": c[4],
                 "value": list(c[5:39]), "sigma": list(c[39:73])}
        body -= CALIB_SIZE
    if body < 0 or body % RESULT_SIZE != 0:
        raise ValueError("%s: %d bytes is not n * %d (+ %d) + %d" %
                         (path, len(data), RESULT_SIZE, CALIB_SIZE, sum_size))
    n = body // RESULT_SIZE
    recs = [struct.unpack_from(RESULT_FMT, data, i * RESULT_SIZE) for i in range(n)]
    s = data[len(data) - sum_size:]
    h = struct.unpack_from(SUMMARY_HEAD_FMT, s)
    if h[0] != b"RINSSUM2":
        raise ValueError("%s: bad summary magic %r" % (path, h[0]))
    summary = dict(zip(SUMMARY_FIELDS, h[1:1 + len(SUMMARY_FIELDS)]))
    mode_cycles = h[1 + len(SUMMARY_FIELDS):1 + len(SUMMARY_FIELDS) + len(MODES)]
    modes = {}
    stages = {n: {"worst_ticks": 0, "worst_at": 0, "total_ticks": 0} for n in STAGES}
    for m, mname in enumerate(MODES):
        modes[mname] = {"cycles": mode_cycles[m]}
        for i, name in enumerate(STAGES):
            worst, at, total = struct.unpack_from(STAGE_FMT, s, head + (m * len(STAGES) + i) * stage)
            modes[mname][name] = {"worst_ticks": worst, "worst_at": at, "total_ticks": total}
            a = stages[name]
            if worst > a["worst_ticks"]:
                a["worst_ticks"], a["worst_at"] = worst, at
            a["total_ticks"] += total
    summary.update({"calib": calib, "modes": modes, "stages": stages})
    return recs, summary


def ticks_to_instructions(ticks, shift=ICOUNT_SHIFT):
    return ticks * NS_PER_TICK / (1 << shift)


def ensure_dir(path):
    os.makedirs(path, exist_ok=True)
    return path
