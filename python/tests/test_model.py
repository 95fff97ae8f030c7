"""The builder API: a selm.Model made in code is the system the same case file describes
(the core reads and validates both), bit for bit; its errors name the case file's key paths;
writers chosen in Python; checkpoints and restore of a model; forces written in Python with
a virial; the mesh velocity."""

import math
from dataclasses import fields

import numpy as np
import pytest

import selm
from selm import writers as w

from conftest import PULLED_DIMER, REPO, selm_cmd

STEADY = REPO / "examples" / "dimers-steady-shear.toml"
STEADY_SET = {"mesh.cells": [24, 24, 24], "integrator.steps": 30}


def steady_model(seed=7, cells=24):
    """examples/dimers-steady-shear.toml, written as a model."""
    return selm.Model(
        seed=seed,
        mesh=selm.Mesh(cells=(cells, cells, cells), spacing=11.25, kernel="peskin4"),
        fluid=selm.Fluid(viscosity=6.0221e5, density=602.21, temperature=300.0),
        integrator=selm.Integrator(dt=1.0),
        bonds={"fene": selm.Fene(stiffness=8.9796e3, max_extension=200.0)},
        particles=[selm.RandomDimers(count=50, bond="fene")],
        shear=selm.SteadyShear(rate=2.0e-4),
    )


# a vesicle, a gel, an explicit group and an external force under oscillatory shear, with
# guards: every builder, bond and angle type in one case
MIXED_CASE = """
version = 1
seed = 11
[mesh]
cells = [30, 30, 30]
spacing = 11.25
kernel = "es4"
[fluid]
temperature = 310.0
net_force = "backflow"
[integrator]
dt = 0.05
steps = 10
scheme = "midpoint"
[bonds.membrane]
type = "harmonic"
stiffness = 2.2449e7
[bonds.chain]
type = "harmonic"
stiffness = 2.9932e5
rest_length = 30.0
[bonds.link]
type = "gaussian_well"
stiffness = 2.9932e5
rest_length = 30.0
width = 5.0
[bonds.fene]
type = "fene"
stiffness = 1.0e4
max_extension = 40.0
[angles.curvature]
type = "bending"
stiffness = 8.9796e7
[angles.link_angle]
type = "cosine"
stiffness = 2.9932e8
angle = 70.0
[[particles]]
builder = "vesicle"
level = 1
diameter = 60.0
center = [100.0, 100.0, 100.0]
bond = "membrane"
angle = "curvature"
[[particles]]
builder = "gel"
chains = 6
points = 5
sites = [1, 3]
bond = "chain"
angle = "curvature"
link = "link"
link_angle = "link_angle"
min_distance = 15.0
[[particles]]
builder = "explicit"
positions = [[250.0, 250.0, 250.0], [270.0, 250.0, 250.0], [270.0, 270.0, 250.0]]
bonds = [[0, 1], [1, 2]]
bond = "fene"
triples = [[0, 1, 2]]
angle = "link_angle"
[[external_force]]
groups = [2]
force = [1.0e3, 0.0, -5.0e2]
[shear]
protocol = "oscillatory"
amplitude = 0.2
omega = 0.5
[guards]
step_warn = 0.3
"""


