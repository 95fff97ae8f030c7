"""Non-bonded pair types in a model and a case: the same system both ways, species, mixing
and explicit pairs, exclusions, the stress column, and the errors naming the key path."""

import numpy as np
import pytest

import selm
from selm import writers as w

from conftest import selm_cmd

KT = selm.BOLTZMANN * 300.0

CASE = f"""
version = 2
seed = 3
[mesh]
cells = [20, 20, 20]
spacing = 5.0
[integrator]
dt = 0.5
steps = 20
[bonds.fene]
type = "fene"
stiffness = 3.0e4
max_extension = 30.0
[pairs.excluded]
type = "wca"
epsilon = {KT}
sigma = 8.0
exclude = "bonds"
[pairs.excluded.species.big]
epsilon = {2 * KT}
sigma = 12.0
[pairs.excluded.between."big:small"]
epsilon = {KT}
sigma = 9.0
[pairs.screened]
type = "yukawa"
strength = {KT * 20.0}
debye_length = 5.0
cutoff = 15.0
exclude = "none"
[[particles]]
builder = "random_dimers"
count = 20
bond = "fene"
species = "small"
[[particles]]
builder = "random_dimers"
count = 5
bond = "fene"
species = "big"
[shear]
protocol = "steady"
rate = 2.0e-3
[output]
thermo_every = 5
trajectory_every = 10
stress_every = 5
"""


def model(**change):
    fields = dict(
        seed=3,
        mesh=selm.Mesh((20, 20, 20), 5.0),
        integrator=selm.Integrator(dt=0.5),
        bonds={"fene": selm.Fene(3.0e4, 30.0)},
        pairs={
            "excluded": selm.Wca(epsilon=KT, sigma=8.0, exclude="bonds",
                                 species={"big": selm.Wca(epsilon=2 * KT, sigma=12.0)},
                                 between={"big:small": {"epsilon": KT, "sigma": 9.0}}),
            "screened": selm.Yukawa(strength=KT * 20.0, debye_length=5.0, cutoff=15.0, exclude="none"),
        },
        particles=[selm.RandomDimers(20, "fene", species="small"), selm.RandomDimers(5, "fene", species="big")],
        shear=selm.SteadyShear(rate=2.0e-3),
    )
    fields.update(change)
    return selm.Model(**fields)


def test_pairs_in_a_model_and_a_case_are_the_same_system(tmp_path):
    path = tmp_path / "pairs.toml"
    path.write_text(CASE)
    case = selm.Simulation.from_case(path, seed=None)
    built = selm.Simulation(model())
    assert case.forces.names == built.forces.names == ["fene", "excluded", "screened"]
    case.run(20)
    built.run(20)
    assert np.array_equal(case.positions, built.positions)
    for k, v in case.stress().items():
        assert np.array_equal(v, built.stress()[k]), k
    # selm run writes the pair terms' stress columns, and the same bytes as the model
    selm_cmd("run", path, "--out", tmp_path / "cli")
    again = selm.Simulation(model())
    again.run(20, out=tmp_path / "py", writers=[w.Thermo(5), w.Trajectory(10), w.Stress(5)])
    header = (tmp_path / "cli" / "stress.csv").read_text().splitlines()[0]
    assert "excluded" in header and "screened" in header
    for name in ["thermo.csv", "trajectory.xyz", "stress.csv"]:
        assert (tmp_path / "py" / name).read_bytes() == (tmp_path / "cli" / name).read_bytes(), name


def test_bonded_neighbours_are_excluded_as_asked():
    # one dimer, its beads 10 nm apart, WCA of sigma 20 (r_c 22.4): the pair repels unless
    # excluded; "angles" also leaves out the ends of a 3-bead chain
    pos = np.array([[30.0, 30.0, 30.0], [40.0, 30.0, 30.0], [50.0, 30.0, 30.0]])

    def energy(exclude):
        m = selm.Model(
            seed=1, mesh=selm.Mesh((20, 20, 20), 5.0), fluid=selm.Fluid(fluctuations=False),
            integrator=selm.Integrator(dt=0.5), bonds={"h": selm.Harmonic(1.0e3, rest_length=10.0)},
            pairs={"ev": selm.Wca(epsilon=KT, sigma=20.0, exclude=exclude)},
            particles=[selm.Explicit(positions=pos, bonds=[(0, 1), (1, 2)], bond="h")],
        )
        return selm.Simulation(m).observables()["potential_energy"]

    wca = lambda r: 4 * KT * ((20.0 / r) ** 12 - (20.0 / r) ** 6) + KT  # noqa: E731
    assert energy("none") == pytest.approx(2 * wca(10.0) + wca(20.0), rel=1e-12)
    assert energy("bonds") == pytest.approx(wca(20.0), rel=1e-12)
    assert energy("angles") == 0.0


