#!/usr/bin/env python3
"""Navigation across a duplicated and a swapped recording block (docs/firmware.md "Front end"): the
velocity after the damage stays within a bound derived from the sensors of the run of the clean
recording, and fewer than 1 % of the cycles are invalid.

Usage: bridge_velocity.py RINS_EMU SCENARIO WORKDIR

A duplicated block stalls the frame stream for one block (N = 256 samples, 64 ms); a swapped pair
runs ahead by one block, then stalls while the late block is dropped. The front end holds the last
PIGA rate over a stall (mean of >= 20 samples) and pays a forward jump's pulses out during the stall
that follows; the FOG holds its last good count. On the static base of SCENARIO the velocity error
that leaves vs the clean run is, per axis:
  PIGA held rate:  quantisation N / 20 pulses x lsb_v, noise N x sigma_dv / sqrt(20),
                   sigma_dv = VRW sqrt(Ts) per sample
  data not yet consumed at the end (64 ms behind): 1 pulse + sqrt(N) sigma_dv
  FOG hold: up to 1 count per held sample, N x lsb_theta of tilt, g N lsb_theta t_after in the
                   horizontal velocity (t_after: from the damage to the end)
  time: the stall's N held samples are integrated time the recording does not have, so at a given
                   time stamp the damaged run is N Ts ahead of the clean one: |dv/dt| N Ts, with
                   dv/dt the clean run's own velocity change (its drift on the static base)
The test allows 3x the sum of the first three plus the time term (1.1 mm/s for short-static); without
the hold the vertical velocity is off by g x 64 ms = 0.63 m/s.
"""
import bisect
import csv
import json
import math
import os
import subprocess
import sys
import tomllib

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import damage_corpus as dc  # noqa: E402  (the corpus' block edits)

DURATION_S = 130.0  # coarse 60 s + fine 60 s + 10 s of navigation
DAMAGE_T_S = 125.0  # in navigation
SEED = "11"
N = dc.PER_BLOCK
TS = 250e-6
G = 9.79


COLS = ("vE_mps", "vN_mps", "vU_mps")


def nav_rows(path):
    """(t_s, (vE, vN, vU)) per row of nav.csv."""
    with open(path) as f:
        return [(float(r["t_s"]), tuple(float(r[k]) for k in COLS)) for r in csv.DictReader(f)]


def at(rows, t):
    """The velocity of rows (200 Hz, sorted) linearly interpolated at t (after the damage the cycle
    times of a damaged run are shifted by a fraction of a cycle against the clean run's)."""
    i = bisect.bisect_left([r[0] for r in rows], t)
    if i == 0 or i >= len(rows):
        return None
    (t0, v0), (t1, v1) = rows[i - 1], rows[i]
    w = (t - t0) / (t1 - t0)
    return tuple(a + w * (b - a) for a, b in zip(v0, v1))


def drift_mps2(rows, t_from):
    """Largest |dv/dt| of the clean run over 1 s steps after t_from, any axis."""
    pts = [r for r in rows[::200] if r[0] >= t_from]
    return max(abs(b[1][k] - a[1][k]) / (b[0] - a[0]) for a, b in zip(pts, pts[1:]) for k in range(3))


def bound_mps(scenario, drift):
    s = tomllib.load(open(scenario, "rb"))
    noise, board = s.get("noise", {}), s.get("board", {})
    vrw = noise.get("accel.vrw", 2.0) * 1e-6 * G           # m/s^2/sqrt(Hz)
    lsb_v = board.get("piga_lsb_mps", 1e-5)                   # m/s per pulse
    lsb_th = board.get("fog_lsb_arcsec", 0.001) * math.pi / 180 / 3600  # rad per count
    sigma_dv = vrw * math.sqrt(TS)
    t_after = DURATION_S - DAMAGE_T_S
    piga = N / 20 * lsb_v + N * sigma_dv / math.sqrt(20) + lsb_v + math.sqrt(N) * sigma_dv
    fog = G * N * lsb_th * t_after
    return 3.0 * (piga + fog) + drift * N * TS


def run(emu, scenario, rec, out):
    p = subprocess.run([emu, "run", "--scenario", scenario, "--recording", rec, "--out", out, "--rate-hz", "200",
                        "--quiet"],
                       capture_output=True, text=True)
    return p.returncode, p.stderr.strip()


def main():
    emu, scenario, work = sys.argv[1:4]
    os.makedirs(work, exist_ok=True)
    clean_path = os.path.join(work, "clean.rec")
    subprocess.run([emu, "generate", "--scenario", scenario, "--out", clean_path, "--duration-s", str(DURATION_S),
                    "--seed", SEED, "--quiet"], check=True)
    clean = open(clean_path, "rb").read()
    rc, msg = run(emu, scenario, clean_path, os.path.join(work, "out-clean"))
    if rc != 0:
        raise SystemExit(f"clean run: exit {rc}: {msg}")
    ref = nav_rows(os.path.join(work, "out-clean", "nav.csv"))
    limit = bound_mps(scenario, drift_mps2(ref, DAMAGE_T_S))
    block = int(DAMAGE_T_S / (N * TS))
    fails = []
    for kind in ("dup_block", "swap_blocks"):
        path = os.path.join(work, kind + ".rec")
        with open(path, "wb") as f:
            f.write(dc.apply(kind, block, 1, 0, "0", clean))
        out = os.path.join(work, "out-" + kind)
        rc, msg = run(emu, scenario, path, out)
        if rc != 3:
            fails.append(f"{kind}: exit {rc} (expected 3, damaged input): {msg}")
            continue
        rows = nav_rows(os.path.join(out, "nav.csv"))
        worst, n = 0.0, 0
        for t, v in rows:
            c = at(ref, t) if t >= DAMAGE_T_S + 1.0 else None
            if c is None:
                continue
            n += 1
            worst = max(worst, max(abs(a - b) for a, b in zip(v, c)))
        if n < 100 * (DURATION_S - DAMAGE_T_S - 2.0):
            fails.append(f"{kind}: only {n} rows after the damage to compare")
        c = json.load(open(os.path.join(out, "counters.json")))
        inv, cyc = c["loop"]["invalid_cycles"], c["loop"]["cycles"]
        # Counted: a duplicate adds one block of time that no data cover; a swapped pair adds none
        # (the early block's credit fills the stall of the late one). Within one cycle (20 samples).
        ext = c["front_end"]["extrapolated_samples"]
        expect_ext = N if kind == "dup_block" else 0
        if abs(ext - expect_ext) > 20:
            fails.append(f"{kind}: front_end.extrapolated_samples {ext}, expected {expect_ext} +- 20")
        print(f"{kind} at block {block} (t = {DAMAGE_T_S} s): max |dv| vs clean after it {worst * 1e3:.3f} mm/s "
              f"(bound {limit * 1e3:.3f} mm/s), {inv} of {cyc} cycles invalid, {ext} samples extrapolated")
        if not worst < limit:
            fails.append(f"{kind}: velocity differs by {worst:.6f} m/s (bound {limit:.6f} m/s)")
        if not inv < 0.01 * cyc:
            fails.append(f"{kind}: {inv} of {cyc} cycles invalid (>= 1 %)")
    for f in fails:
        print("FAIL " + f)
    sys.exit(1 if fails else 0)


if __name__ == "__main__":
    main()
