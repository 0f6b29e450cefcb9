"""How near the optimum the optimiser gets: lexicographic T_min, ε check, cold iterations.

Run: ``PYTHONPATH=. python benchmarks/bench_optimum.py [--tasks pick_and_place random_1 random_2]
[--families hybrid535 quintic septic] [--intervals 20] [--starts | --profile | --sliver N
[N ...] | --curve TASK FAMILY]``

For each task (``random_<seed>``: the held-out :func:`studies.families.random_task`) and
family it prints, in one run: the cold lexicographic minimum time
(:meth:`optim.TimeEnergyProblem.solve_min_time`, the task's torque limits) against the
proven lower bound (:func:`optim.time_lower_bound`) and the kinematic reference
(:func:`optim.reference_min_time`, torque not limited: where torque binds the family's T
may exceed it), the energy its second stage saved over stage 1, the energy an ε solve
capped at T_min·(1 + 1e-9) saves over it (target ≤ 0.01 %; T_min is the returned time
T₂ ≤ T₁·(1 + 1e-9), so this cap is T₁·(1 + 2e-9)), the same at stage 2's own cap
T₁·(1 + 1e-9) (whether stage 2 stopped short of the optimum at its cap; the first
column adds the front's slope over one more 1e-9 of time), the IPOPT iterations of the
cold solve (stage 1 / stage 2 / total; target total ≤ 40) and its seconds with torque
limits on and off, and the minimum energy from each of its starts (``energy_starts``:
min time, initial guess, stretched min time, stop-and-go): the spread of their exact
energies, which start won, and the seconds and iterations of each start. The last lines
give the worst ε saving and the worst cold total.

``--starts`` prints instead, per task, family and torque limits on/off, two solves of the
cold lexicographic minimum time: stage 2 from both starts always (before) and with the
continuation skipped where :func:`optim._active_set.sliver_test` finds one stage-2
minimum (after): the test's verdict and margin, both exact energies (equal?), the
iterations (stage 1 / stage 2 / all) and CPU seconds of each.

``--profile`` prints instead, per task, family and torque limits on/off, where the cold
lexicographic minimum time's IPOPT iterations go: stage 1, stage 2 from stage 1's point
and the continuation (T ≤ T₁·(1 + 1e-6), then the cap), each solve's iterations per
torque refinement round (``a+b``: a second round of b iterations after a new node), each
stage-2 start's exact energy (a start above the cap by any amount does not count), the
winner, the returned T and exact E and the CPU seconds.

``--sliver N [N ...]`` prints instead, for random walks of N waypoints (the walk of
``bench_long_path.py`` from ``long_path``'s start, seed 0; the 5-3-5, lifted) with torque
limits on and off, stage 1 of the minimum time (CPU s, iterations) and the single-minimum
test at its point (:func:`optim._active_set.sliver_test`): its CPU seconds and verdict.

``--curve TASK FAMILY`` prints instead the least energy at caps T₁·(1 + d) near the
minimum time (torque limits on), each an ε solve warm from stage 1's point (independent
of the path stage 2 took), against solve_min_time's energy: the front's slope at T_min,
which the ε(1e-9) column measures when it exceeds what stage 2 missed at its own cap.
"""

from __future__ import annotations

import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np
from _common import uptime
from bench_long_path import random_walk

import optim._lexicographic as lexicographic
from optim import TimeEnergyProblem, reference_min_time, time_lower_bound
from optim._active_set import sliver_test
from optim._lexicographic import _energy_starts
from optim._solve import solve_rounds
from optim.options import ENERGY_STARTS
from studies._cli import make_parser
from studies.families import random_task
from studies.tasks import load_task


def _task(name: str):
    return random_task(int(name.split("_")[1])) if name.startswith("random_") else load_task(name)


def _saving(problem, fastest, time_s: float) -> float:
    """The energy an ε solve capped at ``time_s``·(1 + 1e-9), warm from ``fastest``, saves
    over it (relative; NaN when it fails)."""
    capped = problem.solve_min_energy(time_s * (1 + 1e-9), warm_start=fastest)
    return 1 - capped.energy_N2m2s / fastest.energy_N2m2s if capped.success else float("nan")


