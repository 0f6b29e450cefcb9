"""Time–energy optimal motion along a Cartesian path with corner smoothing (one task file).

A task (TOML, ``[cartesian]``) holds the Cartesian points (``points_mm``, base frame),
the tool orientation (``orientation = "down"``, or ``tool_euler_deg``: one xyz Euler
triple per point, SLERPed along the path), the corner tolerance (``tolerance_mm``), an
optional tool speed limit (``tool_speed_mm_s``), and optionally ``robot`` (default
``"rb08a3"``), ``grid_points`` (default: :class:`optim.PathProblem`'s, sized from the
path: 41 knots per second of a jerk-limited time estimate, 40–400), ``grid_refinements``
(default 2, at most 4: rounds of :meth:`optim.PathProblem.refined` for every plan, each
bisecting the half of the pieces where the minimum time has the most slack;
``--grid-refinements`` overrides it), ``front_points``
(default 11) and ``time_law`` (``"constant_jerk"``, the default, or ``"linear_jerk"``:
:class:`optim.PathProblem`'s, for every plan; ``--time-law`` overrides it); ``name``
(default: the file's stem). Any other key is an error that names it. The path is
:func:`planning.smooth_corners`, followed on the IK branch nearest the robot's ``ready``
configuration, and timed by :class:`optim.PathProblem` with the robot's velocity,
acceleration, jerk and torque limits. Both corner shapes are timed, the default G2 septic
blends and the quintic Hermite blends (:data:`SHAPES`); the front, the knee, the jerk-off
baseline and the figures use the faster (``corner_shape`` in ``front.csv``,
``front_path`` in ``baselines.csv``): on the shipped tasks, their grids refined as their
files ask, the quintic (contour12 3.9769 s against 3.9944 s, weld_seam 5.1031 against
5.1047 s, glue_contour 4.2371 against 4.5404 s); on the default grids unrefined the septic
was the faster on contour12.

Written to ``--out`` (default ``results/cartesian/<task name>``): ``front.parquet``
and ``front.csv`` (an ε front), ``knee.csv`` (the knee, with how far the front spans:
``front_time_span_rel``, ``front_energy_span_rel`` of the exact ∫Στ² dt, and
``energy_model_error_rel``, the largest gap between the NLP's energy on the s-grid and
the exact one; where the energy span is below that gap the front resolves no real
trade-off, ``trade_off_resolved`` is False and the study says so), ``baselines.csv``
(the minimum time of each corner shape, the chosen path with jerk limits off, stop-and-go
at every corner: time and worst limit ratio each), and the figures ``path3d.png`` (tool
path, polyline and the tolerance tube at every corner), ``speed.png`` (ṡ along s against
the speed the velocity limits and the tool speed allow there; below it, every enforced
limit's worst ratio over the joints along s, from the problem's dense check) and
``joints.png`` (|q̇|, |q̈|, |q⃛|, |τ| over their limits along the minimum-time motion),
and ``summary.md``, what the run prints. Each file is written atomically.

Run: ``python -m studies.cartesian --task weld_seam [--workers 2] [--time-law linear_jerk]
[--grid-refinements 0]``
(a shipped task's name, or the path of a task file; ``--workers``: processes for the
front's independent solves and the stop-and-go lines, default 2; the same numbers for any
count).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.spatial.transform import Rotation

import kinematics
import planning
from kinematics.tomlfile import TomlReader, parse_toml
from optim import (
    GRID_POINTS_RANGE,
    MAX_FRONT_POINTS,
    TIME_LAWS,
    PathProblem,
    Solution,
    knee_point,
    pareto_front,
    refined_min_time,
)
from optim._parallel import map_forked
from studies import _figures
from studies._cli import DEFAULT_WORKERS, make_parser, output_dir, positive_int
from studies._common import write_atomic, write_parquet_atomic
from studies._trajectories import FEASIBLE_RATIO
from studies.tasks import SAFE_NAME_RULE, is_safe_name

MM = 1e-3
TASKS = Path(__file__).resolve().parent / "tasks" / "cartesian"
DOWN = np.diag([-1.0, 1.0, -1.0])


class CartesianTaskError(ValueError):
    """A Cartesian task file is malformed; the message names the file and key."""


@dataclass(frozen=True)
class CartesianTask:
    """A Cartesian task (SI units)."""

    name: str
    robot: str
    points_m: np.ndarray
    rotations: np.ndarray  # (N, 3, 3)
    tolerance_m: float
    tool_speed_m_s: float | None
    grid_points: int | None  # None: PathProblem's own, sized from the path
    front_points: int
    time_law: str = "constant_jerk"  # PathProblem's (optim.TIME_LAWS)
    grid_refinements: int = 2  # rounds of PathProblem.refined() for every plan


#: The keys of a task file's ``[cartesian]`` table; any other is refused, with the closest
TASK_KEYS = ("front_points", "grid_points", "grid_refinements", "name", "orientation",
             "points_mm", "robot", "time_law", "tolerance_mm", "tool_euler_deg",
             "tool_speed_mm_s")  # fmt: skip
#: The largest ``grid_refinements`` (each round adds up to half as many knots again)
MAX_GRID_REFINEMENTS = 4


def load_cartesian_task(path) -> CartesianTask:
    """Read and check a task file (module docstring), or a shipped task by its name
    (``studies/tasks/cartesian/<name>.toml``); errors name the file and key."""
    path = Path(path)
    shipped = TASKS / f"{path}.toml"
    if not path.exists() and path.suffix == "" and shipped.is_file():
        path = shipped
    try:
        text = path.read_text()
    except OSError as exc:
        names = ", ".join(sorted(p.stem for p in TASKS.glob("*.toml")))
        raise CartesianTaskError(f"{path}: cannot read the task file ({exc}); shipped "
                                 f"tasks: {names}") from exc  # fmt: skip
    data = parse_toml(text, path, CartesianTaskError)
    table = data.get("cartesian")
    if not isinstance(table, dict):
        raise CartesianTaskError(f"{path}: no [cartesian] table")
    # unknown keys: the same error (closest key, allowed keys) as the joint task files'
    reader = TomlReader(data, path, CartesianTaskError)
    reader.check_keys("", data, ("cartesian",))
    reader.check_keys("cartesian", table, TASK_KEYS)

    def bad(key, why):
        return CartesianTaskError(f"{path}: [cartesian] {key} {why}, got {table.get(key)!r}")

    try:
        points = np.asarray(table["points_mm"], dtype=float) * MM
    except (KeyError, ValueError, TypeError) as exc:
        raise bad("points_mm", "must be a list of [x, y, z] in mm") from exc
    if (
        points.ndim != 2
        or points.shape[1] != 3
        or len(points) < 2
        or not np.all(np.isfinite(points))
    ):
        raise bad("points_mm", "must be >= 2 finite [x, y, z] points in mm")
    if "tool_euler_deg" in table and "orientation" in table:
        raise bad("orientation", "and tool_euler_deg both give the tool's orientation: keep one")
    if "tool_euler_deg" in table:
        triples = f"must be one finite xyz triple per point ({len(points)})"
        try:
            euler = np.asarray(table["tool_euler_deg"], dtype=float)
        except (ValueError, TypeError) as exc:  # text, ragged lists
            raise bad("tool_euler_deg", triples) from exc
        if euler.shape != points.shape or not np.all(np.isfinite(euler)):
            raise bad("tool_euler_deg", triples)
        rotations = Rotation.from_euler("xyz", euler, degrees=True).as_matrix()
    elif table.get("orientation", "down") == "down":
        rotations = np.repeat(DOWN[None], len(points), axis=0)
    else:
        raise bad("orientation", 'must be "down" (or give tool_euler_deg)')
    name = table.get("name", path.stem)
    if not is_safe_name(name):
        raise bad("name", f"is not a safe task name: {SAFE_NAME_RULE} (it names the output "
                          "folder)")  # fmt: skip
    tolerance = table.get("tolerance_mm")
    if (
        isinstance(tolerance, bool)
        or not isinstance(tolerance, (int, float))
        or not (planning.MIN_TOLERANCE_M / MM <= tolerance < np.inf)
    ):
        raise bad("tolerance_mm", f"must be a finite number ≥ {planning.MIN_TOLERANCE_M / MM:g}")
    speed = table.get("tool_speed_mm_s")
    if speed is not None and (isinstance(speed, bool) or not isinstance(speed, (int, float))
                              or not 0 < speed < np.inf):  # fmt: skip
        raise bad("tool_speed_mm_s", "must be a finite number > 0")
    counts = {}
    for key, default, (low, high) in (("grid_points", None, GRID_POINTS_RANGE),
                                      ("front_points", 11, (1, MAX_FRONT_POINTS)),
                                      ("grid_refinements", CartesianTask.grid_refinements,
                                       (0, MAX_GRID_REFINEMENTS))):  # fmt: skip
        value = table.get(key, default)
        if value is None and key == "grid_points":
            counts[key] = None
            continue
        if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
            most = f" and <= {high}" if high < np.inf else ""
            raise bad(key, f"must be an integer >= {low}{most}")
        counts[key] = value
    time_law = table.get("time_law", CartesianTask.time_law)
    if time_law not in TIME_LAWS:
        raise bad("time_law", f"must be one of {', '.join(map(repr, TIME_LAWS))}")
    return CartesianTask(
        time_law=time_law,
        name=name,
        robot=str(table.get("robot", "rb08a3")),
        points_m=points,
        rotations=rotations,
        tolerance_m=float(tolerance) * MM,
        tool_speed_m_s=None if speed is None else float(speed) * MM,
        **counts,
    )


def _joint_path(robot, task: CartesianTask, shape: str = "septic"):
    path = planning.smooth_corners(task.points_m, task.tolerance_m, task.rotations, shape=shape)
    q0 = robot.ik_nearest(path.pose(0.0)[0], robot.configurations["ready"])
    return path, planning.joint_path(robot, path, q0)


#: The corner shapes the study times (:func:`planning.smooth_corners`' ``shape``), and
#: their names in ``baselines.csv``; the front runs on the faster (the first on a tie).
SHAPES = ("septic", "quintic")
SHAPE_NAMES = {"septic": "septic G2 blends", "quintic": "quintic Hermite blends"}


#: What a task's path can fail with before anything is solved: a corner that cannot be
#: smoothed, a point or a stretch of the path out of reach, singular or over a joint limit
PATH_ERRORS = (planning.CornerSmoothingError, planning.JointPathError,
               kinematics.UnreachablePoseError)  # fmt: skip


def joint_paths(robot, task: CartesianTask) -> dict[str, tuple]:
    """{shape: (pose path, joint path)} for each of :data:`SHAPES`, all made before any
    solve, so a path the robot cannot follow fails at once (:data:`PATH_ERRORS`)."""
    return {shape: _joint_path(robot, task, shape) for shape in SHAPES}


@dataclass(frozen=True)
class TimedShape:
    """One corner shape of a task, timed: its pose and joint paths, PathProblem and
    minimum time (:func:`timed_shape`)."""

    shape: str
    path: planning.SmoothPath
    joints: planning.JointPath
    problem: PathProblem
    min_time: Solution

    @property
    def speed_rank(self) -> tuple[bool, float]:
        """Sort key: the successful, then the faster, first."""
        fastest = self.min_time
        return (not fastest.success, fastest.total_time_s if fastest.success else np.inf)


def timed_shape(task: CartesianTask, shape: str, paths: dict) -> TimedShape:
    """The minimum time of ``task`` along one corner ``shape`` of :func:`joint_paths`."""
    path, joints = paths[shape]
    problem, fastest = _timed_problem(joints.robot, joints, task)
    return TimedShape(shape, path, joints, problem, fastest)


@dataclass(frozen=True)
class StopAndGo:
    """Rest at every corner: one rest-to-rest :class:`optim.Solution` per segment."""

    segments: tuple  # of optim.Solution, in path order (up to the first failed one)
    path_error: str = ""  # why the next line could not be followed (PATH_ERRORS), if so
    grid_refinements: tuple = ()  # of each segment's grid (optim.PathProblem.refined)

    @property
    def success(self) -> bool:
        return not self.path_error and all(s.success for s in self.segments)

    @property
    def total_time_s(self) -> float:
        """Sum of the segments' times, s (NaN if one failed)."""
        return sum(s.total_time_s for s in self.segments) if self.success else float("nan")

    @property
    def worst_limit_ratio(self) -> float:
        return max((s.worst_limit_ratio for s in self.segments), default=float("nan"))

    @property
    def peak_jerk_ratio(self) -> np.ndarray:
        if not self.segments:
            return np.array([np.nan])
        return np.max([s.peak_jerk_ratio for s in self.segments], axis=0)

    @property
    def message(self) -> str:
        failed = [f"segment {i}: {s.message}" for i, s in enumerate(self.segments)
                  if not s.success]  # fmt: skip
        if self.path_error:
            failed.append(f"segment {len(self.segments)}: {self.path_error}")
        return failed[0] if failed else f"{len(self.segments)} lines, rest to rest"


