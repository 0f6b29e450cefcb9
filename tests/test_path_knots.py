"""optim.PathProblem's knot grid: the jerk term of its density (optim._path_check.knot_grid).

The knot rows bound the joint jerk at the knots only; inside a corner blend q''' changes
fast, so between the knots the jerk can exceed what the rows allow, and the refinement
then tightens the rows of those pieces. The reference here is that refinement itself:
with the jerk term the minimum time on the same path needs milder tightening.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from test_path_problem import DOWN, GRID, POINTS, READY, SLACK, TOL

import optim._path_check as _path_check
import optim.path_problem as path_problem
from optim import PathProblem
from optim._path_check import DEFAULT_GRID_RANGE, GEOMETRIC_ENDS, default_grid_points, knot_grid
from planning import joint_path, smooth_corners


@pytest.fixture(scope="module")
def joints(rb08a3):
    path = smooth_corners(POINTS, TOL, [DOWN] * len(POINTS))
    return joint_path(rb08a3, path, rb08a3.ik_nearest(path.pose(0.0)[0], READY))


def _in_blend(joints, knots):
    b = joints.path.boundaries_m  # line, blend, line
    return int(np.sum((knots > b[1]) & (knots < b[2])))


def test_jerk_term_puts_more_knots_into_the_corner_blend(rb08a3, joints):
    with_jerk = knot_grid(joints, rb08a3.limits, GRID, True)
    without = knot_grid(joints, rb08a3.limits, GRID, False)
    assert with_jerk[0] == 0.0 and with_jerk[-1] == pytest.approx(joints.length_m, abs=1e-12)
    assert np.all(np.diff(with_jerk) > 0)
    assert _in_blend(joints, with_jerk) > _in_blend(joints, without)


def test_jerk_limits_off_place_knots_by_velocity_and_acceleration_only(rb08a3, joints):
    problem = PathProblem(rb08a3, joints, jerk_limits=False, grid_points=GRID)
    np.testing.assert_array_equal(problem.knots_m, knot_grid(joints, rb08a3.limits, GRID, False))


def test_jerk_term_needs_milder_row_tightening(rb08a3, joints, monkeypatch):
    factors = {}
    for jerk in (True, False):

        def grid(j, lim, n, _flag, tool, jerk=jerk):
            return knot_grid(j, lim, n, jerk, tool)

        monkeypatch.setattr(path_problem, "knot_grid", grid)
        # the knot rows alone (the middle rows bound the jerk between the knots too,
        # and then neither grid needs much tightening: 0.972 and 0.996)
        solution = PathProblem(rb08a3, joints, grid_points=GRID, mid_rows=False).solve_min_time(
            lexicographic=False, exact=False
        )
        assert solution.success, solution.message
        assert solution.worst_limit_ratio <= SLACK
        factors[jerk] = float(np.min(solution.warm_start["tighten_jerk"]))
    # measured: 0.957 with the jerk term, 0.831 without (16 knots)
    assert factors[True] > factors[False]


def test_middle_rows_need_milder_row_tightening(rb08a3, joints):
    # the jerk and its tightening at each piece's middle as well as at its knots
    # (optim._path_nlp): measured 0.972 with them, 0.957 without (16 knots), and faster
    factors, times = {}, {}
    for mid in (True, False):
        solution = PathProblem(rb08a3, joints, grid_points=GRID, mid_rows=mid).solve_min_time(
            lexicographic=False, exact=False
        )
        assert solution.success, solution.message
        assert solution.worst_limit_ratio <= SLACK
        factors[mid] = float(np.min(solution.warm_start["tighten_jerk"]))
        times[mid] = solution.total_time_s
    assert factors[True] > factors[False]
    assert times[True] < times[False]


def test_coarse_grid_with_a_tool_speed_limit_is_solved(rb08a3, joints):
    # 12 knots, 0.3 m/s: with the v/a density alone the refinement ended at jerk 1.007×
    # its limit after 8 rounds (a failed Solution); the jerk and tool-speed terms put
    # the knots where those limits bind
    problem = PathProblem(rb08a3, joints, grid_points=12, tool_speed_m_s=0.3)
    solution = problem.solve_min_time(lexicographic=False, exact=False)
    assert solution.success, solution.message
    assert solution.worst_limit_ratio <= SLACK
    assert np.max(solution.limit_ratios["tool_speed"]) <= SLACK


def test_default_grid_keeps_the_knot_density_in_time(rb08a3, joints):
    # limits ×c, ×c², ×c³ make every local time 1/c as long: the default knots scale so
    lim = rb08a3.limits

    def scaled(c):
        return replace(lim, velocity=c * lim.velocity, acceleration=c**2 * lim.acceleration,
                       jerk=c**3 * lim.jerk)  # fmt: skip

    slow, fast = default_grid_points(joints, scaled(0.25)), default_grid_points(joints, scaled(0.5))
    assert DEFAULT_GRID_RANGE[0] < fast < slow < DEFAULT_GRID_RANGE[1]
    assert fast == pytest.approx(slow / 2, abs=1)
    problem = PathProblem(rb08a3, joints)  # grid_points=None: the default
    assert problem.grid_points == default_grid_points(joints, lim)
    np.testing.assert_array_equal(
        problem.knots_m, knot_grid(joints, lim, problem.grid_points, True)
    )


def test_default_grid_gives_a_path_with_more_corners_more_knots(rb08a3):
    # the same length, one corner or three: the corners' jerk-limited time asks for knots
    one = np.array([[0.80, -0.25, 1.00], [0.95, -0.25, 1.00], [0.95, -0.10, 1.00]])
    three = np.array([[0.80, -0.25, 1.00], [0.875, -0.25, 1.00], [0.875, -0.175, 1.0],
                      [0.95, -0.175, 1.00], [0.95, -0.10, 1.00]])  # fmt: skip
    counts = []
    for points in (one, three):
        path = smooth_corners(points, TOL, [DOWN] * len(points))
        counts.append(
            default_grid_points(
                joint_path(rb08a3, path, rb08a3.ik_nearest(path.pose(0.0)[0], READY)), rb08a3.limits
            )
        )
    assert counts[1] > counts[0]


def test_grid_points_is_checked(rb08a3, joints):
    for bad in (7, 5001, 12.0, True, "auto"):
        with pytest.raises(ValueError, match="grid_points"):
            PathProblem(rb08a3, joints, grid_points=bad)


def test_rest_knots_beat_geometric_ends_with_as_many_pieces(rb08a3, joints, monkeypatch):
    # the knots of a jerk-limited start from rest (optim._path_check._rest_knots) against
    # the geometric end knots with at least as many pieces: measured 0.865404 s (79 pieces)
    # against 0.866599 s (81; 0.875620 s at the default grid's 50)
    rest = PathProblem(rb08a3, joints)
    fastest = rest.solve_min_time(lexicographic=False, exact=False)
    h = fastest.trajectory.law.durations
    # the first pieces no longer take far longer than the rest (geometric: 0.0329 s first,
    # median 0.0100 s)
    assert np.max(h[:5]) < 1.5 * np.median(h)
    monkeypatch.setattr(_path_check, "_rest_knots", lambda *args: None)
    geometric = PathProblem(rb08a3, joints, grid_points=70)
    assert geometric.n_segments >= rest.n_segments
    slower = geometric.solve_min_time(lexicographic=False, exact=False)
    assert fastest.success and slower.success
    assert fastest.total_time_s < slower.total_time_s


def test_a_path_too_short_to_end_its_start_from_rest_keeps_the_geometric_ends(rb08a3):
    # a 10 mm line never reaches the speed of its base knots: rest knots to its middle
    # made 317 pieces of glue_contour's 10 mm chords, where 49 did
    line = smooth_corners(np.array([POINTS[0], POINTS[0] + [0.01, 0.0, 0.0]]), TOL, [DOWN] * 2)
    joints = joint_path(rb08a3, line, rb08a3.ik_nearest(line.pose(0.0)[0], READY))
    points = default_grid_points(joints, rb08a3.limits)
    knots = knot_grid(joints, rb08a3.limits, points, True)
    assert joints.length_m == pytest.approx(0.01)
    assert knots.size <= points + 2 * len(GEOMETRIC_ENDS) + 2
