"""Every Python example of docs/python.md runs (as written, with examples/ at hand)."""

import os
import re

import pytest

from conftest import REPO

DOC = (REPO / "docs" / "python.md").read_text()
EXAMPLES = re.findall(r"```python\n(.*?)```", DOC, flags=re.S)
# what the text says an example prints ("It prints `...`" right after it), by example
PRINTS = {
    EXAMPLES.index(code): said
    for code, said in re.findall(r"```python\n(.*?)```\s*It prints `(.*?)`", DOC, flags=re.S)
}


def test_the_doc_has_examples():
    assert len(EXAMPLES) >= 3 and 0 in PRINTS


@pytest.mark.parametrize("index", range(len(EXAMPLES)))
def test_example_runs(index, monkeypatch, tmp_path, capsys):
    # from a scratch directory holding a link to examples/, so outputs land there
    (tmp_path / "examples").symlink_to(REPO / "examples")
    monkeypatch.chdir(tmp_path)
    exec(compile(EXAMPLES[index], f"docs/python.md example {index}", "exec"), {})
    if index in PRINTS:
        # the numbers the text quotes are the ones the example gives
        assert PRINTS[index] in capsys.readouterr().out


def test_stubs_and_docstrings_cover_the_public_api():
    # every public class, method, property and function of the compiled module has a stub
    # in _selm.pyi and a docstring; every public name of the package has a docstring
    import ast

    import selm
    from selm import _selm

    tree = ast.parse((REPO / "python" / "selm" / "_selm.pyi").read_text())
    stubbed = {}
    for node in tree.body:
        if isinstance(node, ast.ClassDef):
            stubbed[node.name] = {n.name for n in node.body if isinstance(n, (ast.FunctionDef, ast.AnnAssign))}
        elif isinstance(node, ast.FunctionDef):
            stubbed[node.name] = set()
        elif isinstance(node, ast.AnnAssign):
            stubbed[node.target.id] = set()
    missing, undocumented = [], []
    for name in dir(_selm):
        if name.startswith("_") and name != "__version__":
            continue
        obj = getattr(_selm, name)
        if name not in stubbed:
            missing.append(name)
            continue
        if isinstance(obj, type) and not issubclass(obj, BaseException):
            assert obj.__doc__, name
            for attr in vars(obj):
                if attr.startswith("_") and attr not in ("__init__", "__array__", "__len__", "__contains__"):
                    continue
                if attr in ("__init__", "__new__"):
                    continue
                if attr not in stubbed[name]:
                    missing.append(f"{name}.{attr}")
                member = getattr(obj, attr)
                if not (getattr(member, "__doc__", None) or attr.startswith("__")):
                    undocumented.append(f"{name}.{attr}")
        elif callable(obj):
            assert obj.__doc__, name
    assert not missing, f"not in _selm.pyi: {missing}"
    assert not undocumented, f"no docstring: {undocumented}"
    for name in selm.__all__:
        assert getattr(selm, name).__doc__ or name.isupper() or name == "__version__", name
