"""Shared pieces of the Python tests: the repository, the selm command built by cargo
(SELM_BIN, set by scripts/test.sh), scratch cases."""

import json
import os
import pathlib
import subprocess

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]


def selm_bin():
    path = os.environ.get("SELM_BIN", str(REPO / "target" / "release" / "selm"))
    if not os.path.exists(path):
        pytest.fail(f"the selm command is not at {path}: run the tests with scripts/test.sh")
    return path


def selm_cmd(*args, check=True):
    """Runs the selm command; returns the completed process (text)."""
    p = subprocess.run([selm_bin(), *map(str, args)], capture_output=True, text=True)
    if check and p.returncode != 0:
        raise AssertionError(f"selm {' '.join(map(str, args))} failed:\n{p.stdout}{p.stderr}")
    return p


def read_json(path):
    with open(path) as f:
        return json.load(f)


# a FENE dimer pulled apart by opposite external forces: stops within a few steps
PULLED_DIMER = """
version = 1
seed = 1
[mesh]
cells = [8, 8, 8]
spacing = 10.0
[fluid]
fluctuations = false
[integrator]
dt = 1.0
steps = 1000
[bonds.fene]
type = "fene"
stiffness = 1.0e4
max_extension = 30.0
[[particles]]
builder = "explicit"
positions = [[20.0, 20.0, 20.0], [30.0, 20.0, 20.0]]
bonds = [[0, 1]]
bond = "fene"
[[external_force]]
particles = [0]
force = [-2.0e9, 0.0, 0.0]
[[external_force]]
particles = [1]
force = [2.0e9, 0.0, 0.0]
"""
