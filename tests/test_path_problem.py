"""optim.PathProblem: time-optimal motion along a fixed Cartesian path.

References independent of the NLP: the joint path's own q', q'', q''' at the sampled s
and the returned time law's ṡ, s̈, s⃛, combined by the chain rule written here; central
finite differences of the returned trajectory (its derivatives are what they claim);
the robot's FK against the polyline (the corner tolerance); kinematics' rne for torque.
"""

from __future__ import annotations

import re
from dataclasses import replace

import numpy as np
import pytest
from robot_variants import rb08a3_urdf
from test_corners import _distance_to_polyline

import kinematics
from optim import PathProblem, ProblemOptions, pareto_front
from optim._lexicographic import cheaper_of
from optim._parallel import can_fork
from optim.path_problem import PATH_ENERGY_STARTS, STRETCH
from planning import JointPathError, joint_path, smooth_corners

MM = 1e-3
TOL = 5 * MM
DOWN = np.diag([-1.0, 1.0, -1.0])
POINTS = np.array([[0.80, -0.25, 1.00], [0.95, -0.25, 1.00], [0.95, -0.12, 1.02]])
READY = np.radians([0.0, -90.0, 0.0, 0.0, -90.0, 0.0])
GRID = 16
PERIOD = 5e-4
SLACK = 1 + 1e-6


@pytest.fixture(scope="module")
def path():
    return smooth_corners(POINTS, TOL, [DOWN] * len(POINTS))


@pytest.fixture(scope="module")
def q_start(rb08a3, path):
    return rb08a3.ik_nearest(path.pose(0.0)[0], READY)


@pytest.fixture(scope="module")
def problem(rb08a3, path, q_start):
    return PathProblem(rb08a3, path, q_start=q_start, grid_points=GRID)


@pytest.fixture(scope="module")
def fastest(problem):
    solution = problem.solve_min_time()
    assert solution.success, solution.message
    return solution


def _dense(problem, solution):
    """q̇, q̈, q⃛ and τ every 0.5 ms, from the joint path and the time law directly."""
    law = solution.trajectory.law
    t = np.append(np.arange(0.0, law.duration, PERIOD), law.duration)
    s = law.derivative(t, 0)
    v, a, j = (law.derivative(t, k)[:, None] for k in (1, 2, 3))
    g = problem.joints.evaluate(s)
    qd = g.dq_rad_m * v
    qdd = g.d2q_rad_m2 * v**2 + g.dq_rad_m * a
    qddd = g.d3q_rad_m3 * v**3 + 3 * g.d2q_rad_m2 * v * a + g.dq_rad_m * j
    tau = problem.robot.rne(g.q_rad, qd, qdd)
    return t, g.q_rad, qd, qdd, qddd, tau


def test_limits_hold_every_half_millisecond(problem, fastest, rb08a3):
    _, _, qd, qdd, qddd, tau = _dense(problem, fastest)
    lim = rb08a3.limits
    for name, x, limit in (("velocity", qd, lim.velocity), ("acceleration", qdd, lim.acceleration),
                           ("jerk", qddd, lim.jerk), ("torque", tau, lim.torque)):  # fmt: skip
        ratio = np.max(np.abs(x) / limit)
        assert ratio <= SLACK, f"{name}: {ratio}"
    # something binds: the motion is really limited by them (not a slow feasible one)
    assert max(np.max(fastest.peak_jerk_ratio), np.max(fastest.peak_acceleration_ratio)) > 0.999


