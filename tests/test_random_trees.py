"""Property tests: random kinematic trees against Pinocchio.

Hypothesis draws serial and branched trees of 1-8 joints (revolute, continuous, prismatic,
fixed) with random names, axes, origins, masses and physically consistent inertias (principal
moments satisfying the triangle inequality, in a random rotation), written as URDF text.
For each, armdyn's tree and symbolic model (evaluated through CasADi, no C compiled) must
agree with Pinocchio's model built from the same file.

The number of examples is ``$ARMDYN_HYPOTHESIS_EXAMPLES`` (default 200, the CI budget);
e.g. ``ARMDYN_HYPOTHESIS_EXAMPLES=5000 pytest tests/test_random_trees.py``.
"""

from __future__ import annotations

import os
import string
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from armdyn.derive.reader import load_tree
from armdyn.derive.reference import PinocchioReference
from armdyn.derive.regressor import build_model

EXAMPLES = int(os.environ.get("ARMDYN_HYPOTHESIS_EXAMPLES", 200))
STATES = 2  # random states per tree
JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed")


@dataclass(frozen=True)
class Link:
    name: str
    mass: float | None  # None: no <inertial>
    com: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    inertia: tuple[float, ...] = (0.0,) * 6  # ixx ixy ixz iyy iyz izz

    def xml(self) -> str:
        if self.mass is None:
            return f'  <link name="{self.name}"/>'
        i = self.inertia
        return (
            f'  <link name="{self.name}"><inertial>'
            f'<origin xyz="{_v(self.com)}" rpy="{_v(self.rpy)}"/>'
            f'<mass value="{self.mass!r}"/>'
            f'<inertia ixx="{i[0]!r}" ixy="{i[1]!r}" ixz="{i[2]!r}" iyy="{i[3]!r}" '
            f'iyz="{i[4]!r}" izz="{i[5]!r}"/></inertial></link>'
        )


@dataclass(frozen=True)
class Joint:
    name: str
    type: str
    parent: str
    child: str
    xyz: tuple[float, float, float]
    rpy: tuple[float, float, float]
    axis: tuple[float, float, float]

    def xml(self) -> str:
        limit = (
            '<limit lower="-2.5" upper="2.5" effort="100" velocity="5"/>'
            if self.type in ("revolute", "prismatic")
            else ""
        )
        axis = f'<axis xyz="{_v(self.axis)}"/>' if self.type != "fixed" else ""
        return (
            f'  <joint name="{self.name}" type="{self.type}">'
            f'<parent link="{self.parent}"/><child link="{self.child}"/>'
            f'<origin xyz="{_v(self.xyz)}" rpy="{_v(self.rpy)}"/>{axis}{limit}</joint>'
        )


def _v(x) -> str:
    return " ".join(repr(float(c)) for c in x)


unit = st.floats(-1.0, 1.0, allow_nan=False, allow_infinity=False)
vec3 = st.tuples(unit, unit, unit)
angles = st.tuples(*[st.floats(-np.pi, np.pi, allow_nan=False)] * 3)
# Axes along +-x, +-y, +-z (Pinocchio's specialised joints) or anywhere (its unaligned ones).
PRINCIPAL_AXES = [tuple(s * np.eye(3)[k]) for k in range(3) for s in (1.0, -1.0)]
axis = st.one_of(st.sampled_from(PRINCIPAL_AXES), vec3.filter(lambda a: np.linalg.norm(a) > 0.2))


@st.composite
def links(draw, name: str, massless_ok: bool) -> Link:
    if massless_ok and draw(st.integers(0, 5)) == 0:
        return Link(name, None)
    mass = draw(st.floats(0.1, 10.0))
    a = draw(st.floats(0.01, 1.0))
    b = draw(st.floats(0.01, 1.0))
    c = draw(st.floats(max(abs(a - b), 1e-3), a + b))  # triangle inequality
    R = pin.rpy.rpyToMatrix(np.array(draw(angles)))  # a random rotation of the principal axes
    inertia = R @ np.diag([a, b, c]) @ R.T
    return Link(
        name,
        mass,
        tuple(draw(vec3)),
        tuple(draw(angles)),
        tuple(float(inertia[r, s]) for r, s in ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))),
    )


