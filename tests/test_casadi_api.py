"""The CasADi external entry points of the generated C: values against the plain C API,
Jacobians (``jac_`` entry points, ``--derivatives``) against CasADi's AD of the symbolic
model and against central differences of the plain C, hygiene of the Jacobian C."""

from __future__ import annotations

import shutil
import subprocess

import casadi as ca
import numpy as np
import pytest

from armdyn.derive.entry_points import ENTRY_POINTS
from armdyn.derive.errors import OptionError
from armdyn.derive.loader import load
from armdyn.derive.pipeline import DeriveOptions, build_symbolic, derive
from armdyn.derive.reader import load_tree
from armdyn.derive.verify import random_states
from helpers import ARM3_URDF, example_robot_urdf

JACOBIAN_KEYS = sorted(ep.key for ep in ENTRY_POINTS if ep.jacobian)

VARIANTS = {  # robot -> (URDF, options): standard, base + friction, a 6-joint arm, Panda
    "arm3": (lambda: ARM3_URDF, {}),
    "arm3-base-friction": (
        lambda: ARM3_URDF,
        {"params": "base", "friction": ("viscous", "coulomb")},
    ),
    "ur5": (lambda: example_robot_urdf("ur5_robot.urdf"), {}),
    "panda": (lambda: example_robot_urdf("panda.urdf"), {}),
}
_folders: dict[str, object] = {}


@pytest.fixture(
    scope="module",
    params=["arm3", "arm3-base-friction", "ur5", pytest.param("panda", marks=pytest.mark.slow)],
)  # Panda --derivatives compiles ~1 min
def with_derivatives(request, tmp_path_factory):
    """(compiled model, symbolic model) of a variant derived with ``--derivatives``."""
    key = request.param
    if key not in _folders:
        urdf, opts = VARIANTS[key]
        options = DeriveOptions(derivatives=True, **opts)
        manifest = derive(urdf(), out=tmp_path_factory.mktemp(key), options=options)
        _folders[key] = (load(manifest), build_symbolic(load_tree(urdf()), options))
    return _folders[key]


def _inputs(model, key: str, rng) -> list[np.ndarray]:
    """Random inputs of entry point ``key``, θ the URDF's (perturbed: derivatives in θ)."""
    n = model.nv
    names = list(model.manifest.layouts.entries[key].inputs)
    theta = model.theta * (1 + 0.1 * rng.uniform(-1, 1, model.n_params))
    return [theta if s == "theta" else rng.uniform(-1.5, 1.5, n) for s in names]


def _plain(model, key: str):
    """The plain C entry point, output flattened column-major as CasADi numbers it."""
    fn = getattr(model, key)
    return lambda *xs: np.asarray(fn(*xs)).ravel(order="F")


def test_casadi_external_equals_the_plain_api(derived, robot_urdf):
    model = load(derived)
    f = {
        k: model.casadi(k, derivatives=False)
        for k in ("regressor", "mass_matrix", "coriolis", "gravity", "torque")
    }
    assert f["regressor"].name_in() == ["q", "dq", "v", "a"]
    assert f["regressor"].size_out(0) == (model.nv, model.n_params)
    theta = model.theta
    for q, dq, v, a in random_states(load_tree(robot_urdf), 4, seed=41):
        np.testing.assert_array_equal(
            np.asarray(f["regressor"](q, dq, v, a)), model.regressor(q, dq, v, a)
        )
        np.testing.assert_array_equal(np.asarray(f["mass_matrix"](q, theta)), model.mass_matrix(q))
        np.testing.assert_array_equal(
            np.asarray(f["coriolis"](q, dq, theta)), model.coriolis(q, dq)
        )
        np.testing.assert_array_equal(np.asarray(f["gravity"](q, theta)).ravel(), model.gravity(q))
        np.testing.assert_array_equal(
            np.asarray(f["torque"](q, dq, v, a, theta)).ravel(), model.torque(q, dq, v, a)
        )


def test_casadi_external_inside_an_expression_with_zero_inputs():
    from helpers import ARM3_GENERATED

    model = load(ARM3_GENERATED)
    f = model.casadi("regressor", derivatives=False)
    q = ca.MX.sym("q", 3)
    zero = ca.DM.zeros(3)
    g = ca.Function("g", [q], [f(q, zero, zero, zero) @ model.theta])  # CasADi passes NULLs
    q0 = np.array([0.2, -0.4, 0.9])
    np.testing.assert_allclose(np.asarray(g(q0)).ravel(), model.gravity(q0), rtol=0, atol=1e-12)
    with pytest.raises(OptionError, match="regressor"):
        model.casadi("jacobian", derivatives=False)