def stop_and_go(robot, points_m, rotations, q_start, grid_refinements: int = 0,
                workers: int = 1, **problem_kwargs) -> StopAndGo:  # fmt: skip
    """Rest at every corner: each segment a straight line (SLERP between its end
    orientations, rotation matrices (N, 3, 3)) timed by :class:`optim.PathProblem`
    (``problem_kwargs``; without ``grid_points``, each line on PathProblem's default grid
    for its own time, refined ``grid_refinements`` times as the study's other plans) from
    rest to rest, its joint path on the branch where the previous line ended (the first
    from ``q_start``, rad). Stops at a failed segment, or at a line the robot cannot
    follow (``path_error`` says why). The lines' joint paths are made in order; their
    timings are independent solves, on ``workers`` forked processes (the same bits)."""
    lines, path_error, q = [], "", np.asarray(q_start, float)
    for i in range(len(points_m) - 1):
        line = planning.smooth_corners(points_m[i : i + 2], 1.0, rotations[i : i + 2])
        try:
            lines.append(planning.joint_path(robot, line, q))
        except PATH_ERRORS as exc:  # the polyline's line, not the smoothed path, is out
            path_error = str(exc)
            break
        q = lines[-1].grid.q_rad[-1]

    def timed(i: int) -> tuple[Solution, int]:
        problem, fastest = refined_min_time(PathProblem(robot, lines[i], **problem_kwargs),
                                            grid_refinements)  # fmt: skip
        return fastest, problem.grid_refinements

    solved = map_forked(timed, range(len(lines)), workers)
    failed = next((i for i, (fastest, _) in enumerate(solved) if not fastest.success), None)
    if failed is not None:  # the lines after it are not part of the plan
        solved, path_error = solved[: failed + 1], ""
    return StopAndGo(tuple(fastest for fastest, _ in solved), path_error=path_error,
                     grid_refinements=tuple(rounds for _, rounds in solved))  # fmt: skip


