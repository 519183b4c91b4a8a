"""The report of :func:`derive.verify.run_checks`: its rows (stable ids and labels), the
record, and its table and JSON forms."""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any

from . import entry_points as registry


def _compiled_label(check_id: str) -> str:
    """The label of a ``compiled.<key>`` row, from the registry."""
    ep = registry.lookup(check_id.split(".", 1)[1])
    if ep is not None and ep.check == "adjoint":
        return f"compiled C: {ep.key} = Y^T r (Y compiled)"
    return f"compiled C = CasADi: {check_id.split('.', 1)[1]}"


CHECKS: dict[str, str] = {
    "parsers.joints": "parsers: joint names, order and parents",
    "parsers.theta": "parsers: inertial parameters theta",
    "parsers.placements": "parsers: joint placements",
    "files": "generated files match the manifest (not edited)",
    "stale": "generated files match the URDF (not stale)",
    "m_symmetric": "M symmetric",
    "m_positive_definite": "M positive definite (error: -min eigenvalue)",
    "m_vs_crba": "M = pin.crba",
    "skew": "Mdot - 2C skew-symmetric (Mdot by AD of M)",
    "christoffel": "C(q,x)y = C(q,y)x (Christoffel-consistent)",
    "yt_vs_pinocchio": "Y theta = M a + C v + G (Pinocchio crba, Coriolis, gravity)",
    "yt_vs_rnea": "Y(q,dq,dq,ddq) theta = pin.rnea",
    "mimic.rnea": "Y(q,dq,dq,ddq) theta = pin.rnea of Pinocchio's mimic model",
    "mimic.crba": "M = pin.crba of Pinocchio's mimic model",
    **{
        f"compiled.{ep.key}": _compiled_label(f"compiled.{ep.key}")
        for ep in registry.ENTRY_POINTS
        if ep.check is not None
    },
    "fd_vs_aba": "forward dynamics = pin.aba",
    "dtau_vs_pinocchio": "dtau/d(q,dq,v,a) = pin.computeRNEADerivatives (v = dq)",
    "rnea_derivatives_vs_pinocchio": "rnea_derivatives = pin.computeRNEADerivatives",
    "dddq_vs_pinocchio": "dddq/d(q,dq,tau) = pin.computeABADerivatives",
}
"""Check id -> display label, in report order; ``files`` and ``stale`` only for a generated
folder. The derivative rows check the compiled C of a folder derived with ``--derivatives``,
else the CasADi Functions of the same graph. With ``--mimic couple`` the Pinocchio rows use
the chain rule on Pinocchio's full model (:class:`derive.reference.CoupledReference`) and the
``mimic.*`` rows Pinocchio's own mimic model (absent, with a note, where Pinocchio cannot
build it)."""


@dataclass(frozen=True)
class Check:
    """One row of the report: worst error over the states and the tolerance.

    Attributes:
        id: the stable id, a key of :data:`CHECKS`.
        error: the worst error (relative, see the module docstring; NaN or inf fails).
        tol: the tolerance.
        skipped: why the check does not apply to this model (then it is not run and does
            not fail), or "" when it was run.
    """

    id: str
    error: float
    tol: float
    skipped: str = ""

    @property
    def label(self) -> str:
        """The display label."""
        return CHECKS.get(self.id) or _compiled_label(self.id)

    @property
    def passed(self) -> bool:
        """Whether the worst error is within the tolerance (NaN fails), or the check does not
        apply."""
        return bool(self.skipped) or bool(self.error <= self.tol)

    def as_dict(self) -> dict[str, Any]:
        """JSON row: ``{"id", "check" (the label), "error", "tol", "pass", "skipped"}``
        (``skipped``: the reason the check does not apply, or null)."""
        return {
            "id": self.id,
            "check": self.label,
            "error": self.error,
            "tol": self.tol,
            "pass": self.passed,
            "skipped": self.skipped or None,
        }


@dataclass(frozen=True)
class VerifyReport:
    """The result of :func:`run_checks`.

    Attributes:
        target: the URDF or folder checked, as given.
        name: the model's name.
        checks: the rows, in :data:`CHECKS` order.
        warnings: what reading the URDF warned about (misspelled elements, placeholder
            inertias kept under ``--inertia-check warn``, mimic joints, ...).
    """

    target: str
    name: str
    checks: tuple[Check, ...]
    warnings: tuple[str, ...] = ()

    @property
    def passed(self) -> bool:
        """Whether every check passed."""
        return all(c.passed for c in self.checks)

    def check(self, check_id: str) -> Check:
        """The check with id ``check_id``.

        Raises:
            KeyError: no such check in this report (e.g. ``stale`` for a URDF target).
        """
        for c in self.checks:
            if c.id == check_id:
                return c
        raise KeyError(
            f"no check {check_id!r} in this report; it has {', '.join(c.id for c in self.checks)}"
        )

    def as_dict(self) -> dict[str, Any]:
        """JSON form: ``{"target", "name", "checks": [Check.as_dict()], "warnings", "passed"}``."""
        return {
            "target": self.target,
            "name": self.name,
            "checks": [c.as_dict() for c in self.checks],
            "warnings": list(self.warnings),
            "passed": self.passed,
        }


def format_report(report: VerifyReport, as_json: bool = False) -> str:
    """The report as a table (check, worst error, tolerance, pass) or as JSON."""
    if as_json:
        return json.dumps(report.as_dict(), indent=2)
    width = max(len(c.label) for c in report.checks)
    lines = [
        f"armdyn verify {report.target} ({report.name})",
        f"{'check':<{width}}  {'worst error':>11}  {'tolerance':>9}  pass",
    ]
    skipped = [c for c in report.checks if c.skipped]
    for c in report.checks:
        if c.skipped:
            lines.append(f"{c.label:<{width}}  {'n/a':>11}  {c.tol:9.1e}  n/a")
        else:
            lines.append(
                f"{c.label:<{width}}  {c.error:11.3e}  {c.tol:9.1e}  {'yes' if c.passed else 'NO'}"
            )
    for reason in dict.fromkeys(c.skipped for c in skipped):
        ids = ", ".join(c.id for c in skipped if c.skipped == reason)
        lines.append(f"not applicable ({ids}): {reason}")
    if not report.passed:
        lines.append("SOME CHECKS FAILED")
    else:
        lines.append(
            "all checks passed"
            if not skipped
            else f"all applicable checks passed ({len(skipped)} not applicable)"
        )
    return "\n".join(lines)
