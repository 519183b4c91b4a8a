"""Inertial parameters against Pinocchio's Inertia."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from armdyn.derive.inertia import pack_theta, point_mass_theta, transform_theta


def test_transform_theta_equals_pinocchio_se3_action():
    pin.seed(7)
    for _ in range(10):
        inertia = pin.Inertia.Random()
        placement = pin.SE3.Random()
        got = transform_theta(inertia.toDynamicParameters(), placement.homogeneous)
        want = placement.act(inertia).toDynamicParameters()
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)


def test_point_mass_equals_pinocchio():
    point = np.array([1.0, -0.2, 0.3])
    want = pin.Inertia(2.5, point, np.zeros((3, 3))).toDynamicParameters()
    np.testing.assert_allclose(point_mass_theta(2.5, point), want, rtol=0, atol=1e-14)


def test_pack_order_is_pinocchios():
    i_c = np.array([[0.3, 0.01, 0.02], [0.01, 0.4, 0.03], [0.02, 0.03, 0.5]])
    inertia = pin.Inertia(2.0, np.zeros(3), i_c)
    np.testing.assert_allclose(
        pack_theta(2.0, np.zeros(3), i_c), inertia.toDynamicParameters(), rtol=0, atol=0
    )
