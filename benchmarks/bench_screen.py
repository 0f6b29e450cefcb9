"""Row screening of the warm front solves (optim._screen): speed and the same optimum, one run.

Run: ``PYTHONPATH=. python benchmarks/bench_screen.py [--tasks pick_and_place random_1
random_2] [--points 21] [--caps 5] [--long 200] [--quick]``

For each task (``random_<seed>``: the held-out :func:`studies.families.random_task`) with
torque limits on and off, the problem (5-3-5, lifted, compiled) and its two anchors
(:meth:`~optim.TimeEnergyProblem.single_objective_optima`) are made once; then, with
screening off (``optim._screen.ENABLED = False``: every solve on all rows) and on, in
turn and twice (off-on, then on-off, so load drifts hit both), in the same process:

* **warm ε solve**: ``solve_min_energy`` at ``--caps`` caps evenly inside
  (T_min, T(E_min)), each warm from the minimum-time optimum; CPU s per solve,
  verification included;
* **ε front**: ``pareto_front(points, "epsilon")`` (the default adaptive placement) and
  the even one (``spacing="even"``), and the **weighted front**; CPU s after the anchors.

Then, screened, the default ε front's **wall** seconds on one worker and on two
(``workers=2``: forked processes, :mod:`optim._parallel`), alternated 1, 2, 1, 2 and the
better of each kept; the 2-worker rows must be the same bits as the 1-worker ones.

Each time is the better of the two rounds (CPU seconds, ``time.process_time``). The
same optimum: the largest relative difference of T and E between screened and
unscreened at the same cap, over the warm solves and the even ε front; for the weighted
front that of the objective J = w·T/T_ref + (1−w)·E/E_ref (its T and E, shown in
brackets, move along the front, where J is flat to first order); the adaptive front
places its caps from its first points, so its caps may move (their largest relative
move is shown). Bit-identical: the screened rounds agree to the bit (the second round
runs after the unscreened one, with the reduced solvers already made), and the warm
solves in reverse cap order equal the forward ones.

``--long N`` (0: skip): the minimum-time solve (``solve_min_time``, torque limits on:
its cold stage 1 unscreened, the lexicographic stage 2 screened) of the
``bench_long_path.py`` random walk of N waypoints, off and on, once each (CPU and
wall s). Load (``uptime``) before and after.
"""

from __future__ import annotations

import os
import sys
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np
from _common import ROOT, uptime

sys.path.insert(0, str(ROOT))

import optim._screen as screen
from optim import pareto_front

FRONTS = (("ε front", "epsilon", None), ("ε front, even", "epsilon", "even"),
          ("weighted front", "weighted", None))  # fmt: skip


def _task(name: str):
    from studies.families import random_task
    from studies.tasks import load_task

    return random_task(int(name.split("_")[1])) if name.startswith("random_") else load_task(name)


def _cpu(fn):
    start = time.process_time()
    out = fn()
    return out, time.process_time() - start


def _round(problem, caps, fastest, points: int, enabled: bool) -> dict:
    """One round of every measurement with screening ``enabled``."""
    screen.ENABLED = enabled
    try:
        out = {}
        out["warm"], seconds = _cpu(lambda: [problem.solve_min_energy(c, warm_start=fastest)
                                             for c in caps])  # fmt: skip
        out["warm_s"] = seconds / len(caps)
        for label, method, spacing in FRONTS:
            out[label], out[f"{label}_s"] = _cpu(
                lambda m=method, s=spacing: pareto_front(problem, points, m, spacing=s)
            )
        out["reverse"] = [problem.solve_min_energy(c, warm_start=fastest) for c in caps[::-1]]
        return out
    finally:
        screen.ENABLED = True


def _frames_equal(a, b) -> bool:
    cols = ["total_time_s", "energy_N2m2s"]
    return all(np.array_equal(a[c].to_numpy(), b[c].to_numpy(), equal_nan=True) for c in cols)


def _rel(a, b) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    if not np.array_equal(np.isnan(a), np.isnan(b)):
        return float("inf")
    ok = ~np.isnan(a)
    return float(np.max(np.abs(a[ok] / b[ok] - 1.0), initial=0.0))