def _problem(robot, joints, task, **kwargs) -> PathProblem:
    """The task's PathProblem along ``joints`` on its unrefined grid (``kwargs``: more
    PathProblem arguments)."""
    return PathProblem(robot, joints, tool_speed_m_s=task.tool_speed_m_s,
                       grid_points=task.grid_points, time_law=task.time_law,
                       **kwargs)  # fmt: skip


def _timed_problem(robot, joints, task, **kwargs) -> tuple[PathProblem, Solution]:
    """(problem, minimum time) of the task along ``joints``, the grid refined
    ``task.grid_refinements`` times (:func:`optim.refined_min_time`)."""
    return refined_min_time(_problem(robot, joints, task, **kwargs), task.grid_refinements)


def _tube_rings(path, tolerance_m: float, per_side: int = 4) -> list[np.ndarray]:
    """Circles (40, 3) of radius ``tolerance_m`` around the polyline of ``path`` (a
    :class:`planning.SmoothPath`), perpendicular to each segment, at ``per_side`` + 1
    stations from every corner over the half of its blend on that segment: the tube the
    corner error is measured against (the distance to the polyline, not to the corner)."""
    u = np.linspace(0.0, 2.0 * np.pi, 40)[:, None]
    points, rings = path.points_m, []
    for i in range(1, len(points) - 1):
        for neighbour in (points[i - 1], points[i + 1]):
            along = neighbour - points[i]
            reach = min(0.5 * path.blend_length_m[i], 0.5 * np.linalg.norm(along))
            d = along / np.linalg.norm(along)
            e1 = np.cross(d, np.eye(3)[np.argmin(np.abs(d))])
            e1 /= np.linalg.norm(e1)
            e2 = np.cross(d, e1)
            for x in np.linspace(0.0, reach, per_side + 1):
                rings.append(points[i] + x * d + tolerance_m * (np.cos(u) * e1 + np.sin(u) * e2))
    return rings


