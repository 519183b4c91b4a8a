"""armdyn verify: passes on good robots, fails when the generated code is wrong."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys

from conftest import ARM3_GENERATED

from derive.verify import format_report, run_checks

CHECKS = {
    "M symmetric", "Mdot - 2C skew-symmetric (Mdot by AD of M)",
    "C(q,x)y = C(q,y)x (Christoffel-consistent)",
    "Y theta = M a + C v + G (Pinocchio crba, Coriolis, gravity)",
    "Y(q,dq,dq,ddq) theta = pin.rnea", "parsers: inertial parameters theta",
}


def test_verify_passes_on_every_robot(derived):
    report = run_checks(derived, n_states=10)
    names = {r["check"] for r in report["checks"]}
    assert names >= CHECKS and "generated files match the URDF (not stale)" in names
    assert report["passed"], format_report(report)
    for row in report["checks"]:
        if row["check"].startswith(("Y theta", "Y(q")):
            assert row["error"] <= 1e-9


def test_verify_accepts_a_urdf():
    report = run_checks("urdf/arm3.urdf", n_states=5)
    assert report["passed"]


def test_verify_fails_on_tampered_code(tmp_path):
    folder = tmp_path / "arm3"
    shutil.copytree(ARM3_GENERATED, folder)
    c = (folder / "arm3.c").read_text()
    i = c.index("int arm3_regressor(")
    j = c.index(" = 9.81", i) if " = 9.81" in c[i:] else None
    assert j is not None, "expected gravity folded into the regressor"
    (folder / "arm3.c").write_text(c[:j] + " = 9.80" + c[j + len(" = 9.81"):])
    report = run_checks(folder, n_states=5)
    failed = {r["check"] for r in report["checks"] if not r["pass"]}
    assert "compiled C = CasADi: regressor" in failed
    assert "generated files match the URDF (not stale)" in failed
    assert "Y theta = M a + C v + G (Pinocchio crba, Coriolis, gravity)" in failed
    proc = subprocess.run([sys.executable, "-m", "armdyn.cli", "verify", str(folder), "--json"],
                          capture_output=True, text=True)
    assert proc.returncode == 1
    assert json.loads(proc.stdout)["passed"] is False
