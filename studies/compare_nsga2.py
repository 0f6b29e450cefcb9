"""Comparison study: this framework's front vs pymoo's NSGA-II on the same problem.

Run::

    python -m studies.compare_nsga2 --task pick_and_place [--generations 1000]
        [--population 100] [--points 21] [--method weighted|epsilon|both] [--out DIR]

Both optimisers solve exactly the same two-objective problem through
``problem.evaluate`` (the evaluation the NLP uses): objectives total time T and energy
E, one inequality constraint ``worst_limit_ratio − (1 + 1e-6) ≤ 0`` (the Bernstein bounds
that imply the velocity, acceleration and jerk limits everywhere, with the same 1e-6
relative tolerance the optimiser's own success check allows: IPOPT's solutions sit
~1e-8 above the bound, inside its constraint tolerance), box bounds
``problem.bounds``. NSGA-II evaluates its whole population per generation in one
vectorised call, through the dense formulation's ``evaluate`` (:func:`nsga2_problem`,
the faster one; not compiled to C). The framework's front points are re-evaluated through
``problem.evaluate`` too, so both fronts are measured with the same function, and
NSGA-II's final population is put through the framework's own independent check of
every limit (:func:`dense_feasible`: torque densely, not only at the NLP's nodes), which
the framework's points pass by construction: both fronts hold only feasible points.

Hypervolume reference point (common to both fronts): from the union U of the two
feasible non-dominated sets, ``r = nadir(U) + 0.1 · (nadir(U) − ideal(U))`` — 10 % beyond
the worst time and the worst energy either method reports, so every front point
contributes and neither method chooses the reference.

Writes ``DIR/nsga2_comparison.csv`` (every point of both fronts, with its source),
``DIR/nsga2_comparison.png`` and ``DIR/nsga2_summary.md``; prints the numbers.
Default ``DIR``: ``results/compare_nsga2/<task>/``.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pandas as pd

from optim import hypervolume_2d, non_dominated_mask
from optim._verify import verified
from optim.pareto import SPACINGS
from studies._cli import (
    front_points,
    int_at_least,
    make_parser,
    output_dir,
    positive_int,
    task_spec,
)
from studies._common import build_problem, fronts_with_progress, write_atomic, write_frame_atomic
from studies.tasks import load_task

__all__ = ["compare", "dense_feasible", "main", "reference_point", "run_nsga2"]

LIMIT_TOLERANCE = 1e-6  # relative, the same for both optimisers


def reference_point(*fronts: np.ndarray, margin: float = 0.1) -> np.ndarray:
    """``nadir + margin · (nadir − ideal)`` of the union of the fronts, shape (2,)."""
    union = np.vstack([f for f in fronts if len(f)])
    ideal, nadir = union.min(axis=0), union.max(axis=0)
    return nadir + margin * np.maximum(nadir - ideal, 1e-12 * np.abs(nadir))


def nsga2_problem(task):
    """The problem NSGA-II evaluates: the dense formulation, whose ``evaluate`` is the
    faster of the two (about 20 % on pick_and_place_fast; the same function to 1e-10,
    tests/test_optim_lifted.py), evaluated by CasADi's virtual machine."""
    return build_problem(task, formulation="dense")


def run_nsga2(problem, generations: int, population: int, seed: int = 1, progress: bool = True):
    """pymoo NSGA-II on ``problem.evaluate``; returns (feasible final points (N, 2), X, s)."""
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.core.callback import Callback
    from pymoo.core.problem import Problem
    from pymoo.optimize import minimize
    from tqdm.auto import tqdm

    lower, upper = problem.bounds

    class _TimeEnergy(Problem):
        def __init__(self):
            super().__init__(n_var=problem.n_var, n_obj=2, n_ieq_constr=1, xl=lower, xu=upper)

        def _evaluate(self, X, out, *args, **kwargs):
            ev = problem.evaluate(np.atleast_2d(X))
            out["F"] = np.column_stack([ev.total_time_s, ev.energy_N2m2s])
            out["G"] = (np.asarray(ev.worst_limit_ratio) - (1.0 + LIMIT_TOLERANCE))[:, None]

    class _Progress(Callback):
        def notify(self, algorithm):
            bar.update()

    start = time.perf_counter()
    with tqdm(total=generations, desc="NSGA-II", unit="gen", disable=not progress) as bar:
        result = minimize(
            _TimeEnergy(),
            NSGA2(pop_size=population),
            ("n_gen", generations),
            seed=seed,
            verbose=False,
            callback=_Progress(),
        )
    wall = time.perf_counter() - start
    pop = result.pop
    F, G, X = pop.get("F"), pop.get("G"), pop.get("X")
    feasible = np.all(G <= 0.0, axis=1)
    return F[feasible], X[feasible], wall


