"""studies.cartesian end to end on a small task, and its task-file errors."""

from __future__ import annotations

import itertools
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from test_corners import _distance_to_polyline

import kinematics
import optim.pareto as pareto
import optim.path_problem as path_problem
import planning
from optim import PathProblem, refined_min_time
from optim._parallel import can_fork
from studies import _figures, cartesian
from studies._figures import speed_figure
from studies.cartesian import (
    DOWN,
    CartesianTaskError,
    _joint_path,
    _problem,
    _timed_problem,
    load_cartesian_task,
    main,
    stop_and_go,
    trade_off,
)

TASKS = Path(__file__).resolve().parents[1] / "studies" / "tasks" / "cartesian"

TASK = """
[cartesian]
name = "tiny"
points_mm = [[800, -250, 1000], [950, -250, 1000], [950, -120, 1020]]
orientation = "down"
tolerance_mm = 5.0
tool_speed_mm_s = 300.0
grid_points = 16
grid_refinements = 0
front_points = 3
"""


def _recording(build, made: list):
    """PathProblem._build that first appends the problem's time law to ``made``."""

    def wrapped(problem):
        made.append(problem.time_law)
        return build(problem)

    return wrapped


def _recording_grid(build, made: list):
    """PathProblem._build that first appends (knots, grid_refinements) to ``made``."""

    def wrapped(problem):
        made.append((problem.knots_m.size, problem.grid_refinements))
        return build(problem)

    return wrapped


def _ratio_lines(fig) -> dict:
    """The lower panel of a speed figure: {legend label up to " |": line}."""
    assert len(fig.axes) == 2, "speed.png: the speed panel and the limit ratio panel below it"
    top, low = fig.axes
    assert low.get_shared_x_axes().joined(top, low) and low.get_xlabel() == "s (m)"
    assert low.get_ylabel() == "ratio (1 = limit)"
    return {line.get_label().split(" |")[0]: line for line in low.get_lines()}


