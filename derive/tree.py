"""URDF -> armdyn's validated kinematic tree.

The raw XML is checked first (`_xmlcheck`), then yourdfpy reads it into its objects, from
which the tree is built: one moving body per revolute, continuous or prismatic joint, with
fixed joints merged into the parent's inertia and placements. Bodies are ordered like
Pinocchio's URDF parser orders its joints (depth first, children by joint name), so q, θ
and every array of armdyn line up with Pinocchio's.
"""

from __future__ import annotations

import functools
import hashlib
import io
import math
import os
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import yourdfpy
from lxml import etree

from ._elements import ElementFinding, element_findings
from ._xmlcheck import MAX_MAGNITUDE, quote_name, read_urdf_xml
from .errors import (
    ImpossibleInertiaError,
    UnsupportedJointError,
    URDFError,
    URDFStructureError,
    URDFValueError,
)
from .floating import FREE_FLYER, NQ_FREE_FLYER, NV_FREE_FLYER, ROOT_JOINT
from .inertia import pack_theta, transform_theta
from .options import DeriveOptions, MimicKind, RootKind

MOVING_TYPES = ("revolute", "continuous", "prismatic")
PARAM_SUFFIXES = ("m", "mcx", "mcy", "mcz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")
"""The 10 standard parameters of a body, in Pinocchio's ``toDynamicParameters`` order."""

GRAVITY = np.array([0.0, 0.0, -9.81])

MAX_LINKS = 5000
"""Most links (and so joints) accepted; beyond that a file is not a robot arm."""
MAX_MOVING_JOINTS = 128
"""Most movable joints accepted (TIAGo dual has 101)."""
MAX_ANCESTOR_PAIRS = 1024
"""Most (joint, movable ancestor or itself) pairs accepted: the symbolic model, its C and the
compile grow with this sum of the joints' depths (Talos full 282, TIAGo dual 930, a chain of
n joints n (n + 1) / 2: at most a chain of 44), docs/robustness.md, "Size and time"."""

_IGNORED_FOR_DYNAMICS = ("link/visual", "link/collision", "material")
"""Elements armdyn does not use; removed before yourdfpy reads the file, so that odd geometry
or colors (which yourdfpy parses strictly) cannot stop a derive."""


@dataclass(frozen=True)
class Body:
    """One moving body: the child link of a movable joint, with fixed children merged.

    Attributes:
        name: the URDF child link's name.
        joint: the URDF joint's name.
        joint_type: ``revolute``, ``continuous``, ``prismatic``, or ``free-flyer`` for the
            floating base (body 0 under ``--root free-flyer``: the URDF's root link).
        parent: index of the parent body, -1 for the world (the fixed base).
        placement: (4, 4) homogeneous transform from the parent body frame to this body's
            frame at q = 0 (fixed joints in between composed in).
        axis: (3,) unit joint axis in this body's frame (zeros for the free-flyer).
        theta: (10,) standard parameters [m, m c, I_o] about the body origin, body frame
            (kg, kg m, kg m^2).
        lower, upper, velocity, effort: joint limits (rad or m, rad/s or m/s, N m or N);
            None where the URDF gives none.
        mimic: name of the mimicked joint, or None.
        mimic_multiplier, mimic_offset: the ``<mimic multiplier offset>`` of a mimic joint,
            q = multiplier q_mimicked + offset (1 and 0 where absent, as in urdfdom).
        damping, friction: the URDF's ``<dynamics damping friction>`` (viscous N m s/rad and
            Coulomb N m, or N s/m and N), 0 where absent.
    """

    name: str
    joint: str
    joint_type: str
    parent: int
    placement: np.ndarray
    axis: np.ndarray
    theta: np.ndarray
    lower: float | None = None
    upper: float | None = None
    velocity: float | None = None
    effort: float | None = None
    mimic: str | None = None
    damping: float = 0.0
    friction: float = 0.0
    mimic_multiplier: float = 1.0
    mimic_offset: float = 0.0