def test_species_mixing_and_explicit_pairs():
    # Lorentz-Berthelot: sigma_ab = (sigma_a + sigma_b)/2, eps_ab = sqrt(eps_a eps_b); an
    # explicit pair wins; species without parameters and no table defaults do not interact
    pos = np.array([[20.0, 50.0, 50.0], [30.0, 50.0, 50.0]])

    def energy(pairs, species=("a", "b")):
        m = selm.Model(
            seed=1, mesh=selm.Mesh((20, 20, 20), 5.0), fluid=selm.Fluid(fluctuations=False),
            integrator=selm.Integrator(dt=0.5), pairs={"p": pairs},
            particles=[selm.Explicit(positions=pos[:1], species=species[0]),
                       selm.Explicit(positions=pos[1:], species=species[1])],
        )
        return selm.Simulation(m).observables()["potential_energy"]

    def wca(eps, sig, r=10.0):
        return 4 * eps * ((sig / r) ** 12 - (sig / r) ** 6) + eps

    per = {"a": {"epsilon": KT, "sigma": 8.0}, "b": {"epsilon": 4 * KT, "sigma": 12.0}}
    assert energy(selm.Wca(species=per)) == pytest.approx(wca(2 * KT, 10.0), rel=1e-12)
    assert energy(selm.Wca(species=per, mixing="geometric")) == pytest.approx(wca(2 * KT, 96 ** 0.5), rel=1e-12)
    assert energy(selm.Wca(species=per, between={"b:a": {"epsilon": KT, "sigma": 11.0}})) == pytest.approx(
        wca(KT, 11.0), rel=1e-12)
    assert energy(selm.Wca(species={"a": per["a"]})) == 0.0
    assert energy(selm.SoftRepulsion(stiffness=100.0, diameter=15.0)) == pytest.approx(0.5 * 100.0 * 25.0, rel=1e-12)
    lj = selm.LennardJones(epsilon=KT, sigma=8.0, cutoff=20.0)
    bare = lambda r: 4 * KT * ((8.0 / r) ** 12 - (8.0 / r) ** 6)  # noqa: E731
    assert energy(lj) == pytest.approx(bare(10.0) - bare(20.0), rel=1e-12)


def test_pair_errors_name_the_key_path():
    with pytest.raises(selm.CaseError, match=r'pairs\.p\.species\.c: the species "c" is not in the system'):
        selm.Simulation(model(pairs={"p": selm.Wca(species={"c": {"epsilon": KT, "sigma": 2.0}})}))
    with pytest.raises(selm.CaseError, match=r"pairs\.p: the cutoff 44\.898.* more than the 44\.7"):
        selm.Simulation(model(pairs={"p": selm.Wca(epsilon=KT, sigma=40.0)}))
    with pytest.raises(selm.CaseError, match=r"pairs\.fene: \"fene\" is also a bond or angle type"):
        selm.Simulation(model(pairs={"fene": selm.Wca(epsilon=KT, sigma=4.0)}))
    with pytest.raises(selm.CaseError, match=r"pairs\.p\.sigma: missing"):
        selm.Simulation(model(pairs={"p": selm.Wca(epsilon=KT)}))
    with pytest.raises(selm.CaseError, match=r"pairs\.p\.epsilon: -1"):
        selm.Simulation(model(pairs={"p": selm.Wca(epsilon=-1.0, sigma=4.0)}))
    with pytest.raises(selm.CaseError, match=r"yukawa strengths are not mixed"):
        selm.Simulation(model(pairs={"p": selm.Yukawa(species={
            "small": {"strength": 1.0, "debye_length": 2.0, "cutoff": 8.0},
            "big": {"strength": 1.0, "debye_length": 2.0, "cutoff": 8.0}})}))
    with pytest.raises(selm.CaseError, match=r'pairs\.p\.exclude: "all" is not known; use "none", "bonds", "angles"'):
        selm.Simulation(model(pairs={"p": selm.Wca(epsilon=KT, sigma=4.0, exclude="all")}))
    with pytest.raises(selm.CaseError, match=r'pairs\.p\.between\."bigsmall"'):
        selm.Simulation(model(pairs={"p": selm.Wca(between={"bigsmall": {"epsilon": KT, "sigma": 4.0}})}))
    with pytest.raises(selm.CaseError, match=r"pairs\.p: no pair of species has parameters"):
        selm.Simulation(model(pairs={"p": selm.Wca()}))


def test_a_structure_with_species_and_several_types():
    # positions with a species each, two bond types and an angle type in one group: the
    # same system as the case file's structure table
    pos = np.array([[20.0, 20.0, 20.0], [24.0, 20.0, 20.0], [28.0, 21.0, 20.0], [60.0, 60.0, 60.0]])
    m = selm.Model(
        seed=2, mesh=selm.Mesh((20, 20, 20), 5.0), integrator=selm.Integrator(dt=0.5),
        bonds={"stiff": selm.Harmonic(1.0e5, 4.0), "soft": selm.Harmonic(1.0e4, 4.0)},
        angles={"bend": selm.Bending(1.0e6)},
        pairs={"ev": selm.Wca(epsilon=KT, sigma=3.0, exclude="angles")},
        particles=[selm.Structure(positions=pos, species=["a", "b", "a", "c"],
                                  bonds={"stiff": [(0, 1)], "soft": [(1, 2)]}, angles={"bend": [(0, 1, 2)]},
                                  cell=(100.0, 100.0, 100.0))],
    )
    sim = selm.Simulation(m)
    assert sim.forces.names == ["soft", "stiff", "bend", "ev"]
    sim.run(10)
    with pytest.raises(selm.CaseError, match=r"particles\[0\]\.cell: the structure's box \[90\.0, 100\.0, 100\.0\]"):
        selm.Simulation(selm.Model(
            seed=2, mesh=selm.Mesh((20, 20, 20), 5.0), integrator=selm.Integrator(dt=0.5),
            particles=[selm.Structure(positions=pos, cell=(90.0, 100.0, 100.0))]))
    with pytest.raises(selm.CaseError, match=r"particles\[0\]\.bonds\.stiff\[0\]: index 7 is out of range"):
        selm.Simulation(selm.Model(
            seed=2, mesh=selm.Mesh((20, 20, 20), 5.0), integrator=selm.Integrator(dt=0.5),
            bonds={"stiff": selm.Harmonic(1.0e5, 4.0)},
            particles=[selm.Structure(positions=pos, bonds={"stiff": [(0, 7)]})]))
