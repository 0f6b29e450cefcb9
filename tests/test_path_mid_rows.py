"""optim.PathProblem's middle rows on a welding seam with a torch speed limit.

With the rows at the knots only, the minimum time chattered between the knots at the
tool-speed limit (s̈ alternating in sign), the refinement tightened the rows, and the
septic blends (the default) were slower than the study's own quintic baseline on the
shipped ``weld_seam`` task (5.2370 vs 5.2009 s, 100 knots). The references: the same
problem with ``mid_rows=False``, the quintic blend solved alike, and the robot's FK
against the polyline (the corner tolerance).
"""

from __future__ import annotations

import numpy as np
import pytest
from test_corners import _distance_to_polyline

from optim import PathProblem
from planning import joint_path, smooth_corners
from studies.cartesian import TASKS, load_cartesian_task

GRID = 30
SLACK = 1 + 1e-6


@pytest.fixture(scope="module")
def task():
    return load_cartesian_task(TASKS / "weld_seam.toml")


def _min_time(rb, task, shape: str, mid_rows: bool):
    """The first four points of weld_seam (two corners, 3 mm, 250 mm/s), 30 knots."""
    points, rotations = task.points_m[:4], task.rotations[:4]
    path = smooth_corners(points, task.tolerance_m, rotations, shape=shape)
    joints = joint_path(rb, path, rb.ik_nearest(path.pose(0.0)[0], rb.configurations["ready"]))
    problem = PathProblem(rb, joints, grid_points=GRID, tool_speed_m_s=task.tool_speed_m_s,
                          mid_rows=mid_rows)  # fmt: skip
    solution = problem.solve_min_time(lexicographic=False, exact=False)
    assert solution.success, solution.message
    assert solution.worst_limit_ratio <= SLACK
    assert np.max(solution.limit_ratios["tool_speed"]) <= SLACK
    return solution, points


@pytest.fixture(scope="module")
def solved(rb08a3, task):
    return {key: _min_time(rb08a3, task, *key) for key in
            (("septic", True), ("quintic", True), ("septic", False))}  # fmt: skip


def test_weld_seam_septic_is_not_slower_than_its_quintic_baseline(rb08a3, task, solved):
    # measured: septic 2.6365 s, quintic 2.6386 s (without the middle rows 2.7985, 2.7391)
    (septic, points), (quintic, _) = solved["septic", True], solved["quintic", True]
    assert septic.total_time_s <= quintic.total_time_s
    traj = septic.trajectory
    t = np.linspace(0.0, traj.duration, 4001)
    tool = rb08a3.fk(traj.evaluate(t, 0))[:, :3, 3]
    assert _distance_to_polyline(tool, points).max() <= task.tolerance_m + 1e-9


def test_middle_rows_make_the_tool_speed_bound_motion_faster(solved):
    (with_rows, _), (knots_only, _) = solved["septic", True], solved["septic", False]
    assert with_rows.total_time_s < knots_only.total_time_s
    factor = [float(np.min(s.warm_start["tighten_tool_speed"])) for s in (with_rows, knots_only)]
    assert factor[0] >= factor[1]
