#!/usr/bin/env python3
"""QEMU-vs-host agreement of the target replay, and a truth check of the navigation result.

Usage: compare_results.py HOST.bin M7.bin TRUTH.txt [--bad-frames N]

1. Both runs must have the same cycle count, status and missing-sample count per cycle, and the same
   frame/bad-frame counts.
2. Every floating-point result (attitude quaternion, velocity, position, increment sums) of every
   cycle must agree. Both builds compile the same sources with -ffp-contract=off (no fused
   multiply-add; the x86-64 host has none in its baseline ISA) and scalar Eigen (EIGEN_DONT_VECTORIZE
   on the host: the Cortex-M7 has no SIMD, and SSE2 packet code sums products in another order).
   What remains is libm: newlib's (fdlibm) and glibc's sin/cos/atan2/asin are both faithful but not
   always correctly rounded, so they can differ in the last bit (the earth model and the attitude
   update call them every cycle). Measured on the 60 s scenario: first cycles differ by ~1e-16 m/s
   in v; the differences grow with the number of cycles and during the turntable rotations (the
   20-sample coning/sculling sums have coefficients up to ~14 and cancel) to ~4e-9 m/s in v,
   ~5e-15 in q and ~1e-14 rad in lat/lon after 60 s. Tolerances (absolute, ~25x the measured
   values, still far below anything a porting bug - wrong type, packing, FPU mode - produces):
     all cycles:         q 1e-12, v 1e-7 m/s, lat/lon 1e-12 rad, h 1e-9 m;
     cycles 1..100:      q 1e-15, v 1e-13 m/s (before the growth);
     exact:              cycle, status, bridged samples, t_s, increment sums (integer-derived).
   The report states how many cycles were bit-exact.
3. Truth: after the whole scenario the attitude error (angle of q_true^-1 q_nav) must be below
   2e-6 rad (FOG LSB 1e-7 rad, exact increments, known initial attitude; an earth-rate sign error or a
   lost FOG delay would give > 1e-3 rad), |v| < 5e-3 m/s and the horizontal position error < 0.5 m.
"""
import math
import sys

import m7



def quat_angle(a, b):
    """Rotation angle of conj(a) * b for unit quaternions (w, x, y, z); atan2 form, accurate for
    small angles (acos of the dot product is not)."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    # conj(a) * b
    w = aw * bw + ax * bx + ay * by + az * bz
    x = aw * bx - ax * bw - ay * bz + az * by
    y = aw * by + ax * bz - ay * bw - az * bx
    z = aw * bz - ax * by + ay * bx - az * bw
    return 2.0 * math.atan2(math.sqrt(x * x + y * y + z * z), abs(w))


def main(argv):
    if len(argv) < 4:
        print(__doc__)
        return 2
    bad_expected = 0
    if "--bad-frames" in argv:
        bad_expected = int(argv[argv.index("--bad-frames") + 1])
    host, hs = m7.read_results(argv[1])
    tgt, ts = m7.read_results(argv[2])
    truth = {}
    for line in open(argv[3]):
        k, *v = line.split()
        truth[k] = [float(x) for x in v]
    fails = []
    if len(host) != len(tgt) or hs["cycles"] != ts["cycles"] or len(host) == 0:
        fails.append("cycle counts differ or zero: host %d/%d, m7 %d/%d" %
                     (len(host), hs["cycles"], len(tgt), ts["cycles"]))
    for k in ("frames", "bad_frames", "rejected_cycles"):
        if hs[k] != ts[k]:
            fails.append("%s differs: host %d m7 %d" % (k, hs[k], ts[k]))
    if ts["bad_frames"] != bad_expected:
        fails.append("bad_frames %d, expected %d" % (ts["bad_frames"], bad_expected))
    if ts["rejected_cycles"] != 0:
        fails.append("%d cycles rejected by the mechanization" % ts["rejected_cycles"])
    # fields: 0..3 ints, 4 t, 5..8 q, 9..11 v, 12 lat, 13 lon, 14 h, 15..17 dtheta sums
    names = ["cycle", "status", "missing", "reserved", "t_s", "q.w", "q.x", "q.y", "q.z", "v.e", "v.n",
             "v.u", "lat", "lon", "h", "dth.x", "dth.y", "dth.z"]
    tol = [0, 0, 0, 0, 0.0, 1e-12, 1e-12, 1e-12, 1e-12, 1e-7, 1e-7, 1e-7, 1e-12, 1e-12, 1e-9,
           0.0, 0.0, 0.0]
    tol_early = [0, 0, 0, 0, 0.0, 1e-15, 1e-15, 1e-15, 1e-15, 1e-13, 1e-13, 1e-13, 1e-15, 1e-15,
                 1e-12, 0.0, 0.0, 0.0]
    maxdiff = [0.0] * len(names)
    exact = 0
    for a, b in zip(host, tgt):
        if a == b:
            exact += 1
        for i in range(4):
            if a[i] != b[i]:
                fails.append("cycle %d: %s host %d m7 %d" % (a[0], names[i], a[i], b[i]))
        for i in range(4, len(names)):
            d = abs(a[i] - b[i])
            maxdiff[i] = max(maxdiff[i], d)
            t = tol_early[i] if a[0] <= 100 else tol[i]
            if not d <= t:
                fails.append("cycle %d: %s host %.17g m7 %.17g (|diff| %.3g > %.3g)" %
                             (a[0], names[i], a[i], b[i], d, t))
    print("agreement: %d cycles, %d bit-exact (%s); max |host - m7|: %s" %
          (len(host), exact, "BIT-EXACT" if exact == len(host) else "within tolerance",
           ", ".join("%s %.3g" % (n, d) for n, d in zip(names[4:], maxdiff[4:]))))
    if tgt:
        last = tgt[-1]
        q_err = quat_angle(truth["q_b_n"], last[5:9])
        v = math.sqrt(sum(x * x for x in last[9:12]))
        r = 6.37e6
        dn = (last[12] - truth["lat_rad"][0]) * r
        de = (last[13] - truth["lon_rad"][0]) * r * math.cos(truth["lat_rad"][0])
        pos = math.hypot(dn, de)
        dt = abs(last[4] - truth["t_s"][0])
        print("truth at t = %.4f s: attitude error %.3e rad, |v| %.3e m/s, horizontal position "
              "error %.3e m" % (last[4], q_err, v, pos))
        if dt > 1e-9:
            fails.append("last cycle time %.9f != truth time %.9f" % (last[4], truth["t_s"][0]))
        if not q_err < 2e-6:
            fails.append("attitude error %.3e rad >= 2e-6" % q_err)
        if not v < 5e-3:
            fails.append("|v| %.3e m/s >= 5e-3" % v)
        if not pos < 0.5:
            fails.append("position error %.3e m >= 0.5" % pos)
    for f in fails[:20]:
        print("FAIL", f)
    if len(fails) > 20:
        print("FAIL ... %d more" % (len(fails) - 20))
    return 1 if fails else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
