#!/usr/bin/env python3
"""Wall time of one sweep split into 1, 2, 4, ... shards of one core each, with the shares
balanced by cost (selm's default) and round-robin.

    scripts/sweep_shards_bench.py [--selm target/release/selm] [--case examples/fene-shear.toml]
        [--quick] [--replicas R] [--shards 1,2,4] [--balances cost,round-robin]
        [--steps-profile A,B,C] [--json FILE]

Each shard is `selm sweep CASE --shard K/N --jobs 1` with RAYON_NUM_THREADS=1, pinned with
taskset to a core of its own; shards run as many at a time as the machine has cores, each
on its own core. A shard's wall time is what it takes on a node of its own (a Slurm array
task), so the sweep's wall time with N shards (its makespan) is the largest of them; the
speed-up is the 1-shard time over it. `--steps-profile` replaces the quick scale's single
step count by one per point (the full FENE study's 1:1:5, say), so that the runs differ in
cost and the balance matters; with runs of equal cost the two balances give the same
shares. Prints a table (and writes JSON with --json); asserts nothing.
"""

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time


def with_profile(text, steps):
    """The case text with the quick table's sweep parameters given one step count per point."""
    quick = text.index("[sweep.quick]")
    head, tail = text[:quick], text[quick:]
    tail, n = re.subn(r'^"integrator\.steps" = .*\n', "", tail, flags=re.M)
    if n != 1:
        sys.exit("--steps-profile: the case's [sweep.quick] has no single integrator.steps")
    tail, n = re.subn(
        r'("sweep\.parameters" = \{ [^}]*?)\s*\}',
        lambda m: m.group(1) + ', "integrator.steps" = [' + steps + "] }",
        tail,
    )
    if n != 1:
        sys.exit("--steps-profile: the case's [sweep.quick] has no sweep.parameters table")
    return head + tail


def run_config(args, case, shards, balance, root):
    out = os.path.join(root, f"{balance}-{shards}")
    cores = os.cpu_count() or 1
    pin = shutil.which("taskset") is not None
    pending = list(range(1, shards + 1))
    running = {}  # core -> (k, process, start)
    walls, shares = {}, {}
    while pending or running:
        for core in range(cores):
            if core not in running and pending:
                k = pending.pop(0)
                cmd = [args.selm, "sweep", case, "--out", out, "--jobs", "1",
                       "--shard", f"{k}/{shards}", "--balance", balance]
                if args.quick:
                    cmd.append("--quick")
                if args.replicas:
                    cmd += ["--replicas", str(args.replicas)]
                if pin:
                    cmd = ["taskset", "-c", str(core)] + cmd
                env = dict(os.environ, RAYON_NUM_THREADS="1")
                for v in ("SLURM_ARRAY_TASK_ID", "SLURM_ARRAY_TASK_COUNT"):
                    env.pop(v, None)
                p = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE,
                                     stderr=subprocess.STDOUT, text=True)
                running[core] = (k, p, time.perf_counter())
        time.sleep(0.02)
        for core, (k, p, t0) in list(running.items()):
            if p.poll() is None:
                continue
            walls[k] = time.perf_counter() - t0
            said = p.stdout.read()
            if p.returncode != 0:
                sys.exit(f"shard {k}/{shards} failed:\n{said}")
            m = re.search(r"this shard \(\d+/\d+\) (\d+) of them \((\d+) % of the cost\)", said)
            shares[k] = (int(m.group(1)), int(m.group(2))) if m else (None, None)
            del running[core]
    return walls, shares


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--selm", default="target/release/selm")
    ap.add_argument("--case", default="examples/fene-shear.toml")
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--replicas", type=int)
    ap.add_argument("--shards", default="1,2,4")
    ap.add_argument("--balances", default="cost,round-robin")
    ap.add_argument("--steps-profile")
    ap.add_argument("--json")
    args = ap.parse_args()
    root = tempfile.mkdtemp(prefix="selm-shards-")
    case = args.case
    if args.steps_profile:
        case = os.path.join(root, "case.toml")
        with open(args.case) as f:
            text = with_profile(f.read(), args.steps_profile)
        with open(case, "w") as f:
            f.write(text)
    rows = []
    base = None
    for shards in [int(s) for s in args.shards.split(",")]:
        for balance in args.balances.split(",") if shards > 1 else ["cost"]:
            walls, shares = run_config(args, case, shards, balance, root)
            makespan = max(walls.values())
            if shards == 1:
                base = makespan
            rows.append({
                "shards": shards,
                "balance": balance,
                "shard_seconds": [round(walls[k], 2) for k in sorted(walls)],
                "shard_runs": [shares[k][0] for k in sorted(shares)],
                "shard_cost_percent": [shares[k][1] for k in sorted(shares)],
                "makespan_seconds": round(makespan, 2),
                "speedup": round(base / makespan, 2) if base else None,
            })
            r = rows[-1]
            print(f"{shards} shard(s), {balance:11}: makespan {makespan:7.1f} s, speed-up "
                  f"{r['speedup']}, shards {r['shard_seconds']} s, runs {r['shard_runs']}, "
                  f"cost {r['shard_cost_percent']} %", flush=True)
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"case": args.case, "quick": args.quick, "replicas": args.replicas,
                       "steps_profile": args.steps_profile, "rows": rows}, f, indent=1)
    shutil.rmtree(root, ignore_errors=True)


if __name__ == "__main__":
    main()
