"""Trajectory families side by side: how far each is from the physical limit.

Run::

    python -m studies.families --task pick_and_place [--families hybrid535 quintic septic]
        [--points 7] [--via-points 0] [--torque-limits | --no-torque-limits] [--out DIR]
    python -m studies.families --random-seed 3      # a random 6-10-waypoint RB08A3 task

For each family of :class:`optim.TimeEnergyProblem` (``"hybrid535"``, the paper's 5-3-5;
``"quintic"``, C² with free knot velocity and acceleration; ``"septic"``, C³ with free
knot jerk too; optionally the quintic and septic with ``--via-points k`` free knots
inside every segment) it solves the minimum time T_min, the minimum energy and an
ε-constraint front between them, and puts them beside

* the proven lower bound :func:`optim.time_lower_bound` (no trajectory within the
  velocity, acceleration and jerk limits is faster) and the optimality gap
  T_min / bound − 1;
* the reference transcription :func:`optim.reference_min_time` (piecewise-constant
  jerk, kinematic limits only: a feasible upper reference for the kinematic problem);
* the stop-and-go plan and the classical cubic B-spline (with the 5-3-5's time-optimal
  durations), evaluated against every limit.

The 5-3-5 minimum-time solve starts cold; the quintic and septic start from the 5-3-5
optimum (the quintic contains it, so it cannot end slower); a via-point problem starts
from its own family's optimum with one via point fewer by
:func:`optim.via_point_min_time` (a continuation in the count from the optimum without
via points: k = 2 from k = 1; the via times fixed at the start's, then free; never
slower than that start: docs/benchmarks.md, "Via points that converge"). Via points are
off by default (``--via-points k``); with k = 1 and 2 they take minutes, not seconds.

Writes to ``DIR`` (default ``results/families/<task>/``): ``front.csv`` (every front
point, a ``family`` column), ``families.csv`` (one row per family and reference),
``fronts.png``, ``jerk.png`` (normalised jerk of every family's time-optimal trajectory:
the 5-3-5's jumps at the interior knots, the septic's continuity) and ``summary.md``
(saying which limits were enforced).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

import kinematics
from optim import reference_min_time, time_lower_bound, via_point_min_time
from optim.families import FAMILIES
from optim.pareto import flag_dominated, solve_point, sweep_parameters
from studies import _figures
from studies._cli import (
    add_robot_option,
    front_points,
    int_at_least,
    load_task_or_exit,
    make_parser,
    output_dir,
    run_tag,
    task_spec,
)
from studies._common import build_problem, write_atomic, write_frame_atomic
from studies.pareto import baselines
from studies.tasks import Task

__all__ = ["FamilyResult", "jerk_jump_ratio", "main", "random_task", "run_study"]

REFERENCE_INTERVALS = 20  # jerk intervals per segment of the reference transcription


@dataclass(frozen=True)
class FamilyResult:
    """One family on one task: its two anchors and its ε front."""

    label: str  # e.g. "quintic" or "quintic k=1"
    family: str
    via_points_per_segment: int
    fastest: object  # optim.Solution, minimum time
    cheapest: object  # optim.Solution, minimum energy
    front: pd.DataFrame
    build_time_s: float
    wall_time_s: float
    restart_note: str = ""  # what re-solving the front's non-convex points found


def random_task(seed: int, robot: str = "rb08a3") -> Task:
    """A random task: 6–10 waypoints uniform in the middle 40 % of every joint range.

    At rest with zero acceleration at both ends, the robot's nominal limits, its torque
    limits on. The same seed gives the same task.
    """
    rng = np.random.default_rng(seed)
    model = kinematics.load_robot(robot)
    lo, hi = model.limits.position[:, 0], model.limits.position[:, 1]
    n = int(rng.integers(6, 11))
    waypoints = rng.uniform(lo + 0.3 * (hi - lo), hi - 0.3 * (hi - lo), (n, lo.size))
    zero = np.zeros(lo.size)
    return Task(
        name=f"random_{seed}",
        robot=model,
        waypoints_rad=waypoints,
        limits=model.limits,
        start_velocity_rad_s=zero,
        start_acceleration_rad_s2=zero,
        end_velocity_rad_s=zero,
        end_acceleration_rad_s2=zero,
        description=(
            f"Random task (seed {seed}): {n} waypoints drawn uniformly in the middle 40 % "
            f"of every joint range of the {model.name}, nominal limits."
        ),
        torque_limits=model.limits.torque is not None,
        source=f"studies.families.random_task({seed})",
    )


def jerk_jump_ratio(trajectory, jerk_limit) -> float:
    """Largest jerk jump across the interior breakpoints, relative to the jerk limit.

    .. math:: \\max_{k, j} |q⃛_j(t_k^+) - q⃛_j(t_k^-)| / j_{\\max, j}

    from the power-basis coefficients of the pieces on both sides (exact, no sampling).

    Parameters
    ----------
    trajectory : planning.PiecewisePolynomial
    jerk_limit : array_like, shape (dof,)
        rad/s³.
    """
    bp, c = trajectory.breakpoints, trajectory.coefficients  # c: (pieces, m, dof)
    if c.shape[0] < 2 or c.shape[1] < 4:
        return 0.0
    h = np.diff(bp)[:-1, None]  # durations of the pieces left of each interior knot
    k = np.arange(3, c.shape[1])
    factor = k * (k - 1) * (k - 2)  # d³/dt³ of t^k is k(k-1)(k-2) t^(k-3)
    left = np.einsum("k,pkd,pk->pd", factor, c[:-1, 3:, :], h ** (k - 3))
    right = 6.0 * c[1:, 3, :]
    return float(np.max(np.abs(right - left) / np.asarray(jerk_limit, float)))


def solve_family(task, family, via, points, torque_limits, seed, tick=lambda: None):
    """Build one family's problem, solve its anchors from ``seed`` and its ε front."""
    start = time.perf_counter()
    problem = build_problem(task, family=family, via_points_per_segment=via,
                            torque_limits=torque_limits)  # fmt: skip
    if via and seed is not None and seed.success:
        seed = _fewer_via_points(task, family, via, torque_limits, seed)
        fastest = via_point_min_time(problem, seed)  # via times fixed, then free
    else:
        fastest = problem.solve_min_time(warm_start=seed if seed is not None else False)
    tick()
    cheapest = problem.solve_min_energy(None, warm_start=fastest)
    tick()
    rows = []
    if fastest.success and cheapest.success:
        problem.set_references(fastest.total_time_s, cheapest.energy_N2m2s)
    for parameter in sweep_parameters("epsilon", points):
        rows.append(solve_point(problem, "epsilon", parameter, anchors=(fastest, cheapest)))
        tick()
    front = flag_dominated(pd.DataFrame(rows))
    label = family if via == 0 else f"{family} k={via}"
    note = ""
    if fastest.success and cheapest.success:
        note = _restart_nonconvex(problem, front, (fastest, cheapest), label, tick)
    front.insert(0, "family", label)
    return FamilyResult(label, family, via, fastest, cheapest, front, problem.build_time_s,
                        time.perf_counter() - start, note)  # fmt: skip


