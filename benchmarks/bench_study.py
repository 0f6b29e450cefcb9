"""Benchmark of the studies: chained vs nearest-anchor fronts, 1 vs 2 workers, NSGA-II.

Run: ``python benchmarks/bench_study.py [--quick] [--points 21] [--tasks ...]
[--sweep-tasks ...] [--generations 1000] [--population 100]
[--nsga-tasks pick_and_place random_1 random_2] [--skip-nsga2] [--only-nsga2]
[--cover [--dense 301] [--most 60]] [--nsga-cache DIR]``

How long it takes on the 2-core machine: the full run 193 s at load average 1.0–1.2
with compiled derivatives (fronts 69 s, the sweeps 58 s, NSGA-II and six framework
fronts 65 s); earlier, at load 4–7 and not compiled, 11 min, ``--quick`` 72 s. Every
section prints its elapsed time and shows a progress bar (stderr); the total is printed
at the end.

* Fronts (per task, serially in this process): build, the two single-objective
  optima (the anchors, timed apart), then both methods × ``points`` as the chains of
  :func:`optim.pareto.front_chains` (each point warm from the previous converged one,
  what :func:`optim.pareto_front` does) against the peer in the same run: every point
  warm-started from the nearer anchor (:func:`optim.pareto.solve_point` with its
  default warm start, the rule before the chains). Wall time and IPOPT iterations
  per point of each.
* Sweeps: :func:`studies.sweep.run_sweep` (both methods) with 1 worker (serial in
  this process) and 2 local worker processes into fresh temporary folders, once on the
  first front task alone and once on all ``--sweep-tasks``; speed-up, the CPU seconds
  of all processes (work the parallel run duplicates, and what a loaded machine
  takes from the wall-clock ratio) and whether the rows are identical (every column
  but the wall-clock ones).
* NSGA-II comparison (studies.compare_nsga2), torque limits on: per task
  (``pick_and_place`` and the held-out ``random_1``, ``random_2``), NSGA-II once, the
  framework at ``points`` and twice that, with the adaptive (default), even and
  bisection ε caps (``pareto_front(spacing=...)``); NSGA-II's final population is put
  through the framework's own dense check of every limit. ``--nsga-cache DIR`` keeps
  NSGA-II's final population and wall time there and reuses them (it is the slow part).
* Coverage (``--cover``, alone): per ``--nsga-tasks`` task, a ``--dense``-point even ε
  front (each point verified), the bound of :func:`optim.front_hypervolume_bound` on the
  hypervolume any k points of that front reach (upper) and the best k of its points
  (lower), as fractions of NSGA-II's; then the default front (adaptive ε caps) from a
  fresh problem, cold start included, at the first k the bound allows and upward, until
  its hypervolume passes NSGA-II's: the fewest default points that do, and in what
  fraction of NSGA-II's time. On ``pick_and_place_fast`` (load 5-8): NSGA-II 329 s wall,
  126 s CPU; the 301-point dense front 140 s wall, 58 s CPU; each default front 13-28 s
  wall, 7-11 s CPU.

Prints markdown tables (wall-clock on this machine; other jobs may share it, so the
``uptime`` load average is printed with every table).
"""

from __future__ import annotations

import os
import resource
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd
from tqdm.auto import tqdm

from optim import front_hypervolume_bound, hypervolume_2d, non_dominated_mask, pareto_front
from optim.pareto import SPACINGS, epsilon_anchors, solve_point, sweep_parameters
from studies import compare_nsga2
from studies._cli import int_at_least, make_parser, positive_int, task_spec
from studies._common import build_problem, fronts_with_progress
from studies.sweep import run_sweep
from studies.tasks import load_task

SWEEP_TASKS = ("pick_and_place", "pick_and_place_fast", "paper_joints123", "long_path")
FRONT_TASKS = ("pick_and_place", "pick_and_place_fast", "paper_joints123", "long_path",
               "kr16_2_pick_and_place")  # fmt: skip
CLOCKS = ("wall_time_s", "solve_time_s")
METHODS = ("weighted", "epsilon")
#: the shipped cycle and the held-out tasks of benchmarks/bench_optimum.py
NSGA_TASKS = ("pick_and_place", "random_1", "random_2")