def test_casadi_without_derivatives_is_refused_with_the_fix():
    from helpers import ARM3_GENERATED

    model = load(ARM3_GENERATED)  # derived without --derivatives
    with pytest.raises(OptionError, match="--derivatives") as err:
        model.casadi("torque")
    assert "\n" not in str(err.value) and "derivatives=False" in str(err.value)


def test_jacobians_are_casadi_ad_of_the_symbolic_model(with_derivatives, rng):
    """Every ``jac_`` block equals CasADi's own Jacobian of the symbolic Function.

    Both are exact derivatives, so they agree to rounding: 1e-9 relative to the block's
    largest entry (finite differences cannot get below ~1e-8, see the next test).
    """
    model, sym = with_derivatives
    for key in JACOBIAN_KEYS:
        F, S = model.casadi(key), getattr(sym, key)
        assert F.jacobian().name() == f"jac_{F.name()}"  # the generated entry point
        for _ in range(3):
            xs = _inputs(model, key, rng)
            got = F.jacobian()(*xs, 0)
            ref = S.jacobian()(*xs, 0)
            got, ref = (got, ref) if isinstance(got, tuple) else ((got,), (ref,))
            assert len(got) == len(xs) == len(ref)
            for name, g, r in zip(F.name_in(), got, ref, strict=True):
                g, r = np.asarray(g), np.asarray(ca.densify(r))
                scale = max(1.0, np.abs(r).max())
                np.testing.assert_allclose(
                    g, r, rtol=0, atol=1e-9 * scale, err_msg=f"d {key} / d {name}"
                )


def test_jacobians_match_central_differences(with_derivatives, rng):
    """Central differences of the plain C entry points, step h = 1e-6 on inputs of order 1.

    Their error is h² |f'''| / 6 (truncation, ~1e-12 here) plus ε |f| / h (rounding, ~1e-10
    relative); the worst seen is 1.1e-8 relative (Panda's ∂q̈/∂q). Tolerance: 1e-6 relative
    to the block's largest entry, which a wrong block (a sign, a transposed layout, a
    missing term) exceeds by orders of magnitude.
    """
    model, _ = with_derivatives
    h = 1e-6
    for key in JACOBIAN_KEYS:
        F, f = model.casadi(key), _plain(model, key)
        xs = _inputs(model, key, rng)
        blocks = F.jacobian()(*xs, 0)
        blocks = blocks if isinstance(blocks, tuple) else (blocks,)
        for i, (name, block) in enumerate(zip(F.name_in(), blocks, strict=True)):
            cols = []
            for c in range(len(xs[i])):
                up, down = [x.copy() for x in xs], [x.copy() for x in xs]
                up[i][c] += h
                down[i][c] -= h
                cols.append((f(*up) - f(*down)) / (2 * h))
            fd = np.array(cols).T
            scale = max(1.0, np.abs(fd).max())
            np.testing.assert_allclose(
                np.asarray(block), fd, rtol=0, atol=1e-6 * scale, err_msg=f"d {key} / d {name}"
            )


def test_ca_jacobian_through_torque_and_forward_dynamics(with_derivatives, rng):
    """``ca.jacobian`` and ``ca.gradient`` of MX expressions calling the generated code
    equal the same expressions over the symbolic model (θ symbolic too)."""
    model, sym = with_derivatives
    n, p = model.nv, model.n_params
    q, dq, u, th = ca.MX.sym("q", n), ca.MX.sym("dq", n), ca.MX.sym("u", n), ca.MX.sym("t", p)
    x = ca.vertcat(q, dq, u, th)

    def expressions(fns):
        ddq = fns.forward_dynamics(q, dq, u, th)
        tau = fns.torque(q, dq, dq, ddq, th)  # inverse of forward dynamics: tau = u
        return ca.Function(
            "e",
            [x],
            [
                ca.jacobian(ddq, x),
                ca.jacobian(tau, x),
                ca.gradient(ca.sumsqr(ddq) + ca.sumsqr(tau), x),
            ],
        )

    class Generated:
        forward_dynamics = model.casadi("forward_dynamics")
        torque = model.casadi("torque")

    got, ref = expressions(Generated), expressions(sym)
    for _ in range(2):
        x0 = np.concatenate([rng.uniform(-1, 1, 3 * n), model.theta])
        for g, r, what in zip(
            got(x0), ref(x0), ("d ddq / dx", "d tau / dx", "gradient"), strict=True
        ):
            g, r = np.asarray(g), np.asarray(r)
            np.testing.assert_allclose(
                g, r, rtol=0, atol=1e-9 * max(1.0, np.abs(r).max()), err_msg=what
            )
        # tau(q, dq, dq, FD(q, dq, u)) = u: its Jacobian in u is the identity
        np.testing.assert_allclose(
            np.asarray(got(x0)[1])[:, 2 * n : 3 * n], np.eye(n), rtol=0, atol=1e-9
        )