@dataclass(frozen=True)
class KinematicTree:
    """A robot as armdyn models it: moving bodies in q order and gravity.

    Each body has one degree of freedom, except the free-flyer base (body 0 when ``root``
    is ``free-flyer``), which has 7 configuration and 6 velocity coordinates, first in q and
    in q̇ (:mod:`derive.floating`).

    Attributes:
        name: the robot's name in the URDF.
        path: the URDF file as given.
        sha256: hash of the URDF's bytes (hex).
        bodies: the moving bodies, in q order.
        gravity: (3,) gravity in the base frame (m/s^2).
        warnings: one-line notes for the user (e.g. mimic joints kept independent).
        root: ``fixed`` or ``free-flyer``.
        mimic: ``independent`` (every movable joint is a coordinate) or ``couple`` (mimic
            joints follow their leaders: :attr:`coupling`).
    """

    name: str
    path: str
    sha256: str
    bodies: tuple[Body, ...]
    gravity: np.ndarray = field(default_factory=lambda: GRAVITY.copy())
    warnings: tuple[str, ...] = ()
    root: RootKind = "fixed"
    mimic: MimicKind = "independent"

    @functools.cached_property
    def coupling(self):
        """The :class:`derive.mimic.Coupling` of a ``couple`` tree with mimic joints (the
        generalized coordinates are then the independent joints only), else None."""
        if self.mimic != "couple" or not any(b.mimic for b in self.bodies):
            return None
        from .mimic import coupling_of

        return coupling_of(self)

    @property
    def floating(self) -> bool:
        """Whether body 0 is a free-flyer base."""
        return self.root == FREE_FLYER

    @property
    def nv(self) -> int:
        """Number of velocity coordinates (degrees of freedom): n joints, + 6 floating."""
        return len(self.bodies) + (NV_FREE_FLYER - 1 if self.floating else 0)

    @property
    def nq(self) -> int:
        """Number of configuration coordinates: n joints, + 7 floating."""
        return len(self.bodies) + (NQ_FREE_FLYER - 1 if self.floating else 0)

    @property
    def joint_bodies(self) -> list[int]:
        """Indices of the bodies of 1-dof joints (all but the free-flyer base)."""
        return [i for i, b in enumerate(self.bodies) if b.joint_type != FREE_FLYER]

    def v_index(self, i: int) -> int:
        """First index of body i's coordinates in q̇ (and in τ, v, a)."""
        return i + (NV_FREE_FLYER - 1 if self.floating and i > 0 else 0)

    def q_index(self, i: int) -> int:
        """First index of body i's coordinates in q."""
        return i + (NQ_FREE_FLYER - 1 if self.floating and i > 0 else 0)

    def body_nv(self, i: int) -> int:
        """Velocity coordinates of body i's joint: 6 for the free-flyer, else 1."""
        return NV_FREE_FLYER if self.bodies[i].joint_type == FREE_FLYER else 1

    @functools.cached_property
    def dof_parents(self) -> list[int]:
        """Parent of each velocity coordinate in M's sparsity (-1: none), length nv.

        A 1-dof joint's parent is the last coordinate of its parent body; the base's six
        form a chain (its 6x6 block of M is dense), so that M's tree-sparse factorization
        (:mod:`derive.forward`) needs no fill-in.
        """
        out = []
        for i, b in enumerate(self.bodies):
            first = self.v_index(i)
            if b.parent < 0:
                out.append(-1)
            else:
                out.append(self.v_index(b.parent) + self.body_nv(b.parent) - 1)
            out.extend(range(first, first + self.body_nv(i) - 1))
        return out

    @property
    def joint_names(self) -> list[str]:
        """URDF joint names in q order."""
        return [b.joint for b in self.bodies]

    @property
    def theta(self) -> np.ndarray:
        """(10 n,) standard parameters of the URDF, body after body."""
        return np.concatenate([b.theta for b in self.bodies])

    @property
    def param_names(self) -> list[str]:
        """Names ``link.m``, ``link.mcx``, ... in θ order."""
        return [f"{b.name}.{s}" for b in self.bodies for s in PARAM_SUFFIXES]


