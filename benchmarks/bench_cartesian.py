"""Time-optimal motion along Cartesian paths: PathProblem against its baselines, one run.

Run: ``python benchmarks/bench_cartesian.py [--grid N] [--front POINTS] [--cases seam,contour12]
[--workers 2]``.

Per case (the RB08A3; a seam with five corners, and the paper's 12-point contour of
:mod:`studies.cartesian_blend`, each G2-smoothed by :func:`planning.smooth_corners`
within a 5 mm tolerance, tool pointing down):

* ``PathProblem`` minimum time with jerk limits (v, a, j, τ) along the default septic
  blends and along clothoid pairs, and without jerk limits (v, a, τ) along the septic,
  its solve time and worst dense limit ratio (0.5 ms, every enforced limit);
* the optimiser-chosen blends (:func:`optim.choose_corner_blends`: a compass search,
  step 0.1, over the septic ``reach``, ``spread`` and the size of every corner together,
  then of each corner, ``--search-evaluations`` PathProblems of ``--search-grid`` knots
  inside, default the judged grid), judged at ``--search-fine-grid`` (default
  ``--grid``): its two candidate starts, the default septic and the quintic Hermite
  blend (the septic of reach 13/14, spread 10/13) at full size, are solved there first,
  the search starts from the faster, and the choice is the fastest there of the search's
  winner and both starts, so never slower than either on that grid; their rows, and the
  gain of the chosen over both;
* TOPP-RA 0.6 (``toppra``, a benchmark dependency only) with v, a, τ on the *same*
  joint path (``--toppra-grid`` grid points, torque without friction: TOPP-RA's torque
  model is τ = a(s)s̈ + b(s)ṡ² + c(s)), timed densely by the chain rule every 0.5 ms:
  its worst acceleration ratio between grid points, and its path acceleration jumps
  (infinite jerk: s̈ is constant per interval) and the acceleration it ends with;
* the quintic Hermite blend per corner using the full tolerance
  (``smooth_corners(..., shape="quintic")``), re-timed by PathProblem with the same
  limits on a finer grid (``--reference-grid``): the time a better corner must beat;
  and, since a finer grid is itself faster (less tightening between the knots, more
  pieces to follow the limits), both shapes on both grids (``--grid``, default
  PathProblem's own by the path, and ``--reference-grid``), compared grid by grid, and
  both on ``--finest-grid``;
* with ``--linear-jerk`` (default): both shapes re-timed with
  ``PathProblem(time_law="linear_jerk")`` at the default and the finest grid, and the
  faster shape at the default grid against the quintic on the finest grid (re-timed with
  the constant jerk, and with the linear jerk);
* with ``--refinements`` (default 2): both shapes, with each time law, on the default grid
  refined that many times (:meth:`optim.PathProblem.refined`, the pieces where no limit
  is active bisected: ``studies.cartesian``'s default), and the faster against the
  quintic on the finest grid (the default placement with ``--finest-grid`` points)
  with the same law;
* contour only: the paper's blended S-curve (``planning.blended_path``, its own tool
  speeds) with its joint-limit ratios by finite differences at the 2 ms controller
  period (the jerk violation at the G1 line/arc joins is shown, not hidden);
* seam only: a ``--front``-point ε front of the jerk-limited problem (wall time);
* ``--front-tasks``: each study task file (``studies/tasks/cartesian/<name>.toml``, as
  ``python -m studies.cartesian`` builds it: the default septic corners, the task's grid
  and tool speed): its minimum time against the study's own quintic baseline on the same
  grid, and its ``--front``-point ε front timed from the joint path (the problem's
  build, its minimum time, minimum energy and the other points).

Progress goes to stderr, the markdown table and ``uptime`` to stdout.
"""

from __future__ import annotations

import argparse
import itertools
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import kinematics
import planning
from benchmarks._common import uptime
from optim import TIME_LAWS, PathProblem, choose_corner_blends, pareto_front
from studies._cli import DEFAULT_WORKERS, int_at_least, positive_int
from studies.cartesian_blend import POINTS_MM, RADIUS, V_MAX
from studies.cartesian_line import A_MAX, J_MAX, PERIOD_S, joint_samples

