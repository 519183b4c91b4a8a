"""URDF -> armdyn's validated kinematic tree (:mod:`derive.tree`).

The raw XML is checked first (:mod:`derive._xmlcheck`, :mod:`derive._elements`), then
its elements are read (:mod:`derive.urdf_model`), and the tree is built; :mod:`derive.tree_checks`
holds the structural and physical checks.
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Iterator
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
from lxml import etree

from . import urdf_model
from ._elements import ElementFinding, element_findings
from ._xmlcheck import quote_name, read_urdf_xml
from .arrays import FloatArray
from .errors import (
    URDFError,
    URDFValueError,
)
from .floating import FREE_FLYER, ROOT_JOINT
from .inertia import pack_theta, transform_theta
from .options import DeriveOptions, InertiaCheck, MimicKind, RootKind
from .tree import (
    Body,
    KinematicTree,
    massless_bodies,
)
from .tree_checks import (
    check_couplable,
    check_coupling,
    check_size,
    check_structure,
    impossible_inertia,
    inertia_problem,
    massless_problem,
)
from .urdf_model import parse_robot

_IGNORED_FOR_DYNAMICS = ("link/visual", "link/collision", "material")
"""Elements armdyn does not use; removed before the elements are read (:mod:`derive.urdf_model`),
so that odd geometry or colors cannot stop a derive."""


def load_tree(
    path: str | os.PathLike[str],
    options: DeriveOptions | None = None,
    *,
    label: str | os.PathLike[str] | None = None,
    **choices: Any,
) -> KinematicTree:
    """Read a URDF into a validated kinematic tree.

    Args:
        path: the URDF file.
        options: how to read it (:class:`derive.options.DeriveOptions`): ``inertia``
            (``strict`` rejects a rotational inertia that no rigid body has; ``warn`` accepts
            it with one warning line per link, as Pinocchio does), ``strict_urdf`` (reject
            every element URDF parsers skip), ``lenient_urdf`` (only warn about a near-miss
            of an element that decides the dynamics, otherwise an error), ``root``
            (``fixed``, or ``free-flyer``: the root link floats, docs/derive.md, "Floating
            base") and ``mimic`` (``independent`` or ``couple``: docs/derive.md, "Mimic
            joints"). Without it, ``choices`` are its fields (``inertia="warn"``, ...).
        label: the file's name as the user gave it (default ``path``): a ``<robot>`` without
            a name takes its stem, so that a copy of the file (a folder's ``source.urdf``)
            gives the same model.

    Returns:
        The tree, bodies in Pinocchio's joint order.

    Raises:
        URDFError: for every file armdyn cannot use, with the element and a fix.
        OptionError: a bad choice (checked by ``DeriveOptions``, the one place of the rules).
    """
    if options is None:
        options = DeriveOptions(**choices)
    elif choices:
        raise TypeError("load_tree takes options or its fields, not both")
    strict_urdf, lenient_urdf = options.strict_urdf, options.lenient_urdf
    inertia, root_kind, mimic_kind = options.inertia, options.root, options.mimic
    data, root = read_urdf_xml(path)
    check_size(path, root)
    findings = element_findings(root)
    refused = [f for f in findings if strict_urdf or (f.decides_dynamics and not lenient_urdf)]
    if refused:
        raise refused[0].error(path, strict_urdf)
    try:
        tree = _load(
            path,
            data,
            root,
            inertia,
            root_kind,
            mimic_kind,
            Path(str(label if label is not None else path)).stem,
        )
    except URDFError as err:
        owner = err.element.split(" <")[0]  # joint 'j2', link 'l1' or <robot>
        near = [f for f in findings if f.element == owner or f.element.startswith(owner + " ")]
        if not near:
            raise
        raise _with_note(err, near[0]) from err
    notes = tuple(f.warning() for f in findings)
    return replace(tree, warnings=(*notes, *tree.warnings))


def _with_note(err: URDFError, finding: ElementFinding) -> URDFError:
    """The same error, its hint naming a skipped element of the same link or joint."""
    noted = type(err).__new__(type(err))
    noted.__dict__.update(err.__dict__)
    URDFError.__init__(
        noted,
        err.path,
        err.element,
        err.problem,
        f"{err.hint} (note: {finding.where} {finding.problem})",
    )
    return noted


def _load(
    path: str | os.PathLike[str],
    data: bytes,
    root: etree._Element,
    inertia: InertiaCheck,
    root_kind: RootKind,
    mimic_kind: MimicKind,
    stem: str,
) -> KinematicTree:
    check_structure(path, root, floating=root_kind == FREE_FLYER)
    for xpath in _IGNORED_FOR_DYNAMICS:
        for el in root.findall(xpath):
            parent = el.getparent()
            if parent is not None:  # always: the path has a parent step
                parent.remove(el)
    unnamed = not root.get("name")
    if unnamed:  # required by the specification, but vendor files omit it; so does Pinocchio
        root.set("name", stem or "robot")
    tree = _build(
        path, hashlib.sha256(data).hexdigest(), parse_robot(root), inertia, root_kind, mimic_kind
    )
    if unnamed:
        note = f"<robot> has no name; armdyn uses the file's, {quote_name(root.get('name'))}"
        tree = replace(tree, warnings=(note, *tree.warnings))
    return tree


def _origin(origin: FloatArray | None) -> FloatArray:
    return np.eye(4) if origin is None else np.asarray(origin, dtype=float)


def _link_theta(
    path: object,
    link: urdf_model.Link,
    inertia: InertiaCheck,
    warnings: list[str],
    impossible: list[tuple[str, str, str]],
) -> FloatArray:
    """Standard parameters of a URDF link about its own frame; under ``strict`` an impossible
    inertia is appended to ``impossible`` as (link, problem, hint), raised once for all."""
    inertial = link.inertial
    if inertial is None:
        return np.zeros(10)
    label = f"link {quote_name(link.name)} <inertial>"
    m = float(inertial.mass if inertial.mass is not None else 0.0)
    if m < 0:
        raise URDFValueError(path, f"{label} <mass>", "is negative", "give a mass >= 0 kg")
    ic = np.asarray(inertial.inertia if inertial.inertia is not None else np.zeros((3, 3)))
    problem = inertia_problem(ic) or massless_problem(m, ic)
    if problem is not None:
        if inertia == "strict":
            impossible.append((link.name, *problem))
            return np.zeros(10)
        warnings.append(
            f"link {quote_name(link.name)}: the inertia {problem[0]}; kept as "
            "given (--inertia-check warn)"
        )
    T = _origin(inertial.origin)
    R, c = T[:3, :3], T[:3, 3]
    i_origin = R @ ic @ R.T + m * (c @ c * np.eye(3) - np.outer(c, c))
    return pack_theta(m, m * c, i_origin)


def _build(
    path: object,
    sha: str,
    robot: urdf_model.Robot,
    inertia: InertiaCheck,
    root_kind: RootKind = "fixed",
    mimic_kind: MimicKind = "independent",
) -> KinematicTree:
    links = {link.name: link for link in robot.links}
    children: dict[str, list[urdf_model.Joint]] = {}
    child_links = set()
    for joint in robot.joints:
        children.setdefault(joint.parent, []).append(joint)
        child_links.add(joint.child)
    root = next(name for name in links if name not in child_links)
    bodies: list[Body] = []
    thetas: list[FloatArray] = []
    warnings: list[str] = []
    impossible: list[tuple[str, str, str]] = []
    if mimic_kind == "couple":
        check_couplable(path, robot.joints, warnings)

    # Depth first, children by joint name (Pinocchio's order), with an explicit stack: a long
    # chain of fixed joints must not hit Python's recursion limit.
    def kids(link_name: str) -> Iterator[urdf_model.Joint]:
        return iter(sorted(children.get(link_name, []), key=lambda jj: jj.name.encode()))

    if root_kind == FREE_FLYER:  # the root link floats: body 0, Pinocchio's root_joint
        bodies.append(
            Body(
                name=root,
                joint=ROOT_JOINT,
                joint_type=FREE_FLYER,
                parent=-1,
                placement=np.eye(4),
                axis=np.zeros(3),
                theta=np.zeros(10),
            )
        )
        thetas.append(_link_theta(path, links[root], inertia, warnings, impossible))
    stack = [(kids(root), len(bodies) - 1, np.eye(4))]
    while stack:
        it, body, T_body_link = stack[-1]
        j = next(it, None)
        if j is None:
            stack.pop()
            continue
        T_joint = T_body_link @ _origin(j.origin)
        if j.type == "fixed":
            if body >= 0:
                link_theta = _link_theta(path, links[j.child], inertia, warnings, impossible)
                thetas[body] += transform_theta(link_theta, T_joint)
            stack.append((kids(j.child), body, T_joint))
            continue
        axis = np.asarray(j.axis if j.axis is not None else [1.0, 0.0, 0.0], dtype=float)
        axis = axis / np.abs(axis).max()
        lim = j.limit
        mimic = j.mimic.joint if j.mimic is not None else None
        if mimic is not None and mimic_kind != "couple":
            warnings.append(
                f"joint {quote_name(j.name)} mimics {quote_name(mimic)}; "
                "armdyn keeps it as an independent joint, as Pinocchio does"
            )
        bodies.append(
            Body(
                name=j.child,
                joint=j.name,
                joint_type=j.type,
                parent=body,
                placement=T_joint,
                axis=axis / np.linalg.norm(axis),
                theta=np.zeros(10),
                lower=None if lim is None or j.type == "continuous" else lim.lower,
                upper=None if lim is None or j.type == "continuous" else lim.upper,
                velocity=None if lim is None else lim.velocity,
                effort=None if lim is None else lim.effort,
                mimic=mimic,
                mimic_multiplier=_mimic_value(j.mimic, "multiplier", 1.0),
                mimic_offset=_mimic_value(j.mimic, "offset", 0.0),
                damping=float(getattr(j.dynamics, "damping", None) or 0.0),
                friction=float(getattr(j.dynamics, "friction", None) or 0.0),
            )
        )
        thetas.append(_link_theta(path, links[j.child], inertia, warnings, impossible))
        stack.append((kids(j.child), len(bodies) - 1, np.eye(4)))

    if impossible:
        raise impossible_inertia(path, impossible)
    for b, t in zip(bodies, thetas, strict=True):
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(b.placement))):
            raise URDFValueError(
                path,
                f"link {quote_name(b.name)}",
                "has inertial parameters or a placement that overflow",
                "give masses, inertias and origins in SI units",
            )
    bodies = [_with_theta(b, t) for b, t in zip(bodies, thetas, strict=True)]
    _massless_subtrees(bodies, warnings)
    _massless_links(bodies, warnings)
    name = robot.name
    tree = KinematicTree(
        name=name,
        path=str(path),
        sha256=sha,
        bodies=tuple(bodies),
        warnings=tuple(warnings),
        root=root_kind,
        mimic=mimic_kind,
    )
    if tree.coupling is not None:
        check_coupling(path, tree.coupling)
    return tree


def _mimic_value(mimic: urdf_model.Mimic | None, attr: str, default: float) -> float:
    """A ``<mimic>`` attribute as a float, ``default`` without ``<mimic>`` or the attribute."""
    value = None if mimic is None else getattr(mimic, attr, None)
    return default if value is None else float(value)


def _massless_subtrees(bodies: list[Body], warnings: list[str]) -> None:
    """Warn at the top joint of each massless subtree (Romeo's fingers have no <inertial>);
    kept, as massless links are (docs/zoo.md)."""
    light = set(massless_bodies(bodies))
    for i in sorted(light):
        if bodies[i].parent < 0 or bodies[i].parent not in light:
            warnings.append(
                f"joint {quote_name(bodies[i].joint)} (and any joint below it) "
                "moves only massless links, so M is singular and the forward "
                "dynamics undefined; give its links <inertial> elements or make "
                "it fixed"
            )


def _massless_links(bodies: list[Body], warnings: list[str]) -> None:
    """One note naming the links without mass that carry massive links below them (an
    ``<inertial>`` forgotten, or a massless link between two joints on purpose): the model
    is well defined, but a missing mass changes it silently."""
    light = set(massless_bodies(bodies))
    names = [b.name for i, b in enumerate(bodies) if b.theta[0] == 0 and i not in light]
    if names:
        shown = ", ".join(quote_name(x) for x in names[:_SHOWN_LINKS]) + (
            f" and {len(names) - _SHOWN_LINKS} more" if len(names) > _SHOWN_LINKS else ""
        )
        warnings.append(
            f"link{'s' if len(names) > 1 else ''} {shown} "
            f"{'have' if len(names) > 1 else 'has'} no mass but carr"
            f"{'y' if len(names) > 1 else 'ies'} links with mass; give "
            f"{'them' if len(names) > 1 else 'it'} an <inertial> if that is not "
            "meant"
        )


_SHOWN_LINKS = 5


def _with_theta(body: Body, theta: FloatArray) -> Body:
    return replace(body, theta=theta)


__all__ = ["load_tree"]