INERTIA_NOISE = 1e-12
"""kg m^2: violations below this (rounding noise of a zero inertia) are no violations."""


def load_tree(path: str | os.PathLike, options: DeriveOptions | None = None, *,
              label: str | os.PathLike | None = None, **choices: Any) -> KinematicTree:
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
    _check_size(path, root)
    findings = element_findings(root)
    refused = [f for f in findings if strict_urdf or (f.decides_dynamics and not lenient_urdf)]
    if refused:
        raise refused[0].error(path, strict_urdf)
    try:
        tree = _load(path, data, root, inertia, root_kind, mimic_kind,
                     Path(str(label if label is not None else path)).stem)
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
    URDFError.__init__(noted, err.path, err.element, err.problem,
                       f"{err.hint} (note: {finding.where} {finding.problem})")
    return noted


def _load(path: str | os.PathLike, data: bytes, root, inertia: str, root_kind: str,
          mimic_kind: str, stem: str) -> KinematicTree:
    _check_structure(path, root, floating=root_kind == FREE_FLYER)
    for xpath in _IGNORED_FOR_DYNAMICS:
        for el in root.findall(xpath):
            el.getparent().remove(el)
    unnamed = not root.get("name")
    if unnamed:  # required by the specification, but vendor files omit it; so does Pinocchio
        root.set("name", stem or "robot")
    try:
        urdf = yourdfpy.URDF.load(io.BytesIO(etree.tostring(root)), build_scene_graph=False,
                                  load_meshes=False, load_collision_meshes=False)
    except Exception as err:  # yourdfpy raises bare TypeErrors/ValueErrors on odd input
        raise URDFStructureError(path, "<robot>", f"yourdfpy cannot read it ({type(err).__name__})",
                                 "check the file against the URDF specification") from err
    tree = _build(path, hashlib.sha256(data).hexdigest(), urdf.robot, inertia, root_kind,
                  mimic_kind)
    if unnamed:
        note = f"<robot> has no name; armdyn uses the file's, {quote_name(root.get('name'))}"
        tree = replace(tree, warnings=(note, *tree.warnings))
    return tree


def _check_size(path: object, root) -> None:
    """At most MAX_LINKS links and joints: checked first, so later checks stay fast."""
    if len(root.findall("link")) > MAX_LINKS or len(root.findall("joint")) > MAX_LINKS:
        raise URDFStructureError(path, "<robot>", f"has more than {MAX_LINKS} links or joints",
                                 "armdyn models robot arms; split the description")


