"""Hostile input to the package gets what the CLI gets: a Python exception naming the key, the
value and the fix; never a dead interpreter, a hang or a silent NaN. Arrays of the wrong
shape, dtype or length; NaN and inf; positions so far out that wrapping keeps no digit;
meshes and dense matrices beyond the memory budget (refused before allocating, also under a
4 GB address-space limit); zero and negative sizes, steps and thread counts; Python forces
that return the wrong thing or raise; case files that are missing, binary or not UTF-8."""

import subprocess
import sys
import textwrap
import warnings

import numpy as np
import pytest

import selm
from conftest import REPO

AT = np.array([[3.1, 5.7, 9.2], [8.4, 6.3, 10.9]])
ARGS = dict(cells=(12, 12, 12), dx=2.0, viscosity=0.7)
DIMERS = REPO / "examples" / "dimers.toml"


def mobility():
    return selm.Mobility(**ARGS)


def test_arrays_of_other_real_dtypes_and_lists_are_read_as_float64():
    m = mobility()
    want = m.mdot(AT, np.ones_like(AT))
    assert np.array_equal(m.mdot(AT.tolist(), np.ones_like(AT).tolist()), want)
    x32 = AT.astype(np.float32)
    assert np.array_equal(m.mdot(x32, np.ones_like(x32)),
                          m.mdot(x32.astype(np.float64), np.ones_like(AT)))
    ints = np.array([[3, 5, 9], [8, 6, 10]])
    assert np.array_equal(m.mdot(ints, np.ones((2, 3), dtype=np.int32)),
                          m.mdot(ints.astype(float), np.ones((2, 3))))
    # a non-contiguous view is read as its values
    wide = np.zeros((2, 6))
    wide[:, ::2] = AT
    assert np.array_equal(m.mdot(wide[:, ::2], np.ones_like(AT)), want)


@pytest.mark.parametrize("bad, kind, says", [
    (np.zeros((2, 2)), ValueError, r"positions: an array of shape \(N, 3\) is needed, not \[2, 2\]"),
    (np.zeros(3), ValueError, r"positions: an array of shape \(N, 3\) is needed, not \[3\]"),
    (np.zeros((2, 3, 1)), ValueError, r"positions: an array of shape \(N, 3\) is needed"),
    (np.zeros((2, 3), dtype=complex), TypeError, r"positions: a ndarray of dtype complex128 holds no real coordinates; give a float64"),
    (np.zeros((2, 3), dtype=bool), TypeError, r"positions: a ndarray of dtype bool holds no real"),
    (np.array([["a", "b", "c"]]), TypeError, r"positions: a ndarray of dtype <U1 holds no real"),
    ("nonsense", TypeError, r"positions: a str is not an array of numbers"),
    (None, TypeError, r"positions: a NoneType is not an array of numbers"),
    ([[1.0, 2.0], [3.0]], TypeError, r"positions: a list is not an array of numbers"),
    (np.array([[1.0, np.nan, 2.0]]), ValueError, r"positions\[0\]: \[1.0, NaN, 2.0\] is not finite"),
    (np.array([[0.0, 0.0, 0.0], [1.0, -np.inf, 2.0]]), ValueError, r"positions\[1\]: .* is not finite"),
    (np.array([[1e300, 0.0, 0.0]]), ValueError, r"positions\[0\]: \[1e300, 0.0, 0.0\] is not allowed: it lies more than 1e6 cell lengths"),
])
def test_bad_positions_are_refused_naming_the_argument(bad, kind, says):
    m = mobility()
    for call in (lambda: m.mdot(bad, np.ones((1, 3))), lambda: m.matrix(bad),
                 lambda: m.sqrt_mdot_w(bad, 1, 0), lambda: m.div_m(bad)):
        with pytest.raises(kind, match=says):
            call()


def test_bad_forces_are_refused_naming_the_argument():
    m = mobility()
    with pytest.raises(ValueError, match="forces: 1 rows for 2 positions; give one force per particle"):
        m.mdot(AT, np.ones((1, 3)))
    with pytest.raises(ValueError, match=r"forces\[1\]: .* is not finite"):
        m.mdot(AT, np.array([[0.0, 0.0, 0.0], [np.nan, 0.0, 0.0]]))
    with pytest.raises(TypeError, match="forces: a ndarray of dtype complex128"):
        m.mdot(AT, np.ones((2, 3), dtype=complex))