def _load() -> str:
    one, five, fifteen = os.getloadavg()
    return f"load average {one:.2f}, {five:.2f}, {fifteen:.2f} on {os.cpu_count()} cores"


def _chained(problem, name: str, points: int, anchors) -> pd.DataFrame:
    """What ``optim.pareto_front`` does (the chains), with a progress bar."""
    frames = fronts_with_progress(problem, points, METHODS, f"{name} chained")
    return pd.concat(frames, ignore_index=True)


def _nearest(problem, name: str, points: int, anchors) -> pd.DataFrame:
    """The peer: every point warm-started from the nearer anchor."""
    parameters = [(m, p) for m in METHODS for p in sweep_parameters(m, points)]
    bar = tqdm(parameters, desc=f"{name} nearest anchor", unit="pt", leave=False)
    return pd.DataFrame([solve_point(problem, m, p, anchors=anchors) for m, p in bar])


def bench_fronts(tasks, points: int) -> None:
    print(f"\n### {points}-point fronts × both methods, serial: chained vs nearest anchor\n")
    print(f"({_load()})\n")
    print(
        "| task | segments | build [s] | anchors [s] | chained [s] | nearest [s] "
        "| time ratio | iterations/pt chained | nearest | iteration ratio | failed |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")  # fmt: skip
    for name in tasks:
        task = load_task(name)
        t0 = time.perf_counter()
        problem = build_problem(task)
        build = time.perf_counter() - t0
        t0 = time.perf_counter()
        anchors = epsilon_anchors(problem)
        anchor_time = time.perf_counter() - t0
        walls, iterations, failed = {}, {}, 0
        for label, solve in (("chained", _chained), ("nearest", _nearest)):
            t0 = time.perf_counter()
            frame = solve(problem, name, points, anchors)
            walls[label] = time.perf_counter() - t0
            iterations[label] = frame["iterations"].mean()
            failed += int((~frame["success"].astype(bool)).sum())
        print(f"| {name} | {task.n_segments} | {build:.2f} | {anchor_time:.2f} "
              f"| {walls['chained']:.2f} | {walls['nearest']:.2f} "
              f"| {walls['chained'] / walls['nearest']:.2f} | {iterations['chained']:.1f} "
              f"| {iterations['nearest']:.1f} "
              f"| {iterations['chained'] / iterations['nearest']:.2f} | {failed} |",
              flush=True)  # fmt: skip


def _cpu_s() -> float:
    """CPU seconds of this process and of its finished (joined) worker processes."""
    own, children = (resource.getrusage(w) for w in (resource.RUSAGE_SELF,
                                                      resource.RUSAGE_CHILDREN))  # fmt: skip
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def _identical(a: pd.DataFrame, b: pd.DataFrame) -> bool:
    columns = [c for c in a.columns if c not in CLOCKS]
    try:
        pd.testing.assert_frame_equal(a[columns], b[columns], check_exact=True)
    except (AssertionError, KeyError):
        return False
    return True


def bench_sweep(tasks, points: int) -> None:
    print(f"\n### sweep of {', '.join(tasks)} × both methods × {points} points\n")
    print(f"({_load()})\n")
    print(
        "| workers | points | wall [s] | speed-up | CPU, all processes [s] "
        "| rows identical to 1 worker | failed |"
    )
    print("|---:|---:|---:|---:|---:|---|---:|")  # fmt: skip
    serial = None
    for workers in (1, 2):
        with tempfile.TemporaryDirectory() as out:
            cpu0, t0 = _cpu_s(), time.perf_counter()
            frame = run_sweep(tasks, points=points, out=Path(out), workers=workers)
            wall, cpu = time.perf_counter() - t0, _cpu_s() - cpu0
        failed = int((~frame["success"].astype(bool)).sum())
        if serial is None:
            serial = (frame, wall)
            speedup, same = "1", "—"
        else:
            speedup = f"{serial[1] / wall:.2f}"
            same = "yes" if _identical(serial[0], frame) else "**no**"
        print(f"| {workers} | {len(frame)} | {wall:.1f} | {speedup} | {cpu:.1f} | {same} "
              f"| {failed} |", flush=True)  # fmt: skip