def mixed_model():
    return selm.Model(
        seed=11,
        mesh=selm.Mesh(cells=[30, 30, 30], spacing=11.25, kernel="es4"),
        fluid=selm.Fluid(temperature=310.0, net_force="backflow"),
        integrator=selm.Integrator(dt=0.05, scheme="midpoint"),
        bonds={
            "membrane": selm.Harmonic(stiffness=2.2449e7),
            "chain": selm.Harmonic(stiffness=2.9932e5, rest_length=30.0),
            "link": selm.GaussianWell(stiffness=2.9932e5, rest_length=30.0, width=5.0),
            "fene": selm.Fene(stiffness=1.0e4, max_extension=40.0),
        },
        angles={
            "curvature": selm.Bending(stiffness=8.9796e7),
            "link_angle": selm.Cosine(stiffness=2.9932e8, angle=70.0),
        },
        particles=[
            selm.Vesicle(level=1, diameter=60.0, center=np.array([100.0, 100.0, 100.0]), bond="membrane", angle="curvature"),
            selm.Gel(chains=6, points=5, sites=[1, 3], bond="chain", angle="curvature", link="link",
                     link_angle="link_angle", min_distance=15.0),
            selm.Explicit(positions=np.array([[250.0, 250.0, 250.0], [270.0, 250.0, 250.0], [270.0, 270.0, 250.0]]),
                          bonds=np.array([[0, 1], [1, 2]]), bond="fene", triples=[(0, 1, 2)], angle="link_angle"),
        ],
        external_force=[selm.ExternalForce(groups=[2], force=(1.0e3, 0.0, -5.0e2))],
        shear=selm.OscillatoryShear(amplitude=0.2, omega=0.5),
        guards=selm.Guards(step_warn=0.3),
    )


def same_state(a, b):
    assert np.array_equal(a.positions, b.positions)
    assert np.array_equal(a.unwrapped_positions, b.unwrapped_positions)
    assert np.array_equal(a.forces.total, b.forces.total)
    oa, ob = a.observables(), b.observables()
    for k in oa:
        assert np.array_equal(oa[k], ob[k]), k
    sa, sb = a.stress(), b.stress()
    assert sa.keys() == sb.keys()
    for k in sa:
        assert np.array_equal(sa[k], sb[k]), k


def test_a_model_is_the_case_it_mirrors(tmp_path):
    # the example case with the two overrides, and the same system written in code
    case = selm.Simulation.from_case(STEADY, STEADY_SET, seed=7)
    model = selm.Simulation(steady_model(seed=7))
    same_state(case, model)
    case.run(30)
    model.run(30)
    same_state(case, model)
    assert model.source == "selm.Model" and model.case_steps is None and model.seed == 7
    # every builder, type and option: the same, bit for bit, after 10 midpoint steps
    path = tmp_path / "mixed.toml"
    path.write_text(MIXED_CASE)
    case = selm.Simulation.from_case(path, seed=None)
    model = selm.Simulation(mixed_model())
    assert case.forces.names == model.forces.names
    same_state(case, model)
    case.run(10)
    model.run(10)
    same_state(case, model)
    assert model.observables()["strain"] != 0.0


def test_model_outputs_are_the_cli_bytes(tmp_path):
    # writers chosen in Python give the files selm run writes for the same intervals
    path = tmp_path / "case.toml"
    path.write_text(STEADY.read_text().replace("steps = 20000", "steps = 40")
                    .replace("cells = [36, 36, 36]", "cells = [24, 24, 24]")
                    .replace("thermo_every = 100", "thermo_every = 4")
                    .replace("trajectory_every = 1000", "trajectory_every = 10")
                    .replace("stress_every = 10", "stress_every = 5"))
    selm_cmd("run", path, "--out", tmp_path / "cli", "--seed", 7)
    sim = selm.Simulation(steady_model(seed=7))
    chosen = [w.Thermo(4), w.Trajectory(10), w.Stress(5)]
    sim.run(40, out=tmp_path / "py", writers=chosen)
    for name in ["thermo.csv", "trajectory.xyz", "stress.csv", "events.csv"]:
        assert (tmp_path / "py" / name).read_bytes() == (tmp_path / "cli" / name).read_bytes(), name
    # a model's checkpoint is restored by a new simulation of the same model: the
    # continuation is the uninterrupted run's bytes
    part = tmp_path / "part"
    a = selm.Simulation(steady_model(seed=7))
    a.run(25, out=part, writers=chosen)
    del a
    b = selm.Simulation(steady_model(seed=7))
    b.restore(part, writers=chosen)
    assert b.step == 25
    b.run(15)
    for name in ["thermo.csv", "trajectory.xyz", "stress.csv"]:
        assert (part / name).read_bytes() == (tmp_path / "py" / name).read_bytes(), name
    # another seed is another system: its checkpoint is refused
    c = selm.Simulation(steady_model(seed=8))
    with pytest.raises(selm.CaseError, match="another system"):
        c.restore(part, writers=chosen)
    with pytest.raises(ValueError, match="other writers"):
        b.run(1, out=part, writers=[w.Thermo(4)])


