"""Via points that converge: T_min of the quintic and septic with 0, 1, 2 via points per segment.

Run: ``PYTHONPATH=. python benchmarks/bench_via_points.py [--tasks pick_and_place random_1
random_2] [--families quintic septic] [--via 0 1 2] [--intervals 20]``

For each task (``random_<seed>``: the held-out :func:`studies.families.random_task`) and
family it prints, in one run: the lexicographic minimum time without via points (cold,
:meth:`optim.TimeEnergyProblem.solve_min_time`) and with k via points per segment
(:func:`optim.via_point_min_time`: via times fixed, then free; k = 2 from k = 1, a
continuation, unless ``--from-zero``; ``--baseline``: the method before the
continuation, torque seeds, released multipliers and the partial release of the via
times, every k from k = 0; ``--release-fraction 0``: every via time freed in phase 2;
``--hull-subdivisions 8``: the via-point problems' Bernstein hull on 8 sub-intervals
of every piece instead of 4), each
with the task's torque limits, against the kinematic reference
:func:`optim.reference_min_time` (piecewise-constant jerk, torque *not* limited: where
torque binds, a family's T may exceed it) and the proven lower bound
:func:`optim.time_lower_bound`; its IPOPT iterations (k ≥ 1: both phases), its solve
time (wall, and the CPU time of this process: the machine may be shared; "chain CPU":
from k = 0 through this k, the starts included) and status.
The solution's success means IPOPT converged and the dense independent check holds.
"""

from __future__ import annotations

import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from _common import uptime

from optim import ProblemOptions, reference_min_time, time_lower_bound, via_point_min_time
from optim.via_points import RELEASE_FRACTION
from studies._cli import make_parser
from studies.families import random_task
from studies.tasks import load_task


def _task(name: str):
    return random_task(int(name.split("_")[1])) if name.startswith("random_") else load_task(name)


def _returned(solution) -> str:
    """Which phase a via-point solve returned (its message says), for the table."""
    message = solution.message
    if "returned phase 2 (lexicographic;" in message:
        return "partly free"
    if "returned phase 2" in message:
        return "free"
    if "returned phase 1" in message:
        return "fixed"
    return "start" if "returned the start" in message else "-"


def main(argv: list[str] | None = None) -> None:
    parser = make_parser("python benchmarks/bench_via_points.py", __doc__)
    parser.add_argument("--tasks", nargs="+", default=["pick_and_place", "random_1", "random_2"],
                        help="task names; random_<seed>: studies.families.random_task")  # fmt: skip
    parser.add_argument("--families", nargs="+", default=["quintic", "septic"],
                        help="trajectory families with via points")  # fmt: skip
    parser.add_argument("--via", nargs="+", type=int, default=[0, 1, 2],
                        help="via points per segment (0: none; k ≥ 1 from k − 1)")  # fmt: skip
    parser.add_argument("--intervals", type=int, default=20, help="reference jerk intervals")
    parser.add_argument("--from-zero", action="store_true",
                        help="every k from k = 0 (no continuation)")  # fmt: skip
    parser.add_argument("--baseline", action="store_true",
                        help="the method before: from k = 0, no seeds")  # fmt: skip
    parser.add_argument("--hull-subdivisions", type=int,
                        default=ProblemOptions().hull_subdivisions,
                        help="the via-point problems' hull_subdivisions")  # fmt: skip  # fmt: skip
    parser.add_argument("--release-fraction", type=float, default=RELEASE_FRACTION,
                        help="via_point_min_time's release_fraction (0: every via time "
                             "freed; --baseline: 0)")  # fmt: skip  # fmt: skip
    args = parser.parse_args(argv)
    print(f"<!-- {uptime()} -->")
    print("| task | family | via/seg | T_min [s] | reference [s] | bound [s] | T/ref | T/bound "
          "| iterations | solve wall [s] | solve CPU [s] | chain CPU [s] | from k | status "
          "| returned |")  # fmt: skip
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|---|")
    chain = not (args.from_zero or args.baseline)
    options = ({"seed_torque_nodes": False, "release_multipliers": False, "release_fraction": 0.0}
               if args.baseline else {"release_fraction": args.release_fraction})  # fmt: skip
    hull = {"hull_subdivisions": args.hull_subdivisions}
    for name in args.tasks:
        task = _task(name)
        bound = time_lower_bound(task.limits, task.waypoints_rad)
        ref = reference_min_time(task.limits, task.waypoints_rad, args.intervals).total_time_s
        for family in args.families:
            start, chain_cpu = None, 0.0
            for via in range(max(args.via) + 1) if chain else sorted(set(args.via) | {0}):
                problem = task.problem(family=family, via_points_per_segment=via,
                                       **(hull if via else {}))  # fmt: skip
                problem.build_solver()  # not part of the solve time
                wall, cpu = time.perf_counter(), time.process_time()
                if via == 0:
                    solution = start = problem.solve_min_time()
                    start_k = 0
                elif start is not None and start.success:
                    solution = via_point_min_time(problem, start, **options)
                else:
                    print(f"| {name} | {family} | {via} | - | {ref:.4f} | {bound:.4f} | - | - "
                          "| - | - | - | - | - | no start (k = 0 failed) | - |")  # fmt: skip
                    continue
                wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
                chain_cpu += cpu
                from_k = start_k
                if chain and via and solution.success:  # the next k starts from this one
                    start, start_k = solution, via
                if via not in args.via:
                    continue
                T = solution.total_time_s
                status = f"{solution.status}{'' if solution.success else ' (failed)'}"
                print(
                    f"| {name} | {family} | {via} | {T:.6f} | {ref:.4f} | {bound:.4f} "
                    f"| {T / ref:.4f} | {T / bound:.4f} | {solution.iterations} | {wall:.1f} "
                    f"| {cpu:.1f} | {chain_cpu:.1f} | {from_k if via else '-'} | {status} "
                    f"| {_returned(solution) if via else '-'} |",
                    flush=True,
                )
    print(f"<!-- {uptime()} -->")


if __name__ == "__main__":
    main()
