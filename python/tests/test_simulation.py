"""selm.Simulation: the same case and seed give the CLI's numbers bit for bit; arrays in
and out; the GIL is released while it steps; Ctrl-C stops it at a step boundary; errors
are exceptions with the CLI's words."""

import json
import os
import signal
import subprocess
import sys
import textwrap
import threading
import time

import numpy as np
import pytest

import selm
from conftest import PULLED_DIMER, REPO, read_json, selm_cmd

DIMERS = REPO / "examples" / "dimers.toml"


def checkpoint_positions(out):
    """The positions of a run's checkpoint, decoded from their bit patterns."""
    text = (out / "checkpoint.selm").read_text().split("\n", 1)[1]
    bits = json.loads(text)["positions"]
    return np.array(bits, dtype=np.uint64).view(np.float64).reshape(-1, 3)


@pytest.mark.parametrize("case, overrides", [
    (DIMERS, {"integrator.steps": 40}),
    (REPO / "examples" / "dimers-steady-shear.toml", {"integrator.steps": 30, "mesh.kernel": "es4"}),
])
def test_the_same_case_and_seed_give_the_cli_numbers(tmp_path, case, overrides):
    sets = [a for k, v in overrides.items() for a in ("--set", f"{k}={json.dumps(v)}")]
    out = tmp_path / "cli"
    selm_cmd("run", case, "--seed", 5, "--out", out, *sets)
    sim = selm.Simulation.from_case(case, overrides, seed=5)
    assert sim.case_steps == overrides["integrator.steps"]
    sim.run(sim.case_steps)
    assert np.array_equal(sim.positions, checkpoint_positions(out))
    final = read_json(out / "summary.json")["final"]
    obs = sim.observables()
    for k in ["step", "time", "strain", "frame_strain", "potential_energy", "msd", "remaps"]:
        assert obs[k] == final[k], k
    assert np.array_equal(obs["extension_moments"], np.array(final["extension_moments"]))
    assert sim.case_hash == read_json(out / "summary.json")["case_hash"]


SHEAR = REPO / "examples" / "dimers-steady-shear.toml"
SHEAR_SET = {"integrator.steps": 60, "output.stress_every": 5, "output.thermo_every": 3,
             "output.trajectory_every": 10, "checkpoint.every": 20}


def record_files(out):
    return sorted(p.name for p in out.iterdir()
                  if p.is_file() and p.name not in ("summary.json", "checkpoint.selm"))


def test_outputs_and_resume_are_the_cli_bytes(tmp_path):
    """run(steps, out=DIR) writes the case's outputs as selm run does, byte for byte; a
    simulation resumed from a checkpoint part-way continues them to the same bytes."""
    sets = [a for k, v in SHEAR_SET.items() for a in ("--set", f"{k}={v}")]
    cli = tmp_path / "cli"
    selm_cmd("run", SHEAR, "--seed", 5, "--out", cli, *sets)
    whole = tmp_path / "whole"
    sim = selm.Simulation.from_case(SHEAR, SHEAR_SET, seed=5)
    sim.run(60, out=whole)
    assert sim.out == whole
    names = record_files(whole)
    assert {"thermo.csv", "trajectory.xyz", "stress.csv"} <= set(names), names
    assert names == [n for n in record_files(cli) if n in names]
    for n in names:
        assert (whole / n).read_bytes() == (cli / n).read_bytes(), n
    assert np.array_equal(checkpoint_positions(whole), checkpoint_positions(cli))
    # in two parts: 25 steps (a checkpoint at 20 and at the end of run), then resumed
    part = tmp_path / "part"
    a = selm.Simulation.from_case(SHEAR, SHEAR_SET, seed=5)
    a.run(25, out=part)
    a.run(5)                     # more steps go to the same outputs
    del a
    b = selm.Simulation.resume(SHEAR, part, SHEAR_SET, seed=5)
    assert b.step == 30
    b.run(30)
    for n in names:
        assert (part / n).read_bytes() == (cli / n).read_bytes(), n
    with pytest.raises(ValueError, match="one simulation writes one directory"):
        b.run(1, out=tmp_path / "elsewhere")
    with pytest.raises(selm.CaseError, match="another system"):
        selm.Simulation.resume(SHEAR, part, SHEAR_SET, seed=6)


def test_the_thread_count_changes_nothing():
    a = selm.Simulation.from_case(DIMERS, seed=9, threads=1)
    b = selm.Simulation.from_case(DIMERS, seed=9, threads=2)
    a.run(30)
    b.run(30)
    assert np.array_equal(a.positions, b.positions)
    with pytest.raises(ValueError, match="threads: 0"):
        selm.Simulation.from_case(DIMERS, seed=9, threads=0)