def _starts(problem, fastest) -> tuple[str, str]:
    """The minimum energy from each start: (spread of the successful ones' exact energies
    (the winner), each start's seconds (iterations), or its status when it failed)."""
    if not fastest.success:
        return "min time failed", ""
    energies, cells = {}, []
    for label, start in zip(ENERGY_STARTS, _energy_starts(problem, fastest), strict=True):
        t = time.perf_counter()
        solution = problem.solve_min_energy(None, warm_start=start)
        seconds = time.perf_counter() - t
        if solution.success:
            energies[label] = solution.objective_energy
        cells.append(f"{seconds:.1f} ({solution.iterations})" if solution.success
                     else solution.status)  # fmt: skip
    if not energies:
        return "all failed", " / ".join(cells)
    best = min(energies, key=energies.get)
    low, high = energies[best], max(energies.values())
    return f"{(high - low) / low:.1e} ({best})", " / ".join(cells)


CURVE_SLACKS = (1e-10, 5e-10, 1e-9, 1.2e-9, 1.4e-9, 1.6e-9, 1.8e-9, 2e-9, 4e-9, 1e-8, 1e-7)


def _curve(name: str, family: str) -> None:
    """E at T ≤ T₁·(1 + d) for d in ``CURVE_SLACKS``, each from stage 1's point."""
    problem = _task(name).problem(family=family, torque_limits=True)
    fastest = problem.solve_min_time()
    t1 = fastest.first_stage_time_s
    first = solve_rounds(problem, 1.0, 1.0, 1.0, np.inf, False, weight=1.0)  # stage 1 again
    print(f"{name} {family}: T₁ = {t1:.12g} s (again: {first.total_time_s:.12g} s), "
          f"solve_min_time E = {fastest.energy_N2m2s:.9g} at T/T₁ − 1 = "
          f"{fastest.total_time_s / t1 - 1:.2e}\n")  # fmt: skip
    print("| d | T/T₁ − 1 | E [(N·m)²·s] | E / E(solve_min_time) − 1 | iterations |")
    print("|---:|---:|---:|---:|---:|")
    for d in CURVE_SLACKS:
        capped = problem.solve_min_energy(t1 * (1 + d), warm_start=first)
        print(f"| {d:.1e} | {capped.total_time_s / t1 - 1:.3e} | {capped.energy_N2m2s:.9g} "
              f"| {capped.energy_N2m2s / fastest.energy_N2m2s - 1:+.3e} | {capped.iterations}"
              f"{'' if capped.success else ' ' + capped.status} |", flush=True)  # fmt: skip


def _solve_counted(problem, skip: bool):
    """(solve_min_time, its CPU s, the stage-1 point's sliver test), the continuation
    skipped where the test allows it only when ``skip``."""
    tests, test = [], lexicographic.sliver_test

    def recorded(*args):
        tests.append(test(*args))
        return tests[-1]

    lexicographic.SKIP_WHEN_UNIQUE, lexicographic.sliver_test = skip, recorded
    try:
        start = time.process_time()
        fastest = problem.solve_min_time()
        return fastest, time.process_time() - start, tests[0] if tests else None
    finally:
        lexicographic.SKIP_WHEN_UNIQUE, lexicographic.sliver_test = True, test


def _starts_table(tasks, families) -> None:
    """Two starts always (before) against the continuation skipped where stage 1's point
    has a single stage-2 minimum (after), per task, family and torque limits on/off."""
    print("| task | family | τ | stage 1's point | margin | E two starts | E after "
          "| equal | iter before (T₁/T₂/all) | iter after | CPU s before/after |")  # fmt: skip
    print("|---|---|---|---|---:|---:|---:|---|---:|---:|---:|")
    cpu = [0.0, 0.0]
    for name in tasks:
        task = _task(name)
        for family in families:
            for torque in (True, False):
                runs = []
                for skip in (False, True):
                    problem = task.problem(family=family, torque_limits=torque)
                    problem.build_solver()
                    runs.append(_solve_counted(problem, skip))
                (before, cpu_b, test), (after, cpu_a, _) = runs
                cpu[0], cpu[1] = cpu[0] + cpu_b, cpu[1] + cpu_a
                counts = [f"{s.first_stage_iterations}/{s.iterations - s.first_stage_iterations}"
                          f"/{s.iterations}" for s in (before, after)]  # fmt: skip
                ratio = after.objective_energy / before.objective_energy - 1
                same = "yes" if ratio == 0 else f"{ratio:+.1e}"
                print(f"| {name} | {family} | {'on' if torque else 'off'} "
                      f"| {test.kind if test else before.status} "
                      f"| {test.margin if test else float('nan'):.3g} "
                      f"| {before.objective_energy:.10g} | {after.objective_energy:.10g} "
                      f"| {same} | {counts[0]} | {counts[1]} | {cpu_b:.1f}/{cpu_a:.1f} |",
                      flush=True)  # fmt: skip
    print(f"\nCPU total: {cpu[0]:.1f} s two starts, {cpu[1]:.1f} s after")