def dense_feasible(problem, X: np.ndarray) -> np.ndarray:
    """Which decision vectors pass the framework's own independent check of a solution
    (:func:`optim._verify.verified`: every limit's exact ratio, the torque densely on a
    2 ms grid with its maxima refined, each to 1e-6 relative), shape (N,) of bool.

    The framework's front points pass it by construction (a point that does not is not
    a success); NSGA-II's points, constrained only at the NLP's torque nodes, are put
    through the same check, so both fronts hold only points that meet every limit."""

    def ok(x) -> bool:
        solution, _ = verified(problem, x, True, "NSGA-II", 0, np.nan, np.nan, np.inf,
                               time.perf_counter(), 0)  # fmt: skip
        return bool(solution.success)

    return np.array([ok(x) for x in np.atleast_2d(X)], dtype=bool)


def compare(
    task,
    generations: int,
    population: int,
    points: int,
    methods,
    out: Path,
    spacing: str | None = None,
    nsga2: tuple | None = None,
):
    """Run both optimisers, write CSV/PNG/summary, return the numbers (dict).

    ``task``: a :class:`studies.tasks.Task` or a task name / TOML file; ``spacing``: of
    the framework's ε caps (:func:`optim.pareto_front`, default its default); ``nsga2``: a
    result of :func:`run_nsga2` on this task to reuse (default: run it here). The
    framework's wall time counts everything it does: the build, the cold minimum-time
    and the minimum-energy anchors, and the front.
    """
    task = load_task(task) if isinstance(task, str) else task
    start = time.perf_counter()
    problem = build_problem(task)
    print(f"{task.name}: framework front, then NSGA-II; writing to {out}/", flush=True)
    frames = fronts_with_progress(problem, points, methods, task.name, spacing=spacing)
    ours_wall = time.perf_counter() - start
    front = pd.concat(frames, ignore_index=True)
    front = front[front["success"].astype(bool)]
    durations = front[[f"duration_{i}_s" for i in range(problem.n_var)]].to_numpy()
    ev = problem.evaluate(durations)
    F_ours = np.column_stack([ev.total_time_s, ev.energy_N2m2s])
    F_ours = F_ours[(np.asarray(ev.worst_limit_ratio) <= 1.0 + LIMIT_TOLERANCE)]

    if nsga2 is None:
        nsga2 = run_nsga2(nsga2_problem(task), generations, population)
    F_nsga, X_nsga, nsga_wall = nsga2
    nodal = len(F_nsga)
    if nodal:  # the same independent check as the framework's points
        F_nsga = F_nsga[dense_feasible(problem, X_nsga)]

    nd_ours = F_ours[non_dominated_mask(F_ours[:, 0], F_ours[:, 1])]
    nd_nsga = F_nsga[non_dominated_mask(F_nsga[:, 0], F_nsga[:, 1])] if len(F_nsga) else F_nsga
    reference = reference_point(nd_ours, nd_nsga)
    hv_ours, hv_nsga = hypervolume_2d(nd_ours, reference), hypervolume_2d(nd_nsga, reference)
    # NSGA-II energy above the framework front at the same T (linear interpolation between
    # framework points; the front is convex, so the interpolant lies above it: conservative)
    order = np.argsort(nd_ours[:, 0])
    inside = (nd_nsga[:, 0] >= nd_ours[order[0], 0]) & (nd_nsga[:, 0] <= nd_ours[order[-1], 0])
    chord = np.interp(nd_nsga[inside, 0], nd_ours[order, 0], nd_ours[order, 1])
    excess = 100.0 * (nd_nsga[inside, 1] - chord) / chord
    numbers = {
        "task": task.name,
        "spacing": spacing,
        "compiled": problem.compiled,
        "nsga2_energy_excess_median_pct": float(np.median(excess)) if excess.size else np.nan,
        "nsga2_points_below_framework_chord": int(np.sum(excess < 0)),
        "nsga2_points_in_front_time_range": int(excess.size),
        "front_time_range_s": (float(nd_ours[order[0], 0]), float(nd_ours[order[-1], 0])),
        "generations": generations,
        "population": population,
        "nsga2_evaluations": generations * population,
        "framework_points": len(nd_ours),
        "nsga2_feasible_nondominated": len(nd_nsga),
        "nsga2_feasible_at_nodes": nodal,
        "nsga2_feasible_dense": len(F_nsga),
        "reference_T_s": reference[0],
        "reference_E_N2m2s": reference[1],
        "hv_framework": hv_ours,
        "hv_nsga2": hv_nsga,
        "hv_ratio": hv_ours / hv_nsga if hv_nsga > 0 else np.inf,
        "wall_framework_s": ours_wall,
        "wall_nsga2_s": nsga_wall,
        "wall_ratio": ours_wall / nsga_wall,
        "T_min_framework_s": nd_ours[:, 0].min(),
        "T_min_nsga2_s": nd_nsga[:, 0].min() if len(nd_nsga) else np.nan,
        "E_min_framework": nd_ours[:, 1].min(),
        "E_min_nsga2": nd_nsga[:, 1].min() if len(nd_nsga) else np.nan,
    }

    out.mkdir(parents=True, exist_ok=True)
    table = pd.concat(
        [
            pd.DataFrame({"source": "framework", "total_time_s": nd_ours[:, 0],
                          "energy_N2m2s": nd_ours[:, 1]}),
            pd.DataFrame({"source": "nsga2", "total_time_s": nd_nsga[:, 0],
                          "energy_N2m2s": nd_nsga[:, 1]}),
        ],
        ignore_index=True,
    )  # fmt: skip
    write_frame_atomic(table.sort_values(["source", "total_time_s"]), out / "nsga2_comparison.csv")
    _plot(nd_ours, nd_nsga, reference, numbers, out / "nsga2_comparison.png")
    write_atomic(out / "nsga2_summary.md", _markdown(numbers))
    return numbers


