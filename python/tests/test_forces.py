"""Forces written in Python: a harmonic trap gives the Boltzmann distribution of the trap;
a force's exception comes back from run; a force cannot use its own simulation."""

import numpy as np
import pytest

import selm

L = 16.0
# eight traps on a lattice of spacing 8 nm, one particle each
CENTERS = np.array([[i, j, k] for i in (4.0, 12.0) for j in (4.0, 12.0) for k in (4.0, 12.0)])
TRAP_CASE = """
version = 1
seed = 4
[mesh]
cells = [16, 16, 16]
spacing = 1.0
[fluid]
viscosity = 6.0221e5
temperature = 300.0
[integrator]
dt = 0.25
steps = 1
drift = "rfd"
[[particles]]
builder = "explicit"
positions = {positions}
"""
KB = 8.3145e3  # amu nm^2 ns^-2 K^-1 (selm's units)
MU, T, DT = 6.0221e5, 300.0, 0.25


def trap_case(tmp_path):
    path = tmp_path / "trap.toml"
    path.write_text(TRAP_CASE.format(positions=CENTERS.tolist()))
    return path


def harmonic(k):
    def force(x):
        d = x - CENTERS
        d -= L * np.round(d / L)          # the trap's nearest image
        return -k * d, 0.5 * k * float((d * d).sum())
    return force


def test_a_harmonic_trap_gives_its_boltzmann_distribution(tmp_path):
    """<d^2> per coordinate = k_B T / k. Trap k = 0.02 / (M dt) with M = 1/(6 pi mu R_h)
    (R_h = 1.2546 dx): relaxation time tau = 1/(k M) = 50 dt, so Euler-Maruyama's
    stationary variance is high by dt / (2 tau) = 1 % (a step's noise is 0.3 nm, sigma 1.5 nm). The traps are 8 nm apart (pair
    mobility ~ 1/8 of the self mobility): 24 nearly independent coordinates. Over T = 20000
    dt after 10 tau, the mean of d^2 (correlation time tau/2 for d^2) has relative standard
    error sqrt(2 tau / (24 T)) = 1.44 %; allowed: 4 of those plus the 1 % bias and 1 % for
    the weak hydrodynamic coupling."""
    kt = KB * T
    mobility = 1.0 / (6 * np.pi * MU * 1.2546)
    k = 0.02 / (mobility * DT)
    sim = selm.Simulation.from_case(trap_case(tmp_path), seed=4)
    sim.forces.append(harmonic(k), name="trap")
    sim.run(500)
    d2 = []
    for _ in range(2000):
        sim.run(10)
        d = sim.positions - CENTERS
        d -= L * np.round(d / L)
        d2.append((d * d).mean())
    ratio = np.mean(d2) / (kt / k)
    print("trap <d^2> / (kT/k) =", ratio)
    assert abs(ratio - 1.0) < 4 * 0.0144 + 0.02, ratio
    # the trap's energy is the potential energy
    d = sim.positions - CENTERS
    d -= L * np.round(d / L)
    assert sim.observables()["potential_energy"] == pytest.approx(0.5 * k * (d * d).sum(), rel=1e-12)


def test_a_force_that_raises_stops_run_with_its_exception(tmp_path):
    calls = [0]

    def fails_later(x):
        calls[0] += 1
        if calls[0] > 5:
            raise ZeroDivisionError("the user's force failed")
        return np.zeros_like(x)

    sim = selm.Simulation.from_case(trap_case(tmp_path), seed=4)
    sim.forces.append(fails_later)
    with pytest.raises(ZeroDivisionError, match="the user's force failed"):
        sim.run(100)
    assert 0 < sim.step < 100
    sim = selm.Simulation.from_case(trap_case(tmp_path), seed=4)
    with pytest.raises(TypeError, match=r'force "bad": the forces returned: a str'):
        sim.forces.append(lambda x: "nonsense", name="bad")
    with pytest.raises(ValueError, match=r'force "short": 2 rows for 8 particles'):
        sim.forces.append(lambda x: np.zeros((2, 3)), name="short")
    with pytest.raises(ValueError, match="is not callable"):
        sim.forces.append(3)


def test_a_force_cannot_use_its_own_simulation(tmp_path):
    sim = selm.Simulation.from_case(trap_case(tmp_path), seed=4)
    seen = []

    def peeks(x):
        if seen:
            sim.positions  # the simulation is stepping: refused, not a deadlock
        seen.append(1)
        return np.zeros_like(x)

    sim.forces.append(peeks)
    with pytest.raises(RuntimeError, match="the simulation is stepping"):
        sim.run(3)