def _fewer_via_points(task, family, via, torque_limits, seed):
    """The start of ``via`` via points per segment: the continuation in the count.

    From ``seed`` (the family's optimum without via points) the minimum time with 1,
    …, ``via`` − 1 via points, each from the one before (:func:`optim.via_point_min_time`
    keeps the start's knots and halves its longest pieces); the last that succeeded.
    """
    for count in range(1, via):
        problem = build_problem(task, family=family, via_points_per_segment=count,
                                torque_limits=torque_limits)  # fmt: skip
        step = via_point_min_time(problem, seed)
        if not step.success:
            break
        seed = step
    return seed


def nonconvex_points(times_s, energies) -> np.ndarray:
    """Indices of the interior points of a front (sorted by time) above their neighbours'
    chord: where E(T) bends the wrong way for a convex front.

    .. math:: E_i > E_{i-1} + (E_{i+1} - E_{i-1}) (T_i - T_{i-1}) / (T_{i+1} - T_{i-1})

    with a relative margin of 1e-6.
    """
    t, e = np.asarray(times_s, float), np.asarray(energies, float)
    if t.size < 3:
        return np.empty(0, dtype=int)
    chord = e[:-2] + (e[2:] - e[:-2]) * (t[1:-1] - t[:-2]) / (t[2:] - t[:-2])
    return 1 + np.flatnonzero(e[1:-1] > chord * (1.0 + 1e-6))


