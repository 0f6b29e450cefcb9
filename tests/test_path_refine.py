"""optim.PathProblem on given knots and its grid refinement (optim._path_grid).

References: a law carried onto knots that contain its own is the same motion (checked
against the coarse law at dense times, not against the code that carries it); the slack
time of a synthetic check by hand; the refined minimum time, a superset of the coarse
NLP's motions, is no slower and holds every limit at 0.5 ms (``_dense`` of
test_path_problem, from the joint path and the law directly).
"""

from __future__ import annotations

import numpy as np
import pytest
import test_path_problem
from test_path_problem import GRID, SLACK, _dense

from optim import PathProblem
from optim._path_grid import bisected_knots, law_point, slack_time
from planning import TimedJointPath, TimeLaw

# the 3-point path and its start on the IK branch, the fixtures of test_path_problem
path, q_start = test_path_problem.path, test_path_problem.q_start


@pytest.fixture(scope="module")
def coarse(rb08a3, path, q_start):
    problem = PathProblem(rb08a3, path, q_start=q_start, grid_points=GRID, time_law="linear_jerk")
    solution = problem.solve_min_time(lexicographic=False, exact=False)
    assert solution.success, solution.message
    return problem, solution


@pytest.fixture(scope="module")
def refined(coarse):
    problem, solution = coarse
    finer = problem.refined(solution)
    fastest = finer.solve_min_time(lexicographic=False)
    assert fastest.success, fastest.message
    return finer, fastest


def _law_on(problem, law, knots):
    """The TimeLaw of law_point(knots, law) as the problem's law on ``knots`` reads it."""
    x = law_point(knots, law, 2 if problem.time_law == "linear_jerk" else 1)
    n = knots.size
    v, a, h = x[:n], x[n : 2 * n], x[2 * n : 3 * n - 1]
    j = x[3 * n - 1 :]
    start, end = (j[: n - 1], j[n - 1 :]) if j.size == 2 * (n - 1) else (j, None)
    return TimeLaw(np.concatenate([[0.0], np.cumsum(h)]), knots, v, a, start, law.length_m, end)


@pytest.mark.parametrize("time_law", ["linear_jerk", "constant_jerk"])
def test_a_law_on_knots_that_contain_its_own_is_the_same_motion(coarse, rb08a3, path, q_start,
                                                                time_law):  # fmt: skip
    problem, solution = coarse
    if time_law == "constant_jerk":
        problem = PathProblem(rb08a3, path, q_start=q_start, grid_points=GRID)
        solution = problem.solve_min_time(lexicographic=False, exact=False)
    law = solution.trajectory.law
    assert (law.end_jerk_m_s3 is None) == (time_law == "constant_jerk")
    k = law.s_m
    finer = np.union1d(k, np.concatenate([k[:-1] + 0.3 * np.diff(k), k[:-1] + 0.7 * np.diff(k)]))
    carried = _law_on(problem, law, finer)
    t = np.linspace(0.0, law.duration, 4001)
    for order in range(4):
        scale = np.max(np.abs(law.derivative(t, order)))
        np.testing.assert_allclose(carried.derivative(t, order), law.derivative(t, order),
                                   rtol=0, atol=1e-9 * scale)  # fmt: skip
    np.testing.assert_allclose(carried.duration, law.duration, rtol=1e-13)


def test_slack_time_integrates_the_room_below_the_worst_limit():
    law = TimeLaw(np.array([0.0, 1.0, 3.0]), np.array([0.0, 0.5, 1.5]), np.full(3, 0.5),
                  np.zeros(3), np.zeros(2), 1.5)  # fmt: skip
    trajectory = TimedJointPath.__new__(TimedJointPath)
    object.__setattr__(trajectory, "law", law)
    t = np.linspace(0.0, 3.0, 301)
    # piece 0: the worst limit at 0.25 of the velocity limit (slack 0.75 × 1 s); piece 1:
    # acceleration at 1 (no slack) except position, which is left out, and the velocity
    # at 0.5 (not the worst); jerk not enforced (ignored)
    velocity = np.where(t < 1.0, 0.25, 0.5)[:, None] * np.ones((1, 2))
    acceleration = np.where(t < 1.0, 0.1, 1.0)[:, None] * np.ones((1, 2))
    dense = {"velocity": (t, velocity), "acceleration": (t, acceleration),
             "position": (t, np.zeros((t.size, 2))), "jerk": (t, np.full((t.size, 2), 9.0)),
             "s_dot": (t, -np.ones((t.size, 1)))}  # fmt: skip
    slack = slack_time(trajectory, dense, ["velocity", "acceleration", "position"])
    np.testing.assert_allclose(slack, [0.75, 0.0], atol=0.75 * 0.01 / 2 + 1e-12)
    # the bisection splits the piece with the most slack
    knots = bisected_knots(law.s_m, slack, 0.5)
    np.testing.assert_array_equal(knots, [0.0, 0.25, 0.5, 1.5])