def test_writers_are_checked_and_write_their_files(tmp_path):
    sim = selm.Simulation(steady_model(cells=16))
    with pytest.raises(ValueError, match="given without out=DIR"):
        sim.run(1, writers=[w.Thermo(1)])
    with pytest.raises(ValueError, match="a second thermo writer"):
        sim.run(1, out=tmp_path / "x", writers=[w.Thermo(1), w.Thermo(2)])
    with pytest.raises(ValueError, match="is not a writer"):
        sim.run(1, out=tmp_path / "x", writers=["thermo"])
    with pytest.raises(ValueError, match="every = 0"):
        w.Stress(0)
    with pytest.raises(ValueError, match="Regime I"):
        sim.run(1, out=tmp_path / "x", writers=[w.Spectrum(1)])
    out = tmp_path / "all"
    sim.run(6, out=out, writers=[w.Thermo(2), w.Velocity(3), w.Snapshot(3), w.Checkpoint(4)])
    names = sorted(p.name for p in out.iterdir())
    for n in ["thermo.csv", "velocity-0000000000.vti", "velocity-0000000003.vti", "velocity-0000000006.vti",
              "velocity.pvd", "particles-0000000003.vtp", "particles.pvd", "checkpoint.selm"]:
        assert n in names, (n, names)
    assert "stress.csv" not in names
    rows = (out / "thermo.csv").read_text().strip().splitlines()
    assert [r.split(",")[0] for r in rows[1:]] == ["0", "2", "4", "6"]
    # Regime I has the spectrum
    td = selm.Model(seed=1, mesh=selm.Mesh((16, 16, 16), 11.25),
                    integrator=selm.Integrator(dt=1.0, regime="time_dependent"),
                    bonds={"fene": selm.Fene(8.9796e3, 200.0)}, particles=[selm.RandomDimers(5, "fene")])
    s = selm.Simulation(td)
    s.run(4, out=tmp_path / "td", writers=[w.Spectrum(2)])
    assert len((tmp_path / "td" / "spectrum.csv").read_text().splitlines()) > 3


def test_model_errors_name_the_key_path():
    def build(**change):
        m = steady_model(cells=16)
        fields = {f: getattr(m, f) for f in m.__dataclass_fields__}
        fields.update(change)
        return selm.Simulation(selm.Model(**fields))

    with pytest.raises(selm.CaseError, match=r"particles\[0\]\.count"):
        build(particles=[selm.RandomDimers(count=-3, bond="fene")])
    with pytest.raises(selm.CaseError, match=r'particles\[0\].*"spring"'):
        build(particles=[selm.RandomDimers(count=3, bond="spring")])
    with pytest.raises(selm.CaseError, match=r'mesh\.kernel: "peskin5" is not known; use .*"peskin4"'):
        build(mesh=selm.Mesh((16, 16, 16), 11.25, kernel="peskin5"))
    with pytest.raises(selm.CaseError, match=r"mesh\.cells"):
        build(mesh=selm.Mesh((16, 16), 11.25))
    with pytest.raises(selm.CaseError, match=r"mesh\.spacing: -1"):
        build(mesh=selm.Mesh((16, 16, 16), -1.0))
    with pytest.raises(selm.CaseError, match=r"integrator\.scheme"):
        build(integrator=selm.Integrator(dt=1.0, scheme="rk4"))
    with pytest.raises(selm.CaseError, match=r"integrator\.dt"):
        build(integrator=selm.Integrator(dt=0.0))
    with pytest.raises(selm.CaseError, match=r"bonds\.fene\.max_extension"):
        build(bonds={"fene": selm.Fene(stiffness=1.0, max_extension=float("nan"))})
    with pytest.raises(selm.CaseError, match=r"shear\.rate"):
        build(shear=selm.SteadyShear(rate=float("inf")))
    with pytest.raises(TypeError, match="seed"):
        build(seed=-1)
    with pytest.raises(TypeError, match=r"particles\[0\]"):
        build(particles=[selm.Fene(1.0, 2.0)])
    with pytest.raises(selm.CaseError, match="not a selm.Model"):
        selm.Simulation({"seed": 1})
    with pytest.raises(TypeError):
        selm.Model(mesh=selm.Mesh((16, 16, 16), 11.25), integrator=selm.Integrator(1.0), particles=[])  # no seed


