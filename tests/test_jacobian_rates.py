"""kinematics.jacobian_rates: J̇ and J̈ against finite differences of robot.jacobian.

The reference is the robot's own Jacobian differenced along the curve
q(t) = q + t q̇ + t²/2 q̈ (five-point central differences, h = 1e-3 s, truncation error
O(h⁴)), for DH robots and URDF robots (the exported RB08A3, and the same arm with an
offset wrist).
"""

from __future__ import annotations

import numpy as np
import pytest
from robot_variants import rb08a3_urdf

import kinematics
from kinematics.jacobian_rates import (
    jacobian_derivative,
    jacobian_rates,
    jacobian_second_derivative,
)

H = 1e-3


def _fd(f, order: int):
    """Five-point central difference of f(t) at t = 0 (order 1 or 2), error O(H⁴)."""
    f2, f1, f0, m1, m2 = (f(k * H) for k in (2, 1, 0, -1, -2))
    if order == 1:
        return (-f2 + 8 * f1 - 8 * m1 + m2) / (12 * H)
    return (-f2 + 16 * f1 - 30 * f0 + 16 * m1 - m2) / (12 * H**2)


@pytest.fixture(scope="module", params=["rb08a3", "puma560", "urdf", "urdf_offset_wrist"])
def any_robot(request, tmp_path_factory):
    if request.param.startswith("urdf"):
        offset = 0.02 if request.param == "urdf_offset_wrist" else 0.0
        return rb08a3_urdf(tmp_path_factory.mktemp("urdf"), offset)
    return kinematics.load_robot(request.param)


def _motion(robot, seed=7, count=20):
    rng = np.random.default_rng(seed)
    lower, upper = robot.limits.position.T
    q = rng.uniform(np.maximum(lower, -3), np.minimum(upper, 3), (count, robot.n_joints))
    return q, rng.normal(0, 1.5, q.shape), rng.normal(0, 3.0, q.shape)


def _along(q, qd, qdd, t):
    return q + t * qd + 0.5 * t**2 * qdd


def test_first_derivative_matches_finite_differences(any_robot):
    q, qd, _ = _motion(any_robot)
    fd = _fd(lambda t: any_robot.jacobian(q + t * qd), 1)
    exact = jacobian_derivative(any_robot, q, qd)
    assert np.abs(exact).max() > 0.5
    np.testing.assert_allclose(exact, fd, rtol=0, atol=1e-9)


def test_second_derivative_matches_finite_differences(any_robot):
    q, qd, qdd = _motion(any_robot)
    fd = _fd(lambda t: any_robot.jacobian(_along(q, qd, qdd, t)), 2)
    exact = jacobian_second_derivative(any_robot, q, qd, qdd)
    assert np.abs(exact).max() > 1.0
    np.testing.assert_allclose(exact, fd, rtol=0, atol=1e-7)
    # and as the time derivative of the exact J̇ along the same curve
    fd_of_exact = _fd(
        lambda t: jacobian_derivative(any_robot, _along(q, qd, qdd, t), qd + t * qdd), 1
    )
    np.testing.assert_allclose(exact, fd_of_exact, rtol=0, atol=1e-8)


def test_rates_are_vectorised_and_consistent(rb08a3):
    q, qd, qdd = _motion(rb08a3, count=5)
    J, Jd, Jdd = jacobian_rates(rb08a3, q.reshape(5, 1, 6), qd.reshape(5, 1, 6), qdd[None])
    assert J.shape == Jd.shape == Jdd.shape == (5, 5, 6, 6)
    np.testing.assert_array_equal(J[:, 0], rb08a3.jacobian(q))
    for k in range(5):
        np.testing.assert_allclose(Jd[k, 0], jacobian_derivative(rb08a3, q[k], qd[k]), atol=1e-15)
        np.testing.assert_allclose(
            Jdd[k, k], jacobian_second_derivative(rb08a3, q[k], qd[k], qdd[k]), atol=1e-14
        )
    # a motion of the last joint alone changes no axis of the Jacobian
    only_last = np.zeros(6)
    only_last[5] = 1.0
    np.testing.assert_allclose(jacobian_derivative(rb08a3, q[0], only_last)[3:], 0, atol=1e-15)


def test_bad_input_names_the_argument(rb08a3):
    with pytest.raises(ValueError, match=r"qd must have shape \(\.\.\., 6\)"):
        jacobian_derivative(rb08a3, np.zeros(6), np.zeros(5))
    with pytest.raises(ValueError, match=r"qdd contains a non-finite value"):
        jacobian_second_derivative(rb08a3, np.zeros(6), np.zeros(6), [0, 0, np.nan, 0, 0, 0])
    with pytest.raises(ValueError, match=r"do not broadcast"):
        jacobian_derivative(rb08a3, np.zeros((2, 6)), np.zeros((3, 6)))