@pytest.mark.parametrize("time_law", [None, "linear_jerk"])
def test_study_runs_end_to_end(tmp_path, capsys, monkeypatch, time_law):
    task = tmp_path / "tiny.toml"
    # 5 points: the adaptive placement's second pass (2 caps) runs on the forked workers;
    # the linear jerk asked for by the task file (the command line's: the next test).
    # At 400 mm/s, the minimum energy solved from the minimum time only, the constant
    # jerk's fastest motion is not its least-energy one (at 300 they are one motion)
    # The constant jerk with the grid refined once (every plan), the linear jerk without
    law_key = f"\ntime_law = '{time_law}'" if time_law else ""
    rounds = 0 if time_law else 1
    task.write_text(TASK.replace("front_points = 3", "front_points = 5" + law_key)
                    .replace("tool_speed_mm_s = 300.0", "tool_speed_mm_s = 400.0")
                    .replace("grid_refinements = 0", f"grid_refinements = {rounds}"))  # fmt: skip
    law = time_law or "constant_jerk"  # None: the default
    made = []  # the time law of every PathProblem the run builds
    monkeypatch.setattr(PathProblem, "_build",
                        _recording(PathProblem._build, made))  # fmt: skip
    knots = []  # (knots, refinement rounds) of every PathProblem solved
    monkeypatch.setattr(PathProblem, "_build", _recording_grid(PathProblem._build, knots))
    out = tmp_path / "out"
    built = []  # (figure, solution) of the speed figure saved as speed.png

    def record(problem, solution, name):
        built.append((speed_figure(problem, solution, name), solution))
        return built[-1][0]

    monkeypatch.setattr(_figures, "speed_figure", record)
    forked, inner = [], pareto.map_forked  # (items, workers) of each map: the second pass

    def spy(function, items, workers):
        forked.append((len(items), workers))
        return inner(function, items, workers)

    monkeypatch.setattr(pareto, "map_forked", spy)
    lines_forked, lines_inner = [], cartesian.map_forked  # the stop-and-go lines' map

    def lines_here(function, items, workers):  # solved here: the recorders above see them
        lines_forked.append((len(items), workers))
        return lines_inner(function, items, 1)

    monkeypatch.setattr(cartesian, "map_forked", lines_here)
    # the minimum energy from the minimum time only: from the slowed law too, on these 16
    # knots, it ends at a motion as fast or faster and no costlier, a front of one motion
    monkeypatch.setattr(path_problem, "PATH_ENERGY_STARTS", ("min_time",))
    main(["--task", str(task), "--out", str(out), "--workers", "2"])
    if law == "constant_jerk":  # the linear jerk's front spans 5e-7 of E here: not asserted
        assert forked == [(2, 2)]
    assert lines_forked == [(2, 2)]  # the two stop-and-go lines, on the study's workers
    assert made and set(made) == {law}  # every plan: both shapes, jerk off, stop-and-go
    # every plan solved on its default grid, then (refined) on that grid refined: the
    # plans with two corners and the two stop-and-go lines
    assert {rounds for _, rounds in knots} == set(range(rounds + 1))
    refined = [n for n, r in knots if r == rounds]
    assert len(refined) == 5  # both shapes, jerk off, two lines
    for name in ("front.parquet", "front.csv", "knee.csv", "baselines.csv", "path3d.png",
                 "speed.png", "joints.png", "summary.md"):  # fmt: skip
        assert (out / name).is_file(), name
    front = pd.read_parquet(out / "front.parquet")
    assert len(front) == 5 and front["success"].all()
    assert front["time_law"].eq(law).all()
    assert front["grid_knots"].nunique() == 1 and front["grid_knots"].iloc[0] in refined
    assert (front["peak_tool_speed_ratio"] <= 1 + 1e-6).all()
    baselines = pd.read_csv(out / "baselines.csv").set_index("plan")
    assert baselines["success"].all()
    # the tiny task's tool speed is enforced, and every plan's name says so
    names = ("septic G2 blends", "quintic Hermite blends")
    shapes = baselines.loc[[f"{name}, v/a/j/τ, tool speed (PathProblem)" for name in names]]
    [chosen] = shapes.index[shapes["front_path"]]  # the front runs on the faster shape
    fast = shapes["total_time_s"].min()
    assert shapes.loc[chosen, "total_time_s"] == fast
    assert front["corner_shape"].eq(chosen.split()[0]).all()
    assert front["total_time_s"].min() == pytest.approx(fast, rel=1e-9)
    free = baselines.loc[chosen.split(",")[0] + ", jerk limits off", "total_time_s"]
    assert free <= fast  # dropping the jerk limits cannot make the motion slower
    stops = baselines.loc["stop-and-go at every corner, v/a/j/τ, tool speed"]
    assert stops["worst_limit_ratio"] <= 1 + 1e-6
    assert stops["total_time_s"] > fast  # two stops at the corner cost time the blend saves
    printed = capsys.readouterr().out
    assert ("16 points unrefined (grid_refinements = 0)" if rounds == 0 else
            f"16 points refined {rounds} of {rounds} times") in printed  # fmt: skip
    assert baselines["grid_refinements"].eq(rounds).all()  # every plan, as the summary says
    assert "minimum time" in printed and "front spans T" in printed
    assert f"time law {law.replace('_', ' ')} per piece" in printed
    assert f"along the {chosen.split(',')[0]} (the faster corner shape" in printed
    distinct = len(front.loc[front["on_front"], ["total_time_s", "energy_N2m2s"]].drop_duplicates())
    assert f"points on the front ({distinct} distinct motion" in printed
    findings = printed.rsplit("  wrote ", 1)[0]  # what it prints, kept beside the data
    assert findings.count("\n") > 5 and findings in (out / "summary.md").read_text()
    knee = pd.read_csv(out / "knee.csv").iloc[0]
    on_front = front[front["on_front"]]
    assert knee["front_energy_span_rel"] == pytest.approx(
        on_front["energy_N2m2s"].max() / on_front["energy_N2m2s"].min() - 1, rel=1e-9
    )
    assert ("resolves no real" in printed) == (not knee["trade_off_resolved"])
    [(fig, fastest)] = built
    assert fig.axes[0].get_title().startswith(f"tiny ({chosen.split(',')[0]}): T_min = ")
    lines = _ratio_lines(fig)  # every limit the tiny task enforces, and the limit at 1
    assert set(lines) == {"velocity", "acceleration", "jerk", "torque", "position",
                          "tool speed", "limit (ratio 1)"}  # fmt: skip
    np.testing.assert_array_equal(lines["limit (ratio 1)"].get_ydata(), [1.0, 1.0])
    s, jerk = lines["jerk"].get_data()
    length = fastest.trajectory.law.length_m  # s from the time law, sorted, start to end
    assert np.all(np.diff(s) >= 0) and s[0] == 0.0 and s[-1] == pytest.approx(length, rel=1e-9)
    assert np.max(jerk) == pytest.approx(np.max(fastest.peak_jerk_ratio), rel=1e-12)
    assert "(max over joints)" in lines["jerk"].get_label()
    assert fig.axes[1].get_legend().get_title().get_text() == ""  # nothing switched off