def _restart_nonconvex(problem, front: pd.DataFrame, anchors, label: str, tick) -> str:
    """Re-solve every non-convex ε point of ``front`` from a cold start; say what it found.

    A non-convex bend may be a feature of the family's front or a chained warm start
    stuck in a local minimum. Adds ``cold_restart_energy_N2m2s`` (NaN where not re-solved)
    and returns a sentence for the figure and the summary.
    """
    front["cold_restart_energy_N2m2s"] = np.nan
    ok = front[front["success"].astype(bool)].sort_values("total_time_s")
    bends = ok.index[nonconvex_points(ok["total_time_s"], ok["energy_N2m2s"])]
    if not len(bends):
        return ""
    better = []
    for i in bends:
        row = solve_point(problem, "epsilon", float(front.loc[i, "parameter"]),
                          warm_start=False, anchors=anchors)  # fmt: skip
        tick()
        if row["success"]:
            front.loc[i, "cold_restart_energy_N2m2s"] = row["energy_N2m2s"]
            gain = 1.0 - row["energy_N2m2s"] / front.loc[i, "energy_N2m2s"]
            if gain > 1e-6:
                better.append((front.loc[i, "total_time_s"], gain))
    where = ", ".join(f"{t:.3f}" for t in front.loc[bends, "total_time_s"])
    if better:
        found = "; ".join(f"T = {t:.3f} s: {100 * g:.3f} % less" for t, g in better)
        return (
            f"{label}: front not convex at T = {where} s; a cold re-solve found lower "
            f"energy ({found}): a local minimum of the chained solve, not a feature"
        )
    return (f"{label}: front not convex at T = {where} s; re-solved there from a cold start: "
            "the same energy to 1e-6, so the bend is a feature of this family's front, "
            "not a solver artefact")  # fmt: skip


def run_study(
    task: Task,
    families=FAMILIES,
    points: int = 7,
    out: Path | None = None,
    *,
    torque_limits: bool | None = None,
    via_points: int = 0,
    reference_intervals: int = REFERENCE_INTERVALS,
    progress: bool = True,
) -> dict:
    """Run the study and write every output; returns the headline numbers.

    ``hybrid535`` is always solved (its optimum starts the other families). With
    ``via_points`` k > 0 the quintic and septic in ``families`` are also solved with k
    via knots per segment, each from its own optimum with k − 1 (a continuation in the
    count from the optimum without via points).
    """
    from tqdm.auto import tqdm

    start = time.perf_counter()
    torque = task.torque_limits if torque_limits is None else bool(torque_limits)
    ordered = ["hybrid535"] + [f for f in FAMILIES if f in families and f != "hybrid535"]
    plan = [(f, 0) for f in ordered] + [(f, via_points) for f in ordered[1:] if via_points]
    out = Path(out if out is not None else Path("results/families") / task.name)
    out.mkdir(parents=True, exist_ok=True)

    bound = time_lower_bound(task.limits, task.waypoints_rad)
    reference = reference_min_time(task.limits, task.waypoints_rad, reference_intervals)
    results: dict[str, FamilyResult] = {}
    with tqdm(total=len(plan) * (points + 2), desc=f"{task.name} families", unit="solve",
              disable=not progress) as bar:  # fmt: skip
        for family, via in plan:
            if via:
                seed = results[family].fastest
            else:
                seed = results["hybrid535"].fastest if family != "hybrid535" else None
            bar.set_postfix_str(family if via == 0 else f"{family} k={via}")
            result = solve_family(task, family, via, points, torque, seed, bar.update)
            results[result.label] = result

    hybrid = results["hybrid535"].fastest
    bases = baselines(task, hybrid.durations_s) if hybrid.success else {}
    front = pd.concat([r.front for r in results.values()], ignore_index=True)
    write_frame_atomic(front, out / "front.csv")
    table = _table(task, results, bases, bound, reference)
    write_frame_atomic(table, out / "families.csv")

    title = f"{task.name} ({task.robot.name}, {task.limits_note}): {_limits_note(torque)}"
    notes = "\n".join(r.restart_note for r in results.values() if r.restart_note)
    _figures.plot_family_fronts(front, table, title, out / "fronts.png", torque_limits=torque,
                                note=notes)  # fmt: skip
    fastest = {label: r.fastest.trajectory for label, r in results.items()
               if r.fastest.success and r.via_points_per_segment == 0}  # fmt: skip
    jumps = {label: jerk_jump_ratio(t, task.limits.jerk) for label, t in fastest.items()}
    _figures.plot_jerk_profiles(fastest, task.limits.jerk, jumps, title, out / "jerk.png")
    if fastest:  # the time-optimal trajectory of every family, the robot along the fastest
        drawn = min(fastest, key=lambda label: fastest[label].duration)
        _figures.save_trajectories_and_robot(
            out, task.robot, {f"{label}_time_optimal": t for label, t in fastest.items()},
            f"{drawn}_time_optimal", f"{title}\nrobot along the fastest family ({drawn})",
        )  # fmt: skip
    wall = time.perf_counter() - start
    markdown = _summary(task, torque, table, results, reference, wall, points)
    write_atomic(out / "summary.md", markdown)
    return {"markdown": markdown, "table": table, "bound_s": bound, "wall_time_s": wall,
            "success": all(r.fastest.success for r in results.values())}  # fmt: skip


