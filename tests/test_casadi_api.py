"""The CasADi external entry points of the generated C, against the plain C API."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from armdyn.derive.errors import OptionError
from armdyn.derive.loader import load
from armdyn.derive.tree import load_tree
from armdyn.derive.verify import random_states


def test_casadi_external_equals_the_plain_api(derived, robot_urdf):
    model = load(derived)
    f = {k: model.casadi(k) for k in ("regressor", "mass_matrix", "coriolis", "gravity",
                                      "torque")}
    assert f["regressor"].name_in() == ["q", "dq", "v", "a"]
    assert f["regressor"].size_out(0) == (model.nv, model.n_params)
    theta = model.theta
    for q, dq, v, a in random_states(load_tree(robot_urdf), 4, seed=41):
        np.testing.assert_array_equal(np.asarray(f["regressor"](q, dq, v, a)),
                                      model.regressor(q, dq, v, a))
        np.testing.assert_array_equal(np.asarray(f["mass_matrix"](q, theta)),
                                      model.mass_matrix(q))
        np.testing.assert_array_equal(np.asarray(f["coriolis"](q, dq, theta)),
                                      model.coriolis(q, dq))
        np.testing.assert_array_equal(np.asarray(f["gravity"](q, theta)).ravel(),
                                      model.gravity(q))
        np.testing.assert_array_equal(np.asarray(f["torque"](q, dq, v, a, theta)).ravel(),
                                      model.torque(q, dq, v, a))


def test_casadi_external_inside_an_expression_with_zero_inputs():
    from conftest import ARM3_GENERATED

    model = load(ARM3_GENERATED)
    f = model.casadi("regressor")
    q = ca.MX.sym("q", 3)
    zero = ca.DM.zeros(3)
    g = ca.Function("g", [q], [f(q, zero, zero, zero) @ model.theta])  # CasADi passes NULLs
    q0 = np.array([0.2, -0.4, 0.9])
    np.testing.assert_allclose(np.asarray(g(q0)).ravel(), model.gravity(q0), rtol=0,
                               atol=1e-12)
    with pytest.raises(OptionError, match="regressor"):
        model.casadi("jacobian")
