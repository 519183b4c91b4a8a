"""What a URDF must satisfy before a tree is built from it (one error line each, naming the
file, the element and the fix): size, structure, limits, mimic joints, inertias."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from lxml import etree

from ._xmlcheck import MAX_MAGNITUDE, quote_name
from .arrays import FloatArray
from .errors import (
    ImpossibleInertiaError,
    UnsupportedJointError,
    URDFStructureError,
    URDFValueError,
)
from .mimic import Coupling
from .tree import (
    MAX_ANCESTOR_PAIRS,
    MAX_LINKS,
    MAX_MOVING_JOINTS,
    MOVING_TYPES,
)
from .urdf_model import Joint


def check_size(path: object, root: etree._Element) -> None:
    """At most MAX_LINKS links and joints: checked first, so later checks stay fast."""
    if len(root.findall("link")) > MAX_LINKS or len(root.findall("joint")) > MAX_LINKS:
        raise URDFStructureError(
            path,
            "<robot>",
            f"has more than {MAX_LINKS} links or joints",
            "armdyn models robot arms; split the description",
        )


def check_structure(path: object, root: etree._Element, floating: bool = False) -> None:
    """Names unique, joints point at existing links, one root, no loops, known types.

    Every check is linear in the number of links and joints, so large files stay fast.
    """
    link_names = [el.get("name") for el in root.findall("link")]
    joints = root.findall("joint")
    for kind, names in (("link", link_names), ("joint", [j.get("name") for j in joints])):
        seen: set[str] = set()
        for n in names:
            if n is None or n == "":
                raise URDFStructureError(
                    path, f"<{kind}>", "has no name", f"give every <{kind}> a unique name"
                )
            if n in seen:
                raise URDFStructureError(
                    path,
                    f"{kind} {quote_name(n)}",
                    "is defined twice",
                    f"rename one of the two {kind}s",
                )
            seen.add(n)
    links = [n for n in link_names if n]  # all of them: each has a name, checked above
    if not links:
        raise URDFStructureError(path, "<robot>", "has no <link>", "add the robot's links")
    link_set = set(links)
    joint_by_name = {j.get("name"): j for j in joints}
    parent_of: dict[str, str] = {}
    children: dict[str, list[str]] = {}
    n_moving = 0
    moving_child: set[str] = set()
    for j in joints:
        label = f"joint {quote_name(j.get('name'))}"
        jtype = j.get("type")
        if jtype in ("floating", "planar"):
            raise UnsupportedJointError(
                path,
                label,
                f"type {jtype!r} is not supported yet",
                "use revolute, continuous, prismatic or fixed joints",
            )
        if jtype not in (*MOVING_TYPES, "fixed"):
            raise UnsupportedJointError(
                path,
                label,
                f"unknown type {quote_name(jtype)}",
                "use revolute, continuous, prismatic or fixed",
            )
        ends: dict[str, str] = {}
        for end in ("parent", "child"):
            el = j.find(end)
            name = None if el is None else el.get("link")
            if name is None:
                raise URDFStructureError(
                    path, label, f"has no <{end} link=...>", f"add the {end} link"
                )
            if name not in link_set:
                raise URDFStructureError(
                    path,
                    label,
                    f"{end} link {quote_name(name)} does not exist",
                    "define that link or fix the name",
                )
            ends[end] = name
        child, parent = ends["child"], ends["parent"]
        if child == parent:
            raise URDFStructureError(
                path,
                label,
                f"connects link {quote_name(child)} to itself",
                "a joint's parent and child must be different links",
            )
        if child in parent_of:
            if _is_ancestor(child, parent, parent_of):
                raise URDFStructureError(
                    path,
                    label,
                    "closes a kinematic loop",
                    "a URDF must be a tree; remove one joint of the loop",
                )
            raise URDFStructureError(
                path,
                label,
                f"link {quote_name(child)} has a second parent",
                "a URDF must be a tree: each link has one parent joint",
            )
        parent_of[child] = parent
        children.setdefault(parent, []).append(child)
        _check_mimic(path, j, label, joint_by_name)
        if jtype in MOVING_TYPES:
            n_moving += 1
            moving_child.add(child)
            axis = j.find("axis")
            text = None if axis is None else axis.get("xyz")  # required in <axis> (_xmlcheck)
            xyz = [1.0, 0.0, 0.0] if text is None else [float(s) for s in text.split()]
            if max(abs(x) for x in xyz) < 1e-9:
                raise URDFValueError(
                    path, f"{label} <axis xyz>", "is the zero vector", "give a non-zero axis"
                )
            _check_limit(path, j, label, jtype)
    roots = [n for n in links if n not in parent_of]
    if len(roots) != 1:
        problem = (
            "has no root link (kinematic loop)"
            if not roots
            else (f"has {len(roots)} root links ({', '.join(quote_name(r) for r in roots[:3])})")
        )
        raise URDFStructureError(
            path, "<robot>", problem, "connect all links into one tree with a single root"
        )
    reached, stack = {roots[0]}, [roots[0]]
    depth, pairs = {roots[0]: 0}, 0  # movable joints from the root to each link
    while stack:  # a loop not touching the root leaves its links unreachable from the root
        link = stack.pop()
        for c in children.get(link, []):
            if c not in reached:
                reached.add(c)
                stack.append(c)
                depth[c] = depth[link] + (c in moving_child)
                pairs += depth[c] if c in moving_child else 0
    for name in links:
        if name not in reached:
            raise URDFStructureError(
                path,
                f"link {quote_name(name)}",
                "is on a kinematic loop not connected to the root",
                "a URDF must be a tree; remove one joint of the loop",
            )
    if n_moving == 0 and not floating:
        raise URDFStructureError(
            path, "<robot>", "has no movable joint", "add a revolute, continuous or prismatic joint"
        )
    if n_moving > MAX_MOVING_JOINTS:
        raise URDFStructureError(
            path,
            "<robot>",
            f"has {n_moving} movable joints, more than {MAX_MOVING_JOINTS}",
            "armdyn's symbolic model grows like n^2; model fewer joints",
        )
    if pairs > MAX_ANCESTOR_PAIRS:
        raise URDFStructureError(
            path,
            "<robot>",
            f"has {pairs} pairs of a movable joint and a movable ancestor "
            f"(or itself), more than {MAX_ANCESTOR_PAIRS}",
            "armdyn's model and C grow with that number (a chain of n "
            "joints has n (n + 1) / 2); model fewer joints or lock some",
        )


def _check_limit(path: object, joint: etree._Element, label: str, jtype: str) -> None:
    """The URDF specification's <limit> rules, which Pinocchio's parser (urdfdom) enforces."""
    limit = joint.find("limit")
    if limit is None:
        if jtype != "continuous":
            raise URDFValueError(
                path,
                label,
                f"is {jtype} but has no <limit>",
                'add <limit lower="..." upper="..." effort="..." '
                'velocity="..."/> (or make it continuous)',
            )
        return
    for attr in ("effort", "velocity"):
        value = limit.get(attr)
        if value is None:
            raise URDFValueError(
                path,
                f"{label} <limit> {attr}",
                "is missing",
                f'add {attr}="..." (the URDF specification requires it)',
            )
        if float(value) < 0:
            raise URDFValueError(
                path, f"{label} <limit> {attr}", "is negative", f"give a {attr} limit >= 0"
            )
    lower, upper = float(limit.get("lower", 0.0)), float(limit.get("upper", 0.0))
    if jtype != "continuous" and lower > upper:
        raise URDFValueError(path, f"{label} <limit>", "has lower > upper", "swap lower and upper")


def _is_ancestor(link: str, of: str, parent_of: dict[str, str]) -> bool:
    """Whether ``link`` is ``of`` or one of its ancestors (walk bounded by the tree size)."""
    node, steps = of, 0
    while steps <= len(parent_of):
        if node == link:
            return True
        if node not in parent_of:
            return False
        node, steps = parent_of[node], steps + 1
    return False


def _check_mimic(
    path: object, joint: etree._Element, label: str, joint_by_name: dict[str | None, etree._Element]
) -> None:
    """A mimic names another existing joint, and following mimics never comes back."""
    mimic = joint.find("mimic")
    if mimic is None:
        return
    target = mimic.get("joint")
    if target not in joint_by_name:
        raise URDFStructureError(
            path,
            f"{label} <mimic>",
            f"names a missing joint {quote_name(target)}",
            "name an existing joint or remove <mimic>",
        )
    seen = {joint.get("name")}
    while target is not None:
        if target in seen:
            problem = (
                "mimics itself"
                if len(seen) == 1
                else f"is on a cycle of mimic joints through {quote_name(target)}"
            )
            raise URDFStructureError(
                path,
                f"{label} <mimic>",
                problem,
                "a joint must mimic another joint that is not a mimic of it",
            )
        seen.add(target)
        nxt = joint_by_name.get(target)
        el = None if nxt is None else nxt.find("mimic")
        target = None if el is None else el.get("joint")


INERTIA_NOISE = 1e-12
"""kg m^2: violations below this (rounding noise of a zero inertia) are no violations."""


def inertia_problem(ic: FloatArray) -> tuple[str, str] | None:
    """Why a rotational inertia about the COM is impossible (problem, hint), or None."""
    scale = max(float(np.abs(ic).max()), 1e-300)
    eig = np.linalg.eigvalsh(0.5 * (ic + ic.T))
    tol = 1e-9 * scale + INERTIA_NOISE
    if eig.min() < -tol:
        return (
            "is not positive semi-definite",
            "check the signs of ixy, ixz, iyz and the diagonal",
        )
    a, b, c = eig
    if a + b < c - tol:
        return (
            "violates the triangle inequality of principal moments",
            "no rigid body has these moments; recompute the inertia",
        )
    return None


def massless_problem(m: float, ic: FloatArray) -> tuple[str, str] | None:
    """A rotational inertia on a link of mass 0 (no rigid body), beyond rounding noise."""
    if m == 0 and float(np.abs(ic).max()) > INERTIA_NOISE:
        return (
            "is non-zero on a link of mass 0",
            "give the link its mass, or zero the inertia of a massless link",
        )
    return None


def check_coupling(path: object, coupling: Coupling) -> None:
    """Each follower's resolved map q = m q_leader + o within ±MAX_MAGNITUDE (a chain of
    mimics multiplies its multipliers: 1e200 twice would overflow M_r to inf)."""
    for f in coupling.followers:
        if not all(math.isfinite(x) and abs(x) <= MAX_MAGNITUDE for x in (f.multiplier, f.offset)):
            raise URDFValueError(
                path,
                f"joint {quote_name(f.joint)} <mimic>",
                f"resolves to q = {f.multiplier:g} q_{f.leader} + "
                f"{f.offset:g}, beyond ±{MAX_MAGNITUDE:g}",
                "give the multiplier and offset of a real coupling (or "
                "derive with --mimic independent)",
            )


def check_couplable(path: object, joints: Sequence[Joint], warnings: list[str]) -> None:
    """Under ``--mimic couple`` the joint a movable mimic joint follows must be movable (a
    fixed joint has no coordinate to follow). A ``<mimic>`` on a fixed joint couples nothing:
    it is ignored with a warning, as Pinocchio's mimic model ignores it (Talos' grippers)."""
    types = {j.name: j.type for j in joints}
    for j in sorted(joints, key=lambda jj: jj.name.encode()):
        if j.mimic is None:
            continue
        label = f"joint {quote_name(j.name)} <mimic>"
        if j.type not in MOVING_TYPES:
            warnings.append(
                f"joint {quote_name(j.name)} is {j.type}; its <mimic> of "
                f"{quote_name(j.mimic.joint)} is ignored, as Pinocchio does"
            )
            continue
        target = j.mimic.joint
        if types.get(target) not in MOVING_TYPES:
            raise UnsupportedJointError(
                path,
                label,
                f"mimics {quote_name(target)}, a "
                f"{types.get(target)} joint, which has no coordinate "
                "to follow",
                f"make {quote_name(target)} movable, "
                "remove <mimic>, or derive with --mimic independent",
            )


def impossible_inertia(path: object, links: list[tuple[str, str, str]]) -> ImpossibleInertiaError:
    """One error naming every link whose inertia no rigid body has: (link, problem, hint)."""
    warn = "or derive with --inertia-check warn"
    names = tuple(name for name, _, _ in links)
    if len(links) == 1:
        name, problem, hint = links[0]
        return ImpossibleInertiaError(
            path,
            names,
            f"link {quote_name(name)} <inertial> <inertia>",
            problem,
            f"{hint} ({warn})",
        )
    hints = "; ".join(dict.fromkeys(h for _, _, h in links))
    return ImpossibleInertiaError(
        path,
        names,
        f"{len(links)} links' <inertial> <inertia>",
        ", ".join(f"{quote_name(n)} {p}" for n, p, _ in links),
        f"{hints} ({warn})",
    )
