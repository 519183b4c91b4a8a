"""One import namespace: every module imports armdyn's own code relatively or as ``armdyn.``."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from helpers import ROOT

_SOURCES = sorted(
    p
    for folder in ("armdyn", "derive", "identify", "sim", "tests", "benchmarks", "examples")
    for p in (ROOT / folder).rglob("*.py")
)


@pytest.mark.parametrize("path", _SOURCES, ids=lambda p: str(p.relative_to(ROOT)))
def test_no_bare_derive_or_sim_import(path: Path):
    tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
    bare = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            bare += [a.name for a in node.names if a.name.split(".")[0] in ("derive", "sim")]
        elif (
            isinstance(node, ast.ImportFrom)
            and node.level == 0
            and node.module
            and node.module.split(".")[0] in ("derive", "sim")
        ):
            bare.append(node.module)
    assert not bare, f"{path.name} imports {bare}; use armdyn.derive / armdyn.sim or relative"


def test_python_m_armdyn_and_version(tmp_path):
    import subprocess
    import sys

    import armdyn

    proc = subprocess.run(
        [sys.executable, "-m", "armdyn", "--version"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=60,
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == f"armdyn {armdyn.__version__}"


@pytest.mark.parametrize("package", ["armdyn.derive", "armdyn.sim", "armdyn.identify"])
def test_exports_are_sorted_and_resolve(package):
    import importlib

    mod = importlib.import_module(package)
    assert list(mod.__all__) == sorted(mod.__all__)
    for name in mod.__all__:
        assert getattr(mod, name) is not None, f"{package}.{name}"
