"""The linear-jerk time law: planning.TimeLaw with end jerks, and PathProblem(time_law=).

References independent of the closed-form quartic: scipy's solve_ivp integrating
s⃛(t) (linear on each piece) from rest; the constant-jerk law on the same knots (the
linear law holds it, so its minimum time can only be shorter); the dense check and
the robot's FK along the returned motion.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from robot_variants import rb08a3_urdf
from scipy.integrate import solve_ivp
from test_corners import _distance_to_polyline
from test_path_energy import _energy_by_gauss_legendre, _trapezoid

from optim import PathProblem
from planning import TimeLaw, piece_law, smooth_corners

DOWN = np.diag([-1.0, 1.0, -1.0])
POINTS = np.array([[0.80, -0.25, 1.00], [0.95, -0.25, 1.00], [0.95, -0.12, 1.02]])
READY = np.radians([0.0, -90.0, 0.0, 0.0, -90.0, 0.0])
TOL = 5e-3
SLACK = 1 + 1e-6


def _integrated_law(seed: int):
    """(law, solve_ivp solution, s⃛(t)): random piece durations and start/end jerks, the
    knots' s, ṡ, s̈ by integrating s⃛ with solve_ivp (rtol 1e-12) from ṡ = 1.5 m/s, s̈ = 0
    (ṡ stays positive: |s⃛| ≤ 5 m/s³ over at most 0.7 s)."""
    rng = np.random.default_rng(seed)
    h = rng.uniform(0.02, 0.1, 7)
    b = np.concatenate([[0.0], np.cumsum(h)])
    start, end = rng.uniform(-5.0, 5.0, (2, h.size))

    def jerk(t):
        k = min(int(np.searchsorted(b, t, side="right") - 1), h.size - 1)
        return start[k] + (end[k] - start[k]) * (t - b[k]) / h[k]

    ivp = solve_ivp(lambda t, y: [y[1], y[2], jerk(t)], (0.0, b[-1]), [0.0, 1.5, 0.0],
                    method="DOP853", rtol=1e-12, atol=1e-14, dense_output=True,
                    t_eval=b)  # fmt: skip
    s, v, a = ivp.y
    law = TimeLaw(b, s, v, a, start, float(s[-1]), end)
    return law, ivp, jerk


@pytest.mark.parametrize("seed", range(3))
def test_end_jerk_law_matches_the_integrated_jerk(seed):
    law, ivp, jerk = _integrated_law(seed)
    t = np.random.default_rng(seed + 10).uniform(0.0, law.duration, 400)
    reference = ivp.sol(t)
    scale = np.max(np.abs(ivp.y), axis=1)
    for order in (0, 1, 2):
        error = np.abs(law.derivative(t, order) - reference[order])
        assert np.max(error) <= 1e-9 * scale[order], order
    np.testing.assert_allclose(law.derivative(t, 3), [jerk(x) for x in t], rtol=1e-12, atol=1e-12)
    # each piece ends at its end jerk (the left side of the next knot), starts at its start
    np.testing.assert_allclose(law.derivative(law.breakpoints[1:], 3, "left"), law.end_jerks,
                               rtol=1e-12)  # fmt: skip
    np.testing.assert_array_equal(law.derivative(law.breakpoints[:-1], 3), law.jerk_m_s3)
    assert np.all(np.isfinite(law.snaps))


def test_end_jerk_law_time_at_inverts_it():
    law, _, _ = _integrated_law(0)
    t = np.linspace(0.0, law.duration, 501)
    assert np.all(law.derivative(t, 1) > 0)
    np.testing.assert_allclose(law.time_at(law.derivative(t, 0)), t, rtol=0, atol=1e-12)


def test_constant_law_is_the_end_jerk_law_with_equal_ends():
    law, _, _ = _integrated_law(1)
    constant = TimeLaw(law.breakpoints, law.s_m, law.v_m_s, law.a_m_s2, law.jerk_m_s3,
                       law.length_m)  # fmt: skip
    same = TimeLaw(law.breakpoints, law.s_m, law.v_m_s, law.a_m_s2, law.jerk_m_s3,
                   law.length_m, law.jerk_m_s3.copy())  # fmt: skip
    t = np.linspace(0.0, law.duration, 301)
    for order in range(4):
        np.testing.assert_array_equal(constant.derivative(t, order), same.derivative(t, order))
    np.testing.assert_array_equal(constant.snaps, 0.0)


@pytest.mark.parametrize("constant", [False, True])
def test_piece_law_is_the_same_on_numpy_and_on_casadi(constant):
    # planning.piece_law is the one formula of the law, the TimeLaw's and the path NLP's
    rng = np.random.default_rng(3)
    values = rng.uniform(-3.0, 3.0, (5, 40))
    x = ca.SX.sym("x", 5)
    snap = None if constant else x[3]
    graph = ca.Function("law", [x], [ca.vertcat(*piece_law(x[0], x[1], x[2], snap, x[4]))])
    numeric = piece_law(*values[:3], None if constant else values[3], values[4])
    np.testing.assert_allclose(np.asarray(graph.map(values.shape[1])(values)), np.array(numeric),
                               rtol=1e-14, atol=1e-14)  # fmt: skip


def test_end_jerks_of_the_wrong_shape_or_not_finite_are_refused():
    law, _, _ = _integrated_law(2)
    args = (law.breakpoints, law.s_m, law.v_m_s, law.a_m_s2, law.jerk_m_s3, law.length_m)
    with pytest.raises(ValueError, match="end"):
        TimeLaw(*args, law.end_jerks[:-1])
    with pytest.raises(ValueError, match="finite"):
        TimeLaw(*args, np.full(law.jerk_m_s3.size, np.nan))


# --- PathProblem(time_law="linear_jerk") -------------------------------------------


@pytest.fixture(scope="module")
def both(rb08a3):
    """{time_law: (problem, lexicographic minimum time)} on the same path and knots."""
    path = smooth_corners(POINTS, TOL, [DOWN] * len(POINTS))
    q_start = rb08a3.ik_nearest(path.pose(0.0)[0], READY)
    out = {}
    for law in ("constant_jerk", "linear_jerk"):
        problem = PathProblem(rb08a3, path, q_start=q_start, grid_points=16, time_law=law)
        out[law] = problem, problem.solve_min_time()
    return out


def test_linear_jerk_is_never_slower_on_the_same_knots(both):
    (constant_problem, constant), (linear_problem, linear) = both.values()
    np.testing.assert_array_equal(constant_problem.knots_m, linear_problem.knots_m)
    assert constant.success and linear.success, (constant.message, linear.message)
    # measured: 0.86761 s against 0.87471 s (28 knots)
    assert linear.total_time_s <= constant.total_time_s * (1 + 1e-9)
    assert linear.total_time_s < 0.995 * constant.total_time_s


def test_linear_jerk_motion_holds_its_limits_the_tolerance_and_rests_at_both_ends(rb08a3, both):
    _, fastest = both["linear_jerk"]
    assert fastest.worst_limit_ratio <= SLACK
    law = fastest.trajectory.law
    assert law.end_jerk_m_s3 is not None and np.any(law.end_jerks != law.jerk_m_s3)
    # an independent dense check: every 0.2 ms, joint rates by the trajectory's chain rule
    t = np.arange(0.0, law.duration, 2e-4)
    motion = fastest.trajectory.motion(t)
    lim = rb08a3.limits
    for rate, limit in ((motion.qd_rad_s, lim.velocity), (motion.qdd_rad_s2, lim.acceleration),
                        (motion.qddd_rad_s3, lim.jerk)):  # fmt: skip
        assert np.max(np.abs(rate) / limit) <= SLACK
    tau = rb08a3.rne(motion.q_rad, motion.qd_rad_s, motion.qdd_rad_s2)
    assert np.max(np.abs(tau) / lim.torque) <= SLACK
    for end in (0.0, law.duration):
        assert abs(law.derivative([end], 1)[0]) <= 1e-9
        assert abs(law.derivative([end], 2)[0]) <= 1e-9
    tool = rb08a3.fk(motion.q_rad)[:, :3, 3]
    assert _distance_to_polyline(tool, POINTS).max() <= TOL * SLACK


def test_an_unknown_time_law_is_refused(rb08a3, both):
    problem, _ = both["constant_jerk"]
    with pytest.raises(ValueError, match="time_law must be one of constant_jerk, linear_jerk, "
                                         "got 'quartic'"):  # fmt: skip
        PathProblem(rb08a3, problem.joints, time_law="quartic")


def test_linear_jerk_nlp_energy_is_the_exact_one(both):
    # the quintic-exact rule with the interpolated middle (optim._path_nlp._middle_integrand)
    # against 8 Gauss–Legendre nodes per piece along the returned law; measured 4.8e-8,
    # the plain trapezoid 8.8e-3 (constant jerk's trapezoid with end correction: 2.8e-5)
    problem, fastest = both["linear_jerk"]
    x = fastest.warm_start["x0"]
    reference = _energy_by_gauss_legendre(problem, x)
    assert abs(fastest.nlp_objective_energy / reference - 1) <= 1e-6
    assert abs(_trapezoid(problem, x) / reference - 1) >= 1e-3  # the rule is what corrects it
    assert fastest.energy_N2m2s == pytest.approx(reference, rel=1e-9)


def test_a_urdf_robot_gives_the_same_linear_jerk_minimum_time(tmp_path, both):
    problem, fastest = both["linear_jerk"]
    urdf = rb08a3_urdf(tmp_path)
    other = PathProblem(urdf, problem.joints.path, q_start=problem.joints.grid.q_rad[0],
                        grid_points=16, time_law="linear_jerk").solve_min_time()  # fmt: skip
    assert other.success, other.message
    assert other.total_time_s == pytest.approx(fastest.total_time_s, rel=1e-6)
