"""The proven lower bound: exact 1-DoF pieces (Ruckig), tight cases, never above a feasible T."""

from __future__ import annotations

import numpy as np
import pytest

import kinematics
import optim
from optim import lower_bound, stop_to_stop_time, time_lower_bound

ruckig = pytest.importorskip("ruckig")


def _ruckig(p0, p1, v0, v1, a0, a1, vmax, amax, jmax):
    """Ruckig's time-optimal (multi-DoF, synchronised) duration between two states."""
    dof = np.atleast_1d(np.asarray(p0)).size
    args = [np.broadcast_to(np.asarray(x, dtype=float), (dof,)) for x in (p0, p1, v0, v1, a0, a1)]
    lims = [np.broadcast_to(np.asarray(x, dtype=float), (dof,)) for x in (vmax, amax, jmax)]
    inp = ruckig.InputParameter(dof)
    inp.current_position, inp.target_position = list(args[0]), list(args[1])
    inp.current_velocity, inp.target_velocity = list(args[2]), list(args[3])
    inp.current_acceleration, inp.target_acceleration = list(args[4]), list(args[5])
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = (list(x) for x in lims)
    trajectory = ruckig.Trajectory(dof)
    assert ruckig.Ruckig(dof).calculate(inp, trajectory) == ruckig.Result.Working
    return trajectory.duration


def _limits(v, a, j, dof) -> kinematics.JointLimits:
    pos = np.tile([-10.0, 10.0], (dof, 1))
    return kinematics.JointLimits(pos, *(np.broadcast_to(x, (dof,)) for x in (v, a, j)))


def _random_limits(rng, size):
    return rng.uniform(0.5, 3.0, size), rng.uniform(1.0, 15.0, size), rng.uniform(5.0, 200.0, size)


# --- the 1-DoF piece --------------------------------------------------------------------


ENDS = [(True, True), (True, False), (False, True), (False, False)]


@pytest.mark.parametrize("ends", ENDS)
def test_piece_time_is_ruckigs_time_with_the_boundary_accelerations_it_finds(ends, rng):
    """Every regime (a_max reached or not, v_max reached or not), both signs."""
    n = 60
    D = rng.choice([-1.0, 1.0], n) * 10.0 ** rng.uniform(-4, 1, n)
    v, a, j = _random_limits(rng, n)
    piece = stop_to_stop_time(D, v, a, j, start_at_rest=ends[0], end_at_rest=ends[1])
    assert np.all(np.abs(piece.start_acceleration_rad_s2) <= a)
    assert np.all(np.abs(piece.end_acceleration_rad_s2) <= a)
    if ends[0]:
        assert np.all(piece.start_acceleration_rad_s2 == 0.0)
    if ends[1]:
        assert np.all(piece.end_acceleration_rad_s2 == 0.0)
    for i in range(n):
        a0, a1 = piece.start_acceleration_rad_s2[i], piece.end_acceleration_rad_s2[i]
        # The optimal free-end profile is a knife edge (jerk at -j_max all through its
        # middle); with exactly these states Ruckig sometimes returns a slower profile
        # (up to 3x here) or an error. Shrinking the accelerations by 1e-9 relative moves
        # the optimum by far less than the tolerance (the time is continuous in them).
        shrunk = _ruckig(0.0, D[i], 0.0, 0.0, a0 * (1 - 1e-9), a1 * (1 - 1e-9), v[i], a[i], j[i])
        assert piece.duration_s[i] == pytest.approx(shrunk, rel=1e-9, abs=1e-12)
        try:
            exact = _ruckig(0.0, D[i], 0.0, 0.0, a0, a1, v[i], a[i], j[i])
        except ruckig.RuckigError:
            continue
        assert exact >= piece.duration_s[i] * (1 - 1e-12)