def test_a_blend_of_a_tight_tolerance_holds_its_jerk_between_fine_samples(rb08a3):
    """A 10 µm tolerance makes 0.27 mm blends, crossed in about 37 ms. The dense check
    screens the samples between its fine path samples by their Hermite interpolant, its
    error measured on every 8th interval: with 2 fine samples in a blend it missed a
    jerk of 1.22 times the limit (success=True, T = 1.8563 s). Oracle: the joint path
    and the time law every 0.5 ms, by the chain rule written here."""
    q0 = np.radians([0.0, -60.0, 20.0, 0.0, -50.0, 0.0])
    corners = rb08a3.fk(q0)[:3, 3] + np.array([[0, 0, 0], [0.2, 0, 0], [0.2, 0.2, 0],
                                               [0, 0.2, 0.05]])  # fmt: skip
    problem = PathProblem(rb08a3, smooth_corners(corners, 1e-5), q_start=q0, grid_points=40)
    solution = problem.solve_min_time()
    assert solution.success, solution.message
    _, _, qd, qdd, qddd, tau = _dense(problem, solution)
    lim = rb08a3.limits
    for name, x, limit in (("velocity", qd, lim.velocity), ("acceleration", qdd, lim.acceleration),
                           ("jerk", qddd, lim.jerk), ("torque", tau, lim.torque)):  # fmt: skip
        assert np.max(np.abs(x) / limit) <= SLACK, name


def test_trajectory_derivatives_match_finite_differences(fastest):
    traj = fastest.trajectory
    t = np.linspace(0.05, traj.duration - 0.05, 40)
    t = t[np.min(np.abs(t[:, None] - traj.breakpoints[None]), axis=1) > 1e-4]
    h = 1e-5
    for k in (1, 2, 3):
        fd = (traj.evaluate(t + h, k - 1) - traj.evaluate(t - h, k - 1)) / (2 * h)
        exact = traj.evaluate(t, k)
        scale = np.max(np.abs(exact)) + 1e-9
        assert np.max(np.abs(fd - exact)) <= 1e-4 * scale, k


def test_rest_with_zero_acceleration_at_both_ends(fastest, problem):
    traj = fastest.trajectory
    for t in (0.0, traj.duration):
        for k in (1, 2):
            assert np.max(np.abs(traj.evaluate([t], k))) <= 1e-9, (t, k)
    law = traj.law
    assert law.derivative([traj.duration], 0)[0] == pytest.approx(problem.joints.length_m, abs=1e-9)


def test_tolerance_held_by_fk_of_the_joint_trajectory(fastest, rb08a3):
    traj = fastest.trajectory
    t = np.linspace(0.0, traj.duration, 2001)
    tool = rb08a3.fk(traj.evaluate(t, 0))[:, :3, 3]
    assert np.max(_distance_to_polyline(tool, POINTS)) <= TOL * SLACK
    assert np.linalg.norm(tool[0] - POINTS[0]) < 1e-9
    assert np.linalg.norm(tool[-1] - POINTS[-1]) < 1e-9


def test_urdf_robot_gives_the_same_minimum_time(tmp_path, path, q_start, fastest):
    urdf = rb08a3_urdf(tmp_path)
    other = PathProblem(urdf, path, q_start=q_start, grid_points=GRID).solve_min_time()
    assert other.success, other.message
    assert other.total_time_s == pytest.approx(fastest.total_time_s, rel=1e-6)


def test_a_joint_path_made_for_another_arm_is_refused(rb08a3, path, q_start, tmp_path):
    joints = joint_path(rb08a3, path, q_start)
    kr16 = kinematics.load_robot("kr16_2")
    match = (r"the joint path was made for GSK RB08A3, not for KUKA KR 16-2: KUKA KR 16-2's "
             r"tool is .* m from the path there, its rotation matrix .* off")  # fmt: skip
    with pytest.raises(ValueError, match=match):
        PathProblem(kr16, joints, grid_points=GRID)
    twin = kinematics.load_robot(rb08a3.to_urdf(tmp_path / "rb08a3.urdf"))  # same kinematics
    assert PathProblem(twin, joints, grid_points=GRID).joints is joints


def test_jerk_limits_cost_time(rb08a3, problem, fastest):
    free = PathProblem(rb08a3, problem.joints, jerk_limits=False, grid_points=GRID).solve_min_time()
    assert free.success, free.message
    assert free.total_time_s < fastest.total_time_s
    assert np.max(free.peak_acceleration_ratio) <= SLACK