def _profiled(problem):
    """(solve_min_time, its CPU s, [(cap, [iterations of each round], Solution)]) of a
    cold solve, every :func:`optim._solve.solve_rounds` call of it traced."""
    import optim._solve as solve

    calls, rounds = [], []
    run, check = lexicographic.solve_rounds, solve.verified

    def traced_run(problem, w, t_ref, e_ref, t_cap, warm_start, **kwargs):
        rounds.append([])
        solution = run(problem, w, t_ref, e_ref, t_cap, warm_start, **kwargs)
        counts = rounds.pop()
        calls.append((t_cap, list(np.diff(counts, prepend=0)), solution))
        return solution

    def traced_check(problem, x, converged, status, iterations, *args):
        rounds[-1].append(iterations)  # the iterations so far of this solve_rounds call
        return check(problem, x, converged, status, iterations, *args)

    lexicographic.solve_rounds, solve.verified = traced_run, traced_check
    try:
        start = time.process_time()
        fastest = problem.solve_min_time()
        return fastest, time.process_time() - start, calls
    finally:
        lexicographic.solve_rounds, solve.verified = run, check


def _profile_table(tasks, families) -> None:
    """Where the cold minimum time's iterations go, per task, family and torque on/off."""
    print("| task | family | τ | T_min [s] | E [(N·m)²·s] | stage 1 | from stage 1's point "
          "| continuation: T₁(1+1e-6) | then the cap | total | E direct | E continuation "
          "| won | CPU s |")  # fmt: skip
    print("|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|---:|")
    for name in tasks:
        task = _task(name)
        for family in families:
            for torque in (True, False):
                problem = task.problem(family=family, torque_limits=torque)
                problem.build_solver()
                fastest, cpu, calls = _profiled(problem)
                cells = ["+".join(str(int(i)) for i in rounds) for _, rounds, _ in calls]
                cells += ["–"] * (4 - len(cells))
                cap = fastest.first_stage_time_s * (1 + lexicographic.TIME_SLACK)
                energies = [lexicographic._outcome(s, cap) for c, _, s in calls[1:] if c == cap]
                energies += ["–"] * (2 - len(energies))
                won = "stage 1"  # stage 2 gained nothing
                if " won (E: " in fastest.message:
                    direct = "from stage 1's point won" in fastest.message
                    won = "stage 1's point" if direct else "continuation"
                print(f"| {name} | {family} | {'on' if torque else 'off'} "
                      f"| {fastest.total_time_s:.12g} | {fastest.objective_energy:.10g} "
                      f"| {' | '.join(cells)} | {fastest.iterations} | {' | '.join(energies)} "
                      f"| {won} | {cpu:.1f} |", flush=True)  # fmt: skip


def _sliver_table(counts) -> None:
    """Stage 1 and the single-minimum test at its point, per random walk and torque on/off."""
    task = load_task("long_path")
    print("| waypoints | τ | stage 1 CPU s | stage 1 iterations | test CPU s | verdict |")
    print("|---:|---|---:|---:|---:|---|")
    for n in counts:
        walk = random_walk(task.waypoints_rad[0], task.limits.position, n, 0)
        for torque in (True, False):
            problem = TimeEnergyProblem(task.robot, walk, task.limits, torque_limits=torque,
                                        formulation="lifted", **task.boundary_kwargs())  # fmt: skip
            problem.build_solver()
            cpu = time.process_time()
            first = solve_rounds(problem, 1.0, 1.0, 1.0, np.inf, False, weight=1.0)
            stage_cpu, cpu = time.process_time() - cpu, time.process_time()
            test = sliver_test(problem, first, lexicographic.TIME_SLACK, lexicographic.ENERGY_TIE)
            print(
                f"| {n} | {'on' if torque else 'off'} | {stage_cpu:.1f} | {first.iterations} "
                f"| {time.process_time() - cpu:.2f} | {test.describe()} |",
                flush=True,
            )