def test_a_python_force_with_a_virial_is_in_the_stress(tmp_path):
    # two dimers bonded by the built-in harmonic term, and the same springs written in
    # Python with their virial W = -sum_j f_j (x) x_j: the same stress, and (the noise being
    # keyed by seed, step and particle) the same trajectory to round-off
    x0 = np.array([[40.0, 50.0, 60.0], [52.0, 47.0, 66.0], [120.0, 100.0, 90.0], [110.0, 111.0, 95.0]])
    k, pairs = 2.0e4, [(0, 1), (2, 3)]

    def model(bonded):
        return selm.Model(
            seed=5, mesh=selm.Mesh((16, 16, 16), 11.25), integrator=selm.Integrator(dt=0.5),
            bonds={"spring": selm.Harmonic(stiffness=k)} if bonded else {},
            particles=[selm.Explicit(positions=x0, bonds=pairs if bonded else None, bond="spring" if bonded else None)],
            shear=selm.SteadyShear(rate=1e-3),
        )

    box = 16 * 11.25

    def springs(x):
        f, e, wv = np.zeros_like(x), 0.0, np.zeros((3, 3))
        for i, j in pairs:
            r = x[j] - x[i]
            r -= box * np.round(r / box)  # these stay far from the sheared images
            fj = -k * r
            f[j] += fj
            f[i] -= fj
            e += 0.5 * k * r @ r
            wv -= np.outer(fj, r)  # member i at the origin of the tuple, j at r
        return f, e, wv

    a = selm.Simulation(model(True))
    b = selm.Simulation(model(False))
    b.forces.append(springs, name="springs", virial=True)
    assert b.forces.names == ["springs"]
    np.testing.assert_allclose(b.stress()["springs"], a.stress()["spring"], rtol=1e-12)
    np.testing.assert_allclose(b.stress()["total"], a.stress()["total"], rtol=1e-12)
    a.run(20)
    b.run(20, out=tmp_path / "b", writers=[w.Stress(5)])
    np.testing.assert_allclose(b.positions, a.positions, rtol=0, atol=1e-9)
    np.testing.assert_allclose(b.stress()["total"], a.stress()["total"], rtol=1e-6)
    header = (tmp_path / "b" / "stress.csv").read_text().splitlines()[0]
    assert "springs" in header
    with pytest.raises(ValueError, match="stress columns are fixed"):
        b.forces.append(springs, name="late", virial=True)
    with pytest.raises(ValueError, match='a term named "springs" exists'):
        b.forces.append(springs, name="springs")
    c = selm.Simulation(model(False))
    with pytest.raises(ValueError, match=r"returned a tuple of 2; return \(forces, energy, virial\)"):
        c.forces.append(lambda x: (np.zeros_like(x), 0.0), name="novirial", virial=True)


