"""Long paths: build, minimum time and a warm solve against the waypoint count, three versions.

Run: ``python benchmarks/bench_long_path.py [--quick] [--waypoints 8 50 200] [--before REF]``.

Three versions, each in its own worker process, one after the other on the same machine:
**before** (``--before REF``, default the commit before issue 13's long-path work,
checked out into a temporary ``git worktree``), **VM** (this checkout,
``compiled=False``: CasADi's virtual machine) and **compiled** (this checkout,
``compiled=True``; both ``formulation="lifted"``, so that they solve the same NLP
at every waypoint count, and must agree to the bit; its node functions compiled into
a fresh temporary cache, ``TIME_ENERGY_CACHE_DIR``, by a warm-up build first, so the
timed builds load them).
Each builds the 5-3-5 :class:`optim.TimeEnergyProblem` of the RB08A3 (nominal limits,
torque limits on) through a seeded random walk of each waypoint count, and measures:

* the build (s, wall and CPU of the worker);
* the cold minimum-time solve (``solve_min_time``, with its torque refinement rounds);
* a warm solve: the ε point T ≤ 1.02 T_min, started from the minimum-time solution;
* for both solves, IPOPT's iterations and, from ``solver.stats()`` of the last IPOPT
  call, the share of its function-evaluation time spent in the Hessian
  (``t_wall_nlp_hess_l``) and in the constraint Jacobian (``t_wall_nlp_jac_g``).

The random walk (seed ``--seed``) starts at the first waypoint of the ``long_path`` task
and steps every joint by U(-0.35, 0.35) rad, clipped to the middle 80 % of its range,
like ``long_path``'s tour. A solve that exceeds ``--max-solve-s`` (IPOPT's
``max_wall_time``) is reported as such. Progress goes to stderr; the markdown table,
the machine load (``uptime``) before and after, and the wall time go to stdout (the
2-core machine is shared). ``--quick`` (three versions, 23 s of it the compile) took
123 s on 2 shared cores (load 3.0-4.6); ``--waypoints 8 50 200 --max-solve-s 150``
(before and VM only, earlier) took 481 s (load 4.6-6.6), most of it the old build and
solve at 200 waypoints.
"""

from __future__ import annotations

import os
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np
from _common import ROOT, checkout, run_worker, uptime

# the last commit before the long-path work of issue 13 (lifted NLP expanded to one SX
# graph, CasADi's own Jacobian of it)
BEFORE = "08cf954"
FULL = (8, 25, 50, 100, 200)
QUICK = (8, 25, 50)


def random_walk(first: np.ndarray, position_limits: np.ndarray, n: int, seed: int):
    """(n, dof) joint waypoints, rad: a seeded walk from ``first`` inside the limits."""
    lo, hi = position_limits[:, 0], position_limits[:, 1]
    mid, half = (lo + hi) / 2.0, (hi - lo) / 2.0
    steps = np.random.default_rng(seed).uniform(-0.35, 0.35, (n - 1, first.size))
    out = [np.asarray(first, float)]
    for step in steps:  # n ≤ a few hundred rows: a loop is fine here
        out.append(np.clip(out[-1] + step, mid - 0.8 * half, mid + 0.8 * half))
    return np.array(out)


def _ipopt_shares(problem, keys=("_solver",)) -> dict:
    """Function-evaluation time (s) and the Hessian's and Jacobian's shares of it, from
    the last call of each of the problem's solvers named in ``keys`` that has run (a
    cold solve now runs the cold and the lexicographic stage-2 solvers, not
    ``_solver``); {} when none has."""
    totals: dict[str, float] = {}
    for key in keys:
        try:
            stats = problem.__dict__[key].stats()
        except (KeyError, RuntimeError):  # not made, or not called yet
            continue
        for name, value in stats.items():
            if name.startswith("t_wall_nlp"):
                totals[name] = totals.get(name, 0.0) + float(value)
    total = sum(totals.values())
    if total <= 0:
        return {}
    return {  # shares of the function-evaluation time (CasADi reports no IPOPT total)
        "functions_s": total,
        "hess_share": totals.get("t_wall_nlp_hess_l", 0.0) / total,
        "jac_share": totals.get("t_wall_nlp_jac_g", 0.0) / total,
    }