@pytest.mark.parametrize(
    ("refine_fails", "solve_fails", "kept"),
    [((), (), 2), ((0,), (0,), 0), ((1,), (), 0), ((), (2,), 1), ((), (1, 2), 0),
     ((1,), (0,), 0)],
)  # fmt: skip
def test_the_minimum_time_is_on_the_finest_grid_whose_solve_succeeds(refine_fails, solve_fails,
                                                                     kept):  # fmt: skip
    # PathProblem.refined raises where the grid's own first-stage minimum time fails
    # (tests/test_path_refine.py); stand-in grids whose refined() fails on the grids
    # ``refine_fails`` and whose minimum time fails on ``solve_fails``
    solved = []

    class Grid:
        def __init__(self, rounds):
            self.grid_refinements = rounds

        def refined(self):
            if self.grid_refinements in refine_fails:
                raise ValueError("refined(): the minimum time to refine from must be ...")
            return Grid(self.grid_refinements + 1)

        def solve_min_time(self):
            solved.append(self.grid_refinements)
            return _Outcome(self.grid_refinements not in solve_fails)

    grid, solution = refined_min_time(Grid(0), 2)
    for bad in (-1, 1.5, True):
        with pytest.raises(ValueError, match="rounds must be an int >= 0"):
            refined_min_time(Grid(0), bad)
    assert grid.grid_refinements == kept
    assert solution.success == (kept not in solve_fails)
    # a refined grid whose first stage failed is dropped, not solved again
    assert not {k for k in refine_fails if k > 0} & set(solved)


class _Outcome:
    def __init__(self, success: bool):
        self.success = success


@pytest.mark.parametrize(("in_file", "flag", "used"), [(1, None, 1), (1, "0", 0), (None, "3", 3),
                                                     (None, None, 2)])  # fmt: skip
def test_grid_refinements_flag_overrides_the_task_file(tmp_path, monkeypatch, in_file, flag,
                                                       used):  # fmt: skip
    task = tmp_path / "tiny.toml"
    key = "" if in_file is None else f"grid_refinements = {in_file}"
    task.write_text(TASK.replace("grid_refinements = 0", key))
    ran = []  # the task each run was given (the solves are the end-to-end test's)
    monkeypatch.setattr(cartesian, "run", lambda t, out, paths, workers: ran.append(t) or
                        {"summary": ""})  # fmt: skip
    main(["--task", str(task), "--out", str(tmp_path / "out"),
          *(["--grid-refinements", flag] if flag else [])])  # fmt: skip
    assert [t.grid_refinements for t in ran] == [used]


@pytest.mark.parametrize(("in_file", "flag", "used"), [
    ("linear_jerk", None, "linear_jerk"), ("linear_jerk", "constant_jerk", "constant_jerk"),
    (None, "linear_jerk", "linear_jerk"), (None, None, "constant_jerk")])  # fmt: skip
def test_time_law_flag_overrides_the_task_file(tmp_path, monkeypatch, in_file, flag, used):
    task = tmp_path / "tiny.toml"
    key = f"\ntime_law = '{in_file}'" if in_file else ""
    task.write_text(TASK.replace("front_points = 3", "front_points = 3" + key))
    ran = []  # the task each run was given (the solves are the end-to-end test's)
    monkeypatch.setattr(cartesian, "run", lambda t, out, paths, workers: ran.append(t) or
                        {"summary": ""})  # fmt: skip
    main(["--task", str(task), "--out", str(tmp_path / "out"),
          *(["--time-law", flag] if flag else [])])  # fmt: skip
    assert [t.time_law for t in ran] == [used]