def measure(name: str, torque: bool, points: int, n_caps: int) -> dict:
    from studies._common import build_problem

    task = _task(name)
    problem = build_problem(task, torque_limits=torque)
    (fastest, cheapest), anchors_s = _cpu(problem.single_objective_optima)
    if not (fastest.success and cheapest.success):
        return {"task": name, "torque": torque, "failed": f"{fastest.status}/{cheapest.status}"}
    span = cheapest.total_time_s - fastest.total_time_s
    caps = fastest.total_time_s + span * (np.arange(n_caps) + 0.5) / n_caps
    rounds = {False: [], True: []}
    for order in ((False, True), (True, False)):
        for enabled in order:
            rounds[enabled].append(_round(problem, caps, fastest, points, enabled))
            print(f"  {name} torque {'on' if torque else 'off'}: screening "
                  f"{'on' if enabled else 'off'} done ({uptime()})", file=sys.stderr,
                  flush=True)  # fmt: skip
    off, on = rounds[False][0], rounds[True][0]
    row = {"task": name, "torque": torque, "anchors_s": anchors_s, "rows": problem.blocks.size}
    for key in ["warm_s"] + [f"{label}_s" for label, _, _ in FRONTS]:
        row[key] = tuple(min(r[key] for r in rounds[flag]) for flag in (False, True))
    warm_t = [[s.total_time_s for s in r["warm"]] for r in (on, off)]
    warm_e = [[s.energy_N2m2s for s in r["warm"]] for r in (on, off)]
    diffs = [_rel(*warm_t), _rel(*warm_e)]
    for column in ("total_time_s", "energy_N2m2s"):
        diffs.append(_rel(on["ε front, even"][column], off["ε front, even"][column]))
    row["same_optimum"] = max(diffs)
    # a weighted point: the objective it minimises (its T and E move along the front,
    # where J is flat to first order)
    t_ref, e_ref = problem.references
    objective = [r["weight"] * r["total_time_s"] / t_ref
                 + (1 - r["weight"]) * r["nlp_objective_energy"] / e_ref
                 for r in (on["weighted front"], off["weighted front"])]  # fmt: skip
    row["same_objective"] = _rel(*objective)
    row["weighted_moves"] = max(_rel(on["weighted front"][c], off["weighted front"][c])
                                for c in ("total_time_s", "energy_N2m2s"))  # fmt: skip
    row["adaptive_cap_move"] = _rel(on["ε front"]["max_time_s"], off["ε front"]["max_time_s"])
    row["failed"] = sum(int((~r[label]["success"]).sum()) for r in (on, off)
                        for label, _, _ in FRONTS)  # fmt: skip
    identical = all(_frames_equal(rounds[True][0][label], rounds[True][1][label])
                    for label, _, _ in FRONTS)  # fmt: skip
    for r in rounds[True]:
        forward = [(s.total_time_s, s.energy_N2m2s) for s in r["warm"]]
        identical &= forward == [(s.total_time_s, s.energy_N2m2s) for s in r["reverse"][::-1]]
    row["identical"] = identical
    walls, fronts = {1: [], 2: []}, []
    for workers in (1, 2, 1, 2):
        wall = time.perf_counter()
        fronts.append(pareto_front(problem, points, "epsilon", workers=workers))
        walls[workers].append(time.perf_counter() - wall)
    row["front_wall_s"] = (min(walls[1]), min(walls[2]))
    row["workers_identical"] = all(_frames_equal(f, on["ε front"]) for f in fronts)
    return row


