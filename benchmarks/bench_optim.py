"""The time-energy optimiser, before vs after vs compiled, in one run (issue 13 table).

Run: ``python benchmarks/bench_optim.py [--quick] [--tasks pick_and_place pick_and_place_fast]
[--before REV]``

For each task (default: the 8-waypoint RB08A3 pick-and-place cycle at nominal limits,
and the same cycle at 2x limits, where the trade-off is wide; torque limits as the
tasks say, i.e. on) three versions are measured, each in its own worker process
(:func:`_common.run_worker`), one after the other on the same machine:

* **before**: ``--before`` (default ``2be4e7b``, main before the compiled node
  derivatives), checked out into a temporary ``git worktree``;
* **VM**: this checkout, ``compiled=False`` (CasADi's virtual machine);
* **compiled**: this checkout, ``compiled=True``; the node libraries are first compiled
  into a fresh temporary ``TIME_ENERGY_CACHE_DIR`` by a separate build (its time is the
  *compile build*), so the timed build loads them from disk.

Each worker measures: the build; the cold minimum-time solve (``solve_min_time``, from
the initial guess: time and IPOPT iterations); the minimum-energy optimum, warm from it;
warm ε solves at ``--caps`` caps evenly inside (T_min, T(E_min)), each started from the
minimum-time optimum as the studies do: the median wall time of the call, *including*
the independent verification and the exact energy values (``Solution.solve_time_s``
stops before the latter), and, separately, the IPOPT part (wall time inside the solver
calls of the solve, torque rounds included, timed by wrapping ``problem._solver``); the
``--points``-point ε and weighted fronts (``optim.pareto_front``, wall time); the worst
ratio over all front points of the dense 2 ms check of velocity, acceleration and jerk
(``_common.dense_worst_ratio``) and of the torque ratio each Solution reports.

Then the largest relative difference of T_min and of every energy (ε caps and both
fronts) of each version against VM and against before (VM vs compiled must be exactly
0), and a break-even line: compile build − cached build = the compile time of the
robot's libraries, divided by the saving per warm solve (VM − compiled, and VM dense −
compiled, VM dense being what ``formulation="auto"`` gave below 10 segments before)
= solves to amortise it.

Progress (with the elapsed time) goes to stderr; the tables, the machine load
(``uptime``) before and after and the total wall time to stdout. Measured on the shared
2-core machine (load 3.1-3.7, under ``nice -n 5``): a full run took 162 s and 214 s,
``--quick`` 108 s; about 25 s of each task is the compile into a fresh cache.
"""

from __future__ import annotations

import itertools
import os
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np
from _common import ROOT, checkout, dense_worst_ratio, run_worker, uptime

#: main before this session (no compiled node derivatives, 5-3-5 "auto" = dense < 10 segments)
BEFORE = "2be4e7b"
TASKS = ("pick_and_place", "pick_and_place_fast")
#: constructor options of each version; "VM" and "compiled" solve the same (lifted) NLP,
#: "VM, dense" is what this checkout's formulation="auto" picks with compiled=False
VERSIONS = {
    "before": {},
    "VM, dense": {"compiled": False, "formulation": "dense"},
    "VM": {"compiled": False, "formulation": "lifted"},
    "compiled": {"compiled": True, "formulation": "lifted"},
}
FULL, QUICK = {"caps": 9, "points": 21}, {"caps": 7, "points": 7}


def ruckig_chain_time(waypoints: np.ndarray, limits) -> float | None:
    """Sum of Ruckig's time-synchronised rest-to-rest durations per segment."""
    try:
        import ruckig
    except ImportError:
        return None
    dof = waypoints.shape[1]
    total = 0.0
    for start, goal in itertools.pairwise(waypoints):
        inp = ruckig.InputParameter(dof)
        inp.current_position, inp.target_position = list(start), list(goal)
        inp.current_velocity = inp.current_acceleration = [0.0] * dof
        inp.target_velocity = inp.target_acceleration = [0.0] * dof
        inp.max_velocity = list(limits.velocity)
        inp.max_acceleration = list(limits.acceleration)
        inp.max_jerk = list(limits.jerk)
        trajectory = ruckig.Trajectory(dof)
        result = ruckig.Ruckig(dof).calculate(inp, trajectory)
        if result not in (ruckig.Result.Working, ruckig.Result.Finished):
            raise RuntimeError(f"ruckig failed: {result}")
        total += trajectory.duration
    return total