def test_min_energy_at_a_looser_cap_uses_no_more_energy(problem, fastest):
    # the looser cap's feasible set holds the fastest motion, so the NLP's energy cannot
    # be larger; the exact energy agrees to the NLP's trapezoidal rule (gravity makes
    # E = ∫ Σ τ² dt grow with T on this short path: the minimum stays near T_min)
    cap = 1.5 * fastest.total_time_s
    slow = problem.solve_min_energy(cap, warm_start=fastest)
    assert slow.success, slow.message
    assert slow.total_time_s <= cap * SLACK
    assert slow.nlp_objective_energy <= fastest.nlp_objective_energy * (1 + 1e-8)
    assert slow.energy_N2m2s <= fastest.energy_N2m2s * (1 + 1e-3)


def test_a_warm_first_solve_of_a_fresh_problem_works(rb08a3, path, q_start, problem, fastest):
    # it asked for the energy scale before the NLP was built (AttributeError: _eval)
    fresh = PathProblem(rb08a3, path, q_start=q_start, grid_points=GRID)
    cap = 1.05 * fastest.total_time_s
    first = fresh.solve_min_energy(cap, warm_start=fastest)
    assert first.success, first.message
    again = problem.solve_min_energy(cap, warm_start=fastest)  # after other solves
    assert (first.total_time_s, first.energy_N2m2s) == (again.total_time_s, again.energy_N2m2s)


def test_the_uncapped_minimum_energy_is_never_costlier_than_the_front_s_energy_anchor(rb08a3):
    """On this path the front's energy anchor is the fastest motion (the minimum energy from
    it and from it slowed ended costlier); re-solved from it, the uncapped minimum energy
    ended at a motion slower (2.195667 s) and costlier (+2.7e-5) than it. Oracle:
    dominance between what the problem returns."""
    q0 = np.radians([0.0, -60.0, 20.0, 0.0, -50.0, 0.0])
    corners = rb08a3.fk(q0)[:3, 3] + np.array([[0, 0, 0], [0.2, 0, 0], [0.2, 0.2, 0],
                                               [0, 0.2, 0.05]])  # fmt: skip
    problem = PathProblem(rb08a3, smooth_corners(corners, 0.01), q_start=q0, grid_points=40,
                          tool_speed_m_s=0.3)  # fmt: skip
    fastest, anchor = problem.single_objective_optima()
    cheapest = problem.solve_min_energy()
    assert cheapest.success and cheapest.objective_energy <= anchor.objective_energy
    assert not (fastest.total_time_s <= cheapest.total_time_s
                and fastest.objective_energy < cheapest.objective_energy)  # fmt: skip


def test_the_cheaper_of_a_re_solve_and_its_anchor_is_kept(fastest):
    assert fastest.energy_model == "torque_squared"  # its objective energy: energy_N2m2s
    costlier = replace(fastest, energy_N2m2s=2 * fastest.energy_N2m2s)
    cheaper = replace(fastest, energy_N2m2s=0.5 * fastest.energy_N2m2s)
    failed = replace(fastest, success=False, status="Limit_Violation")
    kept = cheaper_of(costlier, fastest)
    assert kept.objective_energy == fastest.objective_energy
    assert kept.message.endswith(
        f"; the front's energy anchor: re-solved from it the minimum energy ended at "
        f"E {costlier.objective_energy:.9g}")  # fmt: skip
    assert cheaper_of(cheaper, fastest) is cheaper
    assert cheaper_of(failed, fastest).message.endswith("ended at Limit_Violation")
    assert cheaper_of(costlier, failed) is costlier  # a failed anchor is not kept


def test_a_cap_below_the_minimum_time_fails_and_says_so(problem, fastest):
    cap = 0.9 * fastest.total_time_s
    capped = problem.solve_min_energy(cap, warm_start=fastest)
    assert not capped.success
    assert f"time cap {cap:.6g} s is below the minimum time {fastest.total_time_s:.6g} s" in (
        capped.message
    ), capped.message