def _limits_note(torque: bool) -> str:
    enforced = "position, velocity, acceleration, jerk" + (", torque" if torque else "")
    return f"limits enforced: {enforced}" + ("" if torque else " (torque limits NOT enforced)")


def _table(task, results, bases, bound, reference) -> pd.DataFrame:
    """One row per family, the bound, the reference and the baselines."""
    ref_t = reference.total_time_s if reference.success else np.nan
    rows = [
        {"trajectory": "lower bound (time_lower_bound)", "kind": "bound", "T_min_s": bound},
        {"trajectory": f"reference transcription (N = {reference.intervals_per_segment})",
         "kind": "reference", "T_min_s": reference.total_time_s,
         "status": reference.status, "solve_time_s": reference.solve_time_s,
         "worst_limit_ratio": max(float(np.max(getattr(reference, f"peak_{n}_ratio")))
                                  for n in ("velocity", "acceleration", "jerk"))},
    ]  # fmt: skip
    for label, r in results.items():
        ok = r.front[r.front["success"].astype(bool)]
        rows.append({
            "trajectory": label, "kind": "family", "T_min_s": r.fastest.total_time_s,
            "status": r.fastest.status, "success": r.fastest.success,
            "E_at_T_min_N2m2s": r.fastest.energy_N2m2s,
            "E_min_N2m2s": r.cheapest.energy_N2m2s, "T_at_E_min_s": r.cheapest.total_time_s,
            "front_points_ok": len(ok), "front_points": len(r.front),
            "worst_limit_ratio": r.fastest.worst_limit_ratio,
            "jerk_jump_ratio": (jerk_jump_ratio(r.fastest.trajectory, task.limits.jerk)
                                if r.fastest.success else np.nan),
            "iterations": r.fastest.iterations, "solve_time_s": r.fastest.solve_time_s,
            "build_time_s": r.build_time_s, "wall_time_s": r.wall_time_s,
        })  # fmt: skip
    for base in bases.values():
        rows.append({"trajectory": base.name, "kind": "baseline", "T_min_s": base.total_time_s,
                     "E_at_T_min_N2m2s": base.energy_N2m2s,
                     "worst_limit_ratio": base.worst_limit_ratio})  # fmt: skip
    table = pd.DataFrame(rows)
    table["T_over_bound"] = table["T_min_s"] / bound
    table["optimality_gap"] = table["T_over_bound"] - 1.0
    table["T_over_reference"] = table["T_min_s"] / ref_t
    return table