def test_the_refined_problem_bisects_half_of_the_pieces_and_is_no_slower(coarse, refined, rb08a3):
    problem, solution = coarse
    finer, fastest = refined
    old, new = problem.knots_m, finer.knots_m
    assert np.all(np.isin(old, new))
    added = new[~np.isin(new, old)]
    assert added.size == round(0.5 * (old.size - 1))
    piece = np.searchsorted(old, added) - 1  # each new knot halves one old piece
    np.testing.assert_allclose(added, 0.5 * (old[piece] + old[piece + 1]), rtol=0, atol=1e-15)
    assert fastest.total_time_s <= solution.total_time_s * (1 + 1e-9)
    _, _, qd, qdd, qddd, tau = _dense(finer, fastest)
    lim = rb08a3.limits
    for name, x, limit in (("velocity", qd, lim.velocity), ("acceleration", qdd, lim.acceleration),
                           ("jerk", qddd, lim.jerk), ("torque", tau, lim.torque)):  # fmt: skip
        assert np.max(np.abs(x) / limit) <= SLACK, name
    # the rest of the problem is the coarse one's
    assert (finer.time_law, finer.jerk_limits, finer.torque_limits) == (
        problem.time_law, problem.jerk_limits, problem.torque_limits)  # fmt: skip


def test_the_refined_problem_starts_from_the_slowed_coarse_law(coarse, refined):
    solution = coarse[1]
    finer, _ = refined
    start = finer.law(finer._initial_guess())
    slow = solution.trajectory.law.slowed(1.1)
    t = np.linspace(0.0, slow.duration, 2001)
    np.testing.assert_allclose(start.derivative(t, 1), slow.derivative(t, 1), rtol=0,
                               atol=1e-9 * np.max(slow.v_m_s))  # fmt: skip


def test_time_law_slowed_is_the_same_motion_on_a_slower_clock(coarse):
    law = coarse[1].trajectory.law
    slow = law.slowed(1.7)
    t = np.linspace(0.0, law.duration, 1001)
    for order in range(4):
        scale = np.max(np.abs(law.derivative(t, order)))
        np.testing.assert_allclose(slow.derivative(1.7 * t, order) * 1.7**order,
                                   law.derivative(t, order), rtol=1e-12,
                                   atol=1e-12 * scale)  # fmt: skip
    with pytest.raises(ValueError, match="factor"):
        law.slowed(0.0)


def test_bad_knots_and_refinements_are_named(rb08a3, path, q_start, coarse):
    problem, solution = coarse
    k, length = problem.knots_m, problem.joints.length_m

    def build(**kw):
        return PathProblem(rb08a3, path, q_start=q_start, **kw)

    with pytest.raises(ValueError, match="not both"):
        build(grid_points=GRID, knots_m=k)
    with pytest.raises(ValueError, match=r"increase by more than 1e-12 .*knots_m\[3\]"):
        build(knots_m=np.concatenate([k[:3], k[2:]]))
    with pytest.raises(ValueError, match="increase by more than"):  # below round-off
        build(knots_m=np.sort(np.append(k, k[5] + 1e-13 * length)))
    with pytest.raises(ValueError, match="1-D array of at least 3"):
        build(knots_m=np.stack([k, k]))
    with pytest.raises(ValueError, match="1-D array of at least 3"):
        build(knots_m=[0.0, length])
    with pytest.raises(ValueError, match="from 0 to the path's length"):
        build(knots_m=k[1:])
    with pytest.raises(TypeError, match="complex"):
        build(knots_m=k + 0j)
    with pytest.raises(ValueError, match="finite"):
        build(knots_m=np.concatenate([k[:3], [np.nan], k[3:]]))
    with pytest.raises(ValueError, match="from 0 to the path's length"):
        build(knots_m=k[:-1])
    assert not np.any(np.isin(path.boundaries_m[1:-1], np.linspace(0.0, length, 7)))
    with pytest.raises(ValueError, match=r"piece boundaries.*missing"):
        build(knots_m=np.linspace(0.0, length, 7))  # not through the blend's ends
    with pytest.raises(TypeError, match="knots_m"):
        build(knots_m=["0", "1"])
    with pytest.raises(ValueError, match="initial_law runs"):
        build(initial_law=TimeLaw(np.array([0.0, 1.0]), np.array([0.0, 0.1]), np.zeros(2),
                                  np.zeros(2), np.zeros(1), 0.1))  # fmt: skip
    with pytest.raises(TypeError, match="initial_law"):
        build(initial_law=solution)
    for bad in (0, 1.5, float("nan"), "0.5", True):
        with pytest.raises((ValueError, TypeError), match="fraction"):
            problem.refined(solution, fraction=bad)
    failed = problem.solve_min_energy(max_time_s=0.5 * solution.total_time_s)
    assert not failed.success
    with pytest.raises(ValueError, match="successful Solution"):
        problem.refined(failed)
    finer = problem.refined(solution)
    with pytest.raises(ValueError, match="not on this problem's knots"):
        finer.refined(solution)