def test_speed_figure_says_which_limits_are_off(tmp_path):
    path = tmp_path / "tiny.toml"
    path.write_text(TASK.replace("tool_speed_mm_s = 300.0\n", ""))
    task = load_cartesian_task(path)
    robot = kinematics.load_robot(task.robot)
    _, joints = _joint_path(robot, task)
    problem = _problem(robot, joints, task, jerk_limits=False)
    solution = problem.solve_min_time()
    assert solution.success, solution.message
    fig = speed_figure(problem, solution, task.name)
    assert set(_ratio_lines(fig)) == {"velocity", "acceleration", "torque", "position",
                                      "limit (ratio 1)"}  # fmt: skip
    title = fig.axes[1].get_legend().get_title().get_text()
    assert title == "not drawn: jerk limits off; no tool speed limit"


def _front(energies, nlp_energies, times=(1.0, 1.1)):
    return pd.DataFrame({"on_front": True, "total_time_s": times, "energy_N2m2s": energies,
                         "nlp_energy_N2m2s": nlp_energies})  # fmt: skip


def test_trade_off_says_when_the_front_is_below_the_energy_model_s_error():
    # E falls 10 % while the NLP's energy is off by 0.5 %: a real trade-off
    real = trade_off(_front([100.0, 90.0], [100.5, 90.2]))
    assert real["front_energy_span_rel"] == pytest.approx(10 / 90)
    assert real["energy_model_error_rel"] == pytest.approx(0.005)
    assert real["front_time_span_rel"] == pytest.approx(0.1)
    assert real["trade_off_resolved"]
    # E falls 0.01 % while the NLP's energy is off by 0.5 %: noise, not a choice
    assert not trade_off(_front([100.0, 99.99], [100.5, 99.99]))["trade_off_resolved"]
    assert not trade_off(_front([100.0], [100.0], times=(1.0,)).iloc[:0])["trade_off_resolved"]


def test_the_study_reports_the_front_s_time_anchor_as_its_minimum_time(tmp_path, capsys):
    # on the tiny task's 16 knots at 400 mm/s the minimum energy from the slowed start
    # ends faster than the minimum-time solve's motion (0.983001 against 0.983628 s, septic)
    # and no costlier: the study's minimum time, its chosen-shape row and the front are
    # that motion, and the summary says where it came from
    task = tmp_path / "tiny.toml"
    task.write_text(TASK.replace("tool_speed_mm_s = 300.0", "tool_speed_mm_s = 400.0"))
    out = tmp_path / "out"
    main(["--task", str(task), "--out", str(out), "--workers", "1"])
    baselines = pd.read_csv(out / "baselines.csv").set_index("plan")
    chosen = baselines[baselines["front_path"] & baselines.index.str.contains("PathProblem")]
    front = pd.read_parquet(out / "front.parquet")
    assert chosen["total_time_s"].iloc[0] == front["total_time_s"].min()
    printed = capsys.readouterr().out
    assert "the front's time anchor too: faster than the minimum-time solve's motion" in printed
    assert f"minimum time {front['total_time_s'].min():.4f} s" in printed