@st.composite
def trees(draw) -> tuple[str, bool]:
    """URDF text of a random tree, and whether every link has an inertia (then M is PD)."""
    n = draw(st.integers(1, 8))
    names = draw(
        st.lists(
            st.text(string.ascii_lowercase + string.digits, min_size=1, max_size=3),
            min_size=n,
            max_size=n,
            unique=True,
        )
    )
    types = draw(st.lists(st.sampled_from(JOINT_TYPES), min_size=n, max_size=n))
    if all(t == "fixed" for t in types):
        types[draw(st.integers(0, n - 1))] = draw(st.sampled_from(JOINT_TYPES[:3]))
    serial = draw(st.booleans())
    massless_ok = draw(st.booleans())
    link_list = [Link("l_base", None)]
    joints = []
    for k in range(n):
        parent = k if serial else draw(st.integers(0, k))
        child = f"l_{names[k]}"
        link_list.append(draw(links(child, massless_ok)))
        joints.append(
            Joint(
                f"j_{names[k]}",
                types[k],
                link_list[parent].name,
                child,
                draw(vec3),
                draw(angles),
                draw(axis),
            )
        )
    order = draw(st.permutations(range(n)))  # document order must not matter
    body = [lk.xml() for lk in link_list] + [joints[k].xml() for k in order]
    text = '<?xml version="1.0"?>\n<robot name="random">\n' + "\n".join(body) + "\n</robot>\n"
    return text, all(lk.mass is not None for lk in link_list[1:])


@pytest.fixture(scope="module")
def urdf_path(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("random_trees") / "tree.urdf"


@pytest.mark.slow
@settings(
    max_examples=EXAMPLES,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
@given(tree_text=trees(), seed=st.integers(0, 2**32 - 1))
def test_random_tree_matches_pinocchio(urdf_path, tree_text, seed):
    text, all_massive = tree_text
    urdf_path.write_text(text)
    tree = load_tree(urdf_path)
    model = pin.buildModelFromUrdf(str(urdf_path))
    data = model.createData()
    n = tree.nv
    assert list(model.names)[1:] == tree.joint_names
    assert model.nv == n
    theta = tree.theta
    ref_theta = np.concatenate(
        [model.inertias[i].toDynamicParameters() for i in range(1, model.njoints)]
    )
    np.testing.assert_allclose(theta, ref_theta, rtol=0, atol=1e-10 * (1 + np.abs(ref_theta).max()))
    sym = build_model(tree)
    to_pinocchio = PinocchioReference(model, data).config
    rng = np.random.default_rng(seed)
    for _ in range(STATES):
        q, dq, v, a = (rng.uniform(-2, 2, n) for _ in range(4))
        qp = to_pinocchio(q)
        Y = np.array(sym.regressor(q, dq, v, a))
        M = np.array(sym.mass_matrix(q, theta))
        C = np.array(sym.coriolis(q, dq, theta))
        G = np.array(sym.gravity(q, theta)).ravel()
        M_ref = pin.crba(model, data, qp).copy()
        M_ref = np.triu(M_ref) + np.triu(M_ref, 1).T
        C_ref = pin.computeCoriolisMatrix(model, data, qp, dq).copy()
        G_ref = pin.computeGeneralizedGravity(model, data, qp).copy()
        tau_ref = M_ref @ a + C_ref @ v + G_ref
        tol = 1e-9 * (1 + np.abs(tau_ref).max())
        np.testing.assert_allclose(Y @ theta, tau_ref, rtol=0, atol=tol)
        np.testing.assert_allclose(M, M_ref, rtol=0, atol=tol)
        np.testing.assert_allclose(C, C_ref, rtol=0, atol=tol)
        np.testing.assert_allclose(G, G_ref, rtol=0, atol=tol)
        # Y(q, q̇, q̇, q̈) θ is inverse dynamics.
        Y_id = np.array(sym.regressor(q, dq, dq, a))
        rnea = pin.rnea(model, data, qp, dq, a)
        np.testing.assert_allclose(Y_id @ theta, rnea, rtol=0, atol=1e-9 * (1 + np.abs(rnea).max()))
        # C(q, x) y = C(q, y) x: C is Christoffel-consistent.
        x, y = rng.uniform(-2, 2, n), rng.uniform(-2, 2, n)
        Cx_y = np.array(sym.coriolis(q, x, theta)) @ y
        Cy_x = np.array(sym.coriolis(q, y, theta)) @ x
        np.testing.assert_allclose(Cx_y, Cy_x, rtol=0, atol=1e-9 * (1 + np.abs(Cx_y).max()))
        # M symmetric, positive definite (semi-definite with massless links).
        scale = 1 + np.abs(M).max()
        np.testing.assert_allclose(M, M.T, rtol=0, atol=1e-12 * scale)
        eig = np.linalg.eigvalsh(M)
        assert eig.min() > (1e-12 * scale if all_massive else -1e-9 * scale), eig
