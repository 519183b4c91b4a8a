"""The manifest of a symbolic model's generated folder (what :func:`derive.codegen.generate`
records beside the C: joints, parameters, layouts, files, tool versions)."""

from __future__ import annotations

import importlib.metadata

import numpy as np

from .batch_c import BATCH_KEY
from .entry_points import INPUTS, EntryPoint, input_size
from .manifest import Manifest
from .regressor import SymbolicModel


def tool_versions() -> dict[str, str]:
    """Versions of the libraries that shaped the generated code."""
    names = ("armdyn", "casadi", "yourdfpy", "lxml", "numpy")
    out = {}
    for n in names:
        try:
            out[n] = importlib.metadata.version(n)
        except importlib.metadata.PackageNotFoundError:
            out[n] = "unknown"
    return out


def manifest_of(model: SymbolicModel, name: str, command: str, urdf_label: str,
                options: dict, casadi_symbols: dict[str, str], eps: list[EntryPoint],
                c_files: dict) -> Manifest:
    """The manifest of ``model`` generated as ``name`` with entry points ``eps`` (the file
    list is added by :meth:`Manifest.with_files`)."""
    tree = model.tree
    n, p, nq = model.nv, model.n_params, model.nq
    joints = [{"name": b.joint, "type": b.joint_type, "link": b.name,
               "parent": tree.bodies[b.parent].joint if b.parent >= 0 else None,
               "lower": b.lower, "upper": b.upper, "velocity": b.velocity, "effort": b.effort,
               "mimic": b.mimic} for b in (tree.bodies[i] for i in _coordinate_bodies(model))]
    layouts: dict = {ep.key: _layout(ep, n, p) for ep in eps}
    used = {arg for ep in eps for arg in ep.inputs}
    layouts.update({arg: [input_size(arg, n, p, nq)] for arg in INPUTS if arg in used})
    layouts[BATCH_KEY] = {
        "symbol": f"{name}_{BATCH_KEY}", "shape": ["N", n, p], "order": "row-major",
        "inputs": ["N", "q", "dq", "v", "a"], "input_shape": ["N", n],
        "note": "size_t N samples; sample k reads q + k*nv and writes Y + k*nv*n_params"}
    if tree.floating:
        layouts[BATCH_KEY].update(
            q_shape=["N", nq],
            note="size_t N samples; sample k reads q + k*nq, dq + k*nv (v, a alike) and "
                 "writes Y + k*nv*n_params")
    return Manifest(
        name=name,
        robot_name=tree.name,
        urdf={"path": urdf_label, "sha256": tree.sha256},
        command=command,
        nv=n,
        n_params=p,
        params=model.params,
        options=options,
        gravity=[float(g) for g in tree.gravity],
        joints=joints,
        param_names=list(model.param_names),
        theta=[float(x) for x in np.asarray(model.theta)],
        standard_param_names=list(tree.param_names),
        standard_theta=[float(x) for x in tree.theta],
        base=None if model.base is None else {
            "columns": list(model.base.columns),
            "K": [[float(x) for x in row] for row in model.base.K],
            "K_exact": [list(row) for row in model.base.K_exact],
            "rank_tol": model.base.rank_tol,
            "note": "theta_base = K @ standard_theta; Y_base = Y_standard[:, columns]",
        },
        friction={"kinds": list(model.friction), "coulomb_width": model.coulomb_width,
                  "coulomb": "tanh(dq / width)" if model.coulomb_width > 0 else "sign(dq)",
                  "columns_per_joint": len(model.friction)} if model.friction else None,
        c_api={ep.key: f"{name}_{ep.key}" for ep in eps},
        c_files=c_files,
        layouts=layouts,
        warnings=list(tree.warnings),
        tools=tool_versions(),
        casadi_external=casadi_symbols,
        root=tree.root,
        nq=nq,
        mimic=None if model.coupling is None else model.coupling.as_dict(tree),
    )


def _coordinate_bodies(model: SymbolicModel) -> list[int]:
    """The tree's bodies listed as the manifest's joints: every body (the free-flyer base
    too), or the independent ones with coupled mimic joints."""
    if model.coupling is None:
        return list(range(len(model.tree.bodies)))
    return list(model.coupling.independent)


def _layout(ep: EntryPoint, n: int, p: int) -> dict:
    """The manifest's layout of one entry point: ``shape`` (single output) or ``outputs``."""
    shapes = ep.output_shapes(n, p)
    layout: dict = {}
    if ep.single:
        layout["shape"] = list(shapes[0])
    else:
        layout["outputs"] = [{"name": o, "shape": list(s)}
                             for o, s in zip(ep.output_names, shapes, strict=True)]
    layout.update({"order": "row-major", "inputs": list(ep.inputs)})
    if ep.layout_note is not None:
        layout["note"] = ep.layout_note
    return layout
