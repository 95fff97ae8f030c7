#!/usr/bin/env python3
"""The cost of driving selm from Python (docs/performance.md).

    python scripts/python_bench.py [--selm target/release/selm] [--steps 400] [--rounds 5]
        [--large-count 5000] [--json FILE]

1. `sim.run(steps)` from Python against `selm run` for the same case (examples/dimers.toml:
   36^3, 100 particles; outputs off, so both only step), per step, in alternating rounds:
   the CLI's per-step time is its summary.json's seconds_per_step (the step loop alone), the
   Python one is the wall time of sim.run over the steps.
2. The cost per step of a force written in Python (a harmonic trap in numpy; and one that
   returns zeros, the bare call) at 100 and 2 x large-count particles, against the same
   simulation without it, in alternating rounds.
Medians over the rounds are printed (and written as JSON with --json); nothing is asserted.
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

import selm

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CASE = os.path.join(REPO, "examples", "dimers.toml")
QUIET = {"output.thermo_every": 0, "output.trajectory_every": 0}


def cli_step(selm_bin, steps, seed, out):
    sets = []
    for k, v in {**QUIET, "integrator.steps": steps}.items():
        sets += ["--set", f"{k}={v}"]
    subprocess.run([selm_bin, "run", CASE, "--seed", str(seed), "--out", out, *sets],
                   check=True, capture_output=True)
    with open(os.path.join(out, "summary.json")) as f:
        return json.load(f)["seconds_per_step"]


def python_step(steps, seed, overrides=None, force=None):
    sim = selm.Simulation.from_case(CASE, {**QUIET, **(overrides or {})}, seed=seed)
    if force is not None:
        sim.forces.append(force)
    sim.run(5)  # warm: plans made, buffers touched
    t0 = time.perf_counter()
    sim.run(steps)
    return (time.perf_counter() - t0) / steps


def trap(k=1e-3, center=202.5):
    def f(x):
        d = x - center
        return -k * d, 0.5 * k * float((d * d).sum())
    return f


def zeros(x):
    return np.zeros_like(x)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--selm", default=os.path.join(REPO, "target", "release", "selm"))
    ap.add_argument("--steps", type=int, default=400)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--large-count", type=int, default=5000)
    ap.add_argument("--json")
    a = ap.parse_args()
    res = {"steps": a.steps, "rounds": a.rounds}
    cli, py = [], []
    with tempfile.TemporaryDirectory() as d:
        for r in range(a.rounds):
            cli.append(cli_step(a.selm, a.steps, 11, os.path.join(d, f"r{r}")))
            py.append(python_step(a.steps, 11))
    res["cli_ms_per_step"] = 1e3 * statistics.median(cli)
    res["python_ms_per_step"] = 1e3 * statistics.median(py)
    res["python_over_cli"] = statistics.median(p / c for p, c in zip(py, cli))
    print(f"36^3, 100 particles: selm run {res['cli_ms_per_step']:.3f} ms/step, "
          f"sim.run {res['python_ms_per_step']:.3f} ms/step, ratio {res['python_over_cli']:.3f} "
          f"(median of {a.rounds} alternating rounds)", flush=True)
    for label, over in [("100", {}), (str(2 * a.large_count),
                                       {"particles[0].count": a.large_count})]:
        base, with_trap, with_zeros = [], [], []
        for _ in range(a.rounds):
            base.append(python_step(a.steps, 11, over))
            with_trap.append(python_step(a.steps, 11, over, trap()))
            with_zeros.append(python_step(a.steps, 11, over, zeros))
        b = statistics.median(base)
        t = statistics.median(x - y for x, y in zip(with_trap, base))
        z = statistics.median(x - y for x, y in zip(with_zeros, base))
        res[f"particles_{label}"] = {"step_ms": 1e3 * b, "trap_force_us": 1e6 * t,
                                      "bare_call_us": 1e6 * z, "trap_fraction": t / b}
        print(f"{label} particles: step {1e3 * b:.3f} ms; a numpy trap force adds "
              f"{1e6 * t:.1f} us/step ({100 * t / b:.1f} %), a bare call {1e6 * z:.1f} us",
              flush=True)
    if a.json:
        with open(a.json, "w") as f:
            json.dump(res, f, indent=1)


if __name__ == "__main__":
    sys.exit(main())
