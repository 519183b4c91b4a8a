"""The identification report: report.md and its figures (matplotlib Agg, PNG bytes)."""

from __future__ import annotations

import io
from collections.abc import Sequence
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from ..derive.arrays import FloatArray  # noqa: E402


def _png(fig: Figure) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100, metadata={"Software": None})
    plt.close(fig)
    return buf.getvalue()


def torque_figure(
    t: FloatArray,
    measured: FloatArray,
    predicted: dict[str, FloatArray],
    joints: Sequence[str],
    title: str,
) -> bytes:
    """Measured vs predicted torque per joint: t (N,) s, (N, n) N m, one curve per method."""
    n = measured.shape[1]
    fig, axes = plt.subplots(n, 1, figsize=(7, 1.6 * n + 0.8), sharex=True, squeeze=False)
    for j, ax in enumerate(axes[:, 0]):
        ax.plot(t, measured[:, j], color="0.5", lw=1.0, label="measured")
        for (name, tau), ls in zip(predicted.items(), ("-", "--", ":"), strict=False):
            ax.plot(t, tau[:, j], ls=ls, lw=0.9, label=name)
        ax.set_ylabel(f"{joints[j]}\n(N m)", fontsize=8)
    axes[0, 0].legend(fontsize=7, loc="upper right", ncol=len(predicted) + 1)
    axes[-1, 0].set_xlabel("time (s)")
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    return _png(fig)


def residual_figure(residual: FloatArray, joints: Sequence[str]) -> bytes:
    """Histogram of the (N, n) torque residuals per joint (N m)."""
    fig, ax = plt.subplots(figsize=(7, 3.2))
    for j in range(residual.shape[1]):
        ax.hist(residual[:, j], bins=60, histtype="step", label=joints[j])
    ax.set_xlabel("measured - predicted torque, WLS (N m)")
    ax.set_ylabel("samples")
    ax.legend(fontsize=7)
    fig.tight_layout()
    return _png(fig)


def report_md(doc: dict[str, Any], figures: list[str]) -> str:
    """Markdown summary of an estimates document."""
    lines = [
        f"# Identification of {doc['model']['name']}",
        "",
        f"Log `{doc['log']['path']}`: {doc['log']['samples']} samples used"
        + (
            f", q̇ and q̈ estimated (zero-phase Butterworth, cutoff "
            f"{doc['log']['cutoff_hz']:g} Hz, {doc['log']['trimmed']} samples dropped at "
            "each end)"
            if doc["log"]["filtered"]
            else ", q̇ and q̈ as logged"
        )
        + ".",
        "",
        f"cond(W_b) {doc['cond']:.4g} ({doc['cond_definition']}). "
        f"Consistent estimate: {doc['consistent']['message']} "
        f"(success: {doc['consistent']['success']}). `armdyn verify identified.urdf`: "
        + (
            "passed."
            if doc["verify"]["passed"]
            else f"FAILED ({', '.join(doc['verify']['failed'])})."
        ),
        "",
        "## Residual RMS per joint (N m)",
        "",
        "| joint | OLS | WLS | consistent | noise σ (WLS residuals) |",
        "|---|---|---|---|---|",
    ]
    for j, name in enumerate(doc["joints"]):
        r = doc["residual_rms"]
        lines.append(
            f"| {name} | {r['ols'][j]:.4g} | {r['wls'][j]:.4g} | "
            f"{r['consistent'][j]:.4g} | {doc['noise_sigma'][j]:.4g} |"
        )
    if "validation" in doc:
        v = doc["validation"]
        lines += [
            "",
            f"Held-out log `{v['path']}`: torque RMS error per joint (WLS) "
            + ", ".join(f"{x:.4g}" for x in v["rms_wls"])
            + "; consistent "
            + ", ".join(f"{x:.4g}" for x in v["rms_consistent"])
            + ".",
        ]
    lines += [
        "",
        "## Base parameters",
        "",
        "| parameter | OLS | WLS | σ (WLS) | consistent |",
        "|---|---|---|---|---|",
    ]
    b = doc["base"]
    for i, name in enumerate(b["names"]):
        lines.append(
            f"| `{name}` | {b['ols'][i]:.6g} | {b['wls'][i]:.6g} | "
            f"{b['wls_std'][i]:.3g} | {b['consistent'][i]:.6g} |"
        )
    if doc.get("armature"):
        lines += [
            "",
            "## Armature (reflected rotor inertia, kg m² or kg)",
            "",
            "| joint | WLS | σ (WLS) | consistent | base parameters it enters |",
            "|---|---|---|---|---|",
        ]
        for joint, arm in doc["armature"].items():
            wls_value, std = (
                (f"{arm['value']:.6g}", f"{arm['std']:.3g}")
                if arm["separable"]
                else ("not separable", "")
            )
            lines.append(
                f"| {joint} | {wls_value} | {std} | {arm['consistent']:.6g} | "
                + ", ".join(f"`{b}`" for b in arm["base"])
                + " |"
            )
    lines += [
        "",
        "## Consistent bodies (link frame, inertia about the COM)",
        "",
        "| link | mass (kg) | COM (m) | Ixx, Ixy, Ixz, Iyy, Iyz, Izz (kg m²) |",
        "|---|---|---|---|",
    ]
    for link, body in doc["consistent"]["bodies"].items():
        lines.append(
            f"| {link} | {body['mass']:.6g} | "
            + ", ".join(f"{x:.4g}" for x in body["com"])
            + " | "
            + ", ".join(f"{x:.4g}" for x in body["inertia"])
            + " |"
        )
    lines += [""] + [f"![{f}]({f})" for f in figures] + [""]
    return "\n".join(lines)