def _write_figures(task, shape: str, path, problem, solution, out: Path) -> None:
    """path3d.png, speed.png and joints.png of the minimum-time ``solution`` along the
    corner ``shape``'s ``path`` (each title names the task and the shape)."""
    name = f"{task.name} ({SHAPE_NAMES[shape]})"
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s = np.linspace(0.0, path.length_m, 1500)
    p = path.position(s)
    fig = plt.figure(figsize=(7, 6))
    ax = fig.add_subplot(projection="3d")
    ax.plot(*(task.points_m.T / MM), "k--", lw=0.8, label="polyline")
    ax.plot(*(p.T / MM), "C0", lw=1.5, label="smoothed path (G2)")
    for ring in _tube_rings(path, task.tolerance_m):
        ax.plot(*(ring.T / MM), "C3", lw=0.4)
    ax.set_xlabel("x mm"), ax.set_ylabel("y mm"), ax.set_zlabel("z mm")
    ax.set_title(f"{name}: tolerance {task.tolerance_m / MM:g} mm\n(red rings: the tube of "
                 "that radius around the polyline, along each blend)")  # fmt: skip
    ax.legend()
    fig.savefig(out / "path3d.png", dpi=120)
    plt.close(fig)

    fig = _figures.speed_figure(problem, solution, name)
    fig.savefig(out / "speed.png", dpi=120)
    plt.close(fig)

    t = np.linspace(0.0, solution.trajectory.law.duration, 3000)
    m = solution.trajectory.motion(t)
    lim = problem.limits
    tau = problem.robot.rne(m.q_rad, m.qd_rad_s, m.qdd_rad_s2)
    rows = [("|q̇|/limit", m.qd_rad_s, lim.velocity), ("|q̈|/limit", m.qdd_rad_s2, lim.acceleration),
            ("|q⃛|/limit", m.qddd_rad_s3, lim.jerk), ("|τ|/limit", tau, lim.torque)]  # fmt: skip
    fig, axes = plt.subplots(len(rows), 1, figsize=(8, 9), sharex=True)
    for ax, (label, x, limit) in zip(axes, rows, strict=True):
        ax.plot(t, np.abs(x) / limit, lw=0.8, label=[f"J{j + 1}" for j in range(x.shape[1])])
        ax.axhline(1.0, color="k", lw=0.8)
        ax.set_ylabel(label)
    axes[0].legend(ncols=x.shape[1], fontsize=7, loc="center")  # the joints' colours
    axes[-1].set_xlabel("t (s)")
    axes[0].set_title(f"{name}: joint profiles against their limits (1 = limit)")
    fig.savefig(out / "joints.png", dpi=120)
    plt.close(fig)


