"""Produces every JSON/CSV output of the tools on a short scenario into OUT_DIR (the fixture of the
data_* tests): rins-emu calibrate (paper and traditional), run, run --no-selfcal, montecarlo
(2 runs), generate + export, and from rins-emu hil: rins results --json, rins params get, rins
record (capture and --csv) and the capture exported. Exits non-zero when any tool fails.

    python3 make_outputs.py RINS_EMU RINS SOURCE_DIR OUT_DIR
"""
import os
import re
import shutil
import signal
import subprocess
import sys

emu, rins, src, out = sys.argv[1:5]
scenario = os.path.join(src, "tests", "app", "scenarios", "calib-store-short.toml")
static = os.path.join(src, "scenarios", "short-static.toml")
shutil.rmtree(out, ignore_errors=True)
os.makedirs(out)


def run(*args, **kw):
    r = subprocess.run(list(args), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, **kw)
    if r.returncode != 0:
        sys.exit("make_outputs: %s exited %d:\n%s" % (" ".join(args), r.returncode, r.stdout))
    return r.stdout


o = lambda *p: os.path.join(out, *p)
run(emu, "calibrate", "--scenario", scenario, "--out", o("calibrate"), "--quiet")
run(emu, "calibrate", "--scenario", scenario, "--model", "traditional", "--out", o("traditional"), "--quiet")
run(emu, "run", "--scenario", scenario, "--out", o("run"), "--quiet")
run(emu, "run", "--scenario", static, "--no-selfcal", "--duration-s", "130", "--out", o("noselfcal"), "--quiet")
run(emu, "montecarlo", "--scenario", scenario, "--runs", "2", "--jobs", "2", "--quiet", "--json", o("montecarlo.json"))
run(emu, "montecarlo", "--scenario", scenario, "--runs", "3", "--passes", "1", "--shard", "2/2", "--quiet",
    "--json", o("montecarlo-shard-2-of-2.json"))
run(emu, "generate", "--scenario", static, "--duration-s", "0.5", "--seed", "4", "--out", o("short.rec"))

# The board side: a calibration through the link against rins-emu hil.
hil = subprocess.Popen([emu, "hil", "--scenario", scenario, "--listen", "127.0.0.1:0"], stdout=subprocess.PIPE,
                       stderr=subprocess.DEVNULL, text=True)
try:
    line = hil.stdout.readline()
    m = re.search(r"listening on (127\.0\.0\.1:\d+)", line)
    if not m:
        sys.exit("make_outputs: rins-emu hil did not say where it listens: %r" % line)
    link = ["--link", "tcp://" + m.group(1), "--timeout-ms", "5000"]
    run(rins, *link, "calibrate", "--wait")
    run(rins, *link, "results", "--json", "--out", o("board-calibration.json"))
    run(rins, *link, "params", "get", o("params.json"))
    run(rins, *link, "record", o("capture.rlk"), "--rate-hz", "50", "--duration-s", "0.5")
    run(rins, *link, "record", o("capture.csv"), "--csv", "--rate-hz", "50", "--duration-s", "0.5")
finally:
    hil.send_signal(signal.SIGTERM)
    try:
        hil.wait(timeout=10)
    except subprocess.TimeoutExpired:
        hil.kill()
        hil.wait()
run(emu, "export", o("capture.rlk"), "--out", o("capture-export.csv"))
run(emu, "export", o("short.rec"), "--out", o("short.csv"))
print("make_outputs: wrote", out)