@pytest.mark.parametrize("ends", ENDS[1:])
def test_no_boundary_acceleration_on_a_grid_beats_the_piece_time(ends, rng):
    """Ruckig's optimum for each free boundary acceleration on a 21-point grid is >= ours."""
    grid = np.linspace(-1.0, 1.0, 21) * (1 - 1e-9)  # Ruckig rejects some exact ±a_max
    for _ in range(6):
        D = 10.0 ** rng.uniform(-3, 0.7)
        v, a, j = (float(x[0]) for x in _random_limits(rng, 1))
        ours = float(
            stop_to_stop_time(D, v, a, j, start_at_rest=ends[0], end_at_rest=ends[1]).duration_s
        )
        starts = [0.0] if ends[0] else a * grid
        stops = [0.0] if ends[1] else a * grid
        times = []
        for a0 in starts:
            for a1 in stops:
                try:
                    times.append(_ruckig(0.0, D, 0.0, 0.0, a0, a1, v, a, j))
                except ruckig.RuckigError:  # a state that must break the velocity limit
                    pass
        assert len(times) >= len(starts) * len(stops) // 4
        assert min(times) >= ours * (1 - 1e-9)
        # and the grid comes close to it (the optimum is ±a_max or interior on the grid's span)
        assert min(times) <= ours * 1.2


def test_free_ends_are_faster_than_rest_and_the_time_is_monotone_in_distance(rng):
    D = np.sort(10.0 ** rng.uniform(-4, 1, 200))
    times = {
        e: stop_to_stop_time(D, 1.2, 5.0, 40.0, start_at_rest=e[0], end_at_rest=e[1]).duration_s
        for e in ENDS
    }
    for t in times.values():
        assert np.all(np.diff(t) > 0)
    assert np.all(times[(False, False)] < times[(True, False)])
    assert np.all(times[(True, False)] < times[(True, True)])
    np.testing.assert_allclose(times[(True, False)], times[(False, True)], rtol=1e-12)


def test_piece_rejects_bad_limits():
    with pytest.raises(ValueError, match=r"a_max must be finite and > 0, got -1\.0"):
        stop_to_stop_time(1.0, 1.0, -1.0, 1.0)
    with pytest.raises(ValueError, match="distance must be finite"):
        stop_to_stop_time(np.nan, 1.0, 1.0, 1.0)


# --- the waypoint bound -------------------------------------------------------------------


def test_one_segment_bound_equals_ruckigs_rest_to_rest_time(rng):
    """Tight: one segment of any number of joints is one rest-to-rest move of the slowest."""
    for _ in range(40):
        dof = int(rng.integers(1, 7))
        v, a, j = _random_limits(rng, dof)
        W = rng.uniform(-2.0, 2.0, (2, dof))
        reference = _ruckig(W[0], W[1], 0, 0, 0, 0, v, a, j)
        assert time_lower_bound(_limits(v, a, j, dof), W) == pytest.approx(reference, rel=1e-9)


def test_monotone_single_joint_bound_is_tight(rng):
    """A joint moving one way through many waypoints: the S-curve from first to last passes them."""
    W = np.cumsum(rng.uniform(0.0, 0.5, 9))[:, None]
    W[3] = W[2]  # a repeated value does not end the run
    reference = _ruckig(W[0], W[-1], 0, 0, 0, 0, 2.0, 6.0, 50.0)
    assert time_lower_bound(_limits(2.0, 6.0, 50.0, 1), W) == pytest.approx(reference, rel=1e-9)


def test_turns_and_per_joint_detail():
    W = np.array([[0.0, 1.0], [1.0, 1.0], [1.0, 1.0], [0.5, 1.0], [2.0, 1.0]])
    limits = _limits(1.0, 2.0, 10.0, 2)
    detail = lower_bound(limits, W)
    np.testing.assert_array_equal(detail.turns[0], [0.0, 1.0, 0.5, 2.0])
    np.testing.assert_array_equal(detail.turns[1], [1.0])
    expected = sum(
        float(stop_to_stop_time(d, 1.0, 2.0, 10.0, start_at_rest=s, end_at_rest=e).duration_s)
        for d, s, e in ((1.0, True, False), (-0.5, False, False), (1.5, False, True))
    )
    assert detail.per_joint_s[0] == pytest.approx(expected, rel=1e-12)
    assert detail.per_joint_s[1] == 0.0 and detail.binding_joint == 0
    assert detail.time_s == time_lower_bound(limits, W)
    batch = time_lower_bound(limits, np.stack([W, W[::-1]]))
    assert batch.shape == (2,) and batch[0] == pytest.approx(detail.time_s, rel=1e-12)