def test_an_infinite_cap_is_no_cap_and_a_bad_warm_start_is_refused(problem, fastest):
    # inf means no cap, as in TimeEnergyProblem (it was refused here); "3" is no cap of
    # 3 s, and True or "no" would have started cold without a word
    uncapped = problem.solve_min_energy(warm_start=fastest)
    infinite = problem.solve_min_energy(np.inf, warm_start=fastest)
    assert uncapped.success, uncapped.message
    np.testing.assert_array_equal(infinite.durations_s, uncapped.durations_s)
    assert infinite.energy_N2m2s == uncapped.energy_N2m2s
    with pytest.raises(TypeError, match="max_time_s must be a number of seconds or None"):
        problem.solve_min_energy("3")
    with pytest.raises(TypeError, match=re.escape("weight must be a number in [0, 1], got '0.5'")):
        problem.solve("0.5")
    for call in (lambda: problem.solve_min_time(warm_start=True),
                 lambda: problem.solve(0.5, warm_start="no"),
                 lambda: problem.solve_min_energy(1.0, warm_start=[1.0, 2.0])):  # fmt: skip
        with pytest.raises(TypeError, match="warm_start must be None, a Solution or its "
                                            "warm_start dict, got"):  # fmt: skip
            call()


def test_min_energy_of_positive_work_is_lower_at_a_looser_cap(rb08a3, problem):
    # positive mechanical work ∫ Σ max(τ q̇, 0) dt: friction work and the work of
    # accelerating fall as the motion slows (both values exact, the same model)
    other = PathProblem(rb08a3, problem.joints, grid_points=GRID, energy="mechanical_positive_work")
    quick = other.solve_min_time()
    slow = other.solve_min_energy(1.5 * quick.total_time_s, warm_start=quick)
    assert quick.success and slow.success, (quick.message, slow.message)
    assert slow.objective_energy < quick.objective_energy


def test_min_time_is_lexicographic(problem, fastest):
    plain = problem.solve_min_time(lexicographic=False)
    assert plain.success, plain.message
    assert fastest.total_time_s <= plain.total_time_s * (1 + 1e-8)
    assert fastest.energy_N2m2s <= plain.energy_N2m2s * (1 + 1e-9)
    # and the result says how it got there, counting both stages' work
    assert fastest.first_stage_time_s == pytest.approx(plain.total_time_s, rel=1e-12)
    assert fastest.total_time_s <= fastest.first_stage_time_s * (1 + fastest.time_slack)
    assert fastest.first_stage_iterations == plain.iterations
    assert fastest.iterations > fastest.first_stage_iterations
    assert "lexicographic: stage 1 T₁ = " in fastest.message
    # on this path stage 2 gains nothing: the first stage's optimum is returned as it is
    # (the same cold solve as ``plain``, bit for bit), not re-solved for its exact energies
    assert "stage 2 gained nothing: stage 1 kept" in fastest.message
    np.testing.assert_array_equal(fastest.durations_s, plain.durations_s)
    assert fastest.energy_N2m2s == plain.energy_N2m2s


def test_bad_inputs_raise_clear_errors(rb08a3, path, q_start, problem):
    with pytest.raises(ValueError, match="q_start"):
        PathProblem(rb08a3, path, q_start=[np.nan] * 6)
    with pytest.raises(ValueError, match="q_start is required"):
        PathProblem(rb08a3, path)
    with pytest.raises(ValueError, match="grid_points"):
        PathProblem(rb08a3, problem.joints, grid_points=3)
    with pytest.raises(ValueError, match="tool_speed_m_s"):
        PathProblem(rb08a3, problem.joints, tool_speed_m_s=-1.0)
    with pytest.raises(ValueError, match="tool_speed_m_s"):
        PathProblem(rb08a3, problem.joints, tool_speed_m_s=float("inf"))
    # a motion whose dense check needs more samples than fit in memory: named before any
    # is made (a numpy MemoryError of 10.5 TiB at 1e-9 m/s before, 43.8 GiB at 1e-9 s)
    with pytest.raises(ValueError, match=r"tool_speed_m_s = 1e-09 m/s.*more than 1,000,000"):
        PathProblem(rb08a3, problem.joints, tool_speed_m_s=1e-9)
    with pytest.raises(ValueError, match=r"check_period_s = 1e-09 s would need"):
        PathProblem(rb08a3, problem.joints, check_period_s=1e-9)
    # a check every 10 s was only a check at the knots, reported as every 10000 ms
    with pytest.raises(ValueError, match=r"check_period_s must be at most 0.002 s .*got 10"):
        PathProblem(rb08a3, problem.joints, check_period_s=10)
    # another IK branch of the same start pose (elbow flipped): not this joint path's start
    others = [q for q in rb08a3.ik(path.pose(0.0)[0]) if np.linalg.norm(q - q_start) > 0.1]
    with pytest.raises(ValueError, match="another IK branch"):
        PathProblem(rb08a3, problem.joints, q_start=others[0])
    with pytest.raises(JointPathError, match="q_start is not on an IK branch"):
        PathProblem(rb08a3, path, q_start=q_start + 0.05)
    for rounds in (-1, 2.7, "x", True):
        message = re.escape(f"refinement_rounds must be an integer >= 0, got {rounds!r}")
        with pytest.raises(ValueError, match=message):
            PathProblem(rb08a3, problem.joints, refinement_rounds=rounds)
    with pytest.raises(TypeError, match="mid_rows must be True or False, got 'no'"):
        PathProblem(rb08a3, problem.joints, mid_rows="no")
    with pytest.raises(TypeError, match=r"options must be an optim\.ProblemOptions"):
        PathProblem(rb08a3, problem.joints, options={"friction": False})


