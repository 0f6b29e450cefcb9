"""How near the optimum the optimiser gets: lexicographic T_min, ε check, cold iterations.

Run: ``PYTHONPATH=. python benchmarks/bench_optimum.py [--tasks pick_and_place random_1 random_2]
[--families hybrid535 quintic septic] [--intervals 20]``

For each task (``random_<seed>``: the held-out :func:`studies.families.random_task`) and
family it prints, in one run: the cold lexicographic minimum time
(:meth:`optim.TimeEnergyProblem.solve_min_time`, the task's torque limits) against the
proven lower bound (:func:`optim.time_lower_bound`) and the kinematic reference
(:func:`optim.reference_min_time`, torque not limited: where torque binds the family's T
may exceed it), the energy its second stage saved over stage 1, the energy an ε solve
capped at T_min·(1 + 1e-9) saves over it (target ≤ 0.01 %), and the IPOPT iterations of
the cold solve (stage 1 / both stages) with torque limits on and off, and the spread
of the minimum energy's four starts (``energy_starts``: min time, initial guess,
stretched min time, stop-and-go).
"""

from __future__ import annotations

import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from _common import uptime

from optim import reference_min_time, time_lower_bound
from optim._lexicographic import optima
from optim.options import ENERGY_STARTS
from studies._cli import make_parser
from studies.families import random_task
from studies.tasks import load_task


def _task(name: str):
    return random_task(int(name.split("_")[1])) if name.startswith("random_") else load_task(name)


def main(argv: list[str] | None = None) -> None:
    parser = make_parser("python benchmarks/bench_optimum.py", __doc__)
    parser.add_argument("--tasks", nargs="+", default=["pick_and_place", "random_1", "random_2"],
                        help="task names; random_<seed>: studies.families.random_task")  # fmt: skip
    parser.add_argument("--families", nargs="+", default=["hybrid535", "quintic", "septic"],
                        help="trajectory families")  # fmt: skip
    parser.add_argument("--intervals", type=int, default=20, help="reference jerk intervals")
    args = parser.parse_args(argv)
    print(f"<!-- {uptime()} -->")
    print(
        "| task | family | bound [s] | reference [s] | T_min [s] | T/ref | T/bound "
        "| T/T₁ − 1 | stage 2 saved | ε(1e-9) saves | cold iter τ on (T₁/all) "
        "| cold iter τ off (T₁/all) | time τ on | E_min spread |"
    )
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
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
                cells[torque] = (fastest, seconds, stage1, problem)
            fastest, seconds, stage1, problem = cells[True]
            capped = problem.solve_min_energy(fastest.total_time_s * (1 + 1e-9), warm_start=fastest)
            saves = (
                1 - capped.energy_N2m2s / fastest.energy_N2m2s if capped.success else float("nan")
            )
            spread = optima(problem, fastest)[1].energy_spread
            T = fastest.total_time_s
            off = cells[False]
            print(
                f"| {name} | {family} | {bound:.4f} | {ref:.4f} | {T:.6f}"
                f"{'' if fastest.success else ' (' + fastest.status + ')'} | {T / ref:.4f} "
                f"| {T / bound:.4f} | {T / fastest.first_stage_time_s - 1:.1e} "
                f"| {fastest.second_stage_energy_saving:.3%} | {saves:.4%} "
                f"| {stage1}/{fastest.iterations} | {off[2]}/{off[0].iterations} "
                f"| {seconds:.1f} s | {spread:.1e} |",
                flush=True,
            )
    print(f"<!-- {uptime()} -->")


if __name__ == "__main__":
    main()