def _ruckig_chain(W, velocities, v, a, j) -> float:
    """A feasible trajectory: time-optimal moves between full states (v given, a = 0)."""
    return sum(
        _ruckig(W[k], W[k + 1], velocities[k], velocities[k + 1], 0, 0, v, a, j)
        for k in range(W.shape[0] - 1)
    )


def test_bound_stays_below_1000_feasible_ruckig_chains(rng):
    """Chains through the waypoints that stop only where a joint turns (never stop-and-go)."""
    dof, cases = 6, 1000
    v, a, j = _random_limits(rng, dof)
    limits = _limits(v, a, j, dof)
    n_points = rng.integers(2, 8, cases)
    W_all = rng.uniform(-1.5, 1.5, (cases, 8, dof))
    # pad shorter sets by repeating their last row (a zero move changes neither side)
    for c, m in enumerate(n_points):
        W_all[c, m:] = W_all[c, m - 1]
    bounds = time_lower_bound(limits, W_all)  # one vectorised pass over all 1000 sets
    ratios = []
    for c, m in enumerate(n_points):
        W = W_all[c, :m]
        d = np.diff(W, axis=0)
        through = np.sign(d[:-1]) == np.sign(d[1:])  # joint keeps its direction there
        speed = rng.uniform(0.0, 1.0, (m - 2, dof)) * v * np.sign(d[:-1]) * through
        velocities = np.vstack([np.zeros(dof), speed, np.zeros(dof)])
        duration = _ruckig_chain(W, velocities, v, a, j)
        assert bounds[c] <= duration * (1 + 1e-12), (c, W)
        ratios.append(duration / bounds[c])
    # not vacuous: the bound comes close to some of these trajectories
    assert min(ratios) < 1.0 + 1e-9  # two-waypoint sets are tight
    assert np.median(ratios) < 2.0


def test_bound_stays_below_the_535_minimum_time(rb08a3, rng):
    limits = rb08a3.limits
    lo, hi = limits.position[:, 0], limits.position[:, 1]
    for n_points in (4, 5, 6):
        W = rng.uniform(lo + 0.3 * (hi - lo), hi - 0.3 * (hi - lo), (n_points, 6))
        solution = optim.TimeEnergyProblem(rb08a3, W).solve_min_time()
        assert solution.success, solution.message
        bound = time_lower_bound(rb08a3, W)
        assert 0.3 * solution.total_time_s < bound <= solution.total_time_s


def test_bad_input_raises_early():
    limits = _limits(1.0, 1.0, 1.0, 2)
    with pytest.raises(ValueError, match=r"shape \(n\+1, 2\)"):
        time_lower_bound(limits, np.zeros((3, 3)))
    with pytest.raises(ValueError, match="n\\+1 >= 2"):
        time_lower_bound(limits, np.zeros((1, 2)))
    with pytest.raises(ValueError, match=r"finite.*nan"):
        time_lower_bound(limits, [[0.0, 0.0], [np.nan, 1.0]])
    with pytest.raises(TypeError, match=r"JointLimits or kinematics\.Robot, got dict"):
        time_lower_bound({}, np.zeros((2, 2)))


@pytest.mark.xdist_group("shipped_pick_and_place")  # tests/conftest.py
def test_every_solution_carries_the_bound_and_its_gap(shipped_problem):
    from optim.pareto import solve_point

    problem = shipped_problem("pick_and_place")
    bound = time_lower_bound(problem.limits, problem.waypoints)
    row = solve_point(problem, "weighted", 1.0)
    assert row["lower_bound_s"] == bound
    assert row["optimality_gap"] == pytest.approx(row["total_time_s"] / bound - 1, rel=1e-12)
    assert 0.0 < row["optimality_gap"] < 1.0
    failed = problem._failed("X", "y", None, None, 0.0)
    assert failed.lower_bound_s == bound and np.isnan(failed.optimality_gap)


def test_no_bound_when_the_ends_are_not_at_rest():
    from studies.tasks import load_task

    task = load_task("paper_joints123")
    moving = optim.TimeEnergyProblem(
        task.robot, task.waypoints_rad, task.limits, start_velocity=0.1
    )
    assert np.isnan(moving.lower_bound_s)
