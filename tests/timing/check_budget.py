#!/usr/bin/env python3
"""Timing budget of the 200 Hz cycle on the Cortex-M7 image (docs/timing.md).

Runs the replay image (app::Firmware on the replay board) under QEMU mps2-an500 with -icount shift=6
(deterministic: 64 ns of virtual time per executed instruction) on the recording of
rins-target-scenario (92 s: coarse and fine alignment, the rotation path with the self-calibration,
navigation), reads the image's per-mode, per-stage SysTick figures and converts them to instruction
counts. Fails when
  (a) the worst 200 Hz cycle (ISR + the background pass after it) of any mode exceeds the budget:
      10 % of the 5 ms cycle at 480 MHz = 240,000 cycles, i.e. 160,000 instructions at the assumed
      1.5 cycles per instruction (docs/timing.md; the figure at CPI 2.0 is printed as well),
  (c) ingest (the input stage's worst cycle / 20 frames) of any mode exceeds INPUT_BUDGET_PER_FRAME, or
  (b) the worst of any stage in any mode grows by more than 10 % (at least 20 instructions) over
      tests/timing/baseline.json ("mode.stage" keys; modes the run does not reach are not checked).

Usage: check_budget.py GEN ELF WORKDIR BASELINE.json [--expect-fail budget|growth|input]
                       [--update-baseline] [--report OUT.json] [--scenario-s S]
--expect-fail REASON inverts the verdict: exit 0 only if the check fails for that reason (used to
prove the test catches a deliberately slowed build). --scenario-s shortens the recording (default: the
whole scenario; the slowed builds use 10 s, coarse alignment only, to keep the test time small).
Also prints the image's static RAM (.data + .bss, arm-none-eabi-size), split into the replay's frame
buffers (the replay board with its RAM FIFO, the recording reader's work buffer) and the rest (the
firmware), against 128 KiB, and the stack reserve with its painted peak.
"""
import json
import os
import shutil
import subprocess
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "target"))
import m7  # noqa: E402

CYCLE_S = 5e-3
BUDGET_FRACTION = 0.10
M7_CLOCK_HZ = 480e6
C6748_CLOCK_HZ = 456e6
CPI_ASSUMED = 1.5
CPI_PESSIMISTIC = 2.0
BUDGET_CYCLES = BUDGET_FRACTION * CYCLE_S * M7_CLOCK_HZ          # 240,000
BUDGET_INSTRUCTIONS = BUDGET_CYCLES / CPI_ASSUMED                # 160,000
FIRMWARE_RAM_LIMIT = 128 * 1024  # static RAM of the firmware beside the frame buffers
# Static objects of the replay image that hold frames, not firmware state (targets/replay/replay.cpp).
REPLAY_BUFFER_SYMBOLS = ("g_board_mem", "g_rec_work")
# Ingest (the input stage: EMIF latch reader + front end) per 4 kHz frame, worst cycle / 20, every
# mode: the current worst (975, the synchronising first cycle; ~900 in steady state) with ~5 %
# margin. Issue 17's target is 300; the floor of the contract's per-frame work is above it (the
# CRC-32 of each frame alone is ~209 on the M7, 32 EMIF reads; docs/timing.md "Ingest floor").
INPUT_BUDGET_PER_FRAME = 1030
FRAMES_PER_CYCLE = 20
GROWTH_LIMIT = 1.10
SCENARIO_S = "92"