@pytest.mark.parametrize("change, kind, says", [
    (dict(cells=(0, 12, 12)), ValueError, "cells: 0 is too small"),
    (dict(cells=(3, 12, 12)), ValueError, "cells: 3 is too small"),
    (dict(cells=(-1, 12, 12)), TypeError, "argument 'cells': -1 is negative; give a whole number >= 0"),
    (dict(cells=(1.5, 12, 12)), TypeError, "argument 'cells': 1.5 is not a whole number"),
    (dict(cells=(20000, 12, 12)), ValueError, "at most 16384 nodes per axis"),
    (dict(dx=0.0), ValueError, "dx: 0 must be a finite number > 0"),
    (dict(dx=float("nan")), ValueError, "dx: NaN must be a finite number > 0"),
    (dict(viscosity=-1.0), ValueError, "viscosity: -1 must be a finite number > 0"),
    (dict(viscosity=float("inf")), ValueError, "viscosity: inf must be"),
    (dict(strain=float("nan")), ValueError, "strain: NaN must be a finite number"),
    (dict(kernel="nope"), ValueError, "kernel"),
    (dict(threads=0), ValueError, "threads: 0; give at least 1"),
    (dict(threads=-2), TypeError, "argument 'threads': -2 is negative"),
])
def test_bad_operator_arguments_are_refused(change, kind, says):
    with pytest.raises(kind, match=says):
        selm.Mobility(**{**ARGS, **change})


def test_more_threads_than_cores_are_capped_with_a_warning():
    with pytest.warns(RuntimeWarning, match="threads: 100000: this machine runs"):
        m = selm.Mobility(**ARGS, threads=100000)
    assert np.array_equal(m.mdot(AT, np.ones_like(AT)), mobility().mdot(AT, np.ones_like(AT)))


def test_a_mesh_or_matrix_beyond_the_memory_budget_is_refused_before_allocating():
    with pytest.raises(MemoryError, match=r"cells: \(16384, 16384, 16384\): the operator's mesh needs about .* more than the .* this process may use .*use a coarser mesh"):
        selm.Mobility((16384, 16384, 16384), 1.0, 1.0)
    m = mobility()
    x = np.random.default_rng(1).uniform(0, 24, size=(200_000, 3))
    with pytest.raises(MemoryError, match=r"positions: 200000 particles: the dense \(600000, 600000\) matrix needs about .*use mdot"):
        m.matrix(x)


def test_under_an_address_space_limit_large_requests_are_exceptions_not_aborts():
    """The issue's report: 2 x 10^5 positions under a 4 GB RLIMIT_AS aborted the interpreter.
    Under that limit the dense matrix, a model's 512^3 mesh (about 6.5 GiB of fields) and a
    case's are refused before allocating, naming the limit; the interpreter lives on."""
    script = textwrap.dedent(f"""
        import resource, numpy as np, selm
        resource.setrlimit(resource.RLIMIT_AS, (4 << 30, 4 << 30))
        m = selm.Mobility((12, 12, 12), 2.0, 0.7)
        tries = {{
            "matrix": lambda: m.matrix(np.random.default_rng(1).uniform(0, 24, size=(200_000, 3))),
            "model": lambda: selm.Simulation(selm.Model(
                seed=1, mesh=selm.Mesh((512, 512, 512), 1.0), integrator=selm.Integrator(1.0),
                bonds={{"fene": selm.Fene(8.9796e3, 200.0)}}, particles=[selm.RandomDimers(5, "fene")])),
            "case": lambda: selm.Simulation.from_case({str(DIMERS)!r}, {{"mesh.cells": [512, 512, 512]}}, seed=1),
        }}
        for name, call in tries.items():
            try:
                call()
                print(name, "accepted")
            except (MemoryError, selm.CaseError) as e:
                print(name, type(e).__name__ + ":", e)
        print("alive")
    """)
    p = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    lines = p.stdout.strip().splitlines()
    assert lines[-1] == "alive", p.stdout
    said = dict(line.split(" ", 1) for line in lines[:-1])
    assert said["matrix"].startswith("MemoryError: positions: 200000 particles"), said
    for k in ("model", "case"):
        assert said[k].startswith("CaseError:") and "mesh.cells" in said[k], said
    for k in said:
        assert "RLIMIT_AS" in said[k] and "this process may use" in said[k], said


def test_simulation_positions_steps_and_threads():
    sim = selm.Simulation.from_case(DIMERS, {"integrator.steps": 10}, seed=3)
    x = sim.positions
    for bad, kind, says in [
        (np.full_like(x, np.nan), ValueError, r"positions\[0\]: .* is not finite"),
        (x + 1e300, ValueError, r"positions\[0\]: .* is not allowed: it lies more than 1e6 cell lengths"),
        (x.astype(complex), TypeError, "positions: a ndarray of dtype complex128"),
        (x[:, :2], ValueError, r"positions: an array of shape \(N, 3\)"),
    ]:
        with pytest.raises(kind, match=says):
            sim.positions = bad
    # refused: nothing changed
    assert np.array_equal(sim.positions, x)
    sim.positions = x.astype(np.float32)  # another real dtype: read as float64
    with pytest.raises(TypeError, match="argument 'steps': -5 is negative"):
        sim.run(-5)
    sim.run(0)
    assert sim.step == 0
    with pytest.raises(ValueError, match="threads: 0"):
        selm.Simulation.from_case(DIMERS, seed=3, threads=0)
    with pytest.raises(TypeError, match="argument 'threads': -1 is negative"):
        selm.Simulation.from_case(DIMERS, seed=3, threads=-1)
    with pytest.raises(TypeError, match="argument 'seed': -1 is negative"):
        selm.Simulation.from_case(DIMERS, seed=-1)
    with pytest.warns(RuntimeWarning, match="this machine runs"):
        selm.Simulation.from_case(DIMERS, seed=3, threads=10**6)


