"""Where a front point's time goes, before vs after: the solver against the post-processing.

Run:  PYTHONPATH=. python benchmarks/bench_front_post.py [--before REV] [--cases ...]
          [--screening off,on] [--build bench|study]

For each case the 21-point ε front (``optim.pareto_front(problem, 21, "epsilon")``, after
the problem's build and its minimum time, which are not counted) is solved in a fresh
process on the code of ``--before`` (a temporary git worktree, default ``main``; ``''``:
none) and on this tree once per ``--screening`` setting (``off``: every warm solve on
all rows, ``optim._screen.ENABLED = False``; ``on``: the row screening of the warm front
solves, the default of the code), all interleaved per case so that they share the
machine's load. The path fronts with screening off and on::

    PYTHONPATH=. python benchmarks/bench_front_post.py --before '' --cases contour12,seam,weld_seam

The minimum time and the front of the shipped Cartesian tasks as ``studies.cartesian``
builds them (issue 22: both together within 10 s), against ``main``::

    PYTHONPATH=. python benchmarks/bench_front_post.py --build study --screening on \
        --cases contour12,weld_seam,glue_contour

Cases:

* ``seam``: ``PathProblem`` along the five-corner seam of ``bench_cartesian.py`` (5 mm,
  septic G2 blends, 120 grid points, jerk limits on);
* ``weld_seam``, ``contour12``, ``glue_contour``: the Cartesian study task files, as
  ``bench_cartesian.py --front-tasks`` builds them (``--build bench``: the default
  corner blends, IK from ``bench_cartesian.READY``) or as ``studies.cartesian`` does
  (``--build study``: its ``_joint_path`` and ``_problem``, the robot of the task file;
  the septic blends only, where the study times both shapes and fronts the faster);
* ``pick_and_place``: the joint-space ``TimeEnergyProblem`` of the shipped task.

Printed per case and tree: the front's CPU and wall time, the cold minimum time's CPU
time (before the front) and the two together, and, per solved point
(every call of the exact-energy pass), the CPU seconds in CasADi calls (IPOPT and the
NLP's own evaluations), in the exact energies and peaks
(``kinematics.energy_metrics_and_values``), in the dense limit check
(``PathProblem.check``; for a ``TimeEnergyProblem`` the rest of ``optim._verify.verified``,
its exact limit ratios), and the remainder; the ``rne`` calls of one energy pass; and
the largest relative difference between the two trees of the minimum time's T and E and
the front's T, exact E, W,
every exact energy model and peak torque ratio, point by point (a peak of round-off size,
e.g. 1e-18 on a joint without load, makes that large), and of T and E alone. The load
(``uptime``) is printed before and after.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import sys  # noqa: E402
import time  # noqa: E402
from contextlib import nullcontext  # noqa: E402
from pathlib import Path  # noqa: E402

from _common import ROOT, checkout, run_worker, uptime  # noqa: E402

from studies._cli import make_parser  # noqa: E402

CASES = ("seam", "weld_seam", "contour12", "glue_contour", "pick_and_place")
BUILDS = ("bench", "study")


def _problem(case: str, timing: dict | None = None, build: str = "bench"):
    """The problem of ``case``, built (``build``: a Cartesian task as this benchmark or
    as ``studies.cartesian`` builds it), with its minimum time solved (its CPU time in
    ``timing["min_time_cpu_s"]``, with the study build's refinement rounds, not in the
    front's; its T and E in ``timing``)."""
    sys.path.insert(0, str(Path.cwd() / "benchmarks"))
    started = None  # the study's build: from before its refinement rounds' solves
    import kinematics
    import planning
    from optim import PathProblem

    if case == "pick_and_place":
        from studies.tasks import load_task

        problem = load_task("pick_and_place").problem()
    elif case == "seam":
        import bench_cartesian as bc

        robot = kinematics.load_robot("rb08a3")
        path, rotation = bc.case_paths("seam")
        problem = PathProblem(robot, bc.joints_of(robot, path, rotation), jerk_limits=True,
                              grid_points=120)  # fmt: skip
    elif build == "study":
        from studies.cartesian import TASKS, _joint_path, _timed_problem, load_cartesian_task

        task = load_cartesian_task(TASKS / f"{case}.toml")
        robot = kinematics.load_robot(task.robot)
        _, joints = _joint_path(robot, task)
        started = time.process_time()
        problem = _timed_problem(robot, joints, task)[0]  # its grid refined as the study's
    else:
        import bench_cartesian as bc

        from studies.cartesian import TASKS, load_cartesian_task

        robot = kinematics.load_robot("rb08a3")
        task = load_cartesian_task(TASKS / f"{case}.toml")
        path = planning.smooth_corners(task.points_m, task.tolerance_m, task.rotations)
        joints = planning.joint_path(robot, path, robot.ik_nearest(path.pose(0.0)[0], bc.READY))
        problem = PathProblem(robot, joints, tool_speed_m_s=task.tool_speed_m_s,
                              grid_points=task.grid_points)  # fmt: skip
    start = time.process_time() if started is None else started
    fastest = problem.solve_min_time()
    if timing is not None:
        timing["min_time_cpu_s"] = time.process_time() - start
        timing["min_time"] = [float(fastest.total_time_s), float(fastest.energy_N2m2s)]
    return problem


def _timed(owner, name: str, clock: dict, key: str, count: bool = False):
    """Replace ``owner.name`` by a wrapper that adds its CPU time to ``clock[key]``."""
    inner = getattr(owner, name)

    def wrapper(*args, **kwargs):
        start = time.process_time()
        try:
            return inner(*args, **kwargs)
        finally:
            clock[key] += time.process_time() - start
            if count:
                clock[f"{key}_calls"] += 1

    setattr(owner, name, wrapper)


def front_worker(case: str, screening: str = "on", build: str = "bench"):
    """One row: the front's CPU time, its per-point split and its (T, E) values;
    ``screening="off"``: :data:`optim._screen.ENABLED` off (a tree from before the
    screening has no ``optim._screen``: it runs unscreened whatever the setting)."""
    import importlib.util

    import casadi

    import kinematics.energy as energy
    import optim._solve as solve
    import optim._verify as verify
    import optim.path_problem as path_problem
    from optim import pareto_front

    if importlib.util.find_spec("optim._screen") is not None:
        import optim._screen as screen

        screen.ENABLED = screening == "on"
    timing = {}
    problem = _problem(case, timing, build)
    clock = dict.fromkeys(("casadi", "energy", "energy_calls", "check", "verified", "rne"), 0)
    _timed(path_problem, "energy_metrics_and_values", clock, "energy", count=True)
    _timed(verify, "energy_metrics_and_values", clock, "energy", count=True)
    _timed(path_problem.PathProblem, "check", clock, "check")
    _timed(solve, "verified", clock, "verified")  # where the joint-space solves call it
    _timed(casadi.Function, "__call__", clock, "casadi")
    rne = energy.rne

    def counted(*args, **kwargs):
        clock["rne"] += 1
        return rne(*args, **kwargs)

    energy.rne = counted
    start, wall = time.process_time(), time.perf_counter()
    front = pareto_front(problem, 21, "epsilon")
    total, wall = time.process_time() - start, time.perf_counter() - wall
    points = max(clock["energy_calls"], 1)
    # the joint-space verification's exact limit ratios: verified less its energy pass
    check = clock["check"] if case != "pick_and_place" else clock["verified"] - clock["energy"]
    yield {
        "case": case,
        "front_cpu_s": total,
        "front_wall_s": wall,
        "min_time_cpu_s": timing["min_time_cpu_s"],
        "points": int(clock["energy_calls"]),
        "casadi_s": clock["casadi"] / points,
        "energy_s": clock["energy"] / points,
        "check_s": check / points,
        "rest_s": (total - clock["casadi"] - clock["energy"] - check) / points,
        "rne_per_pass": clock["rne"] / points,
        "success": int(front["success"].sum()),
        "values": {  # T, the exact E and W, every exact energy model, the peak torques
            "min_time_T_E": timing["min_time"],
            **{
                c: [float(x) for x in front[c]]
                for c in front.columns
                if c in ("total_time_s", "energy_N2m2s", "mechanical_work_J")
                or (c.startswith(("energy_", "peak_torque_ratio")) and front[c].dtype.kind == "f")
            },
        },
    }


def _difference(a: dict, b: dict, keys=None) -> float:
    import numpy as np

    out = 0.0
    for key, y in b["values"].items():
        if keys is not None and key not in keys:
            continue
        x, y = np.asarray(a["values"].get(key, np.nan)), np.asarray(y)
        if x.shape != y.shape:
            return float("nan")
        # both NaN (a failed point's value): equal; NaN on one side only: different
        with np.errstate(invalid="ignore"):
            rel = np.abs(x - y) / np.maximum(np.abs(y), 1e-300)
        rel = np.where(np.isnan(x) & np.isnan(y), 0.0, np.where(np.isnan(rel), np.inf, rel))
        out = max(out, float(np.max(rel, initial=0.0)))
    return out


def main(argv: list[str] | None = None) -> None:
    parser = make_parser("python benchmarks/bench_front_post.py", __doc__)
    parser.add_argument("--before", default="main", help="git revision of the 'before' rows")
    parser.add_argument("--cases", default=",".join(CASES), help="comma-separated cases")
    parser.add_argument("--screening", default="off,on",
                        help="comma-separated row-screening settings of this tree's rows "
                        "(off, on)")  # fmt: skip
    parser.add_argument("--build", default="bench", choices=BUILDS,
                        help="how the Cartesian task cases are built: as this benchmark "
                        "(bench) or as studies.cartesian (study)")  # fmt: skip
    args = parser.parse_args(argv)
    cases = [c for c in args.cases.split(",") if c]
    for c in cases:
        if c not in CASES:
            parser.error(f"unknown case {c!r}; expected some of {', '.join(CASES)}")
    settings = [c for c in args.screening.split(",") if c]
    if not settings or any(c not in ("off", "on") for c in settings):
        parser.error(f"--screening: expected off and/or on, got {args.screening!r}")
    print(f"load before: {uptime()}")
    rows = []
    with checkout(args.before) if args.before else nullcontext(None) as before_tree:
        for case in cases:
            runs = [(args.before, before_tree, "on")] if before_tree is not None else []
            runs += [(f"this tree, screening {c}", ROOT, c) for c in settings]
            for label, tree, setting in runs:
                (row,) = run_worker(tree, front_worker, case=case, screening=setting,
                                    build=args.build)  # fmt: skip
                rows.append((label, row))
                print(f"{case} ({label}): front CPU {row['front_cpu_s']:.2f} s", file=sys.stderr)
    print(
        "| case | code | front CPU s | front wall s | min time CPU s | min time + front CPU s | "
        "points | per point: CasADi s | energy s | dense check s | rest s | "
        "rne calls / energy pass | success | max rel. diff | max rel. diff T, E |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    first = {}
    for label, r in rows:
        first.setdefault(r["case"], r)
        diff = _difference(r, first[r["case"]])
        diff_te = _difference(r, first[r["case"]],
                              ("min_time_T_E", "total_time_s", "energy_N2m2s"))  # fmt: skip
        print(
            f"| {r['case']} | {label} | {r['front_cpu_s']:.2f} | {r['front_wall_s']:.2f} | "
            f"{r['min_time_cpu_s']:.2f} | {r['min_time_cpu_s'] + r['front_cpu_s']:.2f} | "
            f"{r['points']} | "
            f"{r['casadi_s']:.3f} | {r['energy_s']:.3f} | {r['check_s']:.3f} | "
            f"{r['rest_s']:.3f} | {r['rne_per_pass']:.1f} | {r['success']}/21 | {diff:.1e} | "
            f"{diff_te:.1e} |"
        )
    print(f"load after: {uptime()}")


if __name__ == "__main__":
    main()
