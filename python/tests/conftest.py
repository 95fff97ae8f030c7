"""Shared pieces of the Python tests: the repository, the selm command built by cargo
(SELM_BIN, set by scripts/python-tests.sh), scratch cases."""

import functools
import json
import os
import pathlib
import subprocess

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]


@functools.lru_cache(maxsize=None)
def cargo_metadata():
    """`cargo metadata` of the workspace (its packages, their path dependencies, the target
    directory as cargo resolves it: CARGO_TARGET_DIR, build.target-dir)."""
    out = subprocess.run(["cargo", "metadata", "--format-version", "1", "--no-deps"], cwd=REPO,
                         capture_output=True, text=True, check=True).stdout
    return json.loads(out)


def cargo_target_dir():
    return pathlib.Path(cargo_metadata()["target_directory"])


def binary_sources(metadata, package="selm-cli"):
    """The files a workspace binary is built from, as cargo rebuilds it: the sources (src/) and
    manifests of its package and of every workspace package it depends on (not dev or build
    dependencies), the build scripts, and Cargo.lock."""
    packages = {p["name"]: p for p in metadata["packages"]}
    seen, todo, files = set(), [package], []
    while todo:
        name = todo.pop()
        if name in seen or name not in packages:
            continue
        seen.add(name)
        p = packages[name]
        files.append(pathlib.Path(p["manifest_path"]))
        for target in p["targets"]:
            src = pathlib.Path(target["src_path"])
            if "custom-build" in target["kind"]:
                files.append(src)
            elif {"lib", "bin"} & set(target["kind"]):
                files.extend(f for f in src.parent.rglob("*") if f.is_file())
        todo.extend(d["name"] for d in p["dependencies"] if d.get("path") and d.get("kind") is None)
    lock = pathlib.Path(metadata["workspace_root"]) / "Cargo.lock"
    if lock.exists():
        files.append(lock)
    return sorted(set(files))


def stale_reason(binary, sources):
    """Why the binary is older than the code it is built from (None when it is not): the first
    source that changed after it was linked (cargo would rebuild it)."""
    built = pathlib.Path(binary).stat().st_mtime
    for source in sources:
        if pathlib.Path(source).stat().st_mtime > built:
            return f"{source} changed after {binary} was built"
    return None


def selm_bin():
    """The selm command: SELM_BIN (scripts/python-tests.sh sets it from cargo's build output),
    else the release binary in cargo's target directory; refused when missing or older than its
    sources, so the tests never compare against a stale build."""
    return _checked_selm_bin(os.environ.get("SELM_BIN") or None)


@functools.lru_cache(maxsize=None)
def _checked_selm_bin(given):
    path = given or str(cargo_target_dir() / "release" / "selm")
    if not os.path.exists(path):
        pytest.fail(f"the selm command is not at {path}: run `cargo test --release && scripts/python-tests.sh`")
    reason = stale_reason(path, binary_sources(cargo_metadata()))
    if reason is not None:
        pytest.fail(f"the selm command at {path} is stale ({reason}): run `cargo test --release && scripts/python-tests.sh`")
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
