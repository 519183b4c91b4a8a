"""The manifest of a symbolic model's generated folder (what :func:`derive.codegen.generate`
records beside the C: joints, parameters, layouts, files, tool versions)."""

from __future__ import annotations

import importlib.metadata

import numpy as np

from .batch_c import BATCH_KEY
from .entry_points import INPUTS, EntryPoint, input_size
from .manifest import Manifest
from .manifest_fields import CFiles, EntryLayout, Joint, Layouts, UrdfSource
from .manifest_maps import BaseMap, FrictionColumns, MimicMap
from .options import DeriveOptions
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


def manifest_of(
    model: SymbolicModel,
    name: str,
    command: str,
    urdf_label: str,
    options: DeriveOptions,
    casadi_symbols: dict[str, str],
    eps: list[EntryPoint],
    c_files: CFiles,
) -> Manifest:
    """The manifest of ``model`` generated as ``name`` with entry points ``eps`` (the file
    list is added by :meth:`Manifest.with_files`)."""
    tree = model.tree
    n, p, nq = model.nv, model.n_params, model.nq
    joints = tuple(
        Joint(
            b.joint,
            b.joint_type,
            b.name,
            tree.bodies[b.parent].joint if b.parent >= 0 else None,
            b.lower,
            b.upper,
            b.velocity,
            b.effort,
            b.mimic,
        )
        for b in (tree.bodies[i] for i in _coordinate_bodies(model))
    )
    used = {arg for ep in eps for arg in ep.inputs}
    batch = {
        "symbol": f"{name}_{BATCH_KEY}",
        "shape": ["N", n, p],
        "order": "row-major",
        "inputs": ["N", "q", "dq", "v", "a"],
        "input_shape": ["N", n],
        "note": "size_t N samples; sample k reads q + k*nv and writes Y + k*nv*n_params",
    }
    if tree.floating:
        batch.update(
            q_shape=["N", nq],
            note="size_t N samples; sample k reads q + k*nq, dq + k*nv (v, a alike) "
            "and writes Y + k*nv*n_params",
        )
    layouts = Layouts(
        {ep.key: _layout(ep, n, p) for ep in eps},
        {arg: input_size(arg, n, p, nq) for arg in INPUTS if arg in used},
        {BATCH_KEY: batch},
    )
    base = model.base
    return Manifest(
        name=name,
        robot_name=tree.name,
        urdf=UrdfSource(urdf_label, tree.sha256),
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
        base=None
        if base is None
        else BaseMap(
            tuple(base.columns),
            tuple(tuple(float(x) for x in row) for row in base.K),
            tuple(tuple(row) for row in base.K_exact),
            base.rank_tol,
        ),
        friction=FrictionColumns(
            tuple(model.friction),
            model.coulomb_width,
            "tanh(dq / width)" if model.coulomb_width > 0 else "sign(dq)",
            len(model.friction),
        )
        if model.friction
        else None,
        c_api={ep.key: f"{name}_{ep.key}" for ep in eps},
        c_files=c_files,
        layouts=layouts,
        warnings=list(tree.warnings),
        tools=tool_versions(),
        casadi_external=casadi_symbols,
        root=tree.root,
        nq=nq,
        mimic=None if model.coupling is None else MimicMap.from_json(model.coupling.as_dict(tree)),
    )


def _coordinate_bodies(model: SymbolicModel) -> list[int]:
    """The tree's bodies listed as the manifest's joints: every body (the free-flyer base
    too), or the independent ones with coupled mimic joints."""
    if model.coupling is None:
        return list(range(len(model.tree.bodies)))
    return list(model.coupling.independent)


def _layout(ep: EntryPoint, n: int, p: int) -> EntryLayout:
    """The manifest's layout of one entry point (a single output's name is not recorded)."""
    names = [""] if ep.single else ep.output_names
    return EntryLayout(
        ep.inputs, tuple(zip(names, ep.output_shapes(n, p), strict=True)), ep.single, ep.layout_note
    )