def test_impossible_torque_limits_raise(rb08a3, problem):
    import dataclasses

    limits = dataclasses.replace(rb08a3.limits, torque=rb08a3.limits.torque * 1e-3)
    weak = dataclasses.replace(rb08a3, limits=limits)
    with pytest.raises(ValueError, match="gravity torque of joint"):
        PathProblem(weak, joint_path(weak, problem.joints.path, problem.joints.grid.q_rad[0]))


def test_interpolant_error_is_within_its_bound_on_every_interval(problem):
    # the energy pass's q(s) (planning.DenseJointPath) against exact IK at three points
    # of every fine interval; its bound was measured on every 8th interval at u = 1/4
    interp = problem._interp
    nodes = interp.grid.s_m
    s = np.concatenate([nodes[:-1] + u * np.diff(nodes) for u in (0.1, 0.5, 0.9)])
    exact, approx = problem.joints.evaluate(s), interp.evaluate(s)
    for k in range(4):
        error = np.max(np.abs(exact.derivative(k) - approx.derivative(k)), axis=0)
        assert np.all(error <= interp.error_bound[k] + 1e-14), (k, error, interp.error_bound[k])
    scale = np.max(np.abs(exact.derivative(2)))
    assert np.max(interp.error_bound[2]) <= 1e-6 * scale  # q'' (the energy's q̈) to 1e-6


def test_energy_on_the_interpolant_matches_the_exact_joint_path(problem, fastest):
    from kinematics.energy_models import energy_metrics_and_values
    from planning import TimedJointPath

    exact = TimedJointPath(problem.joints, fastest.trajectory.law)  # IK at every sample
    metrics, _ = energy_metrics_and_values(exact, problem.robot, models=("torque_squared",))
    assert fastest.energy_N2m2s == pytest.approx(metrics.torque_squared_N2m2s, rel=1e-9)


def test_screened_check_reports_the_exact_peaks(problem, fastest):
    screened = problem.check(fastest.trajectory)
    interp, problem._interp = problem._interp, None  # every gap sample by IK
    try:
        exact = problem.check(fastest.trajectory)
    finally:
        problem._interp = interp
    for name, (times, r) in exact.items():
        t2, r2 = screened[name]
        np.testing.assert_array_equal(times, t2)
        assert np.all(r2 >= r - 1e-9), name  # never below the exact ratio
        assert np.max(r2) == pytest.approx(np.max(r), abs=1e-9), name


