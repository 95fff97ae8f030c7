"""The selm command the tests compare against is the one cargo just built: found through
cargo's build output (whatever CARGO_TARGET_DIR says), and refused when older than any file
cargo builds it from."""

import os
import pathlib

from conftest import binary_sources, cargo_metadata, cargo_target_dir, selm_bin, stale_reason

REPO = pathlib.Path(__file__).resolve().parents[2]


def test_the_selm_command_is_in_cargos_target_directory_and_fresh():
    binary = pathlib.Path(selm_bin()).resolve()
    target = cargo_target_dir().resolve()
    assert target in binary.parents, f"{binary} is not in cargo's target directory {target}"
    sources = binary_sources(cargo_metadata())
    assert stale_reason(binary, sources) is None
    # built from the CLI, the I/O crate and the core (their sources, not their tests), with
    # the lock file; the Python extension is no part of it
    rel = {str(s.relative_to(REPO)) for s in sources}
    for f in ["crates/selm-cli/src/main.rs", "crates/selm-io/src/atomic.rs",
              "crates/selm-core/src/lib.rs", "crates/selm-core/Cargo.toml", "Cargo.lock"]:
        assert f in rel, f
    assert not any(r.startswith(("crates/selm-py/", "crates/selm-cli/tests/")) for r in rel)


def test_a_binary_older_than_a_source_is_stale(tmp_path):
    binary = tmp_path / "selm"
    binary.write_text("")
    sources = [tmp_path / "a.rs", tmp_path / "b.rs"]
    built = binary.stat().st_mtime
    for s in sources:
        s.write_text("fn f() {}\n")
        os.utime(s, (built - 10, built - 10))
    assert stale_reason(binary, sources) is None
    os.utime(sources[1], (built + 10, built + 10))
    assert stale_reason(binary, sources) == f"{sources[1]} changed after {binary} was built"