def test_the_mesh_velocity():
    # two particles pulled towards each other along x1 (fluctuations off, no shear): the
    # fluid moves with them; the field has no mean (no net force), is fastest at the nodes
    # next to the particles, along x1, and reverses with the forces
    x0 = np.array([[50.0, 40.0, 30.0], [110.0, 40.0, 30.0]])

    def sim(k):
        m = selm.Model(
            seed=1, mesh=selm.Mesh((16, 12, 10), 10.0), fluid=selm.Fluid(fluctuations=False),
            integrator=selm.Integrator(dt=1.0), bonds={"s": selm.Harmonic(stiffness=k)},
            particles=[selm.Explicit(positions=x0, bonds=[(0, 1)], bond="s")],
        )
        return selm.Simulation(m)

    s = sim(1.0e4)
    assert np.array_equal(s.velocity_field(), np.zeros((16, 12, 10, 3)))
    s.run(1)
    v = s.velocity_field()
    assert v.shape == (16, 12, 10, 3) and v.dtype == np.float64
    assert abs(v.mean(axis=(0, 1, 2))).max() < 1e-12 * abs(v).max()
    speed = np.linalg.norm(v, axis=3)
    m = np.unravel_index(np.argmax(speed), speed.shape)
    near = [tuple(np.round(p / 10.0).astype(int)) for p in s.positions]
    assert min(sum(abs(a - b) for a, b in zip(m, n)) for n in near) <= 1, (m, near)
    assert abs(v[m][0]) > 10 * max(abs(v[m][1]), abs(v[m][2]))
    # the particle moves as the fluid at its node
    moved = s.positions - x0
    assert np.sign(moved[0, 0]) == np.sign(v[near[0]][0]) == 1.0
    # Regime I: its velocity state, with the fluid's kinetic energy
    td = selm.Simulation(selm.Model(seed=2, mesh=selm.Mesh((8, 8, 8), 10.0),
                                    integrator=selm.Integrator(dt=1.0, regime="time_dependent"),
                                    particles=[selm.Explicit(positions=[[40.0, 40.0, 40.0]])]))
    td.run(3)
    u = td.velocity_field()
    rho, vol = selm.WATER_DENSITY, 10.0 ** 3
    assert 0.5 * rho * vol * (u * u).sum() == pytest.approx(td.observables()["fluid_kinetic_energy"], rel=1e-9)


def test_pulled_dimer_model_stops_with_the_diagnosis():
    m = selm.Model(
        seed=1, mesh=selm.Mesh((8, 8, 8), 10.0), fluid=selm.Fluid(fluctuations=False),
        integrator=selm.Integrator(dt=1.0), bonds={"fene": selm.Fene(1.0e4, 30.0)},
        particles=[selm.Explicit(positions=[[20.0, 20.0, 20.0], [30.0, 20.0, 20.0]], bonds=[[0, 1]], bond="fene")],
        external_force=[selm.ExternalForce(particles=[0], force=[-2.0e9, 0, 0]),
                        selm.ExternalForce(particles=[1], force=[2.0e9, 0, 0])],
    )
    assert "seed = 1" in PULLED_DIMER  # the case this mirrors
    sim = selm.Simulation(m)
    with pytest.raises(selm.RunStopped, match="FENE bond 0"):
        sim.run(1000)
    assert 0 < sim.step < 1000


def test_every_registry_entry_has_its_class_with_the_core_s_keys():
    # a builder, bond, angle or pair type or shear protocol added to the core needs its
    # dataclass in python/selm/model.py (docs/ARCHITECTURE.md, "how to add"): each
    # registry's Union holds exactly one class per variant, tagged with the variant's name,
    # whose fields are the keys the core's type takes (selm._selm._SCHEMA), and Model._tree
    # accepts exactly the Union's classes
    from typing import get_args

    from selm import _selm, model

    unions = {"builder": model.Group, "bond type": model.BondType, "angle type": model.AngleType,
              "shear protocol": model.Shear, "pair type": model.PairType, "shear segment": model.Segment}
    assert set(unions) == set(_selm._REGISTRIES)
    for what, names in _selm._REGISTRIES.items():
        classes = {c._tag[1]: c for c in get_args(unions[what])}
        # Model(shear=None) is the protocol "none"
        expected = {n for n in names if not (what == "shear protocol" and n == "none")}
        assert set(classes) == expected, f"{what}: classes {sorted(classes)} for {sorted(expected)}"
        for n, cls in classes.items():
            tag_key = cls._tag[0]
            keys = set(_selm._SCHEMA[what][n]) - {tag_key}
            # (a protocol's Python-only fields, the callables of FunctionShear, are not keys)
            python_only = set(getattr(cls, "_python_only", ()))
            assert {f.name for f in fields(cls)} - python_only == keys, f"the {what} {n!r}: fields of selm.{cls.__name__}"
            assert cls.__name__ in model.__all__
    for cls, table in [(model.Mesh, "mesh"), (model.Fluid, "fluid"), (model.Integrator, "integrator"),
                       (model.Guards, "guards"), (model.ExternalForce, "external_force")]:
        assert {f.name for f in fields(cls)} == set(_selm._SCHEMA["tables"][table]), table