def trade_off(front: pd.DataFrame) -> dict[str, float | bool]:
    """How much the front trades: its relative spans in T and exact energy, and the NLP
    energy's largest relative gap to the exact energy (both (N·m)²·s, ∫Στ² dt).

    On a fixed path the objectives may barely conflict (gravity makes a faster motion
    cheaper too); when the exact energies of the front differ by less than the NLP's own
    energy differs from them, the ε points order noise, not a choice.
    """
    rows = front[front["on_front"]]
    if rows.empty:
        return {"front_time_span_rel": np.nan, "front_energy_span_rel": np.nan,
                "energy_model_error_rel": np.nan, "trade_off_resolved": False}  # fmt: skip
    times, energies = rows["total_time_s"], rows["energy_N2m2s"]
    gap = np.abs(rows["nlp_energy_N2m2s"] - energies) / energies
    energy_span = float((energies.max() - energies.min()) / energies.min())
    error = float(gap.max())
    return {"front_time_span_rel": float((times.max() - times.min()) / times.min()),
            "front_energy_span_rel": energy_span, "energy_model_error_rel": error,
            "trade_off_resolved": bool(energy_span > error)}  # fmt: skip


def run(task: CartesianTask, out: Path, paths: dict | None = None, workers: int = 1) -> dict:
    """Solve, write the files of the module docstring; returns a summary dict.
    ``paths``: :func:`joint_paths` of the task, if made already; ``workers``: processes
    for the front (:func:`optim.pareto_front`) and the stop-and-go lines (the same
    numbers for any count)."""
    paths = paths or joint_paths(kinematics.load_robot(task.robot), task)
    timed = [timed_shape(task, shape, paths) for shape in SHAPES]
    out.mkdir(parents=True, exist_ok=True)  # after the problems are made: their errors first
    chosen = min(timed, key=lambda item: item.speed_rank)  # the first (septic) on a tie
    shape, path, joints, problem, fastest = (chosen.shape, chosen.path, chosen.joints,
                                             chosen.problem, chosen.min_time)  # fmt: skip
    robot = joints.robot
    front = pareto_front(problem, task.front_points, "epsilon", workers=workers)
    # the front's time anchor: the minimum-energy motion where it is faster and no
    # costlier than the minimum-time solve's (optim._lexicographic.front_ends)
    anchor = problem.single_objective_optima()[0]
    if anchor is not fastest:
        fastest, chosen = anchor, replace(chosen, min_time=anchor)
        timed = [chosen if item.shape == shape else item for item in timed]
    front.insert(0, "corner_shape", shape)
    front.insert(1, "time_law", task.time_law)
    front.insert(2, "grid_knots", problem.knots_m.size)
    write_parquet_atomic(front, out / "front.parquet")
    write_atomic(out / "front.csv", front.to_csv(index=False))
    knee = knee_point(front) if front["on_front"].any() else None
    spans = trade_off(front)
    if knee is not None:
        knee = pd.concat([knee, pd.Series(spans)])
        write_atomic(out / "knee.csv", knee.to_frame().T.to_csv(index=False))
    free_problem, free = _timed_problem(robot, joints, task, jerk_limits=False)
    # each line on PathProblem's default grid for its own time (at least 40 knots): the
    # task's 100 knots on each 10 mm chord of glue_contour took 214 s CPU for its 29
    # lines, 69 s this way, their sum 0.08 % longer
    stops = stop_and_go(robot, task.points_m, task.rotations, joints.grid.q_rad[0],
                        task.grid_refinements, workers, tool_speed_m_s=task.tool_speed_m_s,
                        time_law=task.time_law)  # fmt: skip
    held = "v/a/j/τ" + ("" if task.tool_speed_m_s is None else ", tool speed")  # enforced
    plans = [(f"{SHAPE_NAMES[item.shape]}, {held} (PathProblem)", item.min_time,
              item is chosen, item.problem.grid_refinements) for item in timed]  # fmt: skip
    plans += [(f"{SHAPE_NAMES[shape]}, jerk limits off", free, False,
               free_problem.grid_refinements),
              (f"stop-and-go at every corner, {held}", stops, False,
               min(stops.grid_refinements, default=0))]  # fmt: skip
    baselines = pd.DataFrame(
        [
            {"plan": name, "front_path": front_path, "success": sol.success,
             "total_time_s": sol.total_time_s, "worst_limit_ratio": sol.worst_limit_ratio,
             "peak_jerk_ratio": float(np.max(sol.peak_jerk_ratio)),
             "grid_refinements": rounds, "message": sol.message}
            for name, sol, front_path, rounds in plans
        ]
    )  # fmt: skip
    write_atomic(out / "baselines.csv", baselines.to_csv(index=False))
    if fastest.success:
        _write_figures(task, shape, path, problem, fastest, out)
    result = {"task": task.name, "corner_shape": shape, "min_time": fastest, "front": front,
              "knee": knee, "baselines": baselines, "trade_off": spans,
              "grid_knots": problem.knots_m.size,
              "grid_refinements": problem.grid_refinements}  # fmt: skip
    result["summary"] = summary_text(task, result)
    write_atomic(out / "summary.md", f"# {task.name} (studies.cartesian)\n\n```text\n"
                                     f"{result['summary']}```\n")  # fmt: skip
    return result


