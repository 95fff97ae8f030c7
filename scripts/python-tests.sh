#!/usr/bin/env bash
# The Python half of the correctness suite (after `cargo test --release`, which builds the
# selm command the tests compare against): the package installed (pip install .) into a
# virtual environment of its own in cargo's target directory with numpy and pytest, then
# python/tests (extra arguments go to pytest). Needs only the Rust toolchain and Python 3.
#
# The selm command is the one cargo's own build output names (`cargo test --release --no-run`,
# a no-op after `cargo test --release`), so the tests run the code just built wherever the
# target directory is (CARGO_TARGET_DIR, build.target-dir), never a stale target/release/selm.
set -euo pipefail
cd "$(dirname "$0")/.."
target_dir="$(scripts/cargo-target-dir.sh)"
if [ -z "${SELM_BIN:-}" ]; then
    SELM_BIN="$(cargo test --release --no-run --message-format=json-render-diagnostics | python3 scripts/cargo-artifact.py selm)"
fi
export SELM_BIN
venv="${SELM_TEST_VENV:-$target_dir/py-venv}"
if [ ! -x "$venv/bin/python" ]; then
    python3 -m venv "$venv"
fi
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check ".[test]"
"$venv/bin/python" -m pytest -q python/tests "$@"