class _TimedSolver:
    """``problem._solver`` with the wall time of its calls summed (the IPOPT part)."""

    def __init__(self, solver):
        self._solver, self.seconds = solver, 0.0

    def __call__(self, *args, **kwargs):
        start = time.perf_counter()
        try:
            return self._solver(*args, **kwargs)
        finally:
            self.seconds += time.perf_counter() - start

    def __getattr__(self, name):
        return getattr(self._solver, name)


def _problem(task_name: str, options: dict):
    """(problem, build s): the task's problem with the extra constructor ``options``,
    its solver included (made lazily at the first solve since df30906)."""
    from studies.tasks import load_task

    task = load_task(task_name)
    start = time.perf_counter()
    problem = task.problem(**options)
    getattr(problem, "build_solver", lambda: None)()
    return problem, time.perf_counter() - start


def _compile_build(task: str):
    """Worker: one ``compiled=True`` build (run it in an empty cache to time the compile)."""
    _, build_s = _problem(task, VERSIONS["compiled"])
    yield {"build_s": build_s}


def _measure(task: str, label: str, caps: int, points: int, started: float):
    """Worker: the optimiser of this process's tree on ``task``; yields one row."""
    import planning
    from optim import pareto_front

    def progress(message):
        print(f"[{time.time() - started:6.1f} s] {task} {label}: {message}", file=sys.stderr,
              flush=True)  # fmt: skip

    problem, build_s = _problem(task, VERSIONS[label])
    progress(f"built in {build_s:.2f} s ({problem.formulation}); cold T_min solve ...")
    timer = problem._solver = _TimedSolver(problem._solver)
    fastest, cheapest = problem.single_objective_optima()
    if not (fastest.success and cheapest.success):
        raise RuntimeError(f"{task} {label}: optima failed: {fastest.message}; {cheapest.message}")
    t_min, t_emin = fastest.total_time_s, cheapest.total_time_s
    progress(f"T_min {t_min:.4f} s in {fastest.solve_time_s:.2f} s; {caps} warm ε solves ...")
    warm = []
    for cap in t_min + (t_emin - t_min) * np.linspace(0.0, 1.0, caps + 2)[1:-1]:
        timer.seconds, start = 0.0, time.perf_counter()
        solution = problem.solve_min_energy(cap, warm_start=fastest)
        warm.append((time.perf_counter() - start, timer.seconds, solution.iterations,
                     solution.success,
                     solution.energy_N2m2s if solution.success else np.nan))  # fmt: skip
    solve_s, ipopt_s, iterations, ok, energies = map(list, zip(*warm, strict=True))
    row = {"task": task, "label": label, "formulation": problem.formulation,
           "build_s": build_s, "cold_s": fastest.solve_time_s,
           "cold_iter": fastest.iterations, "T_min_s": t_min, "T_Emin_s": t_emin,
           "warm_s": float(np.median(solve_s)), "warm_ipopt_s": float(np.median(ipopt_s)),
           "warm_iter": float(np.median(iterations)), "warm_ok": int(sum(ok)),
           "energies": {"caps": energies}}  # fmt: skip
    worst_dense = worst_torque = 0.0
    for method in ("epsilon", "weighted"):
        progress(f"{points}-point {method} front ...")
        start = time.perf_counter()
        front = pareto_front(problem, points=points, method=method)
        row[f"{method}_s"] = time.perf_counter() - start
        row[f"{method}_ok"] = int(front["success"].sum())
        row["energies"][method] = front["energy_N2m2s"].where(front["success"]).tolist()
        columns = [f"duration_{i}_s" for i in range(problem.n_var)]
        for durations in front.loc[front["success"], columns].to_numpy():
            trajectory = problem.trajectory(durations)
            worst_dense = max(worst_dense, dense_worst_ratio(trajectory, problem.limits))
        worst_torque = max(worst_torque, float(front.loc[front["success"],
                                                         "peak_torque_ratio"].max()))  # fmt: skip
    row |= {"worst_dense": worst_dense, "worst_torque": worst_torque}
    if label == "VM":
        row["t_stop_and_go"] = planning.joint_stop_and_go(problem.waypoints,
                                                          problem.limits).duration  # fmt: skip
        row["t_ruckig"] = ruckig_chain_time(problem.waypoints, problem.limits)
        row["front_T"] = (t_min, t_emin)
        row["front_E"] = (cheapest.energy_N2m2s, fastest.energy_N2m2s)
    progress("done")
    yield row