def _check_structure(path: object, root, floating: bool = False) -> None:
    """Names unique, joints point at existing links, one root, no loops, known types.

    Every check is linear in the number of links and joints, so large files stay fast.
    """
    links = [el.get("name") for el in root.findall("link")]
    joints = root.findall("joint")
    for kind, names in (("link", links), ("joint", [j.get("name") for j in joints])):
        seen: set[str] = set()
        for n in names:
            if n is None or n == "":
                raise URDFStructureError(path, f"<{kind}>", "has no name",
                                         f"give every <{kind}> a unique name")
            if n in seen:
                raise URDFStructureError(path, f"{kind} {quote_name(n)}", "is defined twice",
                                         f"rename one of the two {kind}s")
            seen.add(n)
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
            raise UnsupportedJointError(path, label, f"type {jtype!r} is not supported yet",
                                        "use revolute, continuous, prismatic or fixed joints")
        if jtype not in (*MOVING_TYPES, "fixed"):
            raise UnsupportedJointError(path, label, f"unknown type {quote_name(jtype)}",
                                        "use revolute, continuous, prismatic or fixed")
        for end in ("parent", "child"):
            el = j.find(end)
            name = None if el is None else el.get("link")
            if name is None:
                raise URDFStructureError(path, label, f"has no <{end} link=...>",
                                         f"add the {end} link")
            if name not in link_set:
                raise URDFStructureError(path, label,
                                         f"{end} link {quote_name(name)} does not exist",
                                         "define that link or fix the name")
        child, parent = j.find("child").get("link"), j.find("parent").get("link")
        if child == parent:
            raise URDFStructureError(path, label, f"connects link {quote_name(child)} to itself",
                                     "a joint's parent and child must be different links")
        if child in parent_of:
            if _is_ancestor(child, parent, parent_of):
                raise URDFStructureError(path, label, "closes a kinematic loop",
                                         "a URDF must be a tree; remove one joint of the loop")
            raise URDFStructureError(path, label, f"link {quote_name(child)} has a second parent",
                                     "a URDF must be a tree: each link has one parent joint")
        parent_of[child] = parent
        children.setdefault(parent, []).append(child)
        _check_mimic(path, j, label, joint_by_name)
        if jtype in MOVING_TYPES:
            n_moving += 1
            moving_child.add(child)
            axis = j.find("axis")
            xyz = [1.0, 0.0, 0.0] if axis is None else [float(s) for s in axis.get("xyz").split()]
            if max(abs(x) for x in xyz) < 1e-9:
                raise URDFValueError(path, f"{label} <axis xyz>", "is the zero vector",
                                     "give a non-zero axis")
            _check_limit(path, j, label, jtype)
    roots = [n for n in links if n not in parent_of]
    if len(roots) != 1:
        problem = "has no root link (kinematic loop)" if not roots else (
            f"has {len(roots)} root links ({', '.join(quote_name(r) for r in roots[:3])})")
        raise URDFStructureError(path, "<robot>", problem,
                                 "connect all links into one tree with a single root")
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
            raise URDFStructureError(path, f"link {quote_name(name)}",
                                     "is on a kinematic loop not connected to the root",
                                     "a URDF must be a tree; remove one joint of the loop")
    if n_moving == 0 and not floating:
        raise URDFStructureError(path, "<robot>", "has no movable joint",
                                 "add a revolute, continuous or prismatic joint")
    if n_moving > MAX_MOVING_JOINTS:
        raise URDFStructureError(path, "<robot>",
                                 f"has {n_moving} movable joints, more than {MAX_MOVING_JOINTS}",
                                 "armdyn's symbolic model grows like n^2; model fewer joints")
    if pairs > MAX_ANCESTOR_PAIRS:
        raise URDFStructureError(path, "<robot>",
                                 f"has {pairs} pairs of a movable joint and a movable ancestor "
                                 f"(or itself), more than {MAX_ANCESTOR_PAIRS}",
                                 "armdyn's model and C grow with that number (a chain of n "
                                 "joints has n (n + 1) / 2); model fewer joints or lock some")


def _check_limit(path: object, joint, label: str, jtype: str) -> None:
    """The URDF specification's <limit> rules, which Pinocchio's parser (urdfdom) enforces."""
    limit = joint.find("limit")
    if limit is None:
        if jtype != "continuous":
            raise URDFValueError(path, label, f"is {jtype} but has no <limit>",
                                 'add <limit lower="..." upper="..." effort="..." '
                                 'velocity="..."/> (or make it continuous)')
        return
    for attr in ("effort", "velocity"):
        value = limit.get(attr)
        if value is None:
            raise URDFValueError(path, f"{label} <limit> {attr}", "is missing",
                                 f'add {attr}="..." (the URDF specification requires it)')
        if float(value) < 0:
            raise URDFValueError(path, f"{label} <limit> {attr}", "is negative",
                                 f"give a {attr} limit >= 0")
    lower, upper = float(limit.get("lower", 0.0)), float(limit.get("upper", 0.0))
    if jtype != "continuous" and lower > upper:
        raise URDFValueError(path, f"{label} <limit>", "has lower > upper",
                             "swap lower and upper")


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