MM = 1e-3
TOLERANCE_M = 5 * MM
READY = np.radians([0.0, -90.0, 0.0, 0.0, -90.0, 0.0])
SEAM_M = np.array(
    [[0.80, -0.25, 1.00], [1.00, -0.25, 1.00], [1.00, -0.05, 1.05], [0.85, 0.05, 1.00],
     [0.95, 0.25, 0.95], [0.80, 0.30, 1.00], [0.85, 0.10, 1.05]]
)  # fmt: skip
DOWN = np.diag([-1.0, 1.0, -1.0])


def _log(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


CASES = ("seam", "contour12")


def case_points(name: str) -> np.ndarray:
    """The polyline of a case, m."""
    return SEAM_M if name == "seam" else POINTS_MM * MM


def case_paths(name: str, shape: str = "septic"):
    """(pose path, rotation for joint_path) of a case."""
    return planning.smooth_corners(case_points(name), TOLERANCE_M, shape=shape), DOWN


def start_configuration(robot, point, rotation) -> np.ndarray:
    """The IK solution nearest READY at ``point`` with the tool ``rotation``, rad."""
    T0 = np.eye(4)
    T0[:3, :3], T0[:3, 3] = rotation, point
    return robot.ik_nearest(T0, READY)


def joints_of(robot, path, rotation):
    q0 = start_configuration(robot, path.derivative(0.0, 0)[0], rotation)
    return planning.joint_path(robot, path, q0, rotation=rotation)


class _ToppraPath:
    """A :class:`planning.JointPath` as a TOPP-RA geometric path (exact q, q', q'')."""

    def __init__(self, joints):
        import toppra

        class Path(toppra.interpolator.AbstractGeometricPath):
            def __call__(self, s, order=0):
                scalar = np.isscalar(s)
                sample = joints.evaluate(np.clip(np.atleast_1d(s), 0.0, joints.length_m))
                value = sample.derivative(order)
                return value[0] if scalar else value

            @property
            def dof(self):
                return joints.grid.q_rad.shape[1]

            @property
            def path_interval(self):
                return np.array([0.0, joints.length_m])

            @property
            def waypoints(self):
                return None

        self.path = Path()


def toppra_baseline(robot, joints, gridpoints: int) -> dict:
    """TOPP-RA v, a, τ on ``joints``; its time and dense (0.5 ms) ratios by the chain rule."""
    import toppra
    import toppra.algorithm as algo
    import toppra.constraint as constraint

    toppra.setup_logging("WARNING")
    lim = robot.limits
    path = _ToppraPath(joints).path
    constraints = [
        constraint.JointVelocityConstraint(np.column_stack([-lim.velocity, lim.velocity])),
        constraint.JointAccelerationConstraint(
            np.column_stack([-lim.acceleration, lim.acceleration])),
        constraint.JointTorqueConstraint(
            lambda q, qd, qdd: robot.rne(q, qd, qdd, friction=False),
            np.column_stack([-lim.torque, lim.torque]), np.zeros(robot.n_joints)),
    ]  # fmt: skip
    grid = np.linspace(0.0, joints.length_m, gridpoints)
    start = time.perf_counter()
    instance = algo.TOPPRA(constraints, path, gridpoints=grid, parametrizer="ParametrizeConstAccel")
    instance.compute_parameterization(0.0, 0.0)
    sd = np.asarray(instance.problem_data.sd_vec, float)
    elapsed = time.perf_counter() - start
    s = instance.problem_data.gridpoints
    ds = np.diff(s)
    a = (sd[1:] ** 2 - sd[:-1] ** 2) / (2 * ds)  # constant per interval (b linear in s)
    h = 2 * ds / (sd[1:] + sd[:-1])
    law = planning.TimeLaw(np.concatenate([[0.0], np.cumsum(h)]), s, sd, np.append(a, a[-1]),
                           np.zeros(h.size), joints.length_m)  # fmt: skip
    motion = planning.dense_joint_check(joints, law.derivative, law.duration, 5e-4)
    ratios = motion.limit_ratios(lim)
    tau = robot.rne(motion.q_rad, motion.qd_rad_s, motion.qdd_rad_s2)
    jump = np.max(np.abs(np.diff(a))) if a.size > 1 else 0.0
    return {
        "T": law.duration,
        "solve_s": elapsed,
        "velocity": float(np.max(ratios["velocity"])),
        "acceleration": float(np.max(ratios["acceleration"])),
        "torque": float(np.max(np.abs(tau) / lim.torque)),
        "sdd_jump": float(jump),
        "end_acceleration": float(abs(a[-1])),
    }


def path_problem(robot, joints, grid: int, jerk: bool, time_law: str = "constant_jerk",
                 rounds: int = 0):  # fmt: skip
    """(problem, min-time solution, build s, solve s); ``grid`` 0: PathProblem's default;
    ``rounds`` of :meth:`optim.PathProblem.refined` (their solves in the build time)."""
    start = time.perf_counter()
    problem = PathProblem(robot, joints, jerk_limits=jerk, grid_points=grid or None,
                          time_law=time_law)  # fmt: skip
    if rounds:
        problem = problem.refined(rounds=rounds)
    built = time.perf_counter() - start
    start = time.perf_counter()
    solution = problem.solve_min_time()
    return problem, solution, built, time.perf_counter() - start


def stop_and_go(robot, points, rotation, grid: int) -> dict:
    """Rest at every corner (:func:`studies.cartesian.stop_and_go`, v, a, j, τ): each
    segment a straight line from rest to rest; the times add up."""
    from studies.cartesian import stop_and_go as stops

    q0 = start_configuration(robot, points[0], rotation)
    result = stops(robot, points, np.repeat(rotation[None], len(points), axis=0), q0,
                   grid_points=grid)  # fmt: skip
    return {"T": result.total_time_s, "worst": result.worst_limit_ratio,
            "solve_s": sum(s.solve_time_s for s in result.segments),
            "message": result.message}  # fmt: skip


def blended_baseline(robot) -> dict:
    """The paper's blended S-curve on the 12-point contour: time and joint-limit ratios
    by central finite differences of q at the 2 ms controller period."""
    blended = planning.blended_path(POINTS_MM * MM, RADIUS, V_MAX, A_MAX, J_MAX)
    jt = joint_samples(blended, robot, DOWN)
    q, dt = jt.q_rad, PERIOD_S
    qd = np.gradient(q, dt, axis=0)
    qdd = np.gradient(qd, dt, axis=0)
    qddd = np.gradient(qdd, dt, axis=0)
    lim = robot.limits
    return {
        "T": blended.duration,
        "velocity": float(np.max(np.abs(qd) / lim.velocity)),
        "acceleration": float(np.max(np.abs(qdd) / lim.acceleration)),
        "jerk": float(np.max(np.abs(qddd) / lim.jerk)),
    }


def task_rows(robot, name: str, points: int, workers: int = 1) -> list[tuple]:
    """Rows of a study task file (as ``python -m studies.cartesian`` builds it: both
    corner shapes, the task's grid refined as the study's, its time law and tool speed):
    each shape's minimum time, and (``points`` > 0) the ``points``-point ε front on
    ``workers`` processes along the faster shape, timed after the minimum time and from
    the joint path (build and refinement, minimum time, front)."""
    from studies.cartesian import TASKS, _timed_problem, joint_paths, load_cartesian_task

    task = load_cartesian_task(TASKS / f"{name}.toml")
    rows, timed = [], {}
    for shape, (_, joints) in joint_paths(robot, task).items():
        start, cpu = time.perf_counter(), time.process_time()
        problem, sol = _timed_problem(robot, joints, task)  # refined as the study's
        t_min = time.perf_counter() - start
        built = t_min - sol.solve_time_s  # the builds and the refinement rounds' solves
        timed[shape] = (problem, sol, time.process_time() - cpu, built, t_min - built)
        _log(f"{name} {shape}: T = {sol.total_time_s:.4f} s")
        rows.append((name, f"task file, {shape} blends v,a,j,τ, tool speed", sol.total_time_s,
                     sol.solve_time_s, sol.worst_limit_ratio,
                     f"{problem.n_segments} pieces (the default grid refined "
                     f"{problem.grid_refinements}x, its solves {built:.1f} s); "
                     f"time law {task.time_law}; success={sol.success}"))  # fmt: skip
    ratio = timed["septic"][1].total_time_s / timed["quintic"][1].total_time_s
    rows.append((name, "task file: septic / quintic", np.nan, np.nan, np.nan, f"{ratio:.4f}"))
    if points <= 0:
        return rows
    shape = min(timed, key=lambda k: timed[k][1].total_time_s)  # the study's front path
    problem, sol, cpu, built, t_min = timed[shape]
    cpu_before, front_start = time.process_time(), time.perf_counter()
    front = pareto_front(problem, points, "epsilon", workers=workers)
    front_s = time.perf_counter() - front_start
    cpu += time.process_time() - cpu_before  # this shape's own work, front included
    elapsed = built + t_min + front_s
    _log(f"{name}: {points}-point front in {front_s:.1f} s after the minimum time")
    rows.append((name, f"{points}-point ε front (task file, {shape}, jerk on)",
                 sol.total_time_s, front_s, float(front["worst_limit_ratio"].max()),
                 f"front size {len(front)}, {int(front['success'].sum())} succeeded, "
                 f"{int(front['on_front'].sum())} on the front, {workers} worker(s); "
                 f"{front_s:.2f} s wall after the minimum time (its energy anchor "
                 f"included); from the joint path {elapsed:.2f} s = build and refine "
                 f"{built:.2f} + min time {t_min:.2f} + front; this process's CPU "
                 f"{cpu:.2f} s (wall time grows with the load)"))  # fmt: skip
    return rows


def linear_jerk_rows(robot, case: str, joints: dict, finest: int, reference) -> tuple:
    """(rows, {(shape, grid): Solution}): both shapes' minimum time with
    ``time_law="linear_jerk"`` at PathProblem's default grid (0) and at ``finest`` knots
    (0: none), and the default grid's faster shape against the quintic ``reference`` (the
    constant-jerk re-timing on the finest grid) and against the quintic re-timed with
    the linear jerk on the finest grid."""
    rows, solved = [], {}
    for shape, grid in itertools.product(joints, (0, finest) if finest > 0 else (0,)):
        problem, solution, _, solve_s = path_problem(robot, joints[shape], grid, True,
                                                     "linear_jerk")  # fmt: skip
        solved[shape, grid] = solution
        _log(
            f"  linear jerk, {shape}, grid {problem.grid_points}: "
            f"T = {solution.total_time_s:.5f} s in {solve_s:.1f} s"
        )
        rows.append((case, f"PathProblem v,a,j,τ, linear jerk ({shape})", solution.total_time_s,
                     solve_s, solution.worst_limit_ratio,
                     f"grid {problem.grid_points}; {solution.iterations} IPOPT iterations; "
                     f"success={solution.success}"))  # fmt: skip
    best = min((solved[shape, 0] for shape in joints), key=lambda s: s.total_time_s)
    note = f"{best.total_time_s / reference.total_time_s:.4f}"
    if finest > 0:
        note += f"; {best.total_time_s / solved['quintic', finest].total_time_s:.4f}"
    rows.append((case, "linear jerk, faster shape at the default grid / quintic reference "
                 "(constant jerk, finest grid); / quintic with linear jerk, finest grid",
                 np.nan, np.nan, np.nan, note))  # fmt: skip
    return rows, solved


def refined_rows(robot, case: str, joints: dict, rounds: int, laws, references: dict):
    """Both shapes' minimum time on PathProblem's default grid refined ``rounds`` times
    (:meth:`optim.PathProblem.refined`, as ``studies.cartesian`` does by default) with
    each time law of ``laws``, and the faster shape against the quintic ``references``
    ({law: Solution on the finest grid, the default placement of ``finest`` points})."""
    rows = []
    for law in laws:
        solved = {}
        for shape in joints:
            problem, solution, built, solve_s = path_problem(robot, joints[shape], 0, True, law,
                                                             rounds)  # fmt: skip
            solved[shape] = solution
            _log(f"  refined {rounds}x, {law}, {shape}: T = {solution.total_time_s:.5f} s "
                 f"({problem.knots_m.size} knots) in {built + solve_s:.1f} s")  # fmt: skip
            rows.append((case, f"PathProblem v,a,j,τ, {law.replace('_', ' ')}, default grid "
                         f"refined {rounds}x ({shape})", solution.total_time_s, built + solve_s,
                         solution.worst_limit_ratio,
                         f"{problem.knots_m.size} knots; solve s: the refinement rounds' "
                         f"solves ({built:.1f} s) + the minimum time; "
                         f"success={solution.success}"))  # fmt: skip
        best = min(solved, key=lambda shape: solved[shape].total_time_s)
        if law in references:
            ratio = solved[best].total_time_s / references[law].total_time_s
            rows.append((case, f"{law.replace('_', ' ')}: faster shape refined {rounds}x "
                         f"({best}) / quintic, finest grid, same law", np.nan, np.nan,
                         np.nan, f"{ratio:.4f}"))  # fmt: skip
    return rows


def blend_search_rows(robot, case: str, args, reference_s: float) -> list[tuple]:
    """Rows of the optimiser-chosen blends: time, tolerance (dense), its candidate starts
    (the default septic and the quintic as a septic) on the grid it is judged on, gains."""
    points = case_points(case)
    q0 = start_configuration(robot, points[0], DOWN)
    fine_grid = args.search_fine_grid or args.grid or None
    choice = choose_corner_blends(robot, points, TOLERANCE_M, q0, rotation=DOWN,
                                  vary=("reach", "spread", "fraction"), step=0.1,
                                  min_step=0.05,
                                  max_evaluations=args.search_evaluations,
                                  coarse_grid=args.search_grid or None,
                                  fine_grid=fine_grid,
                                  fine_refinements=args.search_refinements,
                                  time_law=args.search_time_law)  # fmt: skip
    sol, path, grid = choice.solution, choice.path, choice.fine_grid
    search_grid = args.search_grid or grid
    if args.search_refinements:  # each fine solve on its own path's grid refined
        grid = f"{grid} refined {args.search_refinements}x"
    _log(f"  chosen blends: T = {sol.total_time_s:.4f} s at grid {grid} ({choice.evaluations} "
         f"solves at grid {search_grid}, {choice.fine_evaluations} at {grid}; CPU "
         f"{choice.search_cpu_s:.0f} s)")  # fmt: skip
    s = np.linspace(0.0, path.length_m, 20_001)
    worst_error = _distance_to_polyline(path.position(s), points).max()
    values = "; ".join(f"{k} {np.round(v[path.blend_length_m > 0], 2).tolist()}"
                       for k, v in choice.values.items())  # fmt: skip
    names = ("default septic", "quintic (septic reach 13/14, spread 10/13)")
    rows = [
        (case, f"optimiser-chosen septic blends, v,a,j,τ ({args.search_time_law})",
         sol.total_time_s,
         choice.search_time_s, sol.worst_limit_ratio,
         f"grid {grid}; {choice.evaluations} search solves (grid {search_grid}) + "
         f"{choice.fine_evaluations} at grid {grid}, CPU {choice.search_cpu_s:.1f} s; from the "
         f"{names[choice.search_start]}; improved={choice.improved}; dense corner error "
         f"{worst_error * 1e3:.4f} mm; {values}; success={sol.success}"),
    ]  # fmt: skip
    for name, start in zip(names, choice.candidate_solutions, strict=False):
        if start is None:
            continue
        rows.append((case, f"candidate start of the search: {name}, v,a,j,τ",
                     start.total_time_s, start.solve_time_s, start.worst_limit_ratio,
                     f"grid {grid}; success={start.success}"))  # fmt: skip
    gains = choice.candidate_gains_s
    quintic = ""
    if gains.size > 1:
        share = gains[1] / (gains[1] + sol.total_time_s)
        quintic = f"; quintic − chosen {gains[1]:.4f} s ({share:.2%} of the quintic's)"
    rows.append(
        (case, "gain of the chosen blends (default − chosen; chosen / quintic)", choice.gain_s,
         np.nan, np.nan, f"grid {grid}: {choice.gain_s / choice.start_solution.total_time_s:.2%} "
         f"of the default's {choice.start_solution.total_time_s:.4f} s{quintic}; chosen / "
         f"quintic reference (grid {args.reference_grid}) {sol.total_time_s / reference_s:.4f}"),
    )  # fmt: skip
    return rows


def _distance_to_polyline(p: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Distance of each row of p to the polyline (union of its closed segments), m."""
    best = np.full(len(p), np.inf)
    for a, b in itertools.pairwise(points):
        ab = b - a
        u = np.clip((p - a) @ ab / (ab @ ab), 0.0, 1.0)
        best = np.minimum(best, np.linalg.norm(p - (a + u[:, None] * ab), axis=1))
    return best


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(
        prog="python benchmarks/bench_cartesian.py",
        description=__doc__.splitlines()[0],
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    parser.add_argument("--grid", type=int, default=0,
                        help="PathProblem grid_points (0: its default, by the path)")  # fmt: skip
    parser.add_argument("--reference-grid", type=int, default=200,
                        help="grid_points of the quintic-blend reference")  # fmt: skip
    parser.add_argument("--finest-grid", type=int, default=400,
                        help="grid_points of both shapes' finest re-timing (0: none)")  # fmt: skip
    parser.add_argument("--toppra-grid", type=int, default=1000, help="TOPP-RA grid points")
    parser.add_argument("--front", type=int, default=21, help="ε front points (seam; 0: none)")
    parser.add_argument("--cases", default="seam,contour12", help="comma-separated cases")
    parser.add_argument("--workers", type=positive_int, default=DEFAULT_WORKERS,
                        help="processes per front (optim.pareto_front; same rows)")  # fmt: skip
    parser.add_argument("--front-tasks", default="weld_seam,contour12",
                        help="comma-separated study task files whose front is timed")  # fmt: skip
    parser.add_argument("--search-evaluations", type=int, default=30,
                        help="trial solves of the blend search (0: no search)")  # fmt: skip
    parser.add_argument("--search-grid", type=int, default=0,
                        help="grid_points of the blend search's trial solves (0: the grid it "
                             "is judged on, whose ranking it then follows exactly)")  # fmt: skip
    parser.add_argument("--search-fine-grid", type=int, default=0,
                        help="grid_points the blend search is judged on, its candidate starts "
                             "(default septic, quintic) included (0: --grid)")  # fmt: skip
    parser.add_argument("--linear-jerk", action=argparse.BooleanOptionalAction, default=True,
                        help="also both shapes with PathProblem(time_law='linear_jerk') "
                             "at the default and the finest grid")  # fmt: skip
    parser.add_argument("--refinements", type=int_at_least(0), default=2,
                        help="rounds of PathProblem.refined() on the default grid for both "
                             "shapes and time laws (0: none; studies.cartesian's default "
                             "is 2)")  # fmt: skip
    parser.add_argument("--search-time-law", choices=TIME_LAWS,
                        default="constant_jerk",
                        help="PathProblem time_law of the blend search's solves")  # fmt: skip
    parser.add_argument("--search-refinements", type=int_at_least(0), default=0,
                        help="rounds of PathProblem.refined() of every grid the blend "
                             "search's choice is judged on (its candidate starts and "
                             "winner; the search's own trials stay on --search-grid)")  # fmt: skip
    parser.add_argument("--search-only", action="store_true",
                        help="only the blend search rows (no reference ratio)")  # fmt: skip
    args = parser.parse_args(argv)
    unknown = sorted(set(filter(None, args.cases.split(","))) - set(CASES))
    if unknown:
        parser.error(f"--cases: unknown case(s) {', '.join(unknown)}; the cases are "
                     f"{', '.join(CASES)} (an empty --cases '' runs none)")  # fmt: skip
    print(f"load before: {uptime()}")
    robot = kinematics.load_robot("rb08a3")
    rows = []
    wall = time.perf_counter()
    for name in filter(None, args.front_tasks.split(",")):
        if not args.search_only:
            rows += task_rows(robot, name, args.front, args.workers)
    for case in filter(None, args.cases.split(",")):
        if args.search_only:
            rows += blend_search_rows(robot, case, args, np.nan)
            continue
        path, R = case_paths(case)
        joints = joints_of(robot, path, R)
        _log(f"{case}: length {path.length_m:.3f} m, {len(path.boundaries_m) - 1} pieces")
        problem, jerk_on, built, t_on = path_problem(robot, joints, args.grid, True)
        _log(f"  jerk on: {jerk_on.message} T = {jerk_on.total_time_s:.4f} s in {t_on:.1f} s")
        rows.append((case, "PathProblem v,a,j,τ (septic G2, default)", jerk_on.total_time_s, t_on,
                     jerk_on.worst_limit_ratio,
                     f"{problem.grid_points} grid points, {problem.n_segments} pieces, "
                     f"built {built:.1f} s; "
                     f"success={jerk_on.success}"))  # fmt: skip
        clothoid, Rc = case_paths(case, "clothoid")
        _, cl, _, t_cl = path_problem(robot, joints_of(robot, clothoid, Rc), args.grid, True)
        _log(f"  clothoid: T = {cl.total_time_s:.4f} s")
        rows.append((case, "PathProblem v,a,j,τ (clothoid G2)", cl.total_time_s, t_cl,
                     cl.worst_limit_ratio, f"success={cl.success}"))  # fmt: skip
        _, jerk_off, _, t_off = path_problem(robot, joints, args.grid, False)
        _log(f"  jerk off: {jerk_off.message} T = {jerk_off.total_time_s:.4f} s in {t_off:.1f} s")
        off_ratio = max(float(np.max(jerk_off.peak_velocity_ratio)),
                        float(np.max(jerk_off.peak_acceleration_ratio)),
                        float(np.max(jerk_off.peak_torque_ratio)))  # fmt: skip
        rows.append((case, "PathProblem v,a,τ (jerk off)", jerk_off.total_time_s, t_off, off_ratio,
                     f"v/a/τ ratio; jerk {np.max(jerk_off.peak_jerk_ratio):.1f}× (not enforced); "
                     f"success={jerk_off.success}"))  # fmt: skip
        tp = toppra_baseline(robot, joints, args.toppra_grid)
        _log(f"  TOPP-RA: T = {tp['T']:.4f} s")
        rows.append((case, "TOPP-RA 0.6 v,a,τ (same joint path)", tp["T"], tp["solve_s"],
                     max(tp["velocity"], tp["acceleration"], tp["torque"]),
                     f"acc {tp['acceleration']:.4f}× between grid points, jerk ∞ (s̈ jumps ≤ "
                     f"{tp['sdd_jump']:.3g} m/s²), ends at s̈ = "
                     f"{tp['end_acceleration']:.3g} m/s²"))  # fmt: skip
        quintic, Rq = case_paths(case, "quintic")
        ref_joints = joints_of(robot, quintic, Rq)
        _, ref, _, t_ref = path_problem(robot, ref_joints, args.reference_grid, True)
        _log(f"  quintic reference: T = {ref.total_time_s:.4f} s")
        rows.append((case, "quintic Hermite blend, re-timed v,a,j,τ", ref.total_time_s, t_ref,
                     ref.worst_limit_ratio,
                     f"grid {args.reference_grid}; success={ref.success}"))  # fmt: skip
        # the same grids for both shapes: a finer grid is less conservative (its knot
        # rows are tightened less between the knots), so a comparison across grids is not
        # one of the corner shapes
        grid = problem.grid_points  # the septic default's, for both shapes
        _, ref_coarse, _, t_rc = path_problem(robot, ref_joints, grid, True)
        rows.append((case, "quintic Hermite blend, re-timed v,a,j,τ", ref_coarse.total_time_s,
                     t_rc, ref_coarse.worst_limit_ratio,
                     f"grid {grid}; success={ref_coarse.success}"))  # fmt: skip
        _, fine, _, t_fine = path_problem(robot, joints, args.reference_grid, True)
        rows.append((case, "PathProblem v,a,j,τ (septic G2, default)", fine.total_time_s,
                     t_fine, fine.worst_limit_ratio,
                     f"grid {args.reference_grid}; success={fine.success}"))  # fmt: skip
        if args.finest_grid > 0:
            finest = [path_problem(robot, jp, args.finest_grid, True)[1]
                      for jp in (ref_joints, joints)]  # fmt: skip
            rows.append((case, "quintic / septic default, both at the finest grid",
                         finest[0].total_time_s, np.nan, max(f.worst_limit_ratio for f in finest),
                         f"grid {args.finest_grid}: quintic {finest[0].total_time_s:.4f} s, "
                         f"septic {finest[1].total_time_s:.4f} s; septic default (grid "
                         f"{problem.grid_points}) / quintic at {args.finest_grid}: "
                         f"{jerk_on.total_time_s / finest[0].total_time_s:.4f}; "
                         f"success={[f.success for f in finest]}"))  # fmt: skip
        shapes = {"septic": joints, "quintic": ref_joints}
        references = {"constant_jerk": finest[0]} if args.finest_grid > 0 else {}
        if args.linear_jerk:
            more, solved = linear_jerk_rows(robot, case, shapes, args.finest_grid,
                                            finest[0] if args.finest_grid > 0 else ref)  # fmt: skip
            rows += more
            if args.finest_grid > 0:
                references["linear_jerk"] = solved["quintic", args.finest_grid]
        if args.refinements > 0:
            laws = ("constant_jerk", "linear_jerk") if args.linear_jerk else ("constant_jerk",)
            rows += refined_rows(robot, case, shapes, args.refinements, laws, references)
        rows.append((case, "jerk on / TOPP-RA; jerk off / TOPP-RA; septic / quintic at grid "
                     f"{grid}, at {args.reference_grid}; septic {grid} / quintic "
                     f"{args.reference_grid}", np.nan, np.nan, np.nan,
                     f"{jerk_on.total_time_s / tp['T']:.4f}; "
                     f"{jerk_off.total_time_s / tp['T']:.4f}; "
                     f"{jerk_on.total_time_s / ref_coarse.total_time_s:.4f}, "
                     f"{fine.total_time_s / ref.total_time_s:.4f}; "
                     f"{jerk_on.total_time_s / ref.total_time_s:.4f}"))  # fmt: skip
        if args.search_evaluations > 0:
            try:
                rows += blend_search_rows(robot, case, args, ref.total_time_s)
            except ValueError as exc:
                _log(f"  blend search failed: {exc}")
                rows.append((case, "optimiser-chosen septic blends (search failed)", np.nan,
                             np.nan, np.nan, str(exc)[:200]))  # fmt: skip
        sg = stop_and_go(robot, case_points(case), R, max(16, grid // 4))
        rows.append((case, "stop-and-go at every corner (lines, v,a,j,τ)", sg["T"], sg["solve_s"],
                     sg["worst"], sg["message"]))  # fmt: skip
        if case == "contour12":
            bl = blended_baseline(robot)
            rows.append((case, "paper's blended S-curve (tool limits)", bl["T"], np.nan,
                         max(bl["velocity"], bl["acceleration"], bl["jerk"]),
                         f"v {bl['velocity']:.3f}, a {bl['acceleration']:.3f}, jerk "
                         f"{bl['jerk']:.2f}× (2 ms finite differences)"))  # fmt: skip
        if case == "seam" and args.front > 0:
            start, cpu = time.perf_counter(), time.process_time()
            front = pareto_front(problem, args.front, "epsilon", workers=args.workers)
            elapsed, cpu = time.perf_counter() - start, time.process_time() - cpu
            rows.append((case, f"{args.front}-point ε front (jerk on, default grid unrefined)",
                         np.nan, elapsed, np.nan,
                         f"wall after the minimum time, {args.workers} worker(s) (this "
                         f"process's CPU {cpu:.2f} s); "
                         f"{int(front['success'].sum())} succeeded, "
                         f"{int(front['on_front'].sum())} on the front; E "
                         f"{front['energy_N2m2s'].min():.4g}–"
                         f"{front['energy_N2m2s'].max():.4g}"))  # fmt: skip
    print("| case | method | T s | solve s | worst ratio | note |")
    print("|---|---|---|---|---|---|")
    for case, method, T, solve, worst, note in rows:
        print(f"| {case} | {method} | {T:.4f} | {solve:.2f} | {worst:.6f} | {note} |")
    print(f"wall time {time.perf_counter() - wall:.0f} s; load after: {uptime()}")


if __name__ == "__main__":
    main()