def _percent(fraction: float) -> str:
    """A relative span as a percentage with 3 significant digits (0.000412 %, not 0.000 %)."""
    return f"{100 * fraction:.3g} %"


def _grid_line(task: CartesianTask, result: dict, shape: str) -> str:
    """The summary's line on the front's grid and its refinement."""
    start = f"{task.grid_points} points" if task.grid_points else "the default grid"
    line = f"  grid: {result['grid_knots']} knots along the {shape}, {start}"
    if task.grid_refinements == 0:
        return line + " unrefined (grid_refinements = 0)"
    kept = result["baselines"]["grid_refinements"]
    return (
        line + f" refined {result['grid_refinements']} of {task.grid_refinements} times "
        "(the pieces with the most slack below the limits bisected, "
        "optim.PathProblem.refined; every plan's rounds in baselines.csv"
        + ("" if kept.eq(task.grid_refinements).all() else ", not all of them")
        + ")"
    )


def summary_text(task: CartesianTask, result: dict) -> str:
    """The study's findings in a few lines (printed, and written as ``summary.md``)."""
    fastest, front, spans = result["min_time"], result["front"], result["trade_off"]
    shape = SHAPE_NAMES[result["corner_shape"]]
    table = result["baselines"][["plan", "front_path", "success", "total_time_s",
                                 "worst_limit_ratio", "peak_jerk_ratio",
                                 "grid_refinements"]]  # fmt: skip
    failed = int((~front["success"]).sum())
    on_front = front.loc[front["on_front"], ["total_time_s", "energy_N2m2s"]]
    distinct = len(on_front.drop_duplicates())
    lines = [
        f"{task.name}: tolerance {task.tolerance_m / MM:g} mm, robot {task.robot}, time law "
        f"{task.time_law.replace('_', ' ')} per piece (optim.PathProblem, every plan)",
        _grid_line(task, result, shape),
        f"  minimum time {fastest.total_time_s:.4f} s along the {shape} (the faster corner "
        f"shape; the front and the figures use it) ({fastest.message})",
        table.to_string(index=False),
        "  worst_limit_ratio: the largest |value|/limit over every limit of the robot, also "
        "one a plan does not enforce (the jerk with jerk limits off); up to "
        f"{FEASIBLE_RATIO:.7g} is within the dense check's tolerance, a held limit",
        f"  front: {int(front['on_front'].sum())}/{len(front)} points on the front "
        f"({distinct} distinct motion{'s' if distinct != 1 else ''})"
        + (f", {failed} failed (their status and message in front.csv)" if failed else ""),
        f"  front spans T {_percent(spans['front_time_span_rel'])} and exact energy (∫Σ τ² "
        f"dt) {_percent(spans['front_energy_span_rel'])}; the NLP's energy is within "
        f"{_percent(spans['energy_model_error_rel'])} of the exact one",
    ]  # fmt: skip
    if not spans["trade_off_resolved"]:
        lines.append("  the energy span is below that gap: on this path the front (and its "
                     "knee) resolves no real time-energy trade-off")  # fmt: skip
    if result["knee"] is not None:
        knee = result["knee"]
        lines.append(f"  knee: T = {knee['total_time_s']:.4f} s, exact E = "
                     f"{knee['energy_N2m2s']:.6g} (N·m)²·s")  # fmt: skip
    return "\n".join(lines) + "\n"