def _check_mimic(path: object, joint, label: str, joint_by_name: dict) -> None:
    """A mimic names another existing joint, and following mimics never comes back."""
    mimic = joint.find("mimic")
    if mimic is None:
        return
    target = mimic.get("joint")
    if target not in joint_by_name:
        raise URDFStructureError(path, f"{label} <mimic>",
                                 f"names a missing joint {quote_name(target)}",
                                 "name an existing joint or remove <mimic>")
    seen = {joint.get("name")}
    while target is not None:
        if target in seen:
            problem = ("mimics itself" if len(seen) == 1
                       else f"is on a cycle of mimic joints through {quote_name(target)}")
            raise URDFStructureError(path, f"{label} <mimic>", problem,
                                     "a joint must mimic another joint that is not a mimic of it")
        seen.add(target)
        nxt = joint_by_name.get(target)
        el = None if nxt is None else nxt.find("mimic")
        target = None if el is None else el.get("joint")


def _origin(origin) -> np.ndarray:
    return np.eye(4) if origin is None else np.asarray(origin, dtype=float)


def _link_theta(path: object, link, inertia: str, warnings: list[str],
                impossible: list[tuple[str, str, str]]) -> np.ndarray:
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
    problem = _inertia_problem(ic) or _massless_problem(m, ic)
    if problem is not None:
        if inertia == "strict":
            impossible.append((link.name, *problem))
            return np.zeros(10)
        warnings.append(f"link {quote_name(link.name)}: the inertia {problem[0]}; kept as "
                        "given (--inertia-check warn)")
    T = _origin(inertial.origin)
    R, c = T[:3, :3], T[:3, 3]
    i_origin = R @ ic @ R.T + m * (c @ c * np.eye(3) - np.outer(c, c))
    return pack_theta(m, m * c, i_origin)


def _inertia_problem(ic: np.ndarray) -> tuple[str, str] | None:
    """Why a rotational inertia about the COM is impossible (problem, hint), or None."""
    scale = max(float(np.abs(ic).max()), 1e-300)
    eig = np.linalg.eigvalsh(0.5 * (ic + ic.T))
    tol = 1e-9 * scale + INERTIA_NOISE
    if eig.min() < -tol:
        return ("is not positive semi-definite",
                "check the signs of ixy, ixz, iyz and the diagonal")
    a, b, c = eig
    if a + b < c - tol:
        return ("violates the triangle inequality of principal moments",
                "no rigid body has these moments; recompute the inertia")
    return None


def _massless_problem(m: float, ic: np.ndarray) -> tuple[str, str] | None:
    """A rotational inertia on a link of mass 0 (no rigid body), beyond rounding noise."""
    if m == 0 and float(np.abs(ic).max()) > INERTIA_NOISE:
        return ("is non-zero on a link of mass 0",
                "give the link its mass, or zero the inertia of a massless link")
    return None


