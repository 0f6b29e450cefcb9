"""The path NLP's energy: the trapezoid with its Euler–Maclaurin end correction.

References independent of the NLP: central finite differences of the torque
coefficients m, c, g along the joint path (kinematics' numpy rne); the energy
∫ Σ τ² dt of the returned motion by 8 Gauss–Legendre nodes per piece, with τ from
kinematics' rne (the NLP's smooth Coulomb model) along the time law and the joint path.
"""

from __future__ import annotations

import numpy as np
import pytest

from optim import PathProblem
from optim._path_check import tightening
from optim._path_nlp import torque_rate_coefficients
from planning import joint_path, smooth_corners

MM = 1e-3
DOWN = np.diag([-1.0, 1.0, -1.0])
POINTS = np.array([[0.80, -0.25, 1.00], [0.95, -0.25, 1.00], [0.95, -0.12, 1.02]])
READY = np.radians([0.0, -90.0, 0.0, 0.0, -90.0, 0.0])


@pytest.fixture(scope="module")
def joints(rb08a3):
    path = smooth_corners(POINTS, 5 * MM, [DOWN] * len(POINTS))
    return joint_path(rb08a3, path, rb08a3.ik_nearest(path.pose(0.0)[0], READY))


def _coefficients(robot, sample):
    zero = np.zeros_like(sample.q_rad)
    g = robot.rne(sample.q_rad, zero, zero, friction=False)
    m = robot.rne(sample.q_rad, zero, sample.dq_rad_m, friction=False) - g
    c = robot.rne(sample.q_rad, sample.dq_rad_m, sample.d2q_rad_m2, friction=False) - g
    return m, c, g


def test_torque_rate_coefficients_match_finite_differences(rb08a3, joints):
    problem = PathProblem(rb08a3, joints, grid_points=16)
    s = np.linspace(0.02, joints.length_m - 0.02, 9)
    sample = joints.evaluate(s)
    exact = torque_rate_coefficients(problem, sample)
    d = 1e-5  # m: the path's pieces are much longer, so no boundary lies in [s - d, s + d]
    ahead, behind = (_coefficients(rb08a3, joints.evaluate(s + k * d)) for k in (1, -1))
    for name, value, plus, minus in zip("mcg", exact, ahead, behind, strict=True):
        fd = (plus - minus) / (2 * d)
        scale = np.max(np.abs(fd)) + 1e-9
        assert np.max(np.abs(value - fd)) <= 1e-5 * scale, name


def _energy_by_gauss_legendre(problem, x) -> float:
    """∫ Σ τ² dt of the time law x along the joint path: 8 nodes per piece, τ by rne."""
    trajectory = problem.trajectory(x)
    t_knots = trajectory.breakpoints
    h = np.diff(t_knots)
    nodes, weights = np.polynomial.legendre.leggauss(8)
    t = (t_knots[:-1, None] + h[:, None] * (nodes + 1) / 2).ravel()
    law = trajectory.law
    s, v, a = (law.derivative(t, k) for k in (0, 1, 2))
    g = problem.joints.evaluate(s)
    qd = g.dq_rad_m * v[:, None]
    qdd = g.d2q_rad_m2 * v[:, None] ** 2 + g.dq_rad_m * a[:, None]
    tau = problem.robot.rne(g.q_rad, qd, qdd, coulomb_smoothing_rad_s=0.01)
    integrand = np.sum(tau**2, axis=1).reshape(h.size, nodes.size)
    return float(np.sum(integrand * weights / 2 * h[:, None]))


def _trapezoid(problem, x) -> float:
    """The plain trapezoid over the knots, for comparison (τ by rne at the knots)."""
    trajectory = problem.trajectory(x)
    t = trajectory.breakpoints
    law = trajectory.law
    v, a = (law.derivative(t, k)[:, None] for k in (1, 2))
    r = problem._right
    tau = problem.robot.rne(r.q_rad, r.dq_rad_m * v, r.d2q_rad_m2 * v**2 + r.dq_rad_m * a,
                            coulomb_smoothing_rad_s=0.01)  # fmt: skip
    e = np.sum(tau**2, axis=1)
    return float(np.sum(np.diff(t) * (e[:-1] + e[1:]) / 2))


def test_nlp_energy_converges_far_below_the_trapezoid(rb08a3, joints):
    errors, trapezoid = [], []
    for grid in (16, 32):
        problem = PathProblem(rb08a3, joints, grid_points=grid)
        fastest = problem.solve_min_time()
        assert fastest.success, fastest.message
        x = fastest.warm_start["x0"]
        reference = _energy_by_gauss_legendre(problem, x)
        errors.append(abs(fastest.nlp_objective_energy - reference) / reference)
        trapezoid.append(abs(_trapezoid(problem, x) - reference) / reference)
        # the Solution's exact energy is computed apart from the NLP: the same value
        assert fastest.energy_N2m2s == pytest.approx(reference, rel=1e-9)
    # measured: 1.3e-5 and 4.8e-7, the trapezoid 7.6e-4 and 3.8e-4 (with the geometric
    # end knots before the knots of the start from rest: 2.8e-5 and 2.7e-6, the
    # trapezoid 7.5e-3 and 2.3e-3, its error then mostly in the long first pieces)
    assert errors[1] < errors[0] / 4, errors
    assert errors[0] <= 3e-5 and errors[1] <= 3e-6, errors
    for corrected, plain in zip(errors, trapezoid, strict=True):
        assert corrected <= plain / 30, (errors, trapezoid)


def test_tightening_is_per_joint_and_per_piece():
    class _Trajectory:
        breakpoints = np.array([0.0, 1.0, 2.0, 3.0])

    times = np.array([0.5, 1.5, 2.5])
    ratios = np.ones((3, 6)) * 0.5
    ratios[1, 2] = 1.01  # joint 3 over its jerk limit in the second piece
    dense = {"jerk": (times, ratios), "velocity": (times, ratios * 0.9)}
    out = tightening(_Trajectory(), dense, ["jerk", "velocity"])
    assert set(out) == {"jerk"}  # velocity holds: nothing tightened
    factor = out["jerk"]
    assert factor.shape == (6, 6)  # start rows of 3 pieces, then end rows, × 6 joints
    tightened = np.argwhere(factor < 1.0)
    assert tightened.tolist() == [[1, 2], [4, 2]]  # piece 2's start and end row, joint 3
    assert factor[1, 2] * 1.01 < 1.0