def test_torque_rows_equal_the_robots_rne_at_the_knots(rb08a3, problem):
    import casadi as ca

    from optim import _path_nlp

    n = problem.knots_m.size
    rng = np.random.default_rng(3)
    v, a = rng.uniform(0.0, 0.5, n), rng.uniform(-3.0, 3.0, n)
    vs, as_ = ca.SX.sym("v", n), ca.SX.sym("a", n)
    qd_sym, _, _ = problem._rates(vs, as_, None, problem._right)
    rows = ca.Function("tau", [vs, as_], [_path_nlp.torque_rows(problem, vs, as_, qd_sym)])
    r = problem._right
    qd = r.dq_rad_m * v[:, None]
    qdd = r.d2q_rad_m2 * v[:, None] ** 2 + r.dq_rad_m * a[:, None]
    rne = rb08a3.rne_casadi(friction=True)  # the recursion itself, smooth Coulomb friction
    expected = np.array([rne(r.q_rad[k], qd[k], qdd[k]).full().ravel() for k in range(n)])
    np.testing.assert_allclose(rows(v, a).full(), expected, rtol=0, atol=1e-9)


def test_friction_casadi_is_the_friction_part_of_rne_casadi(rb08a3):
    from kinematics.dynamics import friction_casadi

    rng = np.random.default_rng(4)
    q, qd, qdd = (rng.uniform(-1.0, 1.0, 6) for _ in range(3))
    qd[2] = 1e-3  # inside the smoothing band of tanh(q̇/ε)
    full = rb08a3.rne_casadi(friction=True)(q, qd, qdd).full().ravel()
    bare = rb08a3.rne_casadi(friction=False)(q, qd, qdd).full().ravel()
    np.testing.assert_allclose(friction_casadi(rb08a3)(qd).full().ravel(), full - bare, atol=1e-10)


def test_fill_splits_every_long_gap_as_linspace():
    from optim._path_check import _fill

    t = np.cumsum(np.random.default_rng(5).uniform(0.0, 3e-3, 300))
    gaps = np.diff(t)
    steps = np.ceil(gaps / PERIOD).astype(int) + 1
    reference = np.concatenate(
        [np.linspace(t[i], t[i + 1], steps[i])[1:-1] for i in np.flatnonzero(gaps > PERIOD)]
    )
    np.testing.assert_allclose(_fill(t, PERIOD), reference, rtol=0, atol=1e-15)
    assert _fill(np.array([0.0, 1e-4, 2e-4]), PERIOD).size == 0


def test_a_min_energy_solve_above_the_fastest_makes_the_front_that_one_point(
    rb08a3, path, q_start, fastest, monkeypatch
):
    # the minimum-energy solve ending with more exact energy than the fastest motion (a
    # local minimum after its refinement rounds; measured on glue_contour) is replaced by
    # the fastest motion, and a front between identical ends solves nothing: every ε cap
    # is T_min, where solve_min_time is already the least energy
    problem = PathProblem(rb08a3, path, q_start=q_start, grid_points=GRID)
    problem._build()
    problem._min_time = fastest  # the cold minimum time of the same problem
    worse = replace(fastest, energy_values={k: 1.01 * v for k, v in fastest.energy_values.items()},
                    energy_N2m2s=1.01 * fastest.energy_N2m2s,
                    total_time_s=1.1 * fastest.total_time_s)  # fmt: skip
    assert worse.objective_energy > fastest.objective_energy
    solves = []
    monkeypatch.setattr(problem, "_solve", lambda *a, **k: solves.append(a) or worse)
    fast, cheap = problem.single_objective_optima()
    assert fast is fastest and len(solves) == len(PATH_ENERGY_STARTS)  # one per start
    assert cheap.total_time_s == fastest.total_time_s
    assert cheap.energy_N2m2s == fastest.energy_N2m2s
    assert "also the least-energy motion found" in cheap.message
    front = pareto_front(problem, 5, "epsilon")
    assert len(solves) == len(PATH_ENERGY_STARTS)  # no ε solve
    assert front["success"].all() and (front["total_time_s"] == fastest.total_time_s).all()
    assert (front["energy_N2m2s"] == fastest.energy_N2m2s).all()