def measure(gen, elf, work, scenario_s):
    m7.ensure_dir(work)
    rec = os.path.join(work, "scenario_%ss.rec" % scenario_s)
    truth = os.path.join(work, "truth_%ss.txt" % scenario_s)
    out = os.path.join(work, os.path.basename(elf) + ".bin")
    subprocess.run([gen, rec, truth, scenario_s], check=True)
    rc, con = m7.run_qemu(elf, ["replay", rec, out], cwd=work)
    if rc != 0:
        print(con)
        raise SystemExit("FAIL: replay image exited with %d" % rc)
    _, s = m7.read_results(out)
    res = {"cycles": s["cycles"], "frames": s["frames"], "stack_peak_bytes": s["stack_peak_bytes"],
           "final_mode": s["final_mode"], "icount_shift": m7.ICOUNT_SHIFT, "modes": {}}
    for mode in m7.MODES:
        md = s["modes"][mode]
        if md["cycles"] == 0:
            continue
        r = {"cycles": md["cycles"]}
        for name in m7.STAGES:
            st = md[name]
            total = m7.ticks_to_instructions(st["total_ticks"])
            r[name] = {"worst_instructions": round(m7.ticks_to_instructions(st["worst_ticks"])),
                       "worst_at": st["worst_at"], "total_instructions": round(total),
                       "mean_instructions": round(total / md["cycles"])}
        res["modes"][mode] = r
    res["worst_cycle_instructions"] = max(r["cycle"]["worst_instructions"] for r in res["modes"].values())
    return res


def static_ram(elf):
    """.data + .bss of the image and the part in the replay's frame buffers (None without binutils)."""
    size, nm = shutil.which("arm-none-eabi-size"), shutil.which("arm-none-eabi-nm")
    if size is None or nm is None:
        return None
    sec = {}
    for line in subprocess.run([size, "-A", elf], check=True, capture_output=True, text=True).stdout.splitlines():
        f = line.split()
        if len(f) >= 2 and f[0].startswith(".") and f[1].isdigit():
            sec[f[0]] = int(f[1])
    buffers = 0
    for line in subprocess.run([nm, "-S", elf], check=True, capture_output=True, text=True).stdout.splitlines():
        f = line.split()
        if len(f) == 4 and f[2] in "bBdD" and any(s in f[3] for s in REPLAY_BUFFER_SYMBOLS):
            buffers += int(f[1], 16)
    data_bss = sec.get(".data", 0) + sec.get(".bss", 0)
    return {"data_bss_bytes": data_bss, "replay_buffer_bytes": buffers,
            "firmware_data_bss_bytes": data_bss - buffers, "stack_reserve_bytes": sec.get(".stack", 0)}


def verdict(res, baseline):
    """Returns a list of (reason, message) violations."""
    v = []
    for mode, r in res["modes"].items():
        worst = r["cycle"]["worst_instructions"]
        if worst > BUDGET_INSTRUCTIONS:
            v.append(("budget", "%s: worst 200 Hz cycle %d instructions > budget %d (%d %% of 5 ms at "
                      "480 MHz, CPI %.1f)" % (mode, worst, BUDGET_INSTRUCTIONS, round(100 * BUDGET_FRACTION),
                                              CPI_ASSUMED)))
        per_frame = r["input"]["worst_instructions"] / FRAMES_PER_CYCLE
        if per_frame > INPUT_BUDGET_PER_FRAME:
            v.append(("input", "%s: ingest %.0f instructions per frame (worst input stage / %d) > %d" %
                      (mode, per_frame, FRAMES_PER_CYCLE, INPUT_BUDGET_PER_FRAME)))
    for key, b in baseline.get("worst_instructions", {}).items():
        mode, _, name = key.partition(".")
        m = res["modes"].get(mode, {}).get(name, {}).get("worst_instructions")
        if m is None:
            continue
        # A stage whose baseline is tiny (< 200 instructions) may move by 20 instructions.
        limit = max(b * GROWTH_LIMIT, b + 20)
        if m > limit:
            v.append(("growth", "%s worst %d instructions > baseline %d + 10 %%" % (key, m, b)))
    return v


def print_table(res):
    modes = list(res["modes"])
    print("  worst / mean instructions per cycle, by mode (at ISR entry) and stage:")
    print("  %-12s" % "stage" + "".join("%24s" % ("%s (%d cycles)" % (m, res["modes"][m]["cycles"]))
                                         for m in modes))
    for name in m7.STAGES:
        print("  %-12s" % name + "".join("%24s" % ("%d / %d" % (res["modes"][m][name]["worst_instructions"],
                                                               res["modes"][m][name]["mean_instructions"]))
                                         for m in modes))


