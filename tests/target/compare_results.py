#!/usr/bin/env python3
"""QEMU-vs-host agreement of the target replay (app::Firmware on the hal/replay board), and truth
checks of its alignment, rotation path, navigation and self-calibration.

Usage: compare_results.py HOST.bin M7.bin TRUTH.txt|- [--control CONTROL.bin] [--bad-frames N]

HOST.bin: the host build of the replay with the target's arithmetic (same sources, -ffp-contract=off,
scalar Eigen). M7.bin: the Cortex-M7 image under QEMU. CONTROL.bin: a second host build that differs
from HOST only in legal floating-point rounding (SSE2 Eigen: another summation order).

1. Exact: cycle count, per-cycle firmware cycle counter / mode / bridged samples / invalid cycles /
   time stamp, frame and bad-frame counts, the firmware's end state (mode, mode changes, path stages
   done, path fault, self-calibration runs and completion, parameter saves, output records, motion
   acks, overruns), filter epochs / scalar updates / gated innovations / recoveries.
2. Floating point. The runs are not bit-exact and cannot be: newlib's (fdlibm) and glibc's
   sin/cos/atan2/asin are both faithful but differ in the last bit for some arguments, and the
   closed-loop 43-state filter amplifies any rounding difference in its first seconds (huge prior
   covariance against 1e-5 m/s measurements: 1e-16 grows to ~1e-6 in q within ~2 s, then stays).
   The control run shows the same amplification between two host builds. Tolerances:
     alignment cycles (coarse, fine) and the first 40 cycles of the self-calibration (before its
       first feedback acts): q, lat, lon 1e-15, v 1e-13 m/s, h 1e-12 m, increment sums 1e-18 rad,
       i.e. a few ulp: the computations are identical;
     every cycle, absolute caps far below the navigation accuracy: q 1e-5, v 1e-4 m/s,
       lat/lon 1e-10 rad (0.6 mm), h 1e-9 m, increment sums 1e-8 rad, raised to 10x the control's
       difference of the field where that is larger;
     calibration estimates and sigmas: |host - m7| <= max(0.05 sigma, 10x the control's);
     with --control: the worst host-vs-m7 difference (over all nav fields, relative to the
       control's difference of that field, and over the calibration in sigma) is at most 100x the
       control's: the target differs from the host like another legal rounding does, not more.
3. Truth (TRUTH.txt from rins-target-scenario): the mode machine's transitions at the configured
   times (coarse -> fine at coarse_s, fine -> selfcal at coarse_s + fine_s, selfcal -> nav at the
   path's end, each within three cycles); with the whole path recorded: every stage acknowledged and
   completed, no path fault, the self-calibration completed and its result stored once;
   |v| < 1e-3 m/s and horizontal position error < 0.05 m (static base), attitude error < 1e-2 rad
   (once coarse alignment has solved) at the last cycle; every calibrated parameter within 5 sigma of the truth, and the excited ones
   (gyro.scale.x by the outer-axis turn, accel.scale.z by gravity) within 3 sigma with sigma < 5 ppm.
"""
import math
import sys

import m7

NAMES = ["cycle", "mode", "bridged", "invalid", "t_s", "q.w", "q.x", "q.y", "q.z", "v.e",
         "v.n", "v.u", "lat", "lon", "h", "dth.x", "dth.y", "dth.z"]
FLOOR = [0, 0, 0, 0, 0.0, 1e-15, 1e-15, 1e-15, 1e-15, 1e-13, 1e-13, 1e-13, 1e-15, 1e-15, 1e-12,
         1e-18, 1e-18, 1e-18]
CAP = [0, 0, 0, 0, 0.0, 1e-5, 1e-5, 1e-5, 1e-5, 1e-4, 1e-4, 1e-4, 1e-10, 1e-10, 1e-9,
       1e-8, 1e-8, 1e-8]
EARLY_CYCLES = 40  # self-calibration cycles compared at the few-ulp floor
MODE_COARSE, MODE_FINE, MODE_SELFCAL, MODE_NAV = 1, 2, 3, 4
END_STATE = ["final_mode", "mode_changes", "selfcal_runs", "selfcal_finished", "param_saves",
             "stages_done", "path_fault", "output_records", "motion_acks", "overrun_late",
             "catchup_cycles"]
