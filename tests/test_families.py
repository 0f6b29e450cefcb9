"""Trajectory families: quintic (C², free knot rates) and septic (C³) beside the 5-3-5.

Oracles: the 5-3-5 trajectory itself (quintic contains it), the exact polynomial
extrema and a 2 ms grid for the limits, the waypoints at the knot times, one-sided jerk
limits at the knots (septic: continuous), and the proven lower bound
(:func:`optim.time_lower_bound`) that no feasible trajectory can beat.
"""

from __future__ import annotations

import numpy as np
import pytest

from optim import TimeEnergyProblem, time_lower_bound
from optim.families import _one_sided
from studies.tasks import load_task

TOL = 1e-6
PERIOD_S = 2e-3


@pytest.fixture(scope="module")
def task():
    return load_task("pick_and_place")


@pytest.fixture(scope="module")
def short(task):
    """The first 5 waypoints of pick_and_place (4 segments): fast to build and solve."""
    return task.waypoints_rad[:5]


@pytest.fixture(scope="module")
def hybrid(task, short):
    problem = TimeEnergyProblem(task.robot, short, task.limits, torque_limits=False)
    return problem, problem.solve_min_time()


@pytest.fixture(scope="module")
def quintic(task, short, hybrid):
    problem = TimeEnergyProblem(
        task.robot, short, task.limits, torque_limits=False, family="quintic"
    )
    return problem, problem.solve_min_time(warm_start=hybrid[1])


@pytest.fixture(scope="module")
def septic(task, short, hybrid):
    problem = TimeEnergyProblem(
        task.robot, short, task.limits, torque_limits=False, family="septic"
    )
    return problem, problem.solve_min_time(warm_start=hybrid[1])


def _dense_ratio(solution, limits) -> float:
    traj = solution.trajectory
    t = np.union1d(np.arange(0.0, traj.duration, PERIOD_S), traj.breakpoints)
    return max(
        float(np.max(np.abs(traj.evaluate(t, k)) / lim))
        for k, lim in ((1, limits.velocity), (2, limits.acceleration), (3, limits.jerk))
    )


def test_quintic_contains_the_535_exactly(hybrid, quintic):
    problem, _ = quintic
    _, solution = hybrid
    mapped = problem.trajectory(problem.decision_vector(solution))
    t = np.linspace(0.0, solution.total_time_s, 1001)
    for k in range(4):
        scale = np.max(np.abs(solution.trajectory.evaluate(t, k)))
        err = np.max(np.abs(mapped.evaluate(t, k) - solution.trajectory.evaluate(t, k)))
        assert err <= 1e-9 * scale, (k, err)


@pytest.mark.parametrize("which", ["quintic", "septic"])
def test_family_min_time_is_feasible_and_never_below_the_bound(which, hybrid, request):
    problem, solution = request.getfixturevalue(which)
    assert solution.success, solution.message
    assert solution.family == which
    assert _dense_ratio(solution, problem.limits) <= 1 + TOL
    assert solution.worst_limit_ratio <= 1 + TOL
    bound = time_lower_bound(problem.limits, problem.waypoints)
    assert solution.total_time_s >= bound
    # waypoints at their knot times, rest with zero acceleration at both ends
    knots = np.concatenate([[0.0], np.cumsum(solution.durations_s)])
    np.testing.assert_allclose(
        solution.trajectory.evaluate(knots), problem.waypoints, rtol=0, atol=1e-9
    )
    x = problem.decision_vector(solution)
    states = problem.family.knot_states(x)  # the knot states are exactly the boundary's
    np.testing.assert_array_equal(states[[0, -1], 1:3], 0.0)
    for k in (1, 2):  # and so is the polynomial there, to the round-off of Σ c_k h^k
        ends = solution.trajectory.evaluate([0.0, solution.total_time_s], k)
        np.testing.assert_allclose(ends, 0.0, rtol=0, atol=1e-9)
    # evaluate() sees the same T and a feasible point
    evaluation = problem.evaluate(x)
    assert evaluation.total_time_s == pytest.approx(solution.total_time_s, rel=1e-12)
    assert evaluation.worst_limit_ratio <= 1 + TOL
    lower, upper = problem.bounds  # IPOPT relaxes bounds by 1e-8 relative (bound_relax_factor)
    slack = 1e-8 * np.maximum(1.0, np.abs(np.concatenate([lower, upper])))
    assert np.all(x >= lower - slack[: x.size]) and np.all(x <= upper + slack[x.size :])