def main(argv):
    args = [a for a in argv[1:] if not a.startswith("--")]
    opts = argv[1:]
    gen, elf, work, base_path = args[:4]
    expect = opts[opts.index("--expect-fail") + 1] if "--expect-fail" in opts else None
    scenario_s = opts[opts.index("--scenario-s") + 1] if "--scenario-s" in opts else SCENARIO_S
    if "--scenario-s" in opts:
        args.remove(scenario_s)
    res = measure(gen, elf, work, scenario_s)
    print("timing (%s, -icount shift=%d, %d cycles, %d frames):" %
          (os.path.basename(elf), m7.ICOUNT_SHIFT, res["cycles"], res["frames"]))
    print_table(res)
    for mode, r in res["modes"].items():
        w = r["cycle"]["worst_instructions"]
        print("  worst cycle in %-8s %7d instructions (cycle %d) = %5.1f %% of the budget; mean %d" %
              (mode, w, r["cycle"]["worst_at"], 100.0 * w / BUDGET_INSTRUCTIONS, r["cycle"]["mean_instructions"]))
    print("  ingest per frame (worst input stage / %d): %s; budget %d" %
          (FRAMES_PER_CYCLE, ", ".join("%s %.0f" % (m, r["input"]["worst_instructions"] / FRAMES_PER_CYCLE)
                                       for m, r in res["modes"].items()), INPUT_BUDGET_PER_FRAME))
    worst = res["worst_cycle_instructions"]
    print("  worst cycle %d instructions = %.1f %% of the %d-instruction budget; at 480 MHz "
          "%.1f us = %.1f %% of 5 ms with CPI %.1f (%.1f %% with CPI %.1f); stack peak %d bytes" %
          (worst, 100.0 * worst / BUDGET_INSTRUCTIONS, BUDGET_INSTRUCTIONS,
           worst * CPI_ASSUMED / M7_CLOCK_HZ * 1e6,
           100.0 * worst * CPI_ASSUMED / M7_CLOCK_HZ / CYCLE_S, CPI_ASSUMED,
           100.0 * worst * CPI_PESSIMISTIC / M7_CLOCK_HZ / CYCLE_S, CPI_PESSIMISTIC,
           res["stack_peak_bytes"]))
    ram = static_ram(elf)
    if ram is not None:
        res["static_ram"] = ram
        print("  static RAM (.data + .bss) %d bytes: firmware %d bytes (%s 128 KiB), replay frame buffers "
              "(board FIFO, recording reader) %d bytes; stack reserve %d bytes, painted peak %d bytes" %
              (ram["data_bss_bytes"], ram["firmware_data_bss_bytes"],
               "<=" if ram["firmware_data_bss_bytes"] <= FIRMWARE_RAM_LIMIT else ">",
               ram["replay_buffer_bytes"], ram["stack_reserve_bytes"], res["stack_peak_bytes"]))
    if "--report" in opts:
        with open(opts[opts.index("--report") + 1], "w") as f:
            json.dump(res, f, indent=2)
    if "--update-baseline" in opts:
        base = {"comment": "worst per-mode, per-stage instruction counts of the Cortex-M7 replay "
                           "(app::Firmware on the replay board) under QEMU -icount "
                           "(tests/timing/check_budget.py --update-baseline); the timing test fails "
                           "when one grows > 10 % over these",
                "scenario_s": float(scenario_s),
                "worst_instructions": {"%s.%s" % (m, n): r[n]["worst_instructions"]
                                       for m, r in res["modes"].items() for n in m7.STAGES}}
        with open(base_path, "w") as f:
            json.dump(base, f, indent=2)
            f.write("\n")
        print("baseline written to", base_path)
        return 0
    baseline = json.load(open(base_path))
    v = verdict(res, baseline)
    for reason, msg in v:
        print("VIOLATION (%s): %s" % (reason, msg))
    if expect:
        if any(r == expect for r, _ in v):
            print("PASS: the check failed for the expected reason (%s)" % expect)
            return 0
        print("FAIL: expected a '%s' violation, got %s" % (expect, [r for r, _ in v] or "none"))
        return 1
    if v:
        print("FAIL: timing budget violated (update tests/timing/baseline.json with --update-baseline "
              "only when the growth is intended)")
        return 1
    print("PASS: within budget and baseline")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
