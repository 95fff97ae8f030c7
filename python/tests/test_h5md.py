"""selm.writers.H5md: trajectory.h5 from a Python run. A package built with the cargo
feature h5md (.ci/tier2 builds one and runs this file with h5py installed) writes the file
selm run writes; one built without it (the README's test command) refuses the writer with
the way to get it."""

import numpy as np
import pytest

import selm
from conftest import REPO

SHEAR = REPO / "examples" / "dimers-steady-shear.toml"


def xyz_positions(path):
    """The frames of trajectory.xyz as arrays (N, 3)."""
    lines = path.read_text().splitlines()
    frames, at = [], 0
    while at < len(lines):
        n = int(lines[at])
        frames.append(np.array([[float(x) for x in l.split()[1:4]]
                                for l in lines[at + 2:at + 2 + n]]))
        at += 2 + n
    return frames


@pytest.mark.skipif("h5md" in selm.FEATURES, reason="this package has the feature h5md")
def test_h5md_without_the_feature_is_refused_with_the_way_to_build_it(tmp_path):
    sim = selm.Simulation.from_case(SHEAR, {"integrator.steps": 10}, seed=1)
    with pytest.raises(ValueError, match=r"writers\[1\].*without H5MD.*--features h5md"):
        sim.run(10, out=tmp_path, writers=[selm.writers.Thermo(5), selm.writers.H5md(5)])
    assert not (tmp_path / "trajectory.h5").exists()


@pytest.mark.skipif("h5md" not in selm.FEATURES, reason="needs a package built with the feature h5md")
def test_h5md_from_python_holds_the_trajectory_and_the_stress(tmp_path):
    h5py = pytest.importorskip("h5py")
    sim = selm.Simulation.from_case(SHEAR, {"integrator.steps": 40}, seed=1)
    w = selm.writers
    sim.run(40, out=tmp_path, writers=[w.Trajectory(10), w.Stress(10), w.H5md(10)])
    xyz = xyz_positions(tmp_path / "trajectory.xyz")
    with h5py.File(tmp_path / "trajectory.h5", "r") as f:
        pos = f["particles/all/position"]
        assert list(pos["step"][()]) == [0, 10, 20, 30, 40]
        assert len(xyz) == 5
        for frame, x in zip(pos["value"][()], xyz):
            assert np.allclose(frame, x, rtol=0, atol=6e-9)
        tilt = f["particles/all/box/edges/value"][-1]
        strain = f["observables/frame_strain/value"][-1]
        assert tilt[2, 0] == pytest.approx(strain * tilt[2, 2], rel=1e-12)
        assert strain != 0.0
        stress = np.loadtxt(tmp_path / "stress.csv", delimiter=",", skiprows=1)
        names = (tmp_path / "stress.csv").read_text().splitlines()[0].split(",")
        xz = stress[:, names.index("total_xz")]
        m = f["observables/stress_total/value"][()]
        assert np.allclose(0.5 * (m[:, 0, 2] + m[:, 2, 0]), xz, rtol=1e-9, atol=1e-6)
        assert sorted(f["connectivity"]) == ["fene"]