def _timed(fn):
    t0, c0 = time.perf_counter(), time.process_time()
    result = fn()
    return result, time.perf_counter() - t0, time.process_time() - c0


def _problem(task, waypoints, max_solve_s, compiled):
    """The task's problem through ``waypoints``; ``compiled`` None: neither it nor the
    formulation is passed (the version's defaults), else the lifted NLP (the one with
    compiled derivatives, whatever the waypoint count)."""
    import optim

    options = {} if compiled is None else {"compiled": compiled, "formulation": "lifted"}
    problem = optim.TimeEnergyProblem(
        task.robot, waypoints, task.limits, torque_limits=True,
        ipopt_options={"max_wall_time": max_solve_s}, **task.boundary_kwargs(), **options,
    )  # fmt: skip
    getattr(problem, "build_solver", lambda: None)()  # the solver is lazy since df30906
    return problem


def _warm_up(seed: int):
    """Build a 4-waypoint problem with ``compiled=True`` (compiles into the cache)."""
    from studies.tasks import load_task

    task = load_task("long_path")
    W = random_walk(task.waypoints_rad[0], task.limits.position, 4, seed)
    _, build_s, _ = _timed(lambda: _problem(task, W, 1.0, True))
    yield {"compile_build_s": build_s}


def _worker(counts: list[int], seed: int, max_solve_s: float, compiled: bool | None):
    """Measure the optimiser of the worker's tree; one row per waypoint count."""
    from studies.tasks import load_task

    task = load_task("long_path")
    for n in counts:
        W = random_walk(task.waypoints_rad[0], task.limits.position, n, seed)
        problem, build_s, build_cpu_s = _timed(lambda W=W: _problem(task, W, max_solve_s, compiled))
        row = {"waypoints": n, "build_s": build_s, "build_cpu_s": build_cpu_s,
               "formulation": problem.formulation}  # fmt: skip
        fastest, row["t_min_s"], row["t_min_cpu_s"] = _timed(problem.solve_min_time)
        row["t_min_iterations"] = fastest.iterations
        row["t_min_status"] = fastest.status
        row["T_min_s"] = fastest.total_time_s
        row["t_min_ipopt"] = _ipopt_shares(problem, ("_cold_solver", "_solver",
                                                     "_second_stage_solver"))  # fmt: skip
        if fastest.success:
            cap = 1.02 * fastest.total_time_s
            warm, row["warm_s"], row["warm_cpu_s"] = _timed(
                lambda p=problem, cap=cap, s=fastest: p.solve_min_energy(cap, warm_start=s)
            )
            row["warm_iterations"] = warm.iterations
            row["warm_status"] = warm.status
            row["warm_energy"] = warm.energy_N2m2s
            row["warm_ipopt"] = _ipopt_shares(problem)
        yield row


def _run_version(label: str, tree: Path, args, compiled, env=None) -> list[dict]:
    print(f"[{label}] {tree}: {' '.join(map(str, args.waypoints))} waypoints ...",
          file=sys.stderr, flush=True)  # fmt: skip

    def progress(row):
        print(f"[{label}] {row['waypoints']:4d} waypoints: build {row['build_s']:.1f} s, "
              f"T_min {row['t_min_s']:.1f} s ({row['t_min_status']}), "
              f"warm {row.get('warm_s', float('nan')):.1f} s", file=sys.stderr,
              flush=True)  # fmt: skip

    return run_worker(tree, _worker, env=env, on_row=progress, counts=args.waypoints,
                      seed=args.seed, max_solve_s=args.max_solve_s, compiled=compiled)  # fmt: skip