def main(argv: list[str] | None = None) -> None:
    parser = make_parser("python benchmarks/bench_optimum.py", __doc__)
    parser.add_argument("--tasks", nargs="+", default=["pick_and_place", "random_1", "random_2"],
                        help="task names; random_<seed>: studies.families.random_task")  # fmt: skip
    parser.add_argument("--families", nargs="+", default=["hybrid535", "quintic", "septic"],
                        help="trajectory families")  # fmt: skip
    parser.add_argument("--intervals", type=int, default=20, help="reference jerk intervals")
    parser.add_argument("--curve", nargs=2, metavar=("TASK", "FAMILY"),
                        help="print the energy near T_min instead of the table "
                             "(default: %(default)s, the table)")  # fmt: skip
    parser.add_argument("--starts", action="store_true",
                        help="print stage 2's starts before/after the single-minimum test "
                             "instead of the table")  # fmt: skip
    parser.add_argument("--profile", action="store_true",
                        help="print where the cold minimum time's iterations go (each "
                             "stage, start and refinement round) instead of the table")  # fmt: skip
    parser.add_argument("--sliver", nargs="+", type=int, metavar="N",
                        help="print the single-minimum test's time and verdict on random "
                             "walks of N waypoints instead of the table "
                             "(default: %(default)s, the table)")  # fmt: skip
    args = parser.parse_args(argv)
    print(f"<!-- {uptime()} -->")
    if args.sliver:
        _sliver_table(args.sliver)
        print(f"<!-- {uptime()} -->")
        return
    if args.starts:
        _starts_table(args.tasks, args.families)
        print(f"<!-- {uptime()} -->")
        return
    if args.profile:
        _profile_table(args.tasks, args.families)
        print(f"<!-- {uptime()} -->")
        return
    if args.curve:
        _curve(*args.curve)
        print(f"<!-- {uptime()} -->")
        return
    print(
        "| task | family | bound [s] | reference [s] | T_min [s] | T/ref | T/bound "
        "| T/T₁ − 1 | stage 2 saved | ε(1e-9) saves | ε at T₁(1+1e-9) saves "
        "| cold iter τ on (T₁/T₂/all) "
        "| cold iter τ off (T₁/T₂/all) | cold s τ on/off | E_min spread (winner) "
        "| E_min starts s (iter): " + " / ".join(ENERGY_STARTS) + " |"
    )
    print("|---|---|" + "---:|" * 14)
    worst_saving, worst_total = (-np.inf, ""), (0, "")
    for name in args.tasks:
        task = _task(name)
        bound = time_lower_bound(task.limits, task.waypoints_rad)
        ref = reference_min_time(task.limits, task.waypoints_rad, args.intervals).total_time_s
        for family in args.families:
            cells = {}
            for torque in (True, False):
                problem = task.problem(family=family, torque_limits=torque,
                                       energy_starts=ENERGY_STARTS)  # fmt: skip
                problem.build_solver()
                start = time.perf_counter()
                fastest = problem.solve_min_time()
                seconds = time.perf_counter() - start
                stage1 = fastest.first_stage_iterations
                iters = f"{stage1}/{fastest.iterations - stage1}/{fastest.iterations}"
                cells[torque] = (fastest, seconds, iters, problem)
                if fastest.iterations > worst_total[0]:
                    worst_total = (fastest.iterations, f"{name} {family} τ {torque}")
            fastest, seconds, _, problem = cells[True]
            saves = _saving(problem, fastest, fastest.total_time_s)
            own = _saving(problem, fastest, fastest.first_stage_time_s)
            if not saves <= worst_saving[0]:
                worst_saving = (saves, f"{name} {family}")
            spread, starts = _starts(problem, fastest)
            T = fastest.total_time_s
            print(
                f"| {name} | {family} | {bound:.4f} | {ref:.4f} | {T:.6f}"
                f"{'' if fastest.success else ' (' + fastest.status + ')'} | {T / ref:.4f} "
                f"| {T / bound:.4f} | {T / fastest.first_stage_time_s - 1:.1e} "
                f"| {fastest.second_stage_energy_saving:.3%} | {saves:.4%} | {own:.4%} "
                f"| {cells[True][2]} | {cells[False][2]} | {seconds:.1f}/{cells[False][1]:.1f} "
                f"| {spread} | {starts} |",
                flush=True,
            )
    print(
        f"\nworst ε(1e-9) saving {worst_saving[0]:.4%} ({worst_saving[1]}; target ≤ 0.01 %);"
        f" worst cold total {worst_total[0]} iterations ({worst_total[1]}; target ≤ 40)"
    )
    print(f"<!-- {uptime()} -->")


if __name__ == "__main__":
    main()