@pytest.mark.parametrize(
    ("edit", "key"),
    [
        (("tolerance_mm = 5.0", "tolerance_mm = -1"), "tolerance_mm"),
        # 1 nm: the study had not finished timing it after 170 s
        (("tolerance_mm = 5.0", "tolerance_mm = 1e-6"), "tolerance_mm.* ≥ 0.001"),
        (("tool_speed_mm_s = 300.0", "tool_speed_mm_s = 'fast'"), "tool_speed_mm_s"),
        (("grid_points = 16", "grid_points = 2"), "grid_points"),
        (
            ("grid_points = 16", "grid_points = 100000"),
            "grid_points must be .* <= 5000",
        ),
        (("front_points = 3", "front_points = 0"), "front_points"),
        (('orientation = "down"', 'orientation = "up"'), "orientation"),
        (("[950, -120, 1020]]", "[950, -120]]"), "points_mm"),
        (
            ("front_points = 3", "front_points = 3\ntime_law = 'cubic'"),
            r"time_law must be one of 'constant_jerk', 'linear_jerk', got 'cubic'",
        ),
        # a typo is refused, not silently dropped (the study would run on the defaults)
        (
            ("front_points = 3", "front_pionts = 3"),
            r"key 'cartesian.front_pionts': unknown key; did you mean 'front_points'\?",
        ),
        (("[cartesian]", "speed = 1\n[cartesian]"), "key 'speed': unknown key; .*cartesian"),
        (("front_points = 3", "front_points = 100000"), "front_points must be .* <= 10000"),
        (("grid_refinements = 0", "grid_refinements = 5"), "grid_refinements must be .* <= 4"),
        (("grid_refinements = 0", "grid_refinements = -1"), "grid_refinements must be .* >= 0"),
        (("grid_refinements = 0", "grid_refinements = true"), "grid_refinements"),
        # numpy's tracebacks before, and the orientation silently dropped
        (
            ('orientation = "down"', 'tool_euler_deg = ["x", "y", "z"]'),
            r"tool_euler_deg must be one finite xyz triple per point \(3\)",
        ),
        (
            ('orientation = "down"', "tool_euler_deg = [[180, 0, 0], [180, 0], [180, 0, 0]]"),
            r"tool_euler_deg must be one finite xyz triple per point",
        ),
        (
            (
                'orientation = "down"',
                'orientation = "up"\ntool_euler_deg = [[180, 0, 0], [180, 0, 0], [180, 0, 0]]',
            ),
            "orientation and tool_euler_deg both give the tool's orientation: keep one",
        ),
        # the name names the output folder: never outside results/cartesian/
        (('name = "tiny"', 'name = "../../escaped"'), r"name is not a safe task name"),
        (('name = "tiny"', 'name = ".hidden"'), r"name is not a safe task name"),
    ],
)
def test_bad_task_files_name_the_key(tmp_path, edit, key):
    task = tmp_path / "bad.toml"
    task.write_text(TASK.replace(*edit))
    with pytest.raises(CartesianTaskError, match=key):
        load_cartesian_task(task)


# T_min (s) and exact E (N²·m²·s) of the shipped weld seam along its septic blends, as
# studies.cartesian solves them (PathProblem's grid sized from the path, 318 pieces,
# refined once as the task file asks, 477 pieces, and the task's tool speed; 5.109042 s
# and 449 967.8 on the default grid unrefined, 5.102895 s and 449 469.1 refined twice,
# 5.137936 s and 452 173.8 on the task file's former 100 knots, 5.109400 s and
# 449 986.1 before the knots of the start from rest and the stop).
# A change that makes either worse fails; one that makes it better fails too, to be
# pinned anew with its commit saying why.
WELD_SEAM_GOLDEN = (5.104665361314957, 449612.704887008)


def test_shipped_weld_seam_minimum_time_is_pinned():
    task = load_cartesian_task(TASKS / "weld_seam.toml")
    robot = kinematics.load_robot(task.robot)
    _, joints = _joint_path(robot, task)
    problem, fastest = _timed_problem(robot, joints, task)
    assert problem.grid_refinements == task.grid_refinements == 1
    assert fastest.success, fastest.message
    assert max(fastest.worst_limit_ratio, 1.0) <= 1 + 1e-6
    t_golden, e_golden = WELD_SEAM_GOLDEN
    assert fastest.total_time_s == pytest.approx(t_golden, rel=1e-7)
    assert fastest.energy_N2m2s == pytest.approx(e_golden, rel=1e-6)


def _cli_error(tmp_path, capsys, text: str) -> tuple[Path, str]:
    """(task file, stderr) of ``python -m studies.cartesian`` on a task ``text`` that it
    must refuse with exit status 2."""
    task = tmp_path / "bad.toml"
    task.write_text(text)
    with pytest.raises(SystemExit) as exit_info:
        main(["--task", str(task), "--out", str(tmp_path / "out")])
    assert exit_info.value.code == 2
    return task, capsys.readouterr().err