def _plot(ours, nsga, reference, numbers, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.5, 5), constrained_layout=True)
    o = ours[np.argsort(ours[:, 0])]
    ax.plot(o[:, 0], o[:, 1] / 1e3, "o-", ms=5,
            label=f"this framework: HV {numbers['hv_framework']:.4g}, "
            f"{numbers['wall_framework_s']:.1f} s")  # fmt: skip
    if len(nsga):
        ax.plot(nsga[:, 0], nsga[:, 1] / 1e3, "x", ms=6,
                label=f"NSGA-II ({numbers['generations']} gen × {numbers['population']}): "
                f"HV {numbers['hv_nsga2']:.4g}, {numbers['wall_nsga2_s']:.1f} s")  # fmt: skip
    ax.plot(*reference / [1, 1e3], "k+", ms=12, label="HV reference point")
    ax.set_xlabel("total time T [s]")
    ax.set_ylabel("energy E [10³ (N·m)²·s]")
    ax.set_title(f"{numbers['task']}: framework vs NSGA-II (same problem.evaluate)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _excess_text(n: dict) -> str:
    """The median energy excess, or why there is none (no NaN in the summary).

    The excess is measured only at the T of NSGA-II points inside the framework front's
    time range (between its points); a short NSGA-II run often has none there (its
    fastest points are far slower than the front's slowest).
    """
    if n["nsga2_points_in_front_time_range"]:
        return f"{n['nsga2_energy_excess_median_pct']:.3f} %"
    low, high = n["front_time_range_s"]
    if not n["nsga2_feasible_nondominated"]:
        return "n/a (no feasible NSGA-II point)"
    return (f"n/a (no NSGA-II point within the front's time range {low:.4f}–{high:.4f} s; "
            f"NSGA-II's fastest: {n['T_min_nsga2_s']:.4f} s)")  # fmt: skip


def _number(value: float, spec: str) -> str:
    """``value`` in ``spec``, or "n/a (no feasible NSGA-II point)" when it is NaN."""
    return format(value, spec) if np.isfinite(value) else "n/a (no feasible NSGA-II point)"


def _markdown(n: dict) -> str:
    within = n["nsga2_points_in_front_time_range"]
    return "\n".join(
        [
            f"# Framework vs NSGA-II: {n['task']}",
            "",
            "| | this framework | NSGA-II | ratio (framework / NSGA-II) |",
            "|---|---:|---:|---:|",
            f"| hypervolume | {n['hv_framework']:.6g} | {n['hv_nsga2']:.6g} | "
            f"{n['hv_ratio']:.4f} |",
            f"| wall time [s] | {n['wall_framework_s']:.2f} | {n['wall_nsga2_s']:.2f} | "
            f"{n['wall_ratio']:.4f} |",
            f"| front points | {n['framework_points']} | {n['nsga2_feasible_nondominated']} | |",
            f"| NSGA-II final population feasible at the torque nodes / densely | | "
            f"{n['nsga2_feasible_at_nodes']} / {n['nsga2_feasible_dense']} | |",
            f"| framework ε caps / derivatives | {n['spacing']} / "
            f"{'compiled' if n['compiled'] else 'CasADi VM'} | | |",
            f"| min T [s] | {n['T_min_framework_s']:.4f} | {_number(n['T_min_nsga2_s'], '.4f')} "
            "| |",
            f"| min E [(N·m)²·s] | {n['E_min_framework']:.6g} | "
            f"{_number(n['E_min_nsga2'], '.6g')} | |",
            f"| NSGA-II energy above the framework front at equal T (median) | | "
            f"{_excess_text(n)} | |",
            f"| NSGA-II points below the framework's chords | | "
            f"{n['nsga2_points_below_framework_chord']} of the {within} within its time range | |",
            "",
            f"NSGA-II: {n['generations']} generations × population {n['population']} = "
            f"{n['nsga2_evaluations']} evaluations. Reference point (T, E) = "
            f"({n['reference_T_s']:.4f} s, {n['reference_E_N2m2s']:.6g}): nadir of the union "
            "of both fronts + 10 % of its range. Framework wall time includes building the NLP.",
            "Hypervolume of a discrete set rewards the number of points as well as their",
            "quality: compare at equal point counts (--points = --population) too.",
            "",
        ]
    )


def main(argv: list[str] | None = None) -> int:
    parser = make_parser("python -m studies.compare_nsga2", __doc__)
    parser.add_argument("--task", required=True, type=task_spec, help="task name or TOML file")
    parser.add_argument(
        "--generations", type=positive_int, default=1000, help="NSGA-II generations"
    )
    parser.add_argument(
        "--population", type=int_at_least(2), default=100, help="NSGA-II population"
    )
    parser.add_argument(
        "--points", type=front_points, default=21, help="framework front points per method"
    )
    parser.add_argument(
        "--method",
        choices=["weighted", "epsilon", "both"],
        default="epsilon",
        help="framework sweep(s)",
    )
    parser.add_argument(
        "--spacing",
        choices=SPACINGS,
        default="adaptive",
        help="framework ε caps (optim.pareto_front): adaptive (default: the hypervolume "
        "optimum on a model of the front), evenly in T, or each bisecting the gap that "
        "leaves the most hypervolume",
    )
    parser.add_argument(
        "--out", type=output_dir, help="output folder (default results/compare_nsga2/<task>)"
    )
    args = parser.parse_args(argv)
    methods = ("weighted", "epsilon") if args.method == "both" else (args.method,)
    out = args.out or Path("results/compare_nsga2") / load_task(args.task).name
    numbers = compare(args.task, args.generations, args.population, args.points, methods, out,
                      spacing=args.spacing)  # fmt: skip
    print(_markdown(numbers))
    print(f"wrote {out}/nsga2_comparison.csv, nsga2_comparison.png, nsga2_summary.md")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