def test_model_tree_refuses_a_class_of_another_registry():
    m = selm.Model(seed=1, mesh=selm.Mesh(cells=(8, 8, 8), spacing=5.0), integrator=selm.Integrator(dt=1.0),
                   particles=[selm.Fene(stiffness=1.0, max_extension=2.0)])
    with pytest.raises(TypeError, match=r"particles\[0\].*selm.RandomDimers"):
        m._tree()


def test_every_writer_of_the_registry_has_its_class():
    # selm.writers holds one class per writer of selm-io's registry, named by it, with its
    # default interval, plus Checkpoint
    from dataclasses import MISSING

    from selm import _selm, writers

    classes = {getattr(writers, n)._key: getattr(writers, n) for n in writers.__all__}
    assert set(classes) == {name for name, _, _ in _selm._WRITERS} | {"checkpoint"}
    for name, cls_name, default in _selm._WRITERS:
        cls = classes[name]
        assert cls.__name__ == cls_name
        every = {f.name: f for f in fields(cls)}["every"]
        if default > 0:
            assert every.default == default, name
        else:
            assert every.default is MISSING, f"{name}: off by default, so every is required"


def test_a_schedule_model_is_the_case_file_s_schedule():
    """selm.ScheduleShear with its segments is tests/cases/schedule.toml's [shear]: the same
    positions bit for bit through start-up, cessation, the step and the oscillation."""
    case = REPO / "crates" / "selm-cli" / "tests" / "cases" / "schedule.toml"
    a = selm.Simulation.from_case(case, seed=None)
    shear = selm.ScheduleShear(start=10.0, segment=[
        selm.SteadySegment(rate=0.002, duration=100.0), selm.RestSegment(50.0), selm.StepSegment(1.7),
        selm.OscillatorySegment(amplitude=0.5, omega=0.1, duration=200.0, decay=0.01)])
    # the case file is version 1: the model says so (version 2 would add the thermal drift)
    fields_ = dict(seed=3, mesh=selm.Mesh((16, 16, 16), 11.25), integrator=selm.Integrator(dt=1.0),
                   bonds={"fene": selm.Fene(8.9796e3, 200.0)}, particles=[selm.RandomDimers(20, "fene")],
                   version=1)
    b = selm.Simulation(selm.Model(shear=shear, **fields_))
    a.run(200)
    b.run(200)
    assert np.array_equal(a.positions, b.positions)
    assert a.observables()["strain"] == b.observables()["strain"] == pytest.approx(
        1.9 + 0.5 * np.exp(-0.4) * np.sin(4.0), rel=1e-12)
    with pytest.raises(TypeError, match=r"shear.segment\[1\]: .* is not one of selm.SteadySegment"):
        selm.Simulation(selm.Model(shear=selm.ScheduleShear(segment=[selm.RestSegment(1.0), selm.Fene(1.0, 2.0)]),
                                   **fields_))
    with pytest.raises(selm.CaseError, match=r"shear.segment\[0\].duration: -1 is not allowed"):
        selm.Simulation(selm.Model(shear=selm.ScheduleShear(segment=[selm.RestSegment(-1.0)]), **fields_))