@pytest.mark.parametrize(
    ("points", "why"),
    [
        ("[[800, -250, 1000], [800, -250, 1000], [950, -120, 1020]]", "coincide"),
        ("[[3000, -250, 1000], [3100, -250, 1000], [3000, -120, 1020]]", "out of reach"),
        ("[[800, -250, 1000], [3000, -250, 1000], [3000, -120, 1020]]", "leaves the workspace"),
    ],
)
def test_a_path_the_robot_cannot_follow_is_a_clear_error_before_any_solve(
    tmp_path, capsys, points, why
):
    task, err = _cli_error(tmp_path, capsys, TASK.replace(
        "points_mm = [[800, -250, 1000], [950, -250, 1000], [950, -120, 1020]]",
        f"points_mm = {points}"))  # fmt: skip
    assert err.startswith(f"error: {task}: the path cannot be followed: ") and why in err
    assert "Traceback" not in err and not (tmp_path / "out").exists()


def test_a_tool_speed_too_slow_to_check_is_a_one_line_error(tmp_path, capsys):
    # 1 µm/s: its dense check would need 1e9 samples (a traceback, exit 1, before)
    task, err = _cli_error(tmp_path, capsys, TASK.replace("tool_speed_mm_s = 300.0",
                                                          "tool_speed_mm_s = 0.001"))  # fmt: skip
    assert err.startswith(f"error: {task}: the motion along this path takes at least ")
    assert err.count("\n") == 1 and "Traceback" not in err and not (tmp_path / "out").exists()


