"""Property-based hostile input (hypothesis): `selm.Mobility` and `selm.Simulation` driven with
random shapes, dtypes and f64 edge values (NaN, +-inf, +-0, subnormals, 1e300, the largest
double). Every call either answers (arrays of the right shape; finite wherever the input was
moderate) or raises one of the package's exceptions naming the argument; none crashes the
interpreter or hangs. The README's test command runs SELM_PROPERTY_EXAMPLES (default 40)
examples of each; tier 2 (.ci/tier2) runs thousands and prints the cases run and the slowest
call."""

import os
import time

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from hypothesis.extra import numpy as hnp  # noqa: E402

import selm  # noqa: E402
from conftest import REPO  # noqa: E402

EXAMPLES = int(os.environ.get("SELM_PROPERTY_EXAMPLES", "40"))
SETTINGS = settings(max_examples=EXAMPLES, deadline=None, database=None, derandomize=True,
                    suppress_health_check=list(HealthCheck))
EDGES = [0.0, -0.0, 1.0, -1.0, 5e-324, 1e-300, 1e300, -1e300, 1.7976931348623157e308,
         float("nan"), float("inf"), float("-inf"), 12.3, 1e7, 2.0**53]
DTYPES = [np.float64, np.float32, np.int64, np.int8, np.uint8, np.bool_, np.complex128]
REFUSALS = (ValueError, TypeError, OverflowError, MemoryError, selm.CaseError, selm.RunStopped)

STATS = {}


def record(name, seconds):
    n, worst = STATS.get(name, (0, 0.0))
    STATS[name] = (n + 1, max(worst, seconds))


@pytest.fixture(scope="module", autouse=True)
def report():
    yield
    for name, (n, worst) in sorted(STATS.items()):
        print(f"\nproperty run {name}: {n} cases, none crashed, slowest call {worst * 1e3:.1f} ms")


F32_MAX = float(np.finfo(np.float32).max)
EDGES32 = [0.0, -0.0, 1.0, -1.0, F32_MAX, -F32_MAX, float("nan"), float("inf"), float("-inf"),
           12.5, 1e7]


def values(dtype):
    if dtype == np.float32:
        return st.one_of(st.sampled_from(EDGES32),
                         st.floats(width=32, allow_nan=True, allow_infinity=True, allow_subnormal=False))
    if dtype in (np.float64, np.complex128):
        return st.one_of(st.sampled_from(EDGES), st.floats(allow_nan=True, allow_infinity=True))
    return None


@st.composite
def arrays(draw, rows=None):
    dtype = draw(st.sampled_from(DTYPES))
    ndim = draw(st.sampled_from([1, 2, 2, 2, 3]))
    if ndim == 2:
        shape = (rows if rows is not None else draw(st.integers(0, 6)),
                 draw(st.sampled_from([3, 3, 3, 0, 2, 4])))
    else:
        shape = tuple(draw(st.integers(0, 4)) for _ in range(ndim))
    return draw(hnp.arrays(dtype, shape, elements=values(dtype)))


def moderate(*arrays_):
    return all(a.dtype != np.complex128 and np.isfinite(a.astype(np.float64)).all()
               and (np.abs(a.astype(np.float64)) < 1e200).all() for a in arrays_)


def check_refusal(e, *names):
    assert isinstance(e, REFUSALS), repr(e)
    assert any(n in str(e) for n in names), str(e)


MOBILITY = selm.Mobility((8, 8, 8), 2.0, 0.7, strain=0.2, threads=1)


@SETTINGS
@given(x=arrays(), f=arrays(), which=st.sampled_from(["mdot", "matrix", "sqrt_mdot_w", "div_m"]))
def test_mobility_answers_or_refuses(x, f, which):
    call = {
        "mdot": lambda: MOBILITY.mdot(x, f),
        "matrix": lambda: MOBILITY.matrix(x),
        "sqrt_mdot_w": lambda: MOBILITY.sqrt_mdot_w(x, 7, 3),
        "div_m": lambda: MOBILITY.div_m(x),
    }[which]
    t0 = time.perf_counter()
    try:
        out = call()
    except Exception as e:  # noqa: BLE001 - what it raises is the property
        check_refusal(e, "positions", "forces")
    else:
        n = x.shape[0]
        assert out.shape == ((3 * n, 3 * n) if which == "matrix" else (n, 3))
        if moderate(x, f):
            assert np.isfinite(out).all()
    record(f"Mobility.{which}", time.perf_counter() - t0)


def small_simulation():
    """Three dimers of examples/dimers.toml on an 8^3 mesh: six particles."""
    return selm.Simulation.from_case(REPO / "examples" / "dimers.toml",
                                     {"integrator.steps": 10, "particles[0].count": 3,
                                      "mesh.cells": [8, 8, 8], "bonds.fene.max_extension": 40.0},
                                     seed=5, threads=1)


@SETTINGS
@given(x=arrays(rows=6), steps=st.integers(-3, 3), forces=arrays(rows=6))
def test_simulation_answers_or_refuses(x, steps, forces):
    sim = small_simulation()
    t0 = time.perf_counter()
    try:
        sim.positions = x
    except Exception as e:  # noqa: BLE001
        # a refusal of the array, or of the forces there (a FENE bond past r0: RunStopped)
        check_refusal(e, "positions", "step 0")
    try:
        sim.forces.append(lambda _: forces, name="random")
    except Exception as e:  # noqa: BLE001
        check_refusal(e, 'force "random"', "step 0")
    try:
        sim.run(steps)
    except Exception as e:  # noqa: BLE001
        check_refusal(e, "steps", "step")
    else:
        assert np.isfinite(sim.positions).all()
    record("Simulation", time.perf_counter() - t0)