def test_a_creep_model_is_the_case_file_s_creep():
    """selm.CreepShear is tests/cases/hookean-creep.toml's [shear]: the same positions and
    strain bit for bit through the creep and into the recovery, the strain an observable."""
    case = REPO / "crates" / "selm-cli" / "tests" / "cases" / "hookean-creep.toml"
    a = selm.Simulation.from_case(case, seed=None)
    fields_ = dict(seed=7, mesh=selm.Mesh((16, 16, 16), 1.0),
                   fluid=selm.Fluid(viscosity=1.0, temperature=1.2027181430031872e-4),
                   integrator=selm.Integrator(dt=0.25), bonds={"spring": selm.Harmonic(0.6)},
                   particles=[selm.RandomDimers(400, "spring")], guards=selm.Guards(step_warn=2.0),
                   version=1)  # as the case file
    b = selm.Simulation(selm.Model(shear=selm.CreepShear(stress=0.05, duration=100.0, recovery=100.0),
                                   **fields_))
    a.run(450)
    b.run(450)
    assert np.array_equal(a.positions, b.positions)
    assert a.observables()["strain"] == b.observables()["strain"] > 0.0
    with pytest.raises(selm.CaseError, match=r"shear.stress: 0 is not allowed"):
        selm.Simulation(selm.Model(shear=selm.CreepShear(stress=0.0, duration=1.0), **fields_))


def test_a_strain_function_from_python_is_the_built_in_protocol_bit_for_bit():
    """selm.FunctionShear with s = gamma0 sin(w t) and its rate gives the positions of
    selm.OscillatoryShear bit for bit (the same closed form, evaluated at the same times);
    a rate past max_rate stops the run naming it; a case file cannot give functions."""
    gamma0, w = 0.5, 0.01
    fields_ = dict(seed=3, mesh=selm.Mesh((16, 16, 16), 11.25), integrator=selm.Integrator(dt=1.0),
                   bonds={"fene": selm.Fene(8.9796e3, 200.0)}, particles=[selm.RandomDimers(20, "fene")])
    a = selm.Simulation(selm.Model(shear=selm.OscillatoryShear(gamma0, w), **fields_))
    f = selm.FunctionShear(strain=lambda t: gamma0 * math.sin(w * t),
                           rate=lambda t: gamma0 * w * math.cos(w * t), max_rate=gamma0 * w)
    b = selm.Simulation(selm.Model(shear=f, **fields_))
    a.run(300)
    b.run(300)
    assert np.array_equal(a.positions, b.positions)
    assert a.observables()["strain"] == b.observables()["strain"]
    assert a.observables()["shear_rate"] == b.observables()["shear_rate"]
    fast = selm.FunctionShear(strain=lambda t: 0.01 * t, rate=lambda t: 0.01, max_rate=0.001)
    with pytest.raises(selm.RunStopped, match=r"past shear.max_rate = 0.001"):
        selm.Simulation(selm.Model(shear=fast, **fields_))
    with pytest.raises(TypeError, match=r"FunctionShear.rate: .* is not callable"):
        selm.Simulation(selm.Model(shear=selm.FunctionShear(strain=math.sin, rate=2.0, max_rate=0.001), **fields_))


def test_a_model_is_version_2_unless_it_says_1():
    """selm.Model defaults to version 2: Euler-Maruyama gets the thermal drift (the same bits
    as drift="rfd"); version=1 keeps the paper's scheme without it (drift="none"); another
    version is refused naming the field."""

    def positions(**change):
        fields_ = dict(seed=5, mesh=selm.Mesh((12, 12, 12), 5.0), integrator=selm.Integrator(dt=1.0),
                       bonds={"fene": selm.Fene(3.0e4, 30.0)}, particles=[selm.RandomDimers(10, "fene")])
        fields_.update(change)
        sim = selm.Simulation(selm.Model(**fields_))
        sim.run(5)
        return sim.positions

    v2, v1 = positions(), positions(version=1)
    assert np.array_equal(v2, positions(integrator=selm.Integrator(dt=1.0, drift="rfd")))
    assert np.array_equal(v1, positions(integrator=selm.Integrator(dt=1.0, drift="none")))
    assert not np.array_equal(v1, v2)
    with pytest.raises(TypeError, match="version: 3"):
        positions(version=3)