def test_a_faster_and_cheaper_min_energy_motion_is_both_ends_of_the_front(rb08a3):
    """Along this two-corner path at 0.25 m/s the minimum-time solve ends in a local
    optimum of its refined NLP (2.522974 s); the minimum energy from the slowed
    minimum-time law ends faster and cheaper. Before, the front was anchored at the
    slower motion and ``solve_min_energy()`` (then a cold solve) returned one that
    dominated every point of it. Oracle: dominance, between what the problem returns."""
    q0 = np.radians([0.0, -60.0, 20.0, 0.0, -50.0, 0.0])
    corners = rb08a3.fk(q0)[:3, 3] + np.array([[0, 0, 0], [0.2, 0, 0], [0.2, 0.2, 0],
                                               [0, 0.2, 0.05]])  # fmt: skip
    problem = PathProblem(rb08a3, smooth_corners(corners, 0.01), q_start=q0,
                          tool_speed_m_s=0.25)  # fmt: skip
    own = problem.solve_min_time()
    fast, cheap = problem.single_objective_optima()
    assert fast.success and cheap.success
    alone = problem.solve_min_energy()  # warm from the energy anchor, as the front's
    front = pareto_front(problem, 3, "epsilon")
    for motion in (own, cheap, alone, *(row for _, row in front.iterrows())):
        dominates = (motion.total_time_s < fast.total_time_s
                     and motion.energy_N2m2s <= fast.energy_N2m2s)  # fmt: skip
        assert not dominates, (motion.total_time_s, motion.energy_N2m2s)
    assert fast.total_time_s < own.total_time_s  # this path's case: the anchor moved
    assert "dominates that motion" in fast.message and "best of 2 starts" in fast.message
    assert front["total_time_s"].min() >= fast.total_time_s


@pytest.mark.skipif(not can_fork(), reason="no fork here: workers > 1 runs serially")
def test_the_energy_starts_on_two_workers_are_the_same_bits(rb08a3, path, q_start):
    """The minimum energy's two starts (the minimum time, and it slowed) solved on two
    forked processes, against a fresh problem of the same path solving them here."""
    here, forked = (PathProblem(rb08a3, path, q_start=q_start, grid_points=GRID)
                    for _ in range(2))  # fmt: skip
    serial = here.single_objective_optima()
    parallel = forked.single_objective_optima(workers=2)
    assert serial[1].success and "min_time" in PATH_ENERGY_STARTS
    for a, b in zip(serial, parallel, strict=True):
        assert (a.total_time_s, a.energy_N2m2s, a.message) == (b.total_time_s, b.energy_N2m2s,
                                                               b.message)  # fmt: skip
        np.testing.assert_equal(a.energy_spread, b.energy_spread)  # NaN where not solved
        for name, value in a.warm_start.items():
            np.testing.assert_array_equal(value, b.warm_start[name], err_msg=name)
    with pytest.raises(ValueError, match=re.escape("workers must be a positive integer, got 0")):
        here.single_objective_optima(workers=0)


def test_the_slowed_start_is_the_minimum_time_law_at_a_slower_clock(problem, fastest):
    """The "stretched" start is s(t/k): the same path positions at k times the time."""
    start = problem._energy_start("stretched", fastest)["x0"]
    slow, quick = problem.law(start), problem.law(fastest.warm_start["x0"])
    t = np.linspace(0.0, quick.duration, 301)
    np.testing.assert_allclose(slow.duration, STRETCH * quick.duration, rtol=1e-14)
    for k in range(3):  # s, ṡ, s̈ at t·k against the fast law's at t
        np.testing.assert_allclose(slow.derivative(STRETCH * t, k) * STRETCH**k,
                                   quick.derivative(t, k), rtol=0, atol=1e-12)  # fmt: skip


def test_a_failed_minimum_time_starts_every_energy_start_from_the_initial_guess(
    rb08a3, path, q_start, fastest, monkeypatch
):
    # with the slowed start alone and a failed minimum time there was no start at all
    # (least_energy([]): IndexError); each start is then the initial guess
    problem = PathProblem(rb08a3, path, q_start=q_start, grid_points=GRID,
                          options=ProblemOptions(energy_starts=("stretched",)))  # fmt: skip
    problem._build()
    problem._min_time = replace(fastest, success=False, status="Stub_Failed")
    starts = []
    monkeypatch.setattr(problem, "_solve", lambda *a, **k: starts.append(a[4]) or fastest)
    fast, cheap = problem.single_objective_optima()
    assert starts == [None] and not fast.success and cheap.success  # the one start solved