def _task(name: str):
    """A shipped task, or ``random_<seed>``: the held-out :func:`studies.families.random_task`
    (the tasks of benchmarks/bench_optimum.py)."""
    from studies.families import random_task

    return random_task(int(name.split("_")[1])) if name.startswith("random_") else load_task(name)


def _nsga2_run(task, generations: int, population: int, cache: Path | None):
    """:func:`studies.compare_nsga2.run_nsga2` on ``task``: (F, X, wall s), from
    ``cache``/nsga2_<task>_<generations>x<population>.npz when there (written after a run)."""
    path = cache / f"nsga2_{task.name}_{generations}x{population}.npz" if cache else None
    if path is not None and path.exists():
        saved = np.load(path)
        print(f"<!-- {task.name}: NSGA-II from {path} (its wall time then: "
              f"{float(saved['wall']):.1f} s at {saved['load']}) -->", flush=True)  # fmt: skip
        return saved["F"], saved["X"], float(saved["wall"])
    print(f"<!-- {task.name}: NSGA-II start, {_load()} -->", flush=True)
    F, X, wall = compare_nsga2.run_nsga2(compare_nsga2.nsga2_problem(task), generations,
                                         population)  # fmt: skip
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez(path, F=F, X=X, wall=wall, load=np.array(os.getloadavg()))
    return F, X, wall