def test_rounds_refine_again_from_each_grid_s_own_minimum_time(coarse, refined):
    problem, _ = coarse
    finer, _ = refined
    twice = problem.refined(rounds=2)
    again = finer.refined()  # the same second round, by hand
    np.testing.assert_array_equal(twice.knots_m, again.knots_m)
    assert (problem.grid_refinements, finer.grid_refinements, twice.grid_refinements) == (0, 1, 2)
    for bad in (0, 1.5, True, "2"):
        with pytest.raises(ValueError, match="rounds"):
            problem.refined(rounds=bad)


def test_given_knots_are_copied_and_a_list_is_taken(rb08a3, path, q_start, coarse):
    problem = coarse[0]
    mine = problem.knots_m.copy()
    given = PathProblem(rb08a3, path, q_start=q_start, knots_m=mine)
    listed = PathProblem(rb08a3, path, q_start=q_start, knots_m=mine.tolist())
    mine[5] += 1e-3  # the caller's array changes later: the problem's knots do not
    np.testing.assert_array_equal(given.knots_m, problem.knots_m)
    np.testing.assert_array_equal(listed.knots_m, problem.knots_m)
    # knots given by the caller were not placed from grid_points, nor refined
    assert (given.grid_points, given.grid_refinements) == (None, 0)


def test_a_share_of_the_pieces_below_one_still_bisects_one(coarse, refined):
    problem, solution = coarse
    finer = refined[0]
    assert (finer.grid_points, problem.grid_points) == (problem.grid_points, 16)
    least = problem.refined(solution, fraction=1e-6)
    assert least.knots_m.size == problem.knots_m.size + 1 and least.grid_refinements == 1
    # the one bisected piece is the slackest: one of those the default half bisects
    assert np.all(np.isin(least.knots_m, finer.knots_m))


def test_a_tool_speed_limit_and_jerk_limits_off_are_refined_too(rb08a3, path, q_start):
    for kwargs in ({"tool_speed_m_s": 0.2}, {"jerk_limits": False}):
        problem = PathProblem(rb08a3, path, q_start=q_start, grid_points=GRID, **kwargs)
        coarse = problem.solve_min_time(lexicographic=False, exact=False)
        finer = problem.refined(coarse)
        fastest = finer.solve_min_time(lexicographic=False, exact=False)
        assert fastest.success, (kwargs, fastest.message)
        assert finer.tool_speed_m_s == problem.tool_speed_m_s
        assert finer.jerk_limits == problem.jerk_limits
        assert fastest.total_time_s <= coarse.total_time_s * (1 + 1e-9), kwargs
        _, _, qd, qdd, _, tau = _dense(finer, fastest)
        lim = rb08a3.limits
        for x, limit in ((qd, lim.velocity), (qdd, lim.acceleration), (tau, lim.torque)):
            assert np.max(np.abs(x) / limit) <= SLACK, kwargs
        if "tool_speed_m_s" in kwargs:  # |p'(s)| ṡ every 0.5 ms, from the pose path
            law = fastest.trajectory.law
            t = np.append(np.arange(0.0, law.duration, 5e-4), law.duration)
            speed = np.linalg.norm(path.derivative(law.derivative(t, 0), 1), axis=1)
            assert np.max(speed * law.derivative(t, 1)) <= 0.2 * SLACK


def test_refined_min_time_solves_on_the_refined_grid(rb08a3, path, q_start, refined):
    from optim import refined_min_time

    problem = PathProblem(rb08a3, path, q_start=q_start, grid_points=GRID, time_law="linear_jerk")
    finer, fastest = refined_min_time(problem, 1)
    assert finer.grid_refinements == 1 and fastest.success
    np.testing.assert_array_equal(finer.knots_m, refined[0].knots_m)  # refined() as above
    assert fastest.trajectory.law.s_m.size == finer.knots_m.size  # solved on those knots
    assert fastest.total_time_s <= refined[1].total_time_s * (1 + 1e-9)  # lexicographic
    same, unrefined = refined_min_time(problem, 0)
    assert same is problem and unrefined.success


def test_a_urdf_robot_refines_as_its_toml_twin(tmp_path, path, q_start, coarse, refined):
    from robot_variants import rb08a3_urdf

    urdf = rb08a3_urdf(tmp_path)  # the RB08A3 exported to URDF and loaded back
    problem = PathProblem(urdf, path, q_start=q_start, grid_points=GRID, time_law="linear_jerk")
    finer = problem.refined()
    fastest = finer.solve_min_time(lexicographic=False)
    assert fastest.success, fastest.message
    assert finer.knots_m.size == refined[0].knots_m.size
    np.testing.assert_allclose(finer.knots_m, refined[0].knots_m, rtol=0, atol=1e-12)
    assert fastest.total_time_s == pytest.approx(refined[1].total_time_s, rel=1e-6)