@pytest.mark.parametrize("which", ["quintic", "septic"])
def test_min_time_is_the_least_energy_among_the_fastest(which, request):
    """Lexicographic: an independent ε solve capped at T_min·(1 + 1e-9) finds at most
    1e-4 relative less energy (before the second stage it found 1.2 % and 2.1 % less
    here), and T_min is stage 1's to IPOPT's bound relaxation."""
    problem, solution = request.getfixturevalue(which)
    t1 = solution.first_stage_time_s
    assert solution.total_time_s <= t1 * (1 + solution.time_slack + 1e-8)
    assert solution.objective_energy <= solution.first_stage_energy
    assert solution.second_stage_energy_saving > 0.01  # the freedom is real here
    assert "lexicographic" in solution.message and solution.to_dict()["first_stage_time_s"] == t1
    capped = problem.solve_min_energy(solution.total_time_s * (1 + 1e-9), warm_start=solution)
    assert capped.success, capped.message
    assert capped.energy_N2m2s >= solution.energy_N2m2s * (1 - 1e-4)


def test_quintic_from_the_535_optimum_is_never_slower(hybrid, quintic):
    assert quintic[1].total_time_s <= hybrid[1].total_time_s * (1 + 1e-9)
    # and the freedom is worth something here: strictly faster
    assert quintic[1].total_time_s < 0.99 * hybrid[1].total_time_s


def test_septic_jerk_is_continuous_and_the_535s_is_not(hybrid, septic):
    for (_, solution), continuous in ((septic, True), (hybrid, False)):
        traj = solution.trajectory
        inner = traj.breakpoints[1:-1]
        jump = np.abs(_one_sided(traj, inner, 3, "left") - _one_sided(traj, inner, 3, "right"))
        peak = np.max(traj.peak_abs(3))
        if continuous:
            assert np.max(jump) <= 1e-9 * peak
        else:
            assert np.max(jump) > 1e-3 * peak


def test_septic_snap_limit_holds_exactly(task, short, septic):
    _, free = septic
    snap = 0.5 * np.max(free.trajectory.peak_abs(4))  # binding: half the free peak
    problem = TimeEnergyProblem(
        task.robot, short, task.limits, torque_limits=False, family="septic",
        snap_limit_rad_s4=snap,
    )  # fmt: skip
    solution = problem.solve_min_time(warm_start=free)
    assert solution.success, solution.message
    t = np.arange(0.0, solution.total_time_s, PERIOD_S)
    assert np.max(np.abs(solution.trajectory.evaluate(t, 4))) <= snap * (1 + TOL)
    assert np.max(solution.peak_snap_ratio) <= 1 + TOL
    assert np.max(solution.peak_snap_ratio) > 0.9  # binds, up to the hull's conservatism
    # the min-time optimum is not unique in its snap: here halving the peak snap costs
    # no time, but a restriction is never faster
    assert solution.total_time_s >= free.total_time_s * (1 - 1e-9)


def test_family_options_are_checked(task, short):
    robot, limits = task.robot, task.limits
    with pytest.raises(ValueError, match="family must be one of"):
        TimeEnergyProblem(robot, short, limits, family="cubic")
    with pytest.raises(ValueError, match="formulation='dense' is only for"):
        TimeEnergyProblem(robot, short, limits, family="quintic", formulation="dense")
    with pytest.raises(ValueError, match="formulation must be one of"):
        TimeEnergyProblem(robot, short, limits, formulation="sparse")
    with pytest.raises(ValueError, match="via_points_per_segment is for"):
        TimeEnergyProblem(robot, short, limits, via_points_per_segment=1)
    with pytest.raises(ValueError, match="snap_limit_rad_s4 must be > 0"):
        TimeEnergyProblem(robot, short, limits, snap_limit_rad_s4=-1.0)


def test_a_solution_of_other_waypoints_is_refused(task, quintic, hybrid):
    problem, _ = quintic
    other = TimeEnergyProblem(task.robot, task.waypoints_rad[1:6], task.limits,
                              torque_limits=False)  # fmt: skip
    with pytest.raises(ValueError, match="different problem"):
        problem.decision_vector(other.solve_min_time())
