"""The symbolic model: Slotine–Li regressor Y(q, q̇, v, a), M, C, G, τ, q̈ and their
derivatives as named CasADi Functions, and everything else the C emitter emits.

Y θ = M(q) a + C(q, q̇) v + G(q) with the Christoffel-consistent C, built by the recursion
of :mod:`derive.recursion`.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass

import casadi as ca
import numpy as np

from .arrays import FloatArray
from .coriolis import coriolis_expression
from .crba import COMPOSITE_M_JOINTS, mass_matrix_expression
from .errors import OptionError
from .forward import (
    FDMethod,
    TreeSparsity,
    check_fd_method,
    forward_dynamics_aba,
    forward_dynamics_derivatives_function,
    forward_dynamics_ltl,
    ltdl_solve_function,
    torque_derivatives_function,
)
from .mimic import Coupling
from .options import (
    COULOMB_WIDTH,
    FrictionKind,
    ParamsKind,
    check_coulomb_width,
    check_friction,
    check_params,
)
from .params import BaseParameters, base_parameters, position_range, random_configurations
from .recursion import (
    COLUMN_NAMES,
    friction_columns,
    regressor_expression,
    torque_expression,
    urdf_friction,
)
from .regressor_loops import bodies_function
from .spatial import (
    N_BODY_PARAMS,
)
from .torque_jacobians import torque_jacobians_expression
from .tree import KinematicTree


@dataclass(frozen=True)
class SymbolicModel:
    """The symbolic dynamics of one robot, each quantity paired with a named Function.

    θ is [inertial parameters (standard 10 per body, or base), friction (and armature) per
    joint].

    Attributes:
        tree: the kinematic tree it was built from.
        regressor: ``regressor(q, dq, v, a) -> Y``, Y of shape (n, p).
        mass_matrix: ``mass_matrix(q, theta) -> M`` (n, n).
        coriolis: ``coriolis(q, dq, theta) -> C`` (n, n), Christoffel-consistent.
        gravity: ``gravity(q, theta) -> G`` (n,).
        torque: ``torque(q, dq, v, a, theta) -> tau`` = Y θ (n,), friction included.
        velocity_product: ``velocity_product(q, dq, v, theta) -> Cv`` = C(q, q̇) v (n,).
        forward_dynamics: ``forward_dynamics(q, dq, tau, theta) -> ddq`` =
            M⁻¹ (τ − C q̇ − G − F θ_f) (n,), rad/s² or m/s².
        torque_derivatives, rnea_derivatives, forward_dynamics_derivatives: see the
            properties (built on first use: they cost symbolic work that generating C without
            them does not need).
        theta: (p,) the URDF's parameters in this model's parameterization.
        param_names: (p,) their names.
        base: the standard-to-base map, or None for standard parameters.
        friction: joint-space column kinds, each one column per joint (``viscous``,
            ``coulomb``, ``armature``).
        coulomb_width: width of the smooth Coulomb sign (0: exact sign).
        torque_jacobians: builds (inputs, [∂τ/∂q, ∂τ/∂q̇, ∂τ/∂v, ∂τ/∂a]) by the structured
            world-frame recursion (:mod:`derive.torque_jacobians`) on call; None (a
            free-flyer base or coupled mimic joints): CasADi's AD of τ instead.
        factored_mass_matrix: ``(q, theta) -> M``, the M that :attr:`forward_dynamics`, its
            derivatives and the C ``NAME_forward_dynamics`` factor where it is not
            ``mass_matrix``'s expression: composite bodies on a fixed base below
            ``COMPOSITE_M_JOINTS``, where ``mass_matrix`` keeps ∂τ/∂a (:mod:`derive.crba`);
            None: ``mass_matrix`` itself.
    """

    tree: KinematicTree
    regressor: ca.Function
    mass_matrix: ca.Function
    coriolis: ca.Function
    gravity: ca.Function
    torque: ca.Function
    velocity_product: ca.Function
    forward_dynamics: ca.Function
    theta: FloatArray
    param_names: tuple[str, ...]
    base: BaseParameters | None = None
    friction: tuple[str, ...] = ()
    coulomb_width: float = COULOMB_WIDTH
    torque_jacobians: Callable[[], tuple[list[ca.SX], list[ca.SX]]] | None = None
    factored_mass_matrix: ca.Function | None = None

    @property
    def coupling(self) -> Coupling | None:
        """The mimic coupling q = G q_r + o (``--mimic couple``), or None."""
        return self.tree.coupling

    @property
    def nv(self) -> int:
        """Number of velocity coordinates: n joints (+ 6 with a free-flyer base; n_r, the
        independent joints, with coupled mimic joints)."""
        return self.tree.nv if self.coupling is None else self.coupling.nv

    @property
    def nq(self) -> int:
        """Number of configuration coordinates (nv, or nv + 1 with a free-flyer base)."""
        return self.tree.nq if self.coupling is None else self.coupling.nv

    @property
    def joint_bodies(self) -> list[int]:
        """Tree bodies of the 1-dof joints that are coordinates (friction columns, limits,
        the manifest's joints): all but a free-flyer base and coupled mimic joints."""
        return self.tree.joint_bodies if self.coupling is None else list(self.coupling.independent)

    @property
    def joint_rows(self) -> list[int]:
        """Velocity coordinate of each of :attr:`joint_bodies`."""
        if self.coupling is None:
            return [self.tree.v_index(i) for i in self.tree.joint_bodies]
        return list(range(self.coupling.nv))

    @property
    def sparsity(self) -> TreeSparsity:
        """What M's sparse factorization reads (``nv``, ``dof_parents``): the tree, or the
        coupling's elimination tree of M_r."""
        return self.tree if self.coupling is None else self.coupling

    @property
    def n_params(self) -> int:
        """Number of parameters p."""
        return int(self.regressor.size2_out(0))

    @property
    def params(self) -> str:
        """``standard`` or ``base``."""
        return "standard" if self.base is None else "base"

    @functools.cached_property
    def ltdl_solve(self) -> ca.Function:
        """``ltdl_solve(M, b) -> (x, D)``: x = M⁻¹ b by M = Lᵀ D L in the tree's sparsity, D
        the pivots (:func:`derive.forward.ltdl_solve_function`), which the C forward
        dynamics composes with M and τ."""
        return ltdl_solve_function(self.sparsity)

    @functools.cached_property
    def regressor_bodies(self) -> ca.Function:
        """``bodies(q, dq, v, a) -> B``: each body's pose in its parent's frame and its body
        regressor, the unrolled part of the regressor's loop form
        (:func:`derive.regressor_loops.bodies_function`)."""
        return bodies_function(self.tree)

    @functools.cached_property
    def regressor_transpose(self) -> ca.Function:
        """``regressor_transpose(q, dq, v, a, r) -> Ytr`` = Y(q, q̇, v, a)ᵀ r, (p,).

        The adaptation signal of Spong's and Slotine–Li's laws (r: (n,) the sliding
        variable) in O(n), never forming Y: τ = Y θ is linear in θ, so Yᵀ r = ∇_θ (rᵀ τ),
        and CasADi's reverse mode through the O(n) recursion of :attr:`torque` carries r
        down the tree once (Panda: 1,701 SX operations against 4,694 for Y alone, before CSE;
        docs/performance.md, "Closed loop"). θ drops out exactly.
        """
        q, dq, v, a, theta = self.torque.sx_in()
        r = ca.SX.sym("r", self.nv)
        ytr = ca.gradient(ca.dot(r, self.torque(q, dq, v, a, theta)), theta)
        return ca.Function(
            "regressor_transpose",
            [q, dq, v, a, r],
            [ca.densify(ytr)],
            ["q", "dq", "v", "a", "r"],
            ["Ytr"],
        )

    @functools.cached_property
    def torque_derivatives(self) -> ca.Function:
        """``torque_derivatives(q, dq, v, a, theta) -> (dtau_dq, dtau_ddq, dtau_dv, dtau_da)``.

        Each (n, n): ∂τ/∂q, ∂τ/∂q̇, ∂τ/∂v (= C), ∂τ/∂a (= M) of τ = Y θ, exact (friction
        included); ∂τ/∂θ is Y itself (``regressor``). Of CasADi's AD of τ and
        :attr:`structured_torque_derivatives`, the one with fewer SX operations (the
        structured one on arm3, UR5 and Panda: docs/performance.md, "Exact derivatives").
        """
        ad = torque_derivatives_function(self.torque)
        structured = self.structured_torque_derivatives
        if structured is not None and structured.n_instructions() < ad.n_instructions():
            return structured
        return ad

    @functools.cached_property
    def rnea_derivatives(self) -> ca.Function:
        """``rnea_derivatives(q, dq, ddq, theta) -> (dtau_dq, dtau_ddq, M)``, each (n, n).

        Pinocchio's ``computeRNEADerivatives``: τ = rnea(q, q̇, q̈) + friction, i.e.
        Y(q, q̇, q̇, q̈) θ, and its Jacobians ∂τ/∂q, ∂τ/∂q̇ (the whole velocity derivative,
        ∂τ/∂q̇ + ∂τ/∂v of :attr:`torque_derivatives` at v = q̇) and ∂τ/∂q̈ = M. The case
        of optimal control (v = q̇ always): a third fewer operations than the general form
        (docs/performance.md, "Exact derivatives").
        """
        q, dq, v, a, theta = self.torque_derivatives.sx_in()
        d_q, d_dq, d_v, d_a = self.torque_derivatives.call([q, dq, dq, a, theta])
        return ca.Function(
            "rnea_derivatives",
            [q, dq, a, theta],
            ca.cse([ca.densify(x) for x in (d_q, d_dq + d_v, d_a)]),
            ["q", "dq", "ddq", "theta"],
            ["dtau_dq", "dtau_ddq", "M"],
        )

    @functools.cached_property
    def structured_torque_derivatives(self) -> ca.Function | None:
        """:attr:`torque_derivatives` by the world-frame recursion of
        :mod:`derive.torque_jacobians` (fixed base, independent joints; else None)."""
        if self.torque_jacobians is None:
            return None
        ins, blocks = self.torque_jacobians()
        return ca.Function(
            "torque_derivatives",
            ins,
            ca.cse([ca.densify(b) for b in blocks]),
            self.torque.name_in(),
            ["dtau_dq", "dtau_ddq", "dtau_dv", "dtau_da"],
        )

    @functools.cached_property
    def forward_dynamics_derivatives(self) -> ca.Function:
        """``forward_dynamics_derivatives(q, dq, tau, theta) -> (ddq, ddq_dq, ddq_ddq, ddq_dtau)``.

        q̈ (n,) and ∂q̈/∂q, ∂q̈/∂q̇, ∂q̈/∂τ (= M⁻¹), each (n, n), as −M⁻¹ ∂τ/∂x at a = q̈,
        v = q̇ with M's sparse factorization (:mod:`derive.forward`).
        """
        mass = self.mass_matrix if self.factored_mass_matrix is None else self.factored_mass_matrix
        return forward_dynamics_derivatives_function(
            self.sparsity, mass, self.forward_dynamics, self.torque_derivatives
        )


def build_model(
    tree: KinematicTree,
    params: ParamsKind = "standard",
    friction: tuple[FrictionKind, ...] = (),
    coulomb_width: float = COULOMB_WIDTH,
    seed: int = 0,
    fd_method: FDMethod = "ltl",
) -> SymbolicModel:
    """Build the regressor, M, C, G, forward dynamics and derivatives as CasADi Functions.

    Args:
        tree: the robot, from :func:`derive.tree.load_tree`.
        params: ``standard`` (10 per body) or ``base`` (identifiable combinations).
        friction: joint-space column kinds to append, from ``viscous``, ``coulomb``,
            ``armature``.
        coulomb_width: width of the smooth Coulomb sign in rad/s (0: exact sign).
        seed: seed of the random states that identify the base parameters.
        fd_method: the form of q̈: ``ltl`` (M's sparse factorization, the default) or ``aba``
            (articulated bodies); see docs/performance.md, "Forward dynamics".

    Raises:
        OptionError: ``params``, ``friction``, ``coulomb_width`` or ``fd_method`` is not one
            of the choices, or ``armature`` is asked with base parameters.
    """
    params = check_params(params)
    fd_method = check_fd_method(fd_method)
    friction = check_friction(friction)
    coulomb_width = check_coulomb_width(coulomb_width)
    if fd_method == "aba" and tree.floating:
        raise OptionError(
            "fd_method", fd_method, "the articulated-body form has no free-flyer root yet; use ltl"
        )
    cp = tree.coupling
    if fd_method == "aba" and cp is not None:
        raise OptionError(
            "fd_method", fd_method, "the articulated-body form has no coupled mimic joints; use ltl"
        )
    if params == "base" and "armature" in friction:
        raise OptionError(
            "--friction",
            ",".join(friction),
            "armature needs --params "
            "standard: the first joint's armature column is collinear with "
            "its body's inertia about the axis, so the base parameters must be "
            "found with it (armdyn identify does)",
        )
    nb = len(tree.bodies)
    n, nq = (tree.nv, tree.nq) if cp is None else (cp.nv, cp.nv)
    q = ca.SX.sym("q", nq)
    dq, v, a = (ca.SX.sym(s, n) for s in ("dq", "v", "a"))
    zeros = ca.SX.zeros(n)
    project: Callable[[ca.SX], ca.SX]
    congruence: Callable[[ca.SX], ca.SX]
    if cp is None:
        qf, dqf, vf, af, af0 = q, dq, v, a, zeros
        project = congruence = _same
    else:  # the full tree's coordinates of the reduced ones: q = G q_r + o, ...
        qf, dqf, vf, af = cp.full(q, position=True), cp.full(dq), cp.full(v), cp.full(a)
        af0 = ca.SX.zeros(tree.nv)
        project, congruence = cp.project, cp.congruence
    Y = project(regressor_expression(tree, qf, dqf, vf, af))
    theta0, names = tree.theta, list(tree.param_names)
    base = None
    if params == "base":
        base = base_parameters(
            ca.Function("Y", [q, dq, v, a], [Y]),
            n,
            names,
            position_range(tree),
            seed=seed,
            sample_q=(lambda rng, count: random_configurations(tree, rng, count))
            if tree.floating
            else None,
        )
        cols = list(base.columns)
        Y = Y[:, cols]
        theta0, names = base.K @ theta0, list(base.names)
        theta = ca.SX.sym("theta", Y.size2())
        # Y_b θ_b = Y E θ_b with E θ_b the standard vector holding θ_b at the kept columns:
        # M, C, G and τ keep the O(n) recursion instead of forming Y_b θ_b.
        theta_std = ca.SX.zeros(N_BODY_PARAMS * nb)
        theta_std[cols] = theta
    else:
        theta = theta_std = ca.SX.sym("theta", N_BODY_PARAMS * nb)
    tau_inertial = project(torque_expression(tree, qf, dqf, vf, af, theta_std))
    Cv = project(torque_expression(tree, qf, dqf, vf, af0, theta_std, with_gravity=False))
    # the same M; see derive.crba. Composite bodies are the cheaper M (Panda: 1,041 against
    # 3,122 operations), which q̈ and its derivatives factor on every tree with a fixed base;
    # the generated NAME_mass_matrix keeps ∂τ/∂a below COMPOSITE_M_JOINTS (derive.crba)
    M_crba = None if tree.floating else congruence(mass_matrix_expression(tree, qf, theta_std))
    M = (
        M_crba
        if tree.nv >= COMPOSITE_M_JOINTS and M_crba is not None
        else ca.jacobian(tau_inertial, a)
    )
    M_fd = M if M_crba is None else M_crba
    # Equal to ∂τ/∂v, but one composite-body expression: CSE-friendly and about as cheap as M.
    C = congruence(coriolis_expression(tree, qf, dqf, theta_std))
    G = ca.substitute(tau_inertial, ca.vertcat(dq, v, a), ca.SX.zeros(3 * n))
    armature = None
    if friction:
        joints = tree.joint_bodies if cp is None else list(cp.independent)
        rows = [tree.v_index(i) for i in joints] if cp is None else list(range(n))
        F = friction_columns(dq, friction, coulomb_width, rows, a)
        theta_f = ca.SX.sym("theta_f", F.size2())
        tau = tau_inertial + F @ theta_f
        Y = ca.horzcat(Y, F)
        theta = ca.vertcat(theta, theta_f)
        theta0 = np.concatenate([theta0, urdf_friction(tree, friction)])
        names += [f"{tree.bodies[i].joint}.{COLUMN_NAMES[k]}" for i in joints for k in friction]
        if "armature" in friction:  # I_a a: M = ∂τ/∂a gains I_a on its diagonal
            armature = theta_f[friction.index("armature") :: len(friction)]
            diag = ca.SX.zeros(n)
            diag[rows] = armature
            M = M + ca.diag(diag)
            M_fd = M_fd + ca.diag(diag)
    else:
        tau = tau_inertial
    jacobians = None
    if cp is None and not tree.floating:

        def jacobians() -> tuple[list[ca.SX], list[ca.SX]]:
            out = torque_jacobians_expression(tree, q, dq, v, a, theta_std)
            d_dq, d_a = out["ddq"], out["da"]
            if friction:  # F θ_f: its slope in q̇, and I_a on M's diagonal
                d_dq = d_dq + ca.jacobian(tau - tau_inertial, dq)
                d_a = d_a + ca.jacobian(tau - tau_inertial, a)
            return [q, dq, v, a, theta], [out["dq"], d_dq, out["dv"], d_a]

    tau_in = ca.SX.sym("tau", n)
    bias = ca.substitute(tau, ca.vertcat(v, a), ca.vertcat(dq, zeros))  # C q̇ + G + F θ_f
    if fd_method == "ltl":
        ddq = forward_dynamics_ltl(tree if cp is None else cp, M_fd, tau_in - bias)
    else:
        tau_net = tau_in - ca.substitute(tau - tau_inertial, a, zeros)  # friction at q̇
        ddq = forward_dynamics_aba(tree, q, dq, tau_net, theta_std, armature)
    return SymbolicModel(
        tree=tree,
        regressor=ca.Function("regressor", [q, dq, v, a], [Y], ["q", "dq", "v", "a"], ["Y"]),
        mass_matrix=ca.Function("mass_matrix", [q, theta], [ca.densify(M)], ["q", "theta"], ["M"]),
        coriolis=ca.Function(
            "coriolis", [q, dq, theta], [ca.densify(C)], ["q", "dq", "theta"], ["C"]
        ),
        gravity=ca.Function("gravity", [q, theta], [ca.densify(G)], ["q", "theta"], ["G"]),
        torque=ca.Function(
            "torque", [q, dq, v, a, theta], [tau], ["q", "dq", "v", "a", "theta"], ["tau"]
        ),
        velocity_product=ca.Function(
            "velocity_product", [q, dq, v, theta], [Cv], ["q", "dq", "v", "theta"], ["Cv"]
        ),
        forward_dynamics=ca.Function(
            "forward_dynamics", [q, dq, tau_in, theta], [ddq], ["q", "dq", "tau", "theta"], ["ddq"]
        ),
        theta=np.asarray(theta0, dtype=float),
        param_names=tuple(names),
        base=base,
        friction=friction,
        coulomb_width=coulomb_width,
        torque_jacobians=jacobians,
        factored_mass_matrix=None
        if M_fd is M
        else ca.Function(
            "factored_mass_matrix", [q, theta], [ca.densify(M_fd)], ["q", "theta"], ["M"]
        ),
    )


def _same(x: ca.SX) -> ca.SX:
    return x