def test_arrays_in_and_out():
    sim = selm.Simulation.from_case(DIMERS, {"integrator.steps": 10}, seed=3)
    x = sim.positions
    assert x.shape == (100, 3) and x.dtype == np.float64
    # a copy: changing it changes nothing
    x[0, 0] += 1.0
    assert sim.positions[0, 0] != x[0, 0]
    f0 = sim.forces.total
    # set between steps: wrapped into the cell, unwrapped from there, forces evaluated
    y = sim.positions
    y[0] += [0.5, -0.25, 0.125]
    sim.positions = y
    assert np.allclose(sim.positions, y, rtol=0, atol=1e-12)
    assert np.array_equal(sim.unwrapped_positions, y)
    assert not np.array_equal(sim.forces.total, f0)
    assert np.array_equal(np.asarray(sim.forces), sim.forces.total)
    sim.run(5)
    assert sim.step == 5 and sim.time == pytest.approx(5 * sim.dt)
    with pytest.raises(ValueError, match="positions: 3 particles is not allowed: this system has 100"):
        sim.positions = y[:3]
    with pytest.raises(ValueError, match=r"positions: an array of shape \(N, 3\)"):
        sim.positions = y[:, :2]
    # the stress: per term and the total, 3x3
    s = sim.stress()
    assert "total" in s and all(m.shape == (3, 3) for m in s.values())
    parts = sum(m for k, m in s.items() if k != "total")
    assert np.allclose(parts, s["total"], rtol=1e-12, atol=0)


def test_the_gil_is_released_while_it_steps():
    """Another Python thread counts while sim.run steps: were the GIL held all along, the
    counter would not move until run returned."""
    sim = selm.Simulation.from_case(DIMERS, {"integrator.steps": 10}, seed=3)
    count, stop = [0], threading.Event()

    def counter():
        while not stop.is_set():
            count[0] += 1

    t = threading.Thread(target=counter)
    t.start()
    before = count[0]
    sim.run(200)
    during = count[0] - before
    stop.set()
    t.join()
    assert during > 10000, during


def test_ctrl_c_stops_at_a_step_boundary_with_a_checkpoint(tmp_path):
    # The child takes Ctrl-C as an interactive Python does even where the test runs with
    # SIGINT ignored (a background job of a non-interactive shell inherits SIG_IGN, which
    # Python keeps: the run then never stopped). A hang prints the Python stacks
    # (faulthandler) and ends the child before the test gives up.
    script = textwrap.dedent(f"""
        import faulthandler, selm, signal, sys
        signal.signal(signal.SIGINT, signal.default_int_handler)
        faulthandler.dump_traceback_later(100, exit=True)
        sim = selm.Simulation.from_case({str(DIMERS)!r}, seed=3)
        print("ready", flush=True)
        try:
            sim.run(10**9, out="out")
        except KeyboardInterrupt:
            n = sim.step
            print("interrupted at step", n, flush=True)
            again = selm.Simulation.resume({str(DIMERS)!r}, "out", seed=3)
            print("resumed at", again.step, flush=True)
            sim.run(3)
            print("continued to", sim.step, flush=True)
    """)
    p = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True, cwd=tmp_path)
    assert p.stdout.readline().strip() == "ready"
    time.sleep(1.0)
    p.send_signal(signal.SIGINT)
    try:
        out, err = p.communicate(timeout=120)
    except subprocess.TimeoutExpired:
        p.kill()
        out, err = p.communicate()
        pytest.fail(f"no end 120 s after Ctrl-C; stdout: {out!r}; stderr: {err[-4000:]}")
    assert p.returncode == 0, f"{out}\n{err}"
    n = int(out.split("interrupted at step")[1].split()[0])
    assert n > 0
    # the outputs were checkpointed at the interrupted step: a resume starts there
    assert f"resumed at {n}" in out
    assert f"continued to {n + 3}" in out


def test_errors_are_exceptions_in_the_cli_words(tmp_path):
    bad = REPO / "crates" / "selm-cli" / "tests" / "bad" / "spacing_zero.toml"
    cli = selm_cmd("run", bad, "--out", tmp_path / "x", check=False)
    with pytest.raises(selm.CaseError) as e:
        selm.Simulation.from_case(bad, seed=1)
    assert cli.stderr.strip().splitlines()[-1] == f"error: {e.value}"
    with pytest.raises(selm.CaseError, match="mesh.bogus: unknown field"):
        selm.Simulation.from_case(DIMERS, {"mesh.bogus": 3}, seed=1)
    with pytest.raises(selm.CaseError, match=r'overrides\["mesh.cells"\]'):
        selm.Simulation.from_case(DIMERS, {"mesh.cells": object()}, seed=1)
    # the seed is required; None takes the case file's own, and a case without one is refused
    with pytest.raises(TypeError):
        selm.Simulation.from_case(DIMERS)
    assert selm.Simulation.from_case(DIMERS, seed=None).seed == 20261213
    pulled = tmp_path / "pulled.toml"
    pulled.write_text(PULLED_DIMER.replace("seed = 1\n", ""))
    with pytest.raises(selm.CaseError, match="seed: the case gives none"):
        selm.Simulation.from_case(pulled, seed=None)
    # a FENE bond pulled past r0 stops the run with the diagnosis
    sim = selm.Simulation.from_case(pulled, seed=1)
    with pytest.raises(selm.RunStopped, match="FENE bond 0"):
        sim.run(1000)
    assert 0 < sim.step < 1000
    assert issubclass(selm.CaseError, ValueError) and issubclass(selm.RunStopped, RuntimeError)