def main(argv=None) -> None:
    parser = make_parser("python -m studies.cartesian", __doc__)
    parser.add_argument("--task", required=True,
                        help="a Cartesian task TOML file, or a shipped task's name")  # fmt: skip
    parser.add_argument(
        "--out",
        type=output_dir,
        default=None,
        help="output folder (default: results/cartesian/<task name>)",
    )
    parser.add_argument(
        "--time-law",
        choices=TIME_LAWS,
        default=None,
        help="optim.PathProblem's time law for every plan (default: the task's time_law, "
        "else constant_jerk)",
    )
    parser.add_argument(
        "--grid-refinements",
        type=int,
        choices=range(MAX_GRID_REFINEMENTS + 1),
        default=None,
        help="rounds of optim.PathProblem.refined() for every plan (default: the task's "
        f"grid_refinements, else {CartesianTask.grid_refinements})",
    )
    parser.add_argument(
        "--workers",
        type=positive_int,
        default=DEFAULT_WORKERS,
        help="processes that solve the front's independent points and the stop-and-go "
        "lines (1: serial; the numbers are the same for any count)",
    )
    args = parser.parse_args(argv)
    try:
        task = load_cartesian_task(args.task)
    except CartesianTaskError as exc:
        parser.exit(2, f"error: {exc}\n")
    if args.time_law is not None:
        task = replace(task, time_law=args.time_law)
    if args.grid_refinements is not None:
        task = replace(task, grid_refinements=args.grid_refinements)
    out = args.out or Path("results/cartesian") / task.name
    try:
        robot = kinematics.load_robot(task.robot)
    except kinematics.RobotModelError as exc:
        parser.exit(2, f"error: {args.task}: [cartesian] robot: {exc}\n")
    try:
        paths = joint_paths(robot, task)
    except PATH_ERRORS as exc:  # before any solve: say why, no traceback
        parser.exit(2, f"error: {args.task}: the path cannot be followed: {exc}\n")
    try:
        result = run(task, out, paths, workers=args.workers)
    except ValueError as exc:  # a problem that cannot be made (e.g. too slow to check)
        parser.exit(2, f"error: {args.task}: {' '.join(str(exc).split())}\n")
    print(result["summary"], end="")
    print(f"  wrote {out}")


if __name__ == "__main__":
    main()