def max_rel_difference(a: dict, b: dict) -> float:
    """Largest |x_a − x_b| / |x_b| over T_min and every energy of two rows (inf: the
    successes differ)."""
    x = np.concatenate([[a["T_min_s"]], *(a["energies"][k] for k in sorted(a["energies"]))])
    y = np.concatenate([[b["T_min_s"]], *(b["energies"][k] for k in sorted(b["energies"]))])
    if x.shape != y.shape or not np.array_equal(np.isnan(x), np.isnan(y)):
        return float("inf")
    both = ~np.isnan(x)
    return float(np.max(np.abs(x[both] - y[both]) / np.abs(y[both]), initial=0.0))


def _tables(rows: list[dict], compile_rows: dict, points: int, caps: int) -> str:
    by_task: dict[str, dict[str, dict]] = {}
    for r in rows:
        by_task.setdefault(r["task"], {})[r["label"]] = r
    out = [
        f"| task | version (NLP) | build s | cold T_min solve s (iter) | warm ε solve s/point, "
        f"median of {caps} (iter) | of it IPOPT s | {points}-pt ε front s | {points}-pt "
        "weighted front s | worst dense 2 ms ratio (v, a, j) | worst torque ratio | max "
        "rel. diff vs VM (T_min, E) | vs before |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        vm, before = by_task[r["task"]]["VM"], by_task[r["task"]]["before"]
        diff = " | ".join("–" if r is other else
                          f"{max_rel_difference(r, other):.1e}".replace("0.0e+00", "0")
                          for other in (vm, before))  # fmt: skip
        out.append(
            f"| {r['task']} | {r['label']} ({r['formulation']}) | {r['build_s']:.3f} "
            f"| {r['cold_s']:.3f} ({r['cold_iter']}) | {r['warm_s']:.3f} "
            f"({r['warm_iter']:.0f}, {r['warm_ok']} ok) | {r['warm_ipopt_s']:.3f} "
            f"| {r['epsilon_s']:.2f} ({r['epsilon_ok']} ok) "
            f"| {r['weighted_s']:.2f} ({r['weighted_ok']} ok) | {r['worst_dense']:.9f} "
            f"| {r['worst_torque']:.9f} | {diff} |"
        )
    out += ["", "| task | compile build s (fresh cache) | cached build s | compile s | saving "
            "s/warm ε solve vs VM | break-even, warm solves | saving vs VM, dense | "
            "break-even |", "|---|---:|---:|---:|---:|---:|---:|---:|"]  # fmt: skip
    for task, v in by_task.items():
        first, cached = compile_rows[task], v["compiled"]["build_s"]
        compile_s = first["build_s"] - cached
        cells = []
        for label in ("VM", "VM, dense"):
            saving = v[label]["warm_s"] - v["compiled"]["warm_s"]
            even = f"{compile_s / saving:.0f}" if saving > 0 else "never (no saving)"
            cells.append(f"{saving:.3f} | {even}")
        out.append(f"| {task} | {first['build_s']:.1f} ({first['libraries']} libraries) "
                   f"| {cached:.2f} | {compile_s:.1f} | {' | '.join(cells)} |")  # fmt: skip
    out += ["", "| task | T_min 5-3-5 s | rest-to-rest chain, Ruckig s | saving | "
            "straight-line stop-and-go s | front T range s | front E range (N·m)²·s |",
            "|---|---|---|---|---|---|---|"]  # fmt: skip
    for task, v in by_task.items():
        r = v["VM"]
        ruck = "n/a" if r["t_ruckig"] is None else f"{r['t_ruckig']:.4f}"
        saving = "n/a" if r["t_ruckig"] is None else f"{1 - r['T_min_s'] / r['t_ruckig']:.1%}"
        out.append(
            f"| {task} | {r['T_min_s']:.4f} | {ruck} | {saving} | {r['t_stop_and_go']:.4f} "
            f"| {r['front_T'][0]:.3f}–{r['front_T'][1]:.3f} "
            f"| {r['front_E'][0]:.4g}–{r['front_E'][1]:.4g} |"
        )
    return "\n".join(out)


def main(argv: list[str] | None = None) -> None:
    sys.path.insert(0, str(ROOT))
    from studies._cli import int_at_least, make_parser, task_spec

    parser = make_parser("python benchmarks/bench_optim.py", __doc__)
    parser.add_argument("--tasks", nargs="+", type=task_spec, default=list(TASKS),
                        help="task names or TOML files")  # fmt: skip
    parser.add_argument("--before", default=BEFORE, help="git revision of the 'before' version")
    parser.add_argument("--quick", action="store_true",
                        help=f"{QUICK['caps']} caps, {QUICK['points']}-point fronts")  # fmt: skip
    parser.add_argument("--caps", type=int_at_least(1), help=f"warm ε caps (default: "
                        f"{FULL['caps']}, --quick {QUICK['caps']})")  # fmt: skip
    parser.add_argument("--points", type=int_at_least(2), help=f"points per front (default: "
                        f"{FULL['points']}, --quick {QUICK['points']})")  # fmt: skip
    args = parser.parse_args(argv)
    sizes = QUICK if args.quick else FULL
    caps, points = args.caps or sizes["caps"], args.points or sizes["points"]
    started = time.time()
    print(f"load before: {uptime()}", flush=True)
    tasks = [str(Path(t).resolve()) if Path(t).exists() else t for t in args.tasks]
    common = {"caps": caps, "points": points, "started": started}
    rows, compile_rows = [], {}
    with checkout(args.before) as old_tree:
        for task in tasks:
            for label in ("before", "VM, dense", "VM"):
                tree = old_tree if label == "before" else ROOT
                rows += run_worker(tree, _measure, task=task, label=label, **common)
            with tempfile.TemporaryDirectory(prefix="bench_optim_cache_") as cache:
                env = {"TIME_ENERGY_CACHE_DIR": cache}
                (compile_rows[task],) = run_worker(ROOT, _compile_build, env=env, task=task)
                compile_rows[task]["libraries"] = len(list(Path(cache).glob("*.so")))
                print(f"[{time.time() - started:6.1f} s] {task}: compile build "
                      f"{compile_rows[task]['build_s']:.1f} s into a fresh cache",
                      file=sys.stderr, flush=True)  # fmt: skip
                rows += run_worker(ROOT, _measure, env=env, task=task, label="compiled",
                                   **common)  # fmt: skip
    print(f"\nbefore = {args.before} (temporary worktree), VM = this checkout with "
          "compiled=False, compiled = compiled=True with the libraries cached; warm ε solves "
          "start from the minimum-time optimum; IPOPT s = wall time inside the solver calls "
          "of the solve (the rest is the verification)\n")  # fmt: skip
    print(_tables(rows, compile_rows, points, caps))
    print(f"\nload after: {uptime()}")
    print(f"wall time: {time.time() - started:.0f} s")


if __name__ == "__main__":
    main()
