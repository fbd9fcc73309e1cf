#!/usr/bin/env python3
"""Timing budget of the 200 Hz cycle on the Cortex-M7 image (docs/timing.md).

Runs the replay image under QEMU mps2-an500 with -icount shift=6 (deterministic: 64 ns of virtual
time per executed instruction) on the 60 s recording, reads the per-stage SysTick figures of the
image's summary and converts them to instruction counts. Fails when
  (a) the worst 200 Hz cycle exceeds the budget: 25 % of the 5 ms cycle at 480 MHz = 600,000 cycles,
      i.e. 400,000 instructions at the assumed 1.5 cycles per instruction (docs/timing.md: FP64-heavy
      code on a Cortex-M7 with code/data in TCM; the figure at CPI 2.0 is printed as well), or
  (b) the worst cycle or any stage's worst grows by more than 10 % over tests/timing/baseline.json.

Usage: check_budget.py GEN ELF WORKDIR BASELINE.json [--expect-fail budget|growth]
                       [--update-baseline] [--report OUT.json] [--scenario-s S]
--expect-fail REASON inverts the verdict: exit 0 only if the check fails for that reason (used to
prove the test catches a deliberately slowed build). --scenario-s shortens the recording (default 60 s;
the slowed builds use 10 s to keep the test time small).
"""
import json
import os
import subprocess
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "target"))
import m7  # noqa: E402

CYCLE_S = 5e-3
BUDGET_FRACTION = 0.25
M7_CLOCK_HZ = 480e6
C6748_CLOCK_HZ = 456e6
CPI_ASSUMED = 1.5
CPI_PESSIMISTIC = 2.0
BUDGET_CYCLES = BUDGET_FRACTION * CYCLE_S * M7_CLOCK_HZ          # 600,000
BUDGET_INSTRUCTIONS = BUDGET_CYCLES / CPI_ASSUMED                # 400,000
GROWTH_LIMIT = 1.10
SCENARIO_S = "60"


def measure(gen, elf, work, scenario_s):
    m7.ensure_dir(work)
    rec = os.path.join(work, "scenario_%ss.rec" % scenario_s)
    truth = os.path.join(work, "truth_%ss.txt" % scenario_s)
    out = os.path.join(work, os.path.basename(elf) + ".bin")
    if not os.path.exists(rec):
        subprocess.run([gen, rec, truth, scenario_s], check=True)
    rc, con = m7.run_qemu(elf, ["replay", rec, out], cwd=work)
    if rc != 0:
        print(con)
        raise SystemExit("FAIL: replay image exited with %d" % rc)
    _, s = m7.read_results(out)
    res = {"cycles": s["cycles"] + 1, "frames": s["frames"], "stack_peak_bytes": s["stack_peak_bytes"],
           "icount_shift": m7.ICOUNT_SHIFT, "stages": {}}
    for name, st in s["stages"].items():
        res["stages"][name] = {
            "worst_instructions": round(m7.ticks_to_instructions(st["worst_ticks"])),
            "worst_at": st["worst_at"],
            "total_instructions": round(m7.ticks_to_instructions(st["total_ticks"])),
        }
    fr = res["stages"]["frame"]
    fr["mean_instructions"] = fr["total_instructions"] / max(1, res["frames"])
    cyc = res["stages"]["cycle"]
    cyc["mean_instructions"] = cyc["total_instructions"] / max(1, res["cycles"])
    return res


def verdict(res, baseline):
    """Returns a list of (reason, message) violations."""
    v = []
    worst = res["stages"]["cycle"]["worst_instructions"]
    if worst > BUDGET_INSTRUCTIONS:
        v.append(("budget", "worst 200 Hz cycle %d instructions > budget %d (25 %% of 5 ms at "
                  "480 MHz, CPI %.1f)" % (worst, BUDGET_INSTRUCTIONS, CPI_ASSUMED)))
    for name, b in baseline.get("worst_instructions", {}).items():
        m = res["stages"].get(name, {}).get("worst_instructions")
        if m is None:
            continue
        # A stage whose baseline is tiny (< 200 instructions) may move by 20 instructions.
        limit = max(b * GROWTH_LIMIT, b + 20)
        if m > limit:
            v.append(("growth", "stage %s worst %d instructions > baseline %d + 10 %%" % (name, m, b)))
    return v


def main(argv):
    args = [a for a in argv[1:] if not a.startswith("--")]
    opts = argv[1:]
    gen, elf, work, base_path = args[:4]
    expect = opts[opts.index("--expect-fail") + 1] if "--expect-fail" in opts else None
    scenario_s = opts[opts.index("--scenario-s") + 1] if "--scenario-s" in opts else SCENARIO_S
    if "--scenario-s" in opts:
        args.remove(scenario_s)
    res = measure(gen, elf, work, scenario_s)
    st = res["stages"]
    print("timing (%s, -icount shift=%d, %d cycles, %d frames):" %
          (os.path.basename(elf), m7.ICOUNT_SHIFT, res["cycles"], res["frames"]))
    for name in m7.STAGES:
        s = st[name]
        print("  %-7s worst %8d instr (at %d)  total %11d instr" %
              (name, s["worst_instructions"], s["worst_at"], s["total_instructions"]))
    worst = st["cycle"]["worst_instructions"]
    print("  worst cycle %d instructions = %.1f %% of the %d-instruction budget; at 480 MHz "
          "%.1f us = %.1f %% of 5 ms with CPI %.1f (%.1f %% with CPI %.1f); mean cycle %.0f "
          "instructions; per-frame ingest mean %.1f, worst-cycle mean %d instructions; stack peak "
          "%d bytes" %
          (worst, 100.0 * worst / BUDGET_INSTRUCTIONS, BUDGET_INSTRUCTIONS,
           worst * CPI_ASSUMED / M7_CLOCK_HZ * 1e6,
           100.0 * worst * CPI_ASSUMED / M7_CLOCK_HZ / CYCLE_S, CPI_ASSUMED,
           100.0 * worst * CPI_PESSIMISTIC / M7_CLOCK_HZ / CYCLE_S, CPI_PESSIMISTIC,
           st["cycle"]["mean_instructions"], st["frame"]["mean_instructions"],
           st["frame"]["worst_instructions"], res["stack_peak_bytes"]))
    if "--report" in opts:
        with open(opts[opts.index("--report") + 1], "w") as f:
            json.dump(res, f, indent=2)
    if "--update-baseline" in opts:
        base = {"comment": "worst per-stage instruction counts of the Cortex-M7 replay under QEMU "
                           "-icount (tests/timing/check_budget.py --update-baseline); the timing "
                           "test fails when a stage grows > 10 % over these",
                "scenario_s": float(SCENARIO_S),
                "worst_instructions": {n: st[n]["worst_instructions"] for n in m7.STAGES}}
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