def long_path(n: int) -> list[str]:
    from bench_long_path import random_walk

    import optim
    from studies.tasks import load_task

    task = load_task("long_path")
    waypoints = random_walk(task.waypoints_rad[0], task.limits.position, n, 0)
    lines, results = [], {}
    for enabled in (False, True):
        # a problem per setting: its cold minimum time is solved once and kept
        problem = optim.TimeEnergyProblem(task.robot, waypoints, task.limits,
                                          torque_limits=True, formulation="lifted",
                                          **task.boundary_kwargs())  # fmt: skip
        problem.build_solver()
        screen.ENABLED = enabled
        try:
            wall = time.perf_counter()
            solution, cpu = _cpu(problem.solve_min_time)
            wall = time.perf_counter() - wall
        finally:
            screen.ENABLED = True
        results[enabled] = solution
        lines.append(f"| {n} waypoints, T_min (torque on), screening {'on' if enabled else 'off'} "
                     f"| {cpu:.1f} | {wall:.1f} | {solution.iterations} | {solution.status} "
                     f"| {solution.total_time_s:.6f} | {uptime()} |")  # fmt: skip
    on, off = results[True], results[False]
    same = [_rel([getattr(on, k)], [getattr(off, k)]) for k in ("total_time_s", "energy_N2m2s")]
    lines.append(
        f"\nscreened against unscreened, relative: T_min {same[0]:.1e}, E at T_min {same[1]:.1e}"
    )
    return lines


def main(argv: list[str] | None = None) -> None:
    from studies._cli import make_parser

    parser = make_parser("python benchmarks/bench_screen.py", __doc__)
    parser.add_argument("--tasks", nargs="+", default=["pick_and_place", "random_1", "random_2"],
                        help="task names; random_<seed>: studies.families.random_task")  # fmt: skip
    parser.add_argument("--points", type=int, default=21, help="points per front")
    parser.add_argument("--caps", type=int, default=5, help="warm ε solves per round")
    parser.add_argument("--long", type=int, default=200, help="long path waypoints (0: skip)")
    parser.add_argument("--quick", action="store_true", help="pick_and_place, torque on only")
    args = parser.parse_args(argv)
    started = time.perf_counter()
    print(f"<!-- load before: {uptime()} -->\n")
    cases = [(t, torque) for t in args.tasks for torque in (True, False)]
    if args.quick:
        cases = [(args.tasks[0], True)]
    rows = [measure(t, torque, args.points, args.caps) for t, torque in cases]
    print(
        "CPU s, unscreened → screened (better of two rounds each, anchors excluded); "
        f"{args.points}-point fronts, {args.caps} warm ε solves from the minimum-time optimum\n"
    )
    labels = ["warm ε solve"] + [label for label, _, _ in FRONTS]
    print(
        f"| task | torque | rows | {' | '.join(labels)} | same optimum: ε max rel ΔT, ΔE "
        "| weighted: rel ΔJ (ΔT, ΔE) "
        "| adaptive caps moved | failed | bit-identical "
        "| ε front wall s, 1 → 2 workers (same bits) |"
    )
    print("|---|---|---:|" + "---:|" * len(labels) + "---:|---:|---:|---:|---|---:|")
    for r in rows:
        if "rows" not in r:
            torque = "on" if r["torque"] else "off"
            print(f"| {r['task']} | {torque} | anchors failed: {r['failed']} |")
            continue
        cells = [f"{r[k][0]:.3f} → {r[k][1]:.3f} ({r[k][0] / r[k][1]:.1f}×)"
                 for k in ["warm_s"] + [f"{label}_s" for label, _, _ in FRONTS]]  # fmt: skip
        print(f"| {r['task']} | {'on' if r['torque'] else 'off'} | {r['rows']} | "
              f"{' | '.join(cells)} | {r['same_optimum']:.1e} | {r['same_objective']:.1e} "
              f"({r['weighted_moves']:.1e}) | {r['adaptive_cap_move']:.1e} "
              f"| {r['failed']} | {'yes' if r['identical'] else '**no**'} "
              f"| {r['front_wall_s'][0]:.3f} → {r['front_wall_s'][1]:.3f} "
              f"({'yes' if r['workers_identical'] else '**no**'}) |")  # fmt: skip
    if args.long:
        print("\n| long path | CPU s | wall s | iterations | status | T_min s | load |")
        print("|---|---:|---:|---:|---|---:|---|")
        print("\n".join(long_path(args.long)))
    print(f"\n<!-- load after: {uptime()}; wall {time.perf_counter() - started:.0f} s -->")


if __name__ == "__main__":
    main()
