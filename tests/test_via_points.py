"""Via points (optim.via_point_min_time): they converge, are never slower, and are feasible.

Oracles: the optimum without via points, which the via family contains (so the via
minimum time can only be faster or equal); a 2 ms grid of the trajectory's own
derivatives against the velocity, acceleration and jerk limits, and the robot's numeric
inverse dynamics (:meth:`kinematics.Robot.rne`) on that grid against the torque limits,
independent of the NLP's Bernstein rows and torque nodes; the waypoints at the segment
ends; equal pieces in every segment when the via times are fixed.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import optim.via_points as via_points
from optim import Quintic, TimeEnergyProblem, via_point_min_time
from studies.tasks import load_task

TOL = 1e-6
PERIOD_S = 2e-3


@pytest.fixture(scope="module")
def task():
    return load_task("pick_and_place")


@pytest.fixture(scope="module")
def waypoints(task):
    """The first 4 waypoints of pick_and_place (3 segments), torque limits on."""
    return task.waypoints_rad[:4]


@pytest.fixture(scope="module")
def no_via(task, waypoints):
    problem = TimeEnergyProblem(task.robot, waypoints, task.limits, family="quintic")
    return problem.solve_min_time()


@pytest.fixture(scope="module")
def via_problem(task, waypoints):
    return TimeEnergyProblem(task.robot, waypoints, task.limits, family=Quintic(1))


@pytest.fixture(scope="module")
def with_via(via_problem, no_via):
    return via_point_min_time(via_problem, no_via)


def _dense_worst(solution, robot, limits) -> float:
    """Worst |q⁽ⁱ⁾| / limit (i = 1, 2, 3) and |τ| / τ_max (unless ``limits.torque`` is
    None) on a 2 ms grid and the knots."""
    traj = solution.trajectory
    t = np.union1d(np.arange(0.0, traj.duration, PERIOD_S), traj.breakpoints)
    q, qd, qdd = (traj.evaluate(t, k) for k in range(3))
    rates = ((1, limits.velocity), (2, limits.acceleration), (3, limits.jerk))
    ratios = [float(np.max(np.abs(traj.evaluate(t, k)) / lim)) for k, lim in rates]
    if limits.torque is not None:  # None: kinematic limits only
        tau = robot.rne(q, qd, qdd)  # the problem's friction default: on
        ratios.append(float(np.max(np.abs(tau) / limits.torque)))
    return max(ratios)


def test_via_solve_converges_and_is_never_slower(no_via, with_via):
    assert no_via.success, no_via.message
    assert with_via.success, with_via.message
    assert with_via.status in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
    # the via family contains the start: its minimum time can only be faster or equal
    assert with_via.total_time_s <= no_via.total_time_s * (1.0 + 1e-12)
    assert with_via.iterations > 0


def test_via_result_is_feasible_by_the_dense_check(task, waypoints, with_via):
    assert _dense_worst(with_via, task.robot, task.limits) <= 1.0 + TOL
    traj = with_via.trajectory
    knots = np.concatenate([[0.0], np.cumsum(with_via.durations_s)])
    np.testing.assert_allclose(traj.evaluate(np.clip(knots, 0, traj.duration)), waypoints,
                               atol=1e-9)  # fmt: skip
    assert traj.n_pieces == 2 * (len(waypoints) - 1)  # one via knot in every segment


def test_fixed_via_timing_gives_equal_pieces(via_problem, no_via):
    from optim._solve import solve_rounds

    via_problem.family.set_via_timing(True)
    try:
        fixed = solve_rounds(via_problem, 1.0, 1.0, 1.0, np.inf, no_via, weight=1.0)
    finally:
        via_problem.family.set_via_timing(False)
    assert fixed.success, fixed.message
    pieces = np.diff(fixed.trajectory.breakpoints).reshape(-1, 2)
    np.testing.assert_allclose(pieces[:, 0], pieces[:, 1], rtol=1e-7)
    assert fixed.total_time_s <= no_via.total_time_s * (1.0 + 1e-9)


def test_a_worse_via_solve_returns_the_start(monkeypatch, via_problem, no_via):
    """The guard: when the via phases end slower than the start, the start is returned."""

    def slower(problem, *args, **kwargs):  # a "converged" phase 1 that ended 10 % slower
        return dataclasses.replace(no_via, total_time_s=1.1 * no_via.total_time_s,
                                   iterations=7, message="stub")  # fmt: skip

    monkeypatch.setattr(via_points, "solve_rounds", slower)
    monkeypatch.setattr(via_points, "min_time", slower)
    kept = via_point_min_time(via_problem, no_via)
    assert kept.success
    assert kept.total_time_s == pytest.approx(no_via.total_time_s, rel=1e-12)
    assert "returned the start" in kept.message
    assert kept.trajectory.n_pieces == 2 * via_problem.n_segments  # in the via family


def test_bad_input_is_refused(task, waypoints, no_via):
    plain = TimeEnergyProblem(task.robot, waypoints, task.limits, family="quintic")
    with pytest.raises(ValueError, match="needs a quintic or septic problem with via points"):
        via_point_min_time(plain, no_via)
    via = TimeEnergyProblem(task.robot, waypoints, task.limits, family=Quintic(1))
    failed = dataclasses.replace(no_via, success=False)
    with pytest.raises(ValueError, match="start must be a successful Solution"):
        via_point_min_time(via, failed)
    with pytest.raises(ValueError, match="release_fraction must be in"):
        via_point_min_time(via, no_via, release_fraction=1.0)


@pytest.fixture(scope="module")
def two_via_problem(task, waypoints):
    return TimeEnergyProblem(task.robot, waypoints, task.limits, family=Quintic(2))


def test_a_start_with_fewer_via_points_is_reproduced_exactly(task, two_via_problem, with_via):
    """The continuation 1 → 2: the start's via knots are kept, its longer piece halved;
    oracle: the start's own derivatives on a grid (a quintic restricted to a sub-interval
    is the quintic of its end states)."""
    pieces = via_points._start_pieces(two_via_problem, with_via)
    x = two_via_problem.family.x_from_trajectory(with_via.trajectory, with_via.durations_s,
                                                 pieces)  # fmt: skip
    mapped, start = two_via_problem.trajectory(x), with_via.trajectory
    assert mapped.n_pieces == 3 * two_via_problem.n_segments
    gaps = np.abs(mapped.breakpoints[:, None] - start.breakpoints[None, :])
    assert np.max(np.min(gaps, axis=0)) < 1e-12  # every knot of the start is kept
    t = np.linspace(0.0, start.duration, 2001)
    scales = (1.0, task.limits.velocity, task.limits.acceleration, task.limits.jerk)
    for k, scale in enumerate(scales):
        np.testing.assert_allclose(mapped.evaluate(t, k) / scale, start.evaluate(t, k) / scale,
                                   rtol=0, atol=1e-9)  # fmt: skip


@pytest.fixture(scope="module")
def chain(task):
    """The continuation in the count on a small case: the first 4 waypoints of
    pick_and_place (3 segments), kinematic limits only, quintic k = 0 → 1 → 2."""
    waypoints = task.waypoints_rad[:4]
    kinds = [Quintic(k) for k in range(3)]
    problems = [TimeEnergyProblem(task.robot, waypoints, task.limits, family=f,
                                  torque_limits=False) for f in kinds]  # fmt: skip
    solutions = [problems[0].solve_min_time()]
    for problem in problems[1:]:
        solutions.append(via_point_min_time(problem, solutions[-1]))
    return waypoints, solutions


def test_two_via_points_from_one_converge_and_are_never_slower(task, chain):
    """k = 2 from k = 1 from k = 0 converges (IPOPT and the dense check), lands in each
    family and is never slower than its start (each family contains the one before)."""
    waypoints, solutions = chain
    for k, solution in enumerate(solutions):
        assert solution.success, (k, solution.message)
        assert solution.status in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
        assert solution.trajectory.n_pieces == (k + 1) * (len(waypoints) - 1)
        limits = dataclasses.replace(task.limits, torque=None)
        assert _dense_worst(solution, task.robot, limits) <= 1.0 + TOL
    times = [s.total_time_s for s in solutions]
    assert times[1] <= times[0] * (1.0 + 1e-12) and times[2] <= times[1] * (1.0 + 1e-12)


def test_the_families_study_continues_in_the_count(monkeypatch, task):
    """studies.families: k via points start from the optimum with k − 1 (1, …, k − 1 solved
    in turn from the no-via seed), and a failed step leaves the last good start."""
    import studies.families as families

    calls = []

    def step(problem, start):
        calls.append((problem.family.via, start.message))
        ok = problem.family.via != 2  # the k = 2 step fails
        return dataclasses.replace(start, success=ok, message=f"k={problem.family.via}")

    monkeypatch.setattr(families, "via_point_min_time", step)
    seed = dataclasses.replace(_stub_solution(), message="k=0")
    assert families._fewer_via_points(task, "quintic", 1, True, seed) is seed  # nothing to do
    assert calls == []
    two = families._fewer_via_points(task, "quintic", 2, True, seed)
    assert calls == [(1, "k=0")] and two.message == "k=1"
    calls.clear()
    three = families._fewer_via_points(task, "quintic", 3, True, seed)
    assert calls == [(1, "k=0"), (2, "k=1")]
    assert three.message == "k=1"  # k = 2 failed: the last good start


def _stub_solution():
    """A successful Solution to hand around (its values are not read by the stub step)."""
    from optim.solution import Solution

    fields = {f.name: None for f in dataclasses.fields(Solution)}
    return Solution(**{**fields, "success": True, "message": ""})