def bench_nsga2(tasks, generations: int, population: int, points: int,
                cache: Path | None = None) -> None:  # fmt: skip
    """Per task, NSGA-II once; the framework at ``points`` and twice that, with each ε
    placement (adaptive, the default, even and bisection), each from a fresh problem
    (build and the cold anchors included in its wall time). NSGA-II's points are put
    through the framework's own dense check (compare_nsga2.dense_feasible)."""
    print(f"\n### NSGA-II ({generations} generations × {population}) vs framework, torque "
          "limits on\n")  # fmt: skip
    print("| task | framework points | ε caps | HV framework | HV NSGA-II | HV ratio "
          "| wall framework [s] | wall NSGA-II [s] | wall ratio | NSGA-II feasible nodes/dense "
          "| NSGA-II E above front (median) |")  # fmt: skip
    print("|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    for name in tasks:
        task = _task(name)
        nsga2 = _nsga2_run(task, generations, population, cache)
        for n_points in sorted({points, 2 * points}):
            for spacing in SPACINGS:
                with tempfile.TemporaryDirectory() as out:
                    n = compare_nsga2.compare(task, generations, population, n_points,
                                              ("epsilon",), Path(out), spacing=spacing,
                                              nsga2=nsga2)  # fmt: skip
                print(f"| {name} | {n_points} | {spacing} | {n['hv_framework']:.6g} "
                      f"| {n['hv_nsga2']:.6g} | {n['hv_ratio']:.4f} "
                      f"| {n['wall_framework_s']:.2f} | {n['wall_nsga2_s']:.2f} "
                      f"| {n['wall_ratio']:.3f} "
                      f"| {n['nsga2_feasible_at_nodes']}/{n['nsga2_feasible_dense']} "
                      f"| {n['nsga2_energy_excess_median_pct']:.3f} % |", flush=True)  # fmt: skip
        print(f"<!-- {name}: done, {_load()} -->", flush=True)


def _bound_table(problem, name: str, nd_nsga: np.ndarray, dense: int, points: int, most: int,
                 cache: Path | None):  # fmt: skip
    """The dense ε front's bounds on k points against NSGA-II's hypervolume: the smallest
    k whose (monotone, rigorous) upper bound passes it, or None. The dense front is kept
    in ``cache`` (a CSV, reused when there) when given."""
    path = cache / f"dense_{name}_{dense}.csv" if cache else None
    t0, c0 = time.perf_counter(), time.process_time()
    if path is not None and path.exists():
        good, made = pd.read_csv(path), f"read from {path}"
    else:
        frame = pareto_front(problem, dense, "epsilon", spacing="hypervolume")
        good = frame[frame["success"].astype(bool)][["total_time_s", "energy_N2m2s"]]
        if path is not None:
            good.to_csv(path, index=False)
        made = f"{time.perf_counter() - t0:.1f} s wall, {time.process_time() - c0:.1f} s CPU"
    T, E = good["total_time_s"].to_numpy(), good["energy_N2m2s"].to_numpy()
    nd = np.column_stack([T, E])[non_dominated_mask(T, E)]
    reference = compare_nsga2.reference_point(nd, nd_nsga)
    hv_nsga = hypervolume_2d(nd_nsga, reference)
    print(f"dense front (bisection of the largest gaps): {len(good)}/{dense} verified points, "
          f"{made}; "
          f"all of them reach {hypervolume_2d(nd, reference) / hv_nsga:.5f} of NSGA-II's "
          f"hypervolume {hv_nsga:.6g} ({_load()})\n")  # fmt: skip
    print("| k | best k of the dense points (lower) | any k front points (upper bound) "
          "| upper bound if the front is convex (8 steps a bracket) |")  # fmt: skip
    print("|---:|---:|---:|---:|")
    first = None
    for k in range(points, most + 1):
        bound = front_hypervolume_bound(T, E, reference, k)
        try:
            tight = front_hypervolume_bound(T, E, reference, k, convex=True, subdivisions=8)
            convex = f"{tight.upper / hv_nsga:.5f}"
        except ValueError as exc:
            convex = f"sample not convex: {exc}"
        print(f"| {k} | {bound.lower / hv_nsga:.5f} | {bound.upper / hv_nsga:.5f} | {convex} |",
              flush=True)  # fmt: skip
        if first is None and bound.upper > hv_nsga:
            first = k
        if bound.lower > hv_nsga * 1.002:
            break
    return first


def _default_front_hv(task, points: int, nd_nsga: np.ndarray) -> tuple[float, float, float]:
    """(hypervolume / NSGA-II's, wall s, CPU s) of the default ε front from a fresh
    problem, build and cold anchors included (what :func:`studies.compare_nsga2.compare`
    times; the reference point as there, of the union of both fronts)."""
    t0, c0 = time.perf_counter(), time.process_time()
    front = pareto_front(build_problem(task), points, "epsilon")
    seconds, cpu = time.perf_counter() - t0, time.process_time() - c0
    good = front[front["on_front"].astype(bool)]
    ours = good[["total_time_s", "energy_N2m2s"]].to_numpy()
    reference = compare_nsga2.reference_point(ours, nd_nsga)
    return hypervolume_2d(ours, reference) / hypervolume_2d(nd_nsga, reference), seconds, cpu


def bench_cover(tasks, generations: int, population: int, points: int, dense: int,
                most: int, cache: Path | None) -> None:  # fmt: skip
    """Per task: how many front points can beat NSGA-II's hypervolume (the bound of
    :func:`optim._hv_bound.front_hypervolume_bound` on a ``dense``-point even ε front,
    hypervolumes as fractions of NSGA-II's), then the default front (adaptive ε caps)
    from the first k the bound allows upward, each from a fresh problem with the cold
    start (:func:`studies.compare_nsga2.compare`), until one beats NSGA-II's hypervolume
    in at most a tenth of its time."""
    print(f"\n### How many points cover the front: bound and default fronts vs NSGA-II "
          f"({generations} × {population}), torque limits on\n")  # fmt: skip
    for name in tasks:
        task = _task(name)
        F, X, wall = _nsga2_run(task, generations, population, cache)
        problem = build_problem(task)
        F = F[compare_nsga2.dense_feasible(problem, X)] if len(F) else F
        nd_nsga = F[non_dominated_mask(F[:, 0], F[:, 1])]
        print(f"\n#### {name}\n")
        first = _bound_table(problem, name, nd_nsga, dense, points, most, cache)
        if first is None:
            print(f"\nno k ≤ {most} can beat NSGA-II's hypervolume on this front")
            continue
        print("\n| points | HV ratio | wall framework [s] | CPU framework [s] "
              f"| wall ratio (NSGA-II {wall:.1f} s) |")  # fmt: skip
        print("|---:|---:|---:|---:|---:|")
        for n_points in range(first, most + 1):
            hv, seconds, cpu = _default_front_hv(task, n_points, nd_nsga)
            print(f"| {n_points} | {hv:.5f} | {seconds:.2f} | {cpu:.2f} | {seconds / wall:.3f} |",
                  flush=True)  # fmt: skip
            if hv > 1.0:
                break
        print(f"<!-- {name}: done, {_load()} -->", flush=True)


def main(argv: list[str] | None = None) -> None:
    parser = make_parser("python benchmarks/bench_study.py", __doc__)
    parser.add_argument(
        "--quick",
        action="store_true",
        help="routine run: pick_and_place only, 7 points, the sweep on pick_and_place and "
        "paper_joints123, NSGA-II 100 generations × 20 (overrides the options below)",
    )
    parser.add_argument("--points", type=int_at_least(2), default=21, help="points per front")
    parser.add_argument(
        "--tasks", nargs="+", type=task_spec, default=list(FRONT_TASKS), help="front tasks"
    )
    parser.add_argument(
        "--sweep-tasks", nargs="+", type=task_spec, default=list(SWEEP_TASKS),
        help="tasks of the multi-task sweep",
    )  # fmt: skip
    parser.add_argument(
        "--generations", type=positive_int, default=1000, help="NSGA-II generations"
    )
    parser.add_argument(
        "--population", type=int_at_least(2), default=100, help="NSGA-II population"
    )
    parser.add_argument(
        "--nsga-tasks", nargs="+", default=list(NSGA_TASKS),
        help="NSGA-II tasks (random_<seed>: studies.families.random_task)",
    )  # fmt: skip
    parser.add_argument("--skip-nsga2", action="store_true", help="skip the NSGA-II comparison")
    parser.add_argument("--only-nsga2", action="store_true", help="only the NSGA-II comparison")
    parser.add_argument(
        "--cover", action="store_true",
        help="only the coverage section: the hypervolume bound of k points on a dense ε "
        "front and the fewest default-front points that beat NSGA-II (--nsga-tasks)",
    )  # fmt: skip
    parser.add_argument("--dense", type=int_at_least(3), default=301,
                        help="points of the dense even ε front of --cover")  # fmt: skip
    parser.add_argument("--most", type=int_at_least(2), default=60,
                        help="the most front points --cover tries")  # fmt: skip
    parser.add_argument(
        "--nsga-cache", type=Path, default=None,
        help="folder for NSGA-II's results (reused when there, written otherwise) "
        "(default: none, NSGA-II runs and nothing is kept)",
    )  # fmt: skip
    args = parser.parse_args(argv)
    if args.quick:
        args.points, args.tasks = 7, ["pick_and_place"]
        args.sweep_tasks = ["pick_and_place", "paper_joints123"]
        args.generations, args.population = 100, 20
        args.nsga_tasks = ["pick_and_place"]
    start = time.perf_counter()
    sections = [
        ("fronts", lambda: bench_fronts(args.tasks, args.points)),
        ("one-task sweep", lambda: bench_sweep(args.tasks[:1], args.points)),
        ("multi-task sweep", lambda: bench_sweep(args.sweep_tasks, args.points)),
    ]
    if args.only_nsga2 or args.cover:
        sections = []
    if not (args.skip_nsga2 or args.cover):
        sections.append(("NSGA-II", lambda: bench_nsga2(args.nsga_tasks, args.generations,
                                                        args.population, args.points,
                                                        args.nsga_cache)))  # fmt: skip
    if args.cover:
        sections.append(("cover", lambda: bench_cover(args.nsga_tasks, args.generations,
                                                      args.population, args.points, args.dense,
                                                      args.most, args.nsga_cache)))  # fmt: skip
    mode = "quick" if args.quick else "full"
    print(f"bench_study ({mode}): {len(sections)} sections; {_load()}", flush=True)
    for name, run in sections:
        t0 = time.perf_counter()
        run()
        print(f"\n({name}: {time.perf_counter() - t0:.0f} s; "
              f"{time.perf_counter() - start:.0f} s so far)", flush=True)  # fmt: skip
    print(f"\nbench_study ({mode}) took {time.perf_counter() - start:.0f} s; {_load()}")


if __name__ == "__main__":
    main()