def _build(path: object, sha: str, robot, inertia: str, root_kind: str = "fixed",
           mimic_kind: str = "independent") -> KinematicTree:
    links = {link.name: link for link in robot.links}
    children: dict[str, list] = {}
    child_links = set()
    for j in robot.joints:
        children.setdefault(j.parent, []).append(j)
        child_links.add(j.child)
    root = next(name for name in links if name not in child_links)
    bodies: list[Body] = []
    thetas: list[np.ndarray] = []
    warnings: list[str] = []
    impossible: list[tuple[str, str, str]] = []
    if mimic_kind == "couple":
        _check_couplable(path, robot.joints, warnings)

    # Depth first, children by joint name (Pinocchio's order), with an explicit stack: a long
    # chain of fixed joints must not hit Python's recursion limit.
    def kids(link_name: str):
        return iter(sorted(children.get(link_name, []), key=lambda jj: jj.name.encode()))

    if root_kind == FREE_FLYER:  # the root link floats: body 0, Pinocchio's root_joint
        bodies.append(Body(name=root, joint=ROOT_JOINT, joint_type=FREE_FLYER, parent=-1,
                           placement=np.eye(4), axis=np.zeros(3), theta=np.zeros(10)))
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
            warnings.append(f"joint {quote_name(j.name)} mimics {quote_name(mimic)}; "
                            "armdyn keeps it as an independent joint, as Pinocchio does")
        bodies.append(Body(
            name=j.child, joint=j.name, joint_type=j.type, parent=body,
            placement=T_joint, axis=axis / np.linalg.norm(axis), theta=np.zeros(10),
            lower=None if lim is None or j.type == "continuous" else lim.lower,
            upper=None if lim is None or j.type == "continuous" else lim.upper,
            velocity=None if lim is None else lim.velocity,
            effort=None if lim is None else lim.effort,
            mimic=mimic,
            mimic_multiplier=_mimic_value(j.mimic, "multiplier", 1.0),
            mimic_offset=_mimic_value(j.mimic, "offset", 0.0),
            damping=float(getattr(j.dynamics, "damping", None) or 0.0),
            friction=float(getattr(j.dynamics, "friction", None) or 0.0)))
        thetas.append(_link_theta(path, links[j.child], inertia, warnings, impossible))
        stack.append((kids(j.child), len(bodies) - 1, np.eye(4)))

    if impossible:
        raise _impossible_inertia(path, impossible)
    for b, t in zip(bodies, thetas, strict=True):
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(b.placement))):
            raise URDFValueError(path, f"link {quote_name(b.name)}",
                                 "has inertial parameters or a placement that overflow",
                                 "give masses, inertias and origins in SI units")
    bodies = [_with_theta(b, t) for b, t in zip(bodies, thetas, strict=True)]
    _massless_subtrees(bodies, warnings)
    _massless_links(bodies, warnings)
    name = robot.name
    tree = KinematicTree(name=name, path=str(path), sha256=sha, bodies=tuple(bodies),
                         warnings=tuple(warnings), root=root_kind, mimic=mimic_kind)
    if tree.coupling is not None:
        _check_coupling(path, tree.coupling)
    return tree


def _check_coupling(path: object, coupling) -> None:
    """Each follower's resolved map q = m q_leader + o within ±MAX_MAGNITUDE (a chain of
    mimics multiplies its multipliers: 1e200 twice would overflow M_r to inf)."""
    for f in coupling.followers:
        if not all(math.isfinite(x) and abs(x) <= MAX_MAGNITUDE
                   for x in (f.multiplier, f.offset)):
            raise URDFValueError(path, f"joint {quote_name(f.joint)} <mimic>",
                                 f"resolves to q = {f.multiplier:g} q_{f.leader} + "
                                 f"{f.offset:g}, beyond ±{MAX_MAGNITUDE:g}",
                                 "give the multiplier and offset of a real coupling (or "
                                 "derive with --mimic independent)")


def _mimic_value(mimic, attr: str, default: float) -> float:
    """A ``<mimic>`` attribute as a float, ``default`` without ``<mimic>`` or the attribute."""
    value = None if mimic is None else getattr(mimic, attr, None)
    return default if value is None else float(value)


