#!/usr/bin/env python3
"""Sharded Monte Carlo on a cluster engine gives the statistics of one unsharded run, byte for byte.

  montecarlo_shards.py parallel RINS_EMU SCENARIO WORKDIR   shards through GNU parallel (local jobs)
  montecarlo_shards.py slurm    RINS_EMU SCENARIO WORKDIR   shards as a Slurm job array on a one-node
                                                            cluster (munged, slurmctld, slurmd) that this
                                                            script starts in WORKDIR and stops again

Both run the same montecarlo unsharded, then as N shards (`--shard K/N`), merge them (`--merge DIR`)
and require montecarlo.json identical to the unsharded one and the same table on stdout; a merge with
a shard missing must fail (exit 1) and name it."""
import os
import shutil
import signal
import socket
import subprocess
import sys
import time

mode, emu, scenario, work = sys.argv[1:5]
RUNS, SHARDS, SEED = 5, 3, 21
common = ["--scenario", scenario, "--runs", str(RUNS), "--seed", str(SEED), "--passes", "1", "--quiet"]


def run(cmd, **kw):
    return subprocess.run(cmd, check=True, capture_output=True, text=True, **kw)


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_slurm(d):
    """A one-node Slurm cluster in d, as root; returns (env, pid files)."""
    for sub in ("state", "spool", "log", "munge"):
        os.makedirs(f"{d}/{sub}", exist_ok=True)
    os.chmod(f"{d}/munge", 0o700)
    with open(f"{d}/munge/munge.key", "wb") as f:
        f.write(os.urandom(1024))
    os.chmod(f"{d}/munge/munge.key", 0o600)
    run(["munged", "--force", "-S", f"{d}/munge/sock", "--key-file", f"{d}/munge/munge.key",
         "--pid-file", f"{d}/munge/pid", "--log-file", f"{d}/munge/log", "--seed-file", f"{d}/munge/seed"])
    host = socket.gethostname()
    conf = f"""ClusterName=rinsmc
SlurmctldHost={host}
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket={d}/munge/sock
CredType=cred/munge
SlurmctldPort={free_port()}
SlurmdPort={free_port()}
StateSaveLocation={d}/state
SlurmdSpoolDir={d}/spool
SlurmctldPidFile={d}/slurmctld.pid
SlurmdPidFile={d}/slurmd.pid
SlurmctldLogFile={d}/log/slurmctld.log
SlurmdLogFile={d}/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
MpiDefault=none
NodeName={host} CPUs={os.cpu_count()} State=UNKNOWN
PartitionName=mc Nodes={host} Default=YES MaxTime=INFINITE State=UP
"""
    with open(f"{d}/slurm.conf", "w") as f:
        f.write(conf)
    env = dict(os.environ, SLURM_CONF=f"{d}/slurm.conf")
    run(["slurmctld", "-c", "-f", f"{d}/slurm.conf"], env=env)
    run(["slurmd", "-f", f"{d}/slurm.conf"], env=env)
    for _ in range(100):  # until the node is up
        out = subprocess.run(["sinfo", "-h", "-o", "%t"], env=env, capture_output=True, text=True).stdout.strip()
        if out in ("idle", "mix", "alloc"):
            return env, [f"{d}/slurmd.pid", f"{d}/slurmctld.pid", f"{d}/munge/pid"]
        time.sleep(0.2)
    raise SystemExit(f"slurm node not up (sinfo: {out!r}); logs in {d}/log")


def stop(pidfiles):
    for p in pidfiles:
        try:
            os.kill(int(open(p).read().split()[0]), signal.SIGTERM)
        except (OSError, ValueError):
            pass


os.makedirs(work, exist_ok=True)
ref = run([emu, "montecarlo", *common, "--json", f"{work}/unsharded.json"], cwd=work).stdout
shard_dir = f"{work}/shards"
os.makedirs(shard_dir, exist_ok=True)
shard_cmd = f"{emu} montecarlo " + " ".join(common) + f" --shard {{}}/{SHARDS} --json {shard_dir}/montecarlo-shard-{{}}-of-{SHARDS}.json"
pidfiles = []
try:
    if mode == "parallel":
        if shutil.which("parallel") is None:
            raise SystemExit("GNU parallel is not installed (scripts/deps.sh installs it)")
        run(["parallel", "--halt", "now,fail=1", "-j", "2", shard_cmd, ":::", *map(str, range(1, SHARDS + 1))])
    elif mode == "slurm":
        env, pidfiles = start_slurm(f"{work}/slurm")
        script = f"{work}/mc-array.sh"
        with open(script, "w") as f:
            f.write("#!/bin/sh\nset -e\nK=$SLURM_ARRAY_TASK_ID\n" + shard_cmd.replace("{}", "$K") + "\n")
        os.chmod(script, 0o755)
        run(["sbatch", "--wait", f"--array=1-{SHARDS}", "-o", f"{work}/slurm-%A_%a.log", script], env=env)
    else:
        raise SystemExit(f"unknown mode {mode}")
finally:
    stop(pidfiles)

merged = run([emu, "montecarlo", "--merge", shard_dir, "--json", f"{work}/merged.json"], cwd=work).stdout
bad = 0
if open(f"{work}/merged.json", "rb").read() != open(f"{work}/unsharded.json", "rb").read():
    print("FAIL montecarlo.json of the merged shards differs from the unsharded run")
    bad += 1
strip = lambda s: [l for l in s.splitlines() if not l.startswith("wrote ")]
if strip(merged) != strip(ref):
    print("FAIL the merged table differs from the unsharded one")
    bad += 1
os.remove(f"{shard_dir}/montecarlo-shard-2-of-{SHARDS}.json")
r = subprocess.run([emu, "montecarlo", "--merge", shard_dir, "--json", f"{work}/bad.json"], capture_output=True, text=True)
if r.returncode != 1 or "shard(s) 2 of 3 missing" not in r.stderr or os.path.exists(f"{work}/bad.json"):
    print(f"FAIL merge with shard 2 missing: exit {r.returncode}, stderr {r.stderr!r}")
    bad += 1
print(f"{mode}: {RUNS} runs in {SHARDS} shards: {'identical' if bad == 0 else f'{bad} failures'}")
sys.exit(1 if bad else 0)