def _summary(task, torque, table, results, reference, wall, points) -> str:
    fam = table[table["kind"] == "family"].set_index("trajectory")
    t_h, bound = fam.loc["hybrid535", "T_min_s"], table.loc[0, "T_min_s"]
    ok = fam[fam["success"].astype(bool)]
    best = ok["T_min_s"].idxmin() if len(ok) else "hybrid535"
    closed = (t_h - fam.loc[best, "T_min_s"]) / (t_h - bound) if t_h > bound else np.nan
    lines = [
        f"# Families study: {task.name}",
        "",
        " ".join(task.description.split()),
        "",
        f"Robot {task.robot.name}, {task.n_segments + 1} waypoints, {task.limits_note}. "
        f"**{_limits_note(torque)}** in every family's NLP and "
        "verification (exact extrema; torque at its refined maxima). The lower bound uses "
        "the velocity, acceleration and jerk limits only (it bounds every trajectory "
        "within them, torque-limited or not); the reference transcription enforces the "
        "position, velocity, acceleration and jerk limits only"
        + (", so with torque limits on it is *not* an upper reference." if torque else ".")
        + f" {points} ε-front points per family.",
        "",
        "| trajectory | T_min [s] | T / bound | T / reference | E at T_min [(N·m)²·s] "
        "| E_min [(N·m)²·s] | worst limit ratio | jerk jump / j_max | status | solve [s] |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---|---:|",
    ]

    def num(value, fmt):
        return "" if value is None or not np.isfinite(value) else format(value, fmt)

    for _, row in table.iterrows():
        ratio = row.get("worst_limit_ratio")
        note = _figures.violation_note(ratio) if ratio is not None and np.isfinite(ratio) else ""
        lines.append(
            f"| {row['trajectory']}{f' — **{note}**' if note else ''} | "
            f"{row['T_min_s']:.4f} | {row['T_over_bound']:.3f} | "
            f"{num(row['T_over_reference'], '.3f')} | {num(row.get('E_at_T_min_N2m2s'), '.6g')} | "
            f"{num(row.get('E_min_N2m2s'), '.6g')} | {num(row.get('worst_limit_ratio'), '.6f')} | "
            f"{num(row.get('jerk_jump_ratio'), '.2e')} | "
            f"{row['status'] if isinstance(row.get('status'), str) else ''} | "
            f"{num(row.get('solve_time_s'), '.2f')} |"
        )
    lines += [
        "",
        f"Best family: **{best}**, T_min {fam.loc[best, 'T_min_s']:.4f} s; it closes "
        f"{100 * closed:.0f} % of the 5-3-5's gap to the lower bound "
        f"((T_hybrid − T_best) / (T_hybrid − bound)). Wall time {wall:.1f} s.",
        "",
        "Worst limit ratio: the largest peak/limit over position, velocity, acceleration, "
        "jerk and torque (torque reported whether enforced or not), but for the reference "
        "transcription's: over velocity, acceleration and jerk, the limits it enforces; a "
        "baseline above 1 violates a limit. Jerk jump: the largest |Δq⃛| across an interior "
        "knot of the time-optimal trajectory over the jerk limit (exact, from the piece "
        "coefficients).",
        "",
    ]
    notes = [r.restart_note for r in results.values() if r.restart_note]
    lines += (
        ["Non-convex bends of the fronts, re-solved from a cold start:", ""]
        + [f"- {n}" for n in notes]
        if notes
        else ["Every front is convex (no bend to re-check).", ""]
    )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = make_parser("python -m studies.families", __doc__)
    which = parser.add_mutually_exclusive_group(required=True)
    which.add_argument("--task", type=task_spec, help="task name or TOML file")
    which.add_argument("--random-seed", type=int_at_least(0),
                       help="a random RB08A3 task (6-10 waypoints) from this seed")  # fmt: skip
    parser.add_argument("--families", nargs="+", choices=FAMILIES, default=list(FAMILIES),
                        help="families to compare (hybrid535 is always solved)")  # fmt: skip
    parser.add_argument("--points", type=front_points, default=7,
                        help="ε-front points per family")  # fmt: skip
    parser.add_argument("--via-points", type=int_at_least(0), default=0,
                        help="quintic, septic also with k via knots per segment (slow: minutes)",
    )  # fmt: skip
    torque = parser.add_mutually_exclusive_group()
    torque.add_argument("--torque-limits", action="store_true", default=None,
                        help="enforce the torque limits (default: the task's setting)")  # fmt: skip
    torque.add_argument("--no-torque-limits", dest="torque_limits", action="store_false",
                        default=None, help="do not enforce the torque limits (still reported; "
                        "default: the task's setting)")  # fmt: skip
    parser.add_argument("--reference-intervals", type=int_at_least(1),
                        default=REFERENCE_INTERVALS,
                        help="jerk intervals per segment of the reference",
    )  # fmt: skip
    parser.add_argument("--out", type=output_dir,
                        help="output folder (default results/families/<task>)")  # fmt: skip
    add_robot_option(parser)
    args = parser.parse_args(argv)
    if args.task is None:
        if args.robot is not None:
            parser.error("argument --robot: applies to --task (a random task is an RB08A3 task)")
        task = random_task(args.random_seed)
    else:
        task = load_task_or_exit(parser, args.task, args.robot)
    out = args.out or Path("results/families") / run_tag(task, args.robot)
    torque = task.torque_limits if args.torque_limits is None else args.torque_limits
    print(f"{task.name}: {len(set(args.families) | {'hybrid535'})} families × "
          f"{args.points} points, {_limits_note(torque)}, writing to {out}/")  # fmt: skip
    numbers = run_study(task, tuple(args.families), args.points, out, torque_limits=torque,
                        via_points=args.via_points,
                        reference_intervals=args.reference_intervals)  # fmt: skip
    print(numbers["markdown"])
    print(
        f"wrote {out}/: front.csv, families.csv, fronts.png, jerk.png, trajectories.json, "
        "trajectories.parquet (.INFEASIBLE.parquet: any outside its limits), robot.png, summary.md"
    )
    return 0 if numbers["success"] else 1


if __name__ == "__main__":
    raise SystemExit(main())