def test_path3d_rings_are_the_tolerance_tube_around_the_polyline():
    # they were circles of radius tol centred on the corner points, which the path misses
    # by its apex deviation (8.5 mm at 5 mm on contour12): a broken tolerance, read alone
    points = np.array([[0.80, -0.25, 1.00], [0.95, -0.25, 1.00], [0.95, -0.12, 1.02],
                       [0.85, -0.12, 1.02]])  # fmt: skip
    path = planning.smooth_corners(points, 5e-3)
    rings = cartesian._tube_rings(path, 5e-3)
    assert len(rings) == 2 * 2 * 5  # two corners, both segments, five stations each
    reach = []
    for k, ring in enumerate(rings):  # a circle of 5 mm round a point of its segment
        corner, neighbour = points[1 + k // 10], points[1 + k // 10 + (-1 if k % 10 < 5 else 1)]
        direction = (neighbour - corner) / np.linalg.norm(neighbour - corner)
        centre = ring[:-1].mean(axis=0)  # the closed circle's first point is its last
        np.testing.assert_allclose(np.linalg.norm(ring - centre, axis=1), 5e-3, rtol=1e-12)
        np.testing.assert_allclose((ring - centre) @ direction, 0.0, atol=1e-15)
        along = (centre - corner) @ direction
        np.testing.assert_allclose(centre, corner + along * direction, atol=1e-15)
        reach.append(along)
    # the last station: half the blend's length, or half the segment where that is shorter
    half = 0.5 * np.linalg.norm(np.diff(points, axis=0), axis=1)
    ends = [min(0.5 * path.blend_length_m[i], half[i + side]) for i in (1, 2) for side in (-1, 0)]
    np.testing.assert_allclose(np.reshape(reach, (4, 5))[:, -1], ends, rtol=1e-12)
    s = np.linspace(0.0, path.length_m, 20001)  # the path stays inside that tube
    assert _distance_to_polyline(path.position(s), points).max() <= 5e-3 * (1 + 1e-12)


def test_stop_and_go_says_which_line_the_robot_cannot_follow():
    robot = kinematics.load_robot("rb08a3")
    points = np.array([[0.80, -0.25, 1.00], [0.95, -0.25, 1.00], [3.0, -0.25, 1.00]])
    rotations = np.repeat(DOWN[None], 3, axis=0)
    q0 = robot.ik_nearest(np.block([[DOWN, points[0][:, None]], [0, 0, 0, 1]]),
                          robot.configurations["ready"])  # fmt: skip
    stops = stop_and_go(robot, points, rotations, q0, grid_points=12)
    assert len(stops.segments) == 1 and stops.segments[0].success
    assert not stops.success and np.isnan(stops.total_time_s)
    assert stops.message.startswith("segment 1: the path leaves the workspace")
    assert stops.worst_limit_ratio == stops.segments[0].worst_limit_ratio


def _three_lines():
    """(robot, points, rotations, q0) of a three-line polyline, tool down."""
    robot = kinematics.load_robot("rb08a3")
    points = np.array([[0.80, -0.25, 1.00], [0.95, -0.25, 1.00], [0.95, -0.12, 1.02],
                       [0.85, -0.12, 1.02]])  # fmt: skip
    rotations = np.repeat(DOWN[None], len(points), axis=0)
    q0 = robot.ik_nearest(np.block([[DOWN, points[0][:, None]], [0, 0, 0, 1]]),
                          robot.configurations["ready"])  # fmt: skip
    return robot, points, rotations, q0


@pytest.mark.skipif(not can_fork(), reason="no fork here: workers > 1 runs serially")
def test_stop_and_go_lines_on_two_workers_are_the_same_bits():
    robot, points, rotations, q0 = _three_lines()
    serial = stop_and_go(robot, points, rotations, q0, 1, grid_points=12)
    forked = stop_and_go(robot, points, rotations, q0, 1, 2, grid_points=12)
    assert serial.success and len(serial.segments) == 3 and serial.grid_refinements == (1,) * 3
    assert forked.grid_refinements == serial.grid_refinements
    for a, b in zip(serial.segments, forked.segments, strict=True):
        assert (a.total_time_s, a.energy_N2m2s, a.message) == (b.total_time_s, b.energy_N2m2s,
                                                               b.message)  # fmt: skip
        np.testing.assert_array_equal(a.durations_s, b.durations_s)
    # each line starts where the previous ended, on the same branch
    ends = [s.trajectory.evaluate(np.array([0.0, s.total_time_s])) for s in serial.segments]
    for before, after in itertools.pairwise(ends):
        np.testing.assert_allclose(after[0], before[1], atol=1e-9)


@pytest.mark.parametrize("workers", [1, 2])
def test_stop_and_go_ends_at_its_first_failed_line(monkeypatch, workers):
    robot, points, rotations, q0 = _three_lines()
    inner = cartesian.refined_min_time

    def second_fails(problem, rounds):  # a stand-in failure of the second line
        problem, fastest = inner(problem, rounds)
        if np.isclose(problem.joints.length_m, np.hypot(0.13, 0.02), rtol=1e-9):
            fastest = replace(fastest, success=False, message="stand-in failure")
        return problem, fastest

    monkeypatch.setattr(cartesian, "refined_min_time", second_fails)
    stops = stop_and_go(robot, points, rotations, q0, 0, workers, grid_points=12)
    assert len(stops.segments) == 2 and stops.segments[0].success and not stops.success
    assert stops.message == "segment 1: stand-in failure" and stops.path_error == ""
    assert stops.grid_refinements == (0, 0)


def test_an_unknown_robot_is_a_clear_error(tmp_path, capsys):
    text = TASK.replace('name = "tiny"', 'name = "tiny"\nrobot = "no_such_arm"')
    task, err = _cli_error(tmp_path, capsys, text)
    assert err.startswith(f"error: {task}: [cartesian] robot: ") and "no_such_arm" in err


def test_a_shipped_task_loads_by_its_name_and_a_missing_one_lists_them():
    by_name = load_cartesian_task("weld_seam")
    by_file = load_cartesian_task(TASKS / "weld_seam.toml")
    assert by_name.name == by_file.name == "weld_seam"
    np.testing.assert_array_equal(by_name.points_m, by_file.points_m)
    shipped = "shipped tasks: contour12, glue_contour, weld_seam"
    with pytest.raises(CartesianTaskError, match=shipped):
        load_cartesian_task("no_such_task")


def test_every_shipped_task_loads_with_the_time_law_the_guide_gives():
    """Each shipped file parses; glue_contour (0.5 mm) asks for the linear jerk, the others
    take the default (README, docs/how-to/cartesian.md)."""
    laws = {path.stem: load_cartesian_task(path).time_law for path in sorted(TASKS.glob("*.toml"))}
    assert laws == {"contour12": "constant_jerk", "glue_contour": "linear_jerk",
                    "weld_seam": "constant_jerk"}  # fmt: skip
    # and the grid refinements the README gives: weld_seam refines once, the others twice
    rounds = {path.stem: load_cartesian_task(path).grid_refinements
              for path in sorted(TASKS.glob("*.toml"))}  # fmt: skip
    assert rounds == {"contour12": 2, "glue_contour": 2, "weld_seam": 1}