@pytest.mark.parametrize("returned, kind, says", [
    (lambda x: np.zeros((2, 3)), ValueError, r'force "f": 2 rows for 100 particles'),
    (lambda x: np.zeros((100, 2)), ValueError, r'force "f": the forces returned: an array of shape \(N, 3\)'),
    (lambda x: np.full_like(x, np.nan), ValueError, r'force "f": the forces returned\[0\]: .* is not finite'),
    (lambda x: "nonsense", TypeError, r'force "f": the forces returned: a str is not an array of numbers'),
    (lambda x: None, TypeError, r'force "f": the forces returned: a NoneType'),
    (lambda x: (np.zeros_like(x), float("inf")), ValueError, r'force "f": energy inf is not finite'),
    (lambda x: (np.zeros_like(x), 1.0, 2.0), ValueError, r'force "f": returned a tuple of 3'),
    (lambda x: 1 / 0, ZeroDivisionError, "division by zero"),
])
def test_a_python_force_that_returns_the_wrong_thing_or_raises(returned, kind, says):
    sim = selm.Simulation.from_case(DIMERS, {"integrator.steps": 10}, seed=3)
    before = sim.forces.total
    with pytest.raises(kind, match=says):
        sim.forces.append(returned, name="f")
    # refused and not added: the forces are those before
    assert np.array_equal(sim.forces.total, before)
    sim.run(2)
    # float32 forces are read as float64
    sim.forces.append(lambda x: np.zeros(x.shape, dtype=np.float32), name="g")


def test_case_files_that_are_missing_binary_or_not_utf8(tmp_path):
    with pytest.raises(selm.CaseError, match=r"nope.toml: no such file; give the path of a case file"):
        selm.Simulation.from_case(tmp_path / "nope.toml", seed=1)
    with pytest.raises(selm.CaseError, match=r"is a directory; give a case file"):
        selm.Simulation.from_case(tmp_path, seed=1)
    bad = tmp_path / "latin1.toml"
    bad.write_bytes(b"version = 1\nname = \"caf\xe9\"\n")
    with pytest.raises(selm.CaseError, match=r"latin1.toml: line 2: byte 0xe9 is not UTF-8 text"):
        selm.Simulation.from_case(bad, seed=1)
    junk = tmp_path / "junk.toml"
    junk.write_bytes(b"a = \"\x1b[2J\x1b]0;pwned\x07\x00\"\n" + b"x" * 10_000)
    with pytest.raises(selm.CaseError) as e:
        selm.Simulation.from_case(junk, seed=1)
    msg = str(e.value)
    assert "not valid TOML" in msg and "\x1b" not in msg and "\x00" not in msg, msg
    assert len(msg) < 400, msg


def test_non_finite_and_non_positive_parameters_name_their_key():
    def model(**change):
        fields = dict(seed=1, mesh=selm.Mesh((16, 16, 16), 11.25), integrator=selm.Integrator(1.0),
                      bonds={"fene": selm.Fene(8.9796e3, 200.0)}, particles=[selm.RandomDimers(5, "fene")])
        fields.update(change)
        return selm.Model(**fields)

    for change, says in [
        (dict(bonds={"fene": selm.Fene(float("nan"), 200.0)}), "bonds.fene.stiffness: NaN is not a finite number"),
        (dict(mesh=selm.Mesh((16, 16, 16), float("inf"))), "mesh.spacing: inf is not a finite number"),
        (dict(mesh=selm.Mesh((0, 16, 16), 11.25)), r"mesh.cells\[0\]: 0 is too small"),
        (dict(particles=[selm.RandomDimers(-5, "fene")]), r"particles\[0\].count: -5 dimers: give count >= 1"),
    ]:
        with pytest.raises(selm.CaseError, match=says):
            selm.Simulation(model(**change))
    with pytest.raises(selm.CaseError, match=r'overrides\["integrator.dt"\]: NaN is not a finite number'):
        selm.Simulation.from_case(DIMERS, {"integrator.dt": float("nan")}, seed=1)