CONTROL_FACTOR = 100.0
CAP_CONTROL_FACTOR = 10.0
CAL_ABS_SIGMA = 0.05


def quat_angle(a, b):
    """Rotation angle of conj(a) * b for unit quaternions (w, x, y, z); atan2 form, accurate for
    small angles (acos of the dot product is not)."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    w = aw * bw + ax * bx + ay * by + az * bz
    x = aw * bx - ax * bw - ay * bz + az * by
    y = aw * by + ax * bz - ay * bw - az * bx
    z = aw * bz - ax * by + ay * bx - az * bw
    return 2.0 * math.atan2(math.sqrt(x * x + y * y + z * z), abs(w))


def field_maxdiff(a_recs, b_recs):
    md = [0.0] * len(NAMES)
    for a, b in zip(a_recs, b_recs):
        for i in range(4, len(NAMES)):
            md[i] = max(md[i], abs(a[i] - b[i]))
    return md


def check_timeline(recs, summ, truth):
    """The mode machine against the configured timeline, and the path's end state."""
    fails = []
    cycle_s = 0.005
    coarse_s, fine_s, path_s = truth["coarse_s"][0], truth["fine_s"][0], truth["path_duration_s"][0]
    first = {}
    prev = None
    for r in recs:
        if prev is not None and r[1] < prev:
            fails.append("mode went back from %d to %d at t = %.3f s" % (prev, r[1], r[4]))
        prev = r[1]
        first.setdefault(r[1], r[4])
    expect = [(MODE_FINE, coarse_s), (MODE_SELFCAL, coarse_s + fine_s),
              (MODE_NAV, coarse_s + fine_s + path_s)]
    t_last = recs[-1][4]
    for mode, t in expect:
        if t_last < t + cycle_s:
            if mode in first:
                fails.append("mode %d entered at %.3f s, before its time %.3f s" % (mode, first[mode], t))
            continue
        t0 = first.get(mode)
        print("mode %d entered at t = %s s (configured %.3f s)" % (mode, t0, t))
        # The alignment modes switch in the first cycle whose end is at or after the configured
        # time; the path is seen finished by the scheduler pass after its duration has elapsed
        # (one cycle, two with the rounding of t - t_start), the mode switches in the next cycle.
        if t0 is None or not t <= t0 <= t + 3 * cycle_s + 1e-9:
            fails.append("mode %d entered at %s s, configured %.3f s" % (mode, t0, t))
    n_stages = int(truth["n_stages"][0])
    if t_last >= coarse_s + fine_s + path_s + 2 * cycle_s:
        want = {"stages_done": n_stages, "path_fault": 0, "selfcal_runs": 1, "selfcal_finished": 1,
                "param_saves": 1, "final_mode": MODE_NAV}
        for k, v in want.items():
            if summ[k] != v:
                fails.append("%s = %d, expected %d (whole path recorded)" % (k, summ[k], v))
        if summ["motion_acks"] < n_stages:
            fails.append("motion responder acked %d stage commands for %d stages" %
                         (summ["motion_acks"], n_stages))
        print("path: %d stages done, %d acks, fault %d; self-calibration finished %d, %d parameter "
              "saves; %d output records" % (summ["stages_done"], summ["motion_acks"], summ["path_fault"],
                                           summ["selfcal_finished"], summ["param_saves"],
                                           summ["output_records"]))
    # One output record per 200 cycles (output_decimation) after the first.
    if abs(summ["output_records"] - summ["cycles"] // 200) > 1:
        fails.append("%d output records for %d cycles (1 per 200 expected)" %
                     (summ["output_records"], summ["cycles"]))
    return fails


def main(argv):
    if len(argv) < 4:
        print(__doc__)
        return 2
    bad_expected = int(argv[argv.index("--bad-frames") + 1]) if "--bad-frames" in argv else 0
    host, hs = m7.read_results(argv[1])
    tgt, ts = m7.read_results(argv[2])
    ctl, cs = (m7.read_results(argv[argv.index("--control") + 1]) if "--control" in argv
               else (None, None))
    truth = {}
    if argv[3] != "-":  # "-": no truth file (a rins-emu recording): agreement checks only
        for line in open(argv[3]):
            k, *v = line.split()
            truth[k] = [float(x) for x in v]
    fails = []
    if len(host) != len(tgt) or hs["cycles"] != ts["cycles"] or len(host) == 0:
        fails.append("cycle counts differ or zero: host %d/%d, m7 %d/%d" %
                     (len(host), hs["cycles"], len(tgt), ts["cycles"]))
    for k in ["frames", "bad_frames", "rejected_cycles"] + END_STATE:
        if hs[k] != ts[k]:
            fails.append("%s differs: host %d m7 %d" % (k, hs[k], ts[k]))
    if ts["bad_frames"] != bad_expected:
        fails.append("bad_frames %d, expected %d" % (ts["bad_frames"], bad_expected))
    if tgt and bad_expected and tgt[-1][2] < bad_expected:
        fails.append("%d samples bridged for %d bad frames" % (tgt[-1][2], bad_expected))
    if ts["rejected_cycles"] != 0:
        fails.append("%d cycles rejected by the mechanization" % ts["rejected_cycles"])

    ctl_md = field_maxdiff(host, ctl) if ctl else [0.0] * len(NAMES)
    maxdiff = [0.0] * len(NAMES)
    exact = 0
    n_selfcal = 0
    for a, b in zip(host, tgt):
        exact += a == b
        n_selfcal += a[1] == MODE_SELFCAL
        early = a[1] in (MODE_COARSE, MODE_FINE) or (a[1] == MODE_SELFCAL and n_selfcal <= EARLY_CYCLES)
        for i in range(4):
            if a[i] != b[i]:
                fails.append("record %d: %s host %d m7 %d" % (a[0], NAMES[i], a[i], b[i]))
        for i in range(4, len(NAMES)):
            d = abs(a[i] - b[i])
            maxdiff[i] = max(maxdiff[i], d)
            t = FLOOR[i] if early else max(CAP[i], CAP_CONTROL_FACTOR * ctl_md[i])
            if not d <= t:
                fails.append("cycle %d: %s host %.17g m7 %.17g (|diff| %.3g > %.3g)" %
                             (a[0], NAMES[i], a[i], b[i], d, t))
    print("agreement: %d cycles, %d bit-exact; max |host - m7|: %s" %
          (len(host), exact, ", ".join("%s %.3g" % (n, d) for n, d in zip(NAMES[4:], maxdiff[4:]))))
    if ctl:
        print("control:   max |host - host(SSE2)|: %s" %
              ", ".join("%s %.3g" % (n, d) for n, d in zip(NAMES[4:], ctl_md[4:])))
        ratios = [maxdiff[i] / max(ctl_md[i], FLOOR[i]) for i in range(5, len(NAMES))]
        print("           worst (host - m7) / (host - control) over the fields: %.1f" % max(ratios))
        if max(ratios) > CONTROL_FACTOR:
            fails.append("host-vs-m7 differences are %.1f x the control's (> %.0f)" %
                         (max(ratios), CONTROL_FACTOR))

    hc, tc = hs["calib"], ts["calib"]
    cc = cs["calib"] if cs else None
    if hc is None or tc is None:
        fails.append("calibration record missing (host %s, m7 %s)" % (hc is not None, tc is not None))
    elif ts["selfcal_runs"] == 0:
        if tc["epochs"] != 0 or n_selfcal != 0:
            fails.append("no self-calibration run, but %d epochs / %d self-calibration cycles" %
                         (tc["epochs"], n_selfcal))
        print("calibration: not run (no rotation path in this recording)")
    else:
        for k in ("epochs", "updates", "gated", "recoveries"):
            if hc[k] != tc[k]:
                fails.append("calib %s differs: host %d m7 %d" % (k, hc[k], tc[k]))
        worst_v = worst_s = worst_c = 0.0
        worst_ctl_sigma = 0.0
        if cc:
            worst_ctl_sigma = max(abs(hc[k][i] - cc[k][i]) / hc["sigma"][i]
                                  for i in range(34) for k in ("value", "sigma"))
        for i in range(34):
            sig = hc["sigma"][i]
            for key in ("value", "sigma"):
                d = abs(hc[key][i] - tc[key][i]) / sig
                c = abs(hc[key][i] - cc[key][i]) / sig if cc else 0.0
                worst_c = max(worst_c, c)
                if key == "value":
                    worst_v = max(worst_v, d)
                else:
                    worst_s = max(worst_s, d)
                lim = max(CAL_ABS_SIGMA, CAP_CONTROL_FACTOR * worst_ctl_sigma)
                if not d <= lim:
                    fails.append("calib parameter %d %s: host %.17g m7 %.17g (%.3g sigma > %.3g)" %
                                 (i, key, hc[key][i], tc[key][i], d, lim))
        if cc and max(worst_v, worst_s) > CONTROL_FACTOR * max(worst_c, 1e-12):
            fails.append("calibration host-vs-m7 %.3g sigma is > %.0f x the control's %.3g sigma" %
                         (max(worst_v, worst_s), CONTROL_FACTOR, worst_c))
        print("calibration: %d epochs, %d scalar updates; max |host - m7| = %.3g sigma (estimates), "
              "%.3g sigma (sigmas); control %.3g sigma" %
              (tc["epochs"], tc["updates"], worst_v, worst_s, worst_c))
        if tc["epochs"] < n_selfcal // 20 - 2 or tc["updates"] == 0:
            fails.append("filter ran %d epochs / %d updates for %d self-calibration cycles" %
                         (tc["epochs"], tc["updates"], n_selfcal))
        tv = truth.get("params_si")
        if tv:
            zs = [(tc["value"][i] - tv[i]) / tc["sigma"][i] for i in range(34)]
            worst = max(range(34), key=lambda i: abs(zs[i]))
            print("calibration vs truth: worst %.2f sigma (parameter %d); gyro.scale.x %.2f ppm "
                  "(truth %.2f, sigma %.2f), accel.scale.z %.2f ppm (truth %.2f, sigma %.2f)" %
                  (zs[worst], worst, tc["value"][3] * 1e6, tv[3] * 1e6, tc["sigma"][3] * 1e6,
                   tc["value"][14] * 1e6, tv[14] * 1e6, tc["sigma"][14] * 1e6))
            if abs(zs[worst]) > 5.0:
                fails.append("parameter %d is %.2f sigma from the truth" % (worst, zs[worst]))
            if ts["selfcal_finished"]:  # the excitation needs the outer-axis turn
                for i in (3, 14):
                    if abs(zs[i]) > 3.0 or tc["sigma"][i] > 5e-6:
                        fails.append("parameter %d: %.3g +- %.3g, truth %.3g" %
                                     (i, tc["value"][i], tc["sigma"][i], tv[i]))
    if tgt and truth:
        fails += check_timeline(tgt, ts, truth)
        last = tgt[-1]
        q_err = quat_angle(truth["q_b_n"], last[5:9])
        v = math.sqrt(sum(x * x for x in last[9:12]))
        r = 6.37e6
        dn = (last[12] - truth["lat_rad"][0]) * r
        de = (last[13] - truth["lon_rad"][0]) * r * math.cos(truth["lat_rad"][0])
        pos = math.hypot(dn, de)
        print("truth at t = %.4f s: attitude error %.3e rad, |v| %.3e m/s, horizontal position "
              "error %.3e m" % (last[4], q_err, v, pos))
        if abs(last[4] - truth["t_s"][0]) > 1e-9:
            fails.append("last cycle time %.9f != truth time %.9f" % (last[4], truth["t_s"][0]))
        if last[1] >= MODE_FINE and not q_err < 1e-2:  # no attitude before the coarse solution
            fails.append("attitude error %.3e rad >= 1e-2" % q_err)
        if not v < 1e-3:
            fails.append("|v| %.3e m/s >= 1e-3" % v)
        if not pos < 0.05:
            fails.append("position error %.3e m >= 0.05" % pos)
    for f in fails[:20]:
        print("FAIL", f)
    if len(fails) > 20:
        print("FAIL ... %d more" % (len(fails) - 20))
    return 1 if fails else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
