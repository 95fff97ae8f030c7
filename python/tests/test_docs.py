"""Every Python example of docs/python.md runs (as written, with examples/ at hand)."""

import os
import re

import pytest

from conftest import REPO

DOC = (REPO / "docs" / "python.md").read_text()
EXAMPLES = re.findall(r"```python\n(.*?)```", DOC, flags=re.S)


def test_the_doc_has_examples():
    assert len(EXAMPLES) >= 3


@pytest.mark.parametrize("index", range(len(EXAMPLES)))
def test_example_runs(index, monkeypatch, tmp_path):
    # from a scratch directory holding a link to examples/, so outputs land there
    (tmp_path / "examples").symlink_to(REPO / "examples")
    monkeypatch.chdir(tmp_path)
    exec(compile(EXAMPLES[index], f"docs/python.md example {index}", "exec"), {})
