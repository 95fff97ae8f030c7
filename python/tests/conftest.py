"""Shared pieces of the Python tests: the repository, the selm command built by cargo
(SELM_BIN, set by scripts/python-tests.sh), scratch cases."""

import json
import os
import pathlib
import subprocess

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]


def selm_bin():
    path = os.environ.get("SELM_BIN", str(REPO / "target" / "release" / "selm"))
    if not os.path.exists(path):
        pytest.fail(f"the selm command is not at {path}: run `cargo test --release && scripts/python-tests.sh`")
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


# a FENE dimer pulled apart by opposite external forces (stops within a few steps): the case
# the Rust tests use too, with a seed
PULLED_DIMER = "seed = 1\n" + (REPO / "crates" / "selm-cli" / "tests" / "cases" / "pulled-dimer.toml").read_text()