def _table(versions: list[list[dict]]) -> str:
    """One row per waypoint count; cells "before → VM → compiled"."""
    head = ("| waypoints | build s (before → VM → compiled) | T_min solve s | T_min iters | "
            "Hessian share | warm solve s | warm iters | T_min s (VM) | E same before/VM | "
            "compiled = VM (T_min, E) |\n"
            "|---:|---:|---:|---:|---:|---:|---:|---:|:---:|:---:|")  # fmt: skip
    lines = [head]
    by_n = [{r["waypoints"]: r for r in rows} for rows in versions]
    for n, vm in by_n[1].items():
        rows = [v.get(n, {}) for v in by_n]

        def cell(get, fmt="{:.2f}", rows=rows):
            return " → ".join("–" if (x := get(r)) is None else fmt.format(x) for r in rows)

        share = cell(lambda r: r.get("t_min_ipopt", {}).get("hess_share"), "{:.0%}")
        before, compiled = rows[0], rows[2]
        same = "–"
        if "warm_energy" in before and "warm_energy" in vm:
            same = "yes" if abs(before["warm_energy"] / vm["warm_energy"] - 1) < 1e-5 else "no"
        bits = "–"
        if compiled:
            keys = ("T_min_s", "warm_energy")
            bits = "exact" if all(compiled.get(k) == vm.get(k) for k in keys) else "DIFFERENT"
        lines.append(
            f"| {n} | {cell(lambda r: r.get('build_s'))} | {cell(lambda r: r.get('t_min_s'))} | "
            f"{cell(lambda r: r.get('t_min_iterations'), '{:d}')} | {share} | "
            f"{cell(lambda r: r.get('warm_s'))} | "
            f"{cell(lambda r: r.get('warm_iterations'), '{:d}')} | {vm['T_min_s']:.4f} | "
            f"{same} | {bits} |"
        )
    return "\n".join(lines)


def main(argv=None) -> None:
    sys.path.insert(0, str(ROOT))
    from studies._cli import int_at_least, make_parser, positive_float

    parser = make_parser("python benchmarks/bench_long_path.py", __doc__)
    parser.add_argument("--waypoints", type=int_at_least(4), nargs="+", default=list(FULL),
                        help="waypoint counts of the random walks")  # fmt: skip
    parser.add_argument("--quick", action="store_true",
                        help=f"only {', '.join(map(str, QUICK))} waypoints")  # fmt: skip
    parser.add_argument("--before", default=BEFORE, help="git revision to compare with")
    parser.add_argument("--seed", type=int, default=0, help="seed of the random walk")
    parser.add_argument("--max-solve-s", type=positive_float, default=300.0,
                        help="IPOPT max_wall_time of every solve, s")  # fmt: skip
    args = parser.parse_args(argv)
    if args.quick:
        args.waypoints = list(QUICK)
    start = time.perf_counter()
    print(f"load before: {uptime()}")
    with checkout(args.before) as old_root:
        before = _run_version(f"before {args.before}", old_root, args, None)
    vm = _run_version("VM", ROOT, args, False)
    with tempfile.TemporaryDirectory(prefix="bench_long_path_cache_") as cache:
        env = {"TIME_ENERGY_CACHE_DIR": cache}
        (warm,) = run_worker(ROOT, _warm_up, env=env, seed=args.seed)
        libraries = len(list(Path(cache).glob("*.so")))
        print(f"[compiled] warm-up build (compiles {libraries} libraries into {cache}): "
              f"{warm['compile_build_s']:.1f} s", file=sys.stderr, flush=True)  # fmt: skip
        compiled = _run_version("compiled", ROOT, args, True, env)
    print(f"\nRB08A3 random walk (seed {args.seed}), torque limits on; before = {args.before}, "
          "VM = this checkout with compiled=False, compiled = compiled=True, both lifted "
          f"(libraries compiled first: {warm['compile_build_s']:.1f} s for {libraries}); "
          "Hessian share = t_wall_nlp_hess_l / all t_wall_nlp_* of the last IPOPT call of "
          "the minimum-time solve.\n")  # fmt: skip
    print(_table([before, vm, compiled]))
    print(f"\nload after: {uptime()}")
    print(f"wall time: {time.perf_counter() - start:.0f} s")


if __name__ == "__main__":
    main()