_DRIVER = r"""
#include <stdio.h>
#include <stdlib.h>
typedef long long int ci;
#define DECLARE(f) int f(const double **, double **, ci *, double *, int); \
  ci f##_n_in(void); ci f##_n_out(void); const ci *f##_sparsity_in(ci); \
  const ci *f##_sparsity_out(ci); int f##_work(ci *, ci *, ci *, ci *);
%(declare)s
static ci numel(const ci *sp) { return sp[2] == 1 ? sp[0] * sp[1] : sp[2 + sp[1]]; }
#define RUN(f) run(#f, f, f##_n_in, f##_n_out, f##_sparsity_in, f##_sparsity_out, f##_work)
static int run(const char *name, int (*f)(const double **, double **, ci *, double *, int),
               ci (*n_in)(void), ci (*n_out)(void), const ci *(*sp_in)(ci),
               const ci *(*sp_out)(ci), int (*work)(ci *, ci *, ci *, ci *))
{
  const double *arg[16];
  double *res[16], *w;
  ci i, k, sz_arg, sz_res, sz_iw, sz_w;
  int pass, status = 0;
  work(&sz_arg, &sz_res, &sz_iw, &sz_w);
  if (sz_arg < n_in() || sz_res < n_out() || sz_iw != 0) return printf("%%s work\n", name), 1;
  for (pass = 0; pass < 3; ++pass) { /* all given; inputs NULL; every other output NULL */
    for (i = 0; i < n_in(); ++i) {
      ci m = numel(sp_in(i));
      double *x = m ? malloc(m * sizeof *x) : NULL;
      for (k = 0; k < m; ++k) x[k] = (double)rand() / RAND_MAX - 0.5;
      arg[i] = pass == 1 ? NULL : x;
      if (pass == 1) free(x);
    }
    for (i = 0; i < n_out(); ++i)
      res[i] = pass == 2 && i %% 2 ? NULL : malloc(numel(sp_out(i)) * sizeof(double));
    w = malloc(sz_w * sizeof *w); /* exactly the declared work: ASan sees any overrun */
    status |= f(arg, res, NULL, w, 0);
    free(w);
    for (i = 0; i < n_in(); ++i) free((void *)arg[i]);
    for (i = 0; i < n_out(); ++i) free(res[i]);
  }
  return status;
}
int main(void)
{
  int status = 0;
%(run)s
  if (status == 0) printf("ok\n");
  return status;
}
"""


@pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc is not installed")
def test_jacobian_c_is_strict_and_sanitizer_clean(tmp_path):
    """The ``jac_`` entry points compile with -Wall -Wextra -Werror -pedantic and run under
    ASan/UBSan with exactly the work they declare, NULL inputs and NULL outputs."""
    manifest = derive(
        ARM3_URDF,
        out=tmp_path / "gen",
        options=DeriveOptions(params="base", friction=("viscous", "coulomb"), derivatives=True),
    )
    folder, name = manifest.folder, manifest.name
    fns = [f"jac_{name}_{key}_casadi" for key in JACOBIAN_KEYS]
    driver = tmp_path / "driver.c"
    driver.write_text(
        _DRIVER
        % {
            "declare": "\n".join(f"DECLARE({f})" for f in fns),
            "run": "\n".join(f"  status |= RUN({f});" for f in fns),
        }
    )
    cmd = [
        "gcc",
        "-std=c99",
        "-Wall",
        "-Wextra",
        "-Werror",
        "-pedantic",
        "-O1",
        "-g",
        "-fsanitize=address,undefined",
        "-fno-sanitize-recover=all",
        str(driver),
        str(folder / f"{name}.c"),
        "-o",
        str(tmp_path / "driver"),
        "-lm",
    ]
    build = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert build.returncode == 0 and build.stderr == "", build.stderr[-3000:]
    run = subprocess.run(
        [str(tmp_path / "driver")],
        capture_output=True,
        text=True,
        timeout=120,
        env={"ASAN_OPTIONS": "detect_leaks=1", "PATH": "/usr/bin:/bin"},
    )
    assert run.returncode == 0 and run.stderr == "", run.stderr[-3000:]
    assert run.stdout.strip() == "ok"
