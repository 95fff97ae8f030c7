#!/usr/bin/env bash
# The Python half of the correctness suite (after `cargo test --release`, which builds the
# selm command the tests compare against): the package installed (pip install .) into a
# virtual environment of its own under target/ with numpy and pytest, then python/tests.
# Needs only the Rust toolchain and Python 3.
set -euo pipefail
cd "$(dirname "$0")/.."
venv="${SELM_TEST_VENV:-target/py-venv}"
if [ ! -x "$venv/bin/python" ]; then
    python3 -m venv "$venv"
fi
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check ".[test]"
SELM_BIN="$(pwd)/target/release/selm" "$venv/bin/python" -m pytest -q python/tests
