"""armdyn's kinematic tree: the records every stage after the URDF works on.

One moving body per revolute, continuous or prismatic joint (and a free-flyer base), with
fixed joints merged into the parent's inertia and placements; bodies in the order of
Pinocchio's URDF parser (depth first, children by joint name), so that q, θ and every
array of armdyn line up with Pinocchio's. :func:`derive.reader.load_tree` builds one from a
URDF; :mod:`derive.tree_checks` holds what it checks.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np

from .arrays import FloatArray
from .floating import FREE_FLYER, NQ_FREE_FLYER, NV_FREE_FLYER
from .mimic import Coupling, coupling_of
from .options import MimicKind, RootKind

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
    placement: FloatArray
    axis: FloatArray
    theta: FloatArray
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
    gravity: FloatArray = field(default_factory=lambda: GRAVITY.copy())
    warnings: tuple[str, ...] = ()
    root: RootKind = "fixed"
    mimic: MimicKind = "independent"

    @functools.cached_property
    def coupling(self) -> Coupling | None:
        """The :class:`derive.mimic.Coupling` of a ``couple`` tree with mimic joints (the
        generalized coordinates are then the independent joints only), else None."""
        if self.mimic != "couple" or not any(b.mimic for b in self.bodies):
            return None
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
    def theta(self) -> FloatArray:
        """(10 n,) standard parameters of the URDF, body after body."""
        return np.concatenate([b.theta for b in self.bodies])

    @property
    def param_names(self) -> list[str]:
        """Names ``link.m``, ``link.mcx``, ... in θ order."""
        return [f"{b.name}.{s}" for b in self.bodies for s in PARAM_SUFFIXES]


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


__all__ = ["Body", "KinematicTree", "massless_bodies"]