def _check_couplable(path: object, joints, warnings: list[str]) -> None:
    """Under ``--mimic couple`` the joint a movable mimic joint follows must be movable (a
    fixed joint has no coordinate to follow). A ``<mimic>`` on a fixed joint couples nothing:
    it is ignored with a warning, as Pinocchio's mimic model ignores it (Talos' grippers)."""
    types = {j.name: j.type for j in joints}
    for j in sorted(joints, key=lambda jj: jj.name.encode()):
        if j.mimic is None:
            continue
        label = f"joint {quote_name(j.name)} <mimic>"
        if j.type not in MOVING_TYPES:
            warnings.append(f"joint {quote_name(j.name)} is {j.type}; its <mimic> of "
                            f"{quote_name(j.mimic.joint)} is ignored, as Pinocchio does")
            continue
        target = j.mimic.joint
        if types.get(target) not in MOVING_TYPES:
            raise UnsupportedJointError(path, label, f"mimics {quote_name(target)}, a "
                                        f"{types.get(target)} joint, which has no coordinate "
                                        "to follow", f"make {quote_name(target)} movable, "
                                        "remove <mimic>, or derive with --mimic independent")


def massless_bodies(bodies: tuple[Body, ...] | list[Body]) -> list[int]:
    """Bodies whose joint moves only massless links (the body and all below it have θ = 0).

    M(q) has zero rows and columns there, so it is singular and q̈ undefined (Pinocchio's
    ``aba`` returns NaN too); Y, M, C and G stay valid.
    """
    massive = [bool(np.any(b.theta != 0.0)) for b in bodies]
    for i in reversed(range(len(bodies))):
        if bodies[i].parent >= 0:
            massive[bodies[i].parent] |= massive[i]
    return [i for i, m in enumerate(massive) if not m]


def _massless_subtrees(bodies: list[Body], warnings: list[str]) -> None:
    """Warn at the top joint of each massless subtree (Romeo's fingers have no <inertial>);
    kept, as massless links are (docs/zoo.md)."""
    light = set(massless_bodies(bodies))
    for i in sorted(light):
        if bodies[i].parent < 0 or bodies[i].parent not in light:
            warnings.append(f"joint {quote_name(bodies[i].joint)} (and any joint below it) "
                            "moves only massless links, so M is singular and the forward "
                            "dynamics undefined; give its links <inertial> elements or make "
                            "it fixed")


def _impossible_inertia(path: object,
                        links: list[tuple[str, str, str]]) -> ImpossibleInertiaError:
    """One error naming every link whose inertia no rigid body has: (link, problem, hint)."""
    warn = "or derive with --inertia-check warn"
    names = tuple(name for name, _, _ in links)
    if len(links) == 1:
        name, problem, hint = links[0]
        return ImpossibleInertiaError(path, names, f"link {quote_name(name)} <inertial> "
                                      "<inertia>", problem, f"{hint} ({warn})")
    hints = "; ".join(dict.fromkeys(h for _, _, h in links))
    return ImpossibleInertiaError(
        path, names, f"{len(links)} links' <inertial> <inertia>",
        ", ".join(f"{quote_name(n)} {p}" for n, p, _ in links), f"{hints} ({warn})")


def _massless_links(bodies: list[Body], warnings: list[str]) -> None:
    """One note naming the links without mass that carry massive links below them (an
    ``<inertial>`` forgotten, or a massless link between two joints on purpose): the model
    is well defined, but a missing mass changes it silently."""
    light = set(massless_bodies(bodies))
    names = [b.name for i, b in enumerate(bodies) if b.theta[0] == 0 and i not in light]
    if names:
        shown = ", ".join(quote_name(x) for x in names[:_SHOWN_LINKS]) + (
            f" and {len(names) - _SHOWN_LINKS} more" if len(names) > _SHOWN_LINKS else "")
        warnings.append(f"link{'s' if len(names) > 1 else ''} {shown} "
                        f"{'have' if len(names) > 1 else 'has'} no mass but carr"
                        f"{'y' if len(names) > 1 else 'ies'} links with mass; give "
                        f"{'them' if len(names) > 1 else 'it'} an <inertial> if that is not "
                        "meant")


_SHOWN_LINKS = 5


def _with_theta(body: Body, theta: np.ndarray) -> Body:
    return replace(body, theta=theta)


__all__ = ["Body", "KinematicTree", "URDFError", "load_tree", "massless_bodies"]

