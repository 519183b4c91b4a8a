"""One definition per law: outside tests/, each law's formula is written in one file only.

Each law leaves a mark that any implementation of it must write in some form: Eq. 9's layer
gain ρ̂²/ε, Slotine–Li's update of θ̂ by Γ Yᵀr, computed torque's error dynamics 2Λė + Λ²e,
and the fuzzy centroid's segment moments. The tracked sources (Python and C) outside tests/
are searched; each mark must be found in its one defining file and nowhere else.
benchmarks/ is left out on purpose: the benchmarks write the same laws with Pinocchio, as
the reference the generated step is timed against (docs/performance.md).
"""

from __future__ import annotations

import re
import shutil
import subprocess

import pytest

from helpers import ROOT

MARKS = {
    "Spong's layer gain rho^2 / eps (Eq. 9)": (
        r"rho\w*\s*(\*\s*rho\w*|\*\*\s*2)\s*/\s*eps",
        "controller/laws.py",
    ),
    "Slotine-Li's update theta_hat - dt Gamma w": (
        r"-=?\s*[\w.>\[\]\"-]*\bdt\b[\]\"]*\s*\*\s*\(?\s*[\w.>\[\]\"-]*gamma",
        "controller/laws.py",
    ),
    "computed torque's 2 Lam de + Lam^2 e": (
        r"(?i)2(\.0)?\s*\*\s*[\w.]*lam\w*\s*\*\s*[\w\[\"]*de\b",
        "controller/laws.py",
    ),
    "the fuzzy centroid's segment moments": (r"seg_moments\s*\(", "sim/csrc/fuzzy.c"),
}
SUFFIXES = (".py", ".c", ".h", ".cpp")
ANALYSES = {"sim/linearized.py": "Spong's layer gain rho^2 / eps (Eq. 9)"}
"""Files that write a mark without implementing the law: the divergence diagnosis takes the
local gain du/dw of Eq. 9 at logged (rho_hat, eps) to linearize the sampled loop."""


def _sources() -> list[str]:
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        pytest.skip("needs the git checkout (git ls-files)")
    out = subprocess.run(
        ["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True, timeout=60
    ).stdout.split()
    return [f for f in out if f.endswith(SUFFIXES) and not f.startswith(("tests/", "benchmarks/"))]


@pytest.mark.parametrize("mark", sorted(MARKS))
def test_each_law_is_written_once(mark):
    pattern, home = MARKS[mark]
    rx = re.compile(pattern)
    found = sorted(
        f
        for f in _sources()
        if ANALYSES.get(f) != mark and rx.search((ROOT / f).read_text(errors="replace"))
    )
    assert found == [home], f"{mark}: written in {found}, expected only in {home}"


def test_the_marks_find_the_oracles():
    """Control: each mark also matches the numpy oracle, so a second implementation written
    like it would be found."""
    text = (ROOT / "tests" / "law_oracles.py").read_text()
    for mark, (pattern, _) in MARKS.items():
        assert re.search(pattern, text), mark
