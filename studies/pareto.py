"""The main study: the time–energy Pareto front of one task, with its baselines.

Run::

    python -m studies.pareto --task pick_and_place [--points 21]
        [--method weighted|epsilon|both] [--out DIR] [--trajectory-format parquet|csv]
        [--no-figures]

Builds the task's :class:`optim.TimeEnergyProblem` once, sweeps the weighting
(w = 1 … 0) and/or the ε-constraint (T_max from T_min to the min-energy time), and
writes to ``DIR`` (default ``results/pareto/<task>/``):

* ``front.csv`` and ``front.parquet``: one row per point — trajectory name,
  method, weight or ε cap, total time, energy, mechanical work, peak velocity /
  acceleration / jerk / torque ratios, status, iterations, solve time, durations,
  ``dominated`` and ``on_front`` flags (judged on the minimised model's exact energy:
  ``energy_N2m2s`` for ``torque_squared``, else ``energy_<model>_J``), ``energy_model``
  and every model's exact ``energy_<model>_<unit>``; ``nlp_objective_energy`` is the
  NLP's own value of the minimised model, in that model's unit: (N·m)²·s for
  ``torque_squared``, J for the others;
* ``trajectories.json``: the exact spline of every successful solution and both
  baselines (breakpoints and piece coefficients; for the 5-3-5 solutions also the
  durations, waypoints and boundary conditions), which ``python -m studies.export``
  samples at any controller period (ROS 2 YAML, CSV, parquet);
* ``trajectories.parquet`` (default; or ``trajectories/<name>.csv`` with
  ``--trajectory-format csv``): those trajectories sampled at 2 ms, long format with a
  ``trajectory`` column — ``t_s``, ``q{j}_rad``, ``qd{j}_rad_s``, ``qdd{j}_rad_s2``,
  ``qddd{j}_rad_s3``, ``tau{j}_Nm`` — including ``time_optimal``, ``knee``,
  ``energy_optimal``, ``baseline_cubic`` and ``baseline_stop_and_go``. One outside its
  limits (usually ``baseline_cubic``) is marked as ``python -m studies.export
  --include-infeasible`` marks it: in ``trajectories.INFEASIBLE.parquet`` with a
  ``limit_note`` column, or ``trajectories/<name>.INFEASIBLE.csv`` whose first line
  (``#``) says which limit it exceeds by how much; ``front.csv``'s ``trajectory_file``
  names the file of each point;
* ``pareto_front.png``: time vs energy, knee marked, the two baselines as points
  (classical cubic B-spline with the time-optimal durations; stop at every waypoint);
* ``profiles.png``: position, velocity, acceleration, jerk and torque of the
  time-optimal, knee and energy-optimal solutions with the limits drawn;
* ``summary.md``: the headline numbers.
"""

# The first message is printed before the slow imports, hence imports below code:
# ruff: noqa: E402
from __future__ import annotations

import sys
import time

_STARTED = time.perf_counter()
if __name__ == "__main__" and not {"-h", "--help"} & set(sys.argv[1:]):
    # the first line within a second: the imports below take 2-8 s on a loaded machine
    print("studies.pareto: loading numpy, pandas, CasADi and matplotlib …", flush=True)

import dataclasses
import importlib.util
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

import planning
from kinematics.energy import energy_metrics
from kinematics.energy_models import ENERGY_MODELS, energy_values
from optim import knee_point
from optim.solution import energy_column
from studies import _figures
from studies._cli import (
    add_robot_option,
    front_points,
    load_task_or_exit,
    make_parser,
    output_dir,
    run_tag,
    task_spec,
)
from studies._common import (
    build_problem,
    fronts_with_progress,
    sample_times,
    saving_or_cost,
    write_atomic,
    write_frame_atomic,
)
from studies._trajectories import FORMATS, SAMPLES_FILE, write_trajectories
from studies.tasks import Task, check_energy_model

__all__ = ["Baseline", "baselines", "boundary_note", "main", "run_study"]


@dataclass(frozen=True)
class Baseline:
    """A reference trajectory evaluated like a front point."""

    name: str
    trajectory: object
    total_time_s: float
    energy_N2m2s: float
    mechanical_work_J: float
    worst_limit_ratio: float  # max of peak |q̇|, |q̈|, |q⃛| / limit (exact) and |τ| / τ_max
    peak_torque_ratio: float  # max over joints of |τ_j| / τ_max,j (0.5 ms samples), or NaN
    boundary_note: str = ""  # how its ends differ from the task's (boundary_note), or ""
    objective_energy: float = float("nan")  # exact value of the front's model (J or (N·m)²·s)

    def caveats(self) -> list[str]:
        """What makes a comparison with it unequal: ``"it violates limits ×1.18"``, ``"it
        starts and ends at zero velocity, …"``; empty for a feasible rest-to-rest one."""
        violation = _figures.violation_note(self.worst_limit_ratio)
        return [f"it {note}" for note in (violation, self.boundary_note) if note]


def boundary_note(task: Task) -> str:
    """Why the baselines solve another problem than a task with moving ends, or ``""``.

    Both baselines start and end at zero velocity (the stop-and-go plan stops at every
    waypoint, the classical cubic B-spline is clamped at zero end velocity), so for a task whose
    boundary velocity or acceleration is not zero their T and E are not comparable as
    equals: the note names the task's non-zero boundary values (rad/s, rad/s²).
    """
    moving = [
        f"{key} up to {np.max(np.abs(value)):.3g} {'rad/s' if 'velocity' in key else 'rad/s²'}"
        for key, value in task.boundary_kwargs().items()
        if np.any(value != 0.0)
    ]
    if not moving:
        return ""
    return f"starts and ends at zero velocity, where the task has {', '.join(moving)}"


def _baseline(name: str, trajectory, task: Task, model: str = "torque_squared") -> Baseline:
    """A baseline's figures, with its worst ratio over every limit the task has.

    Position (exact range; the stop-and-go plan's straight-line moves sampled at 0.5 ms,
    their extremes are waypoints), velocity, acceleration, jerk (exact extrema) and, when the
    robot has torque limits, torque (refined maxima, :func:`kinematics.energy_metrics`)
    whether or not the optimiser enforces them. ``objective_energy``: its exact energy
    under ``model`` (:func:`kinematics.energy_values`; ∫Στ² dt for ``torque_squared``).
    """
    limits = task.limits
    metrics = energy_metrics(trajectory, task.robot, torque_limits_Nm=limits.torque)
    ratios = [
        float(np.max(trajectory.peak_abs(k) / bound))
        for k, bound in ((1, limits.velocity), (2, limits.acceleration), (3, limits.jerk))
    ]
    lower, upper = limits.position[:, 0], limits.position[:, 1]
    middle, half = (upper + lower) / 2.0, (upper - lower) / 2.0
    if hasattr(trajectory, "value_range"):
        q_min, q_max = trajectory.value_range(0)
    else:  # stop-and-go: straight-line moves, so the 0.5 ms samples include the extremes
        q = trajectory.evaluate(sample_times(trajectory.duration, 5e-4), 0)
        q_min, q_max = q.min(axis=0), q.max(axis=0)
    ratios.append(float(np.max(np.maximum(np.abs(q_min - middle), np.abs(q_max - middle)) / half)))
    torque = np.nan
    if limits.torque is not None:  # reported always, enforced or not
        torque = float(np.max(metrics.peak_torque_ratio))
        ratios.append(torque)
    note = boundary_note(task)
    own = (metrics.torque_squared_N2m2s if model == "torque_squared"
           else energy_values(trajectory, task.robot, model).value(model))  # fmt: skip
    return Baseline(
        f"{name}; {note}" if note else name,
        trajectory,
        float(trajectory.duration),
        metrics.torque_squared_N2m2s,
        metrics.mechanical_work_J,
        max(ratios),
        torque,
        note,
        own,
    )


def baselines(task: Task, durations_s: np.ndarray, model="torque_squared") -> dict[str, Baseline]:
    """The classical cubic B-spline with ``durations_s`` and the stop-and-go plan, their
    ``objective_energy`` under ``model`` (the energy model the front minimised)."""
    cubic = planning.CubicBSpline(task.waypoints_rad, durations_s)
    stop = planning.joint_stop_and_go(task.waypoints_rad, task.limits)
    name = "classical cubic B-spline (time-optimal durations)"
    return {
        "cubic": _baseline(name, cubic, task, model),
        "stop_and_go": _baseline(
            "stop at every waypoint (time-optimal straight-line moves)", stop, task, model
        ),
    }


def _pick(front: pd.DataFrame) -> dict[str, int]:
    """Row positions of the time-optimal, knee and energy-optimal points."""
    ok = front[front["success"].astype(bool)]
    if ok.empty:
        raise RuntimeError("no point of the front was solved successfully")
    energy = energy_column(front)  # the energy the front minimised, as its knee
    fastest = ok.sort_values(["total_time_s", energy]).index[0]
    cheapest = ok.sort_values([energy, "total_time_s"]).index[0]
    return {"time_optimal": fastest, "knee": knee_point(front).name, "energy_optimal": cheapest}


def _definition_of(problem, spline) -> dict:
    """What a 5-3-5 solution is made of: durations, waypoints and boundary conditions."""
    return {
        "durations_s": spline.durations.tolist(),
        "waypoints_rad": np.asarray(problem.waypoints).tolist(),
        "boundary_rad_s_rad_s2": {
            k: np.asarray(v, dtype=float).tolist() for k, v in problem.boundary.as_kwargs().items()
        },
    }


def _figure_title(task: Task, problem, front: pd.DataFrame) -> str:
    """Task, robot, limits, torque enforcement and the front's peak torque ratio."""
    ok = front[front["success"].astype(bool)]
    peak = float(ok["peak_torque_ratio"].max()) if len(ok) else float("nan")
    model = problem.energy_model
    minimised = "" if model == "torque_squared" else f"; minimised and drawn: {model} [J]"
    return (
        f"{task.name} ({task.robot.name}, {task.limits_note})\n"
        f"{_torque_note(problem)}; peak τ/τ_max over the front {peak:.3f}{minimised}"
    )


def _torque_note(problem) -> str:
    """Whether the NLP enforced the torque limits (``problem.torque_limits``)."""
    return "torque limits enforced" if problem.torque_limits else "torque limits NOT enforced"


def run_study(
    task: Task,
    points: int,
    methods: tuple[str, ...],
    out: Path,
    *,
    trajectory_format: str = "parquet",
    progress: bool = True,
    animate: bool = False,
    figures: bool = True,
) -> dict:
    """Run the study and write every output; returns the headline numbers.

    ``trajectory_format`` is ``"parquet"`` (one ``trajectories.parquet``) or ``"csv"``
    (``trajectories/<name>.csv``); ``trajectories.json`` is written in both cases.
    ``animate`` also writes ``robot.gif`` (skipped with a message without Pillow);
    ``figures=False`` draws no figure (the numbers and trajectory files only).
    """
    timings = {}
    start = time.perf_counter()

    def step(message: str) -> None:  # progress for every step that can take over a second
        if progress:
            print(f"[{time.perf_counter() - start:5.1f} s] {message}", flush=True)

    step(f"building the problem ({task.n_segments} segments, {task.robot.name})")
    problem = build_problem(task)
    timings["build_s"] = time.perf_counter() - start

    solutions = {}
    frames = fronts_with_progress(problem, points, methods, task.name, timings, progress)
    front = pd.concat(frames, ignore_index=True)

    # the trajectories of the solutions (rebuilt from the durations: the same spline)
    out.mkdir(parents=True, exist_ok=True)
    counters: dict[str, int] = {}
    names = []
    for i, row in front.iterrows():
        k = counters[row["method"]] = counters.get(row["method"], -1) + 1
        names.append(f"{row['method']}_{k:02d}")
        if row["success"]:
            solutions[i] = problem.trajectory(_durations(row))
    ok = front["success"].astype(bool).to_numpy()
    front.insert(0, "trajectory", np.where(ok, names, ""))
    files = [f"trajectories/{n}.csv" for n in names] if trajectory_format == "csv" else None
    front.insert(1, "trajectory_file", np.where(ok, files or SAMPLES_FILE, ""))

    step("writing front.csv")
    _write_front(front, out)  # first: a failed sweep is data too
    if not ok.any():
        statuses = ", ".join(f"{k}: {v}" for k, v in front["status"].value_counts().items())
        markdown = (
            f"# {task.name}: no point of the front was solved successfully\n\n"
            f"{_torque_note(problem)}\n\n"
            f"statuses: {statuses}\n\nfirst message: {front['message'].iloc[0]}\n"
        )
        write_atomic(out / "summary.md", markdown)
        return {"markdown": markdown, "success": False, "failed_points": len(front)}

    picks = _pick(front)
    bases = baselines(task, _durations(front.loc[picks["time_optimal"]]), problem.energy_model)
    named = {names[i]: solutions[i] for i in solutions}
    named.update({label: solutions[i] for label, i in picks.items()})
    named.update({f"baseline_{key}": base.trajectory for key, base in bases.items()})
    definitions = {names[i]: _definition_of(problem, solutions[i]) for i in solutions}
    definitions.update({label: definitions[names[i]] for label, i in picks.items()})
    step(f"writing trajectories.json and the 2 ms samples ({len(named)} trajectories)")
    files = write_trajectories(out, named, task.robot, trajectory_format, definitions,
                               task.limits)  # fmt: skip
    written = [files[n].relative_to(out).as_posix() if n else "" for n in front["trajectory"]]
    if written != front["trajectory_file"].tolist():  # a point marked INFEASIBLE: its file
        front["trajectory_file"] = written
        _write_front(front, out)

    if figures:
        _draw(task, problem, front, picks, bases, solutions, out, step, animate)
    timings["total_s"] = time.perf_counter() - start
    step(f"done: wall time {timings['total_s']:.1f} s (build {timings['build_s']:.1f} s)")
    headline = _summary(task, problem, front, picks, bases, timings, points, methods)
    parquet = sorted({f.name for f in files.values()})  # with the INFEASIBLE one, if any
    headline["sample_files"] = ["trajectories/"] if trajectory_format == "csv" else parquet
    write_atomic(out / "summary.md", headline["markdown"])
    return headline


def _draw(task, problem, front, picks, bases, solutions, out: Path, step, animate: bool) -> None:
    """The figures of :func:`run_study`: the front, the profiles and the robot."""
    title = _figure_title(task, problem, front)
    step("drawing pareto_front.png")
    _figures.plot_front(front, picks, bases, title, out / "pareto_front.png",
                        problem.lower_bound_s, problem.energy_model)  # fmt: skip
    picked = {label: solutions[i] for label, i in picks.items()}
    step("drawing profiles.png")
    _figures.plot_profiles(task, picked, front, picks, title, out / "profiles.png")
    step("drawing profiles_normalised.png")
    _figures.plot_normalised_profiles(
        task, picked, front, picks, title, out / "profiles_normalised.png"
    )
    t_knee = sample_times(picked["knee"].duration)
    step("drawing robot.png" + (" and robot.gif" if animate else ""))
    _figures.plot_robot(
        task.robot,
        t_knee,
        picked["knee"].evaluate(t_knee, 0),
        f"{task.name}: {task.robot.name} along the knee trajectory\n{title.splitlines()[-1]}",
        out / "robot.png",
        animation_path=out / "robot.gif" if animate else None,
    )


def _front_files() -> str:
    """The names of the front's files: front.csv, and front.parquet with pyarrow."""
    parquet = importlib.util.find_spec("pyarrow") is not None
    return "front.csv, front.parquet" if parquet else "front.csv"


def _write_front(front: pd.DataFrame, out: Path) -> None:
    """The files of :func:`_front_files` (each atomically)."""
    write_frame_atomic(front, out / "front.csv")
    if "front.parquet" in _front_files():
        tmp = out / ".front.parquet.tmp"
        front.to_parquet(tmp, index=False)
        tmp.replace(out / "front.parquet")


def _durations(row: pd.Series) -> np.ndarray:
    columns = sorted(
        (c for c in row.index if c.startswith("duration_") and c.endswith("_s")),
        key=lambda c: int(c.split("_")[1]),
    )
    return row[columns].to_numpy(dtype=float)


# --- summary ---------------------------------------------------------------------------


def _local_note(spread: float) -> str:
    """What the minimum energy's starts' spread says (optim._lexicographic.optima)."""
    return (
        " (the starts disagree: the optimum may be local; the best is used)"
        if spread > 1e-6
        else ""
    )


def _judged_on(model: str) -> str:
    """What the summary's energies are: the picks follow the minimised model's energy."""
    if model == "torque_squared":
        return ("(front, knee and E below are ∫Στ²; W_abs = ∫Σ abs(τ·q̇) dt, the absolute "
                "mechanical work; front.csv has every model's exact value per point).")  # fmt: skip
    return (f"(the front's dominance, its knee and energy-optimal point judged on that model's "
            f"exact energy, front.csv's {energy_column(model)}, its column in the table, as the "
            "headline energies; E in the table is ∫Στ², W_abs = ∫Σ abs(τ·q̇) dt the absolute "
            "mechanical work; front.csv has every model's exact value per point).")  # fmt: skip


def _summary(task, problem, front, picks, bases, timings, points, methods) -> dict:
    sel = {label: front.loc[i] for label, i in picks.items()}
    model = problem.energy_model
    own = "" if model == "torque_squared" else f" {model} [J] |"  # the minimised energy
    t_min = sel["time_optimal"]["total_time_s"]
    sg, cubic = bases["stop_and_go"], bases["cubic"]

    def pct(new, old):
        return 100.0 * (old - new) / old

    lines = [
        f"# Pareto study: {task.name}",
        "",
        task.description,
        "",
        f"Robot {task.robot.name}, {task.n_segments + 1} waypoints, {task.limits_note}, "
        f"{_torque_note(problem)}; "
        f"{points} points per method ({', '.join(methods)}); energy model minimised: "
        f"{problem.energy_model} {_judged_on(problem.energy_model)}",
        "",
        f"| trajectory | T [s] | E [(N·m)²·s] |{own} W_abs [J] | worst limit ratio "
        "| peak τ/τ_max |",
        f"|---|---:|---:|{'---:|' if own else ''}---:|---:|---:|",
    ]
    for label, row in sel.items():
        minimised = f" {row[energy_column(model)]:.6g} |" if own else ""
        lines.append(
            f"| 5-3-5 {label.replace('_', '-')} | {row['total_time_s']:.4f} | "
            f"{row['energy_N2m2s']:.6g} |{minimised} {row['mechanical_work_J']:.6g} | "
            f"{row['worst_limit_ratio']:.6f} | {row['peak_torque_ratio']:.6f} |"
        )
    for base in (cubic, sg):
        note = _figures.violation_note(base.worst_limit_ratio)
        minimised = f" {base.objective_energy:.6g} |" if own else ""
        lines.append(
            f"| {base.name}{f' — **{note}**' if note else ''} | {base.total_time_s:.4f} | "
            f"{base.energy_N2m2s:.6g} |{minimised} "
            f"{base.mechanical_work_J:.6g} | {base.worst_limit_ratio:.6f} | "
            f"{base.peak_torque_ratio:.6f} |"
        )
    bound = problem.lower_bound_s
    if np.isfinite(bound):
        lines += [
            "",
            f"Proven lower bound on T for any rest-to-rest trajectory through these waypoints "
            f"within the velocity, acceleration and jerk limits (optim.time_lower_bound): "
            f"{bound:.4f} s; the time-optimal 5-3-5 is at most "
            f"{100 * (t_min / bound - 1):.1f} % above the fastest possible (the true gap is "
            "smaller: the bound ignores torque and the coupling of the joints).",
        ]
    ok = front["success"].astype(bool)
    sizes = ", ".join(
        f"{m}: {int(front[(front['method'] == m) & front['on_front'].astype(bool)].shape[0])}"
        f"/{int((front['method'] == m).sum())}"
        for m in methods
    )
    # the energies of the minimised model (∫Στ² dt: energy_N2m2s, as its picks)
    e = {label: row[energy_column(front)] for label, row in sel.items()}
    squared = problem.energy_model == "torque_squared"
    e_sg, e_cubic = (b.energy_N2m2s if squared else b.objective_energy for b in (sg, cubic))
    numbers = {
        "time_saved_vs_stop_and_go_pct": pct(t_min, sg.total_time_s),
        "energy_saved_knee_vs_stop_and_go_pct": pct(e["knee"], e_sg),
        "energy_saved_min_energy_vs_cubic_pct": pct(e["energy_optimal"], e_cubic),
        "energy_saved_time_optimal_vs_cubic_pct": pct(e["time_optimal"], e_cubic),
        "front_energy_range_pct": pct(e["energy_optimal"], e["time_optimal"]),
        "front_time_range_pct": -pct(sel["energy_optimal"]["total_time_s"], t_min),
        "failed_points": int((~ok).sum()),
        **timings,
    }
    # the energy anchor's row (the front's ends are the anchors) carries its starts' spread
    spreads = front.get("energy_spread", pd.Series(dtype=float)).dropna()
    numbers["energy_starts_spread"] = float(spreads.max()) if len(spreads) else float("nan")

    def took(row, base: Baseline) -> str:  # an energy compared across different times
        return f"{row['total_time_s']:.4g} s against {base.total_time_s:.4g} s"

    def vs(base: Baseline, *facts: str) -> str:  # every caveat of a comparison, or ""
        notes = [*facts, *base.caveats()]
        return f" ({'; '.join(notes)})" if notes else ""

    lines += [
        "",
        "| headline | value |",
        "|---|---:|",
        f"| time of the time-optimal 5-3-5 vs stop-and-go{vs(sg)} | "
        f"{saving_or_cost(numbers['time_saved_vs_stop_and_go_pct'])} |",
        f"| energy of the knee vs stop-and-go{vs(sg, took(sel['knee'], sg))} | "
        f"{saving_or_cost(numbers['energy_saved_knee_vs_stop_and_go_pct'])} |",
        f"| energy of the time-optimal 5-3-5 vs the cubic B-spline{vs(cubic, 'same durations')} | "
        f"{saving_or_cost(numbers['energy_saved_time_optimal_vs_cubic_pct'])} |",
        f"| energy of the min-energy 5-3-5 vs the cubic B-spline"
        f"{vs(cubic, took(sel['energy_optimal'], cubic))} | "
        f"{saving_or_cost(numbers['energy_saved_min_energy_vs_cubic_pct'])} |",
        f"| front span: energy / time | {numbers['front_energy_range_pct']:.1f} % / "
        f"{numbers['front_time_range_pct']:.1f} % |",
        f"| front size (non-dominated/points) | {sizes} |",
        f"| failed points | {numbers['failed_points']} |",
        f"| min energy: spread of its {len(problem.options.energy_starts)} starts "
        f"({', '.join(problem.options.energy_starts)}) | "
        f"{numbers['energy_starts_spread']:.2e}{_local_note(numbers['energy_starts_spread'])} |",
        f"| wall time: build / total | {timings['build_s']:.2f} s / {timings['total_s']:.1f} s |",
        "",
        "The cubic B-spline uses the time-optimal durations but is not limit-checked by any",
        "optimiser: a worst limit ratio above 1 means it violates a limit (the baselines'",
        "ratio covers the position range, velocity, acceleration, jerk and, whenever the",
        "robot has torque limits, the torque at its refined maxima;",
        f"{_torque_note(problem)} in the optimiser). Knee: the",
        "successful non-dominated point farthest below the chord joining the normalised",
        "extremes (optim.knee_point).",
        "",
    ]
    if sg.boundary_note:  # the savings above are against another problem: say it plainly
        lines[-1:-1] = [
            "",
            "Both baselines start and end at zero velocity, unlike this task: their T and E",
            "are for other boundary conditions, so the savings against them are not between",
            "equals.",
        ]
    numbers["markdown"] = "\n".join(lines)
    return numbers


def main(argv: list[str] | None = None) -> int:
    parser = make_parser("python -m studies.pareto", __doc__)
    parser.add_argument("--task", required=True, type=task_spec, help="task name or TOML file")
    parser.add_argument("--points", type=front_points, default=21, help="points per method")
    parser.add_argument(
        "--method", choices=["weighted", "epsilon", "both"], default="both", help="sweep(s) to run"
    )
    parser.add_argument(
        "--out", type=output_dir, help="output folder (default results/pareto/<task>)"
    )
    parser.add_argument(
        "--trajectory-format",
        choices=FORMATS,
        default="parquet",
        help="samples in one trajectories.parquet, or one CSV per trajectory in trajectories/",
    )
    parser.add_argument(
        "--animate", action="store_true", help="also write robot.gif (needs Pillow)"
    )
    parser.add_argument(
        "--no-figures", action="store_true", help="write the numbers and trajectories only"
    )
    add_robot_option(parser)
    parser.add_argument(
        "--energy",
        choices=ENERGY_MODELS,
        help="energy model the optimiser minimises (default: the task's 'energy', "
        "else torque_squared); the electrical models need a robot with [drives]",
    )
    args = parser.parse_args(argv)
    task = load_task_or_exit(parser, args.task, args.robot)
    if args.energy is not None:
        try:
            energy = check_energy_model(task.robot, args.energy)
        except ValueError as exc:  # e.g. an electrical model on a robot without drives
            parser.error(" ".join(str(exc).split()))
        if energy != task.energy:  # its description speaks of its own model's trade-off
            task = dataclasses.replace(task, energy=energy, description=(
                f"{task.description.strip()}\n\n(The task file's description, written for its "
                f"energy model {task.energy}; this run minimises {energy}.)"))  # fmt: skip
    out = args.out or Path("results/pareto") / run_tag(task, args.robot)
    methods = ("weighted", "epsilon") if args.method == "both" else (args.method,)
    print(f"{task.name}: {args.points} points × {len(methods)} method(s), writing to {out}/ "
          f"(loaded in {time.perf_counter() - _STARTED:.1f} s)", flush=True)  # fmt: skip
    numbers = run_study(
        task,
        args.points,
        methods,
        out,
        trajectory_format=args.trajectory_format,
        animate=args.animate,
        figures=not args.no_figures,
    )
    print(numbers["markdown"])
    if not numbers.get("success", True):
        print(f"wrote {out}/: {_front_files()}, summary.md (no successful point: no figures)")
        return 1
    samples = ", ".join(numbers["sample_files"])
    drawn = "" if args.no_figures else (
        "pareto_front.png, profiles.png, profiles_normalised.png, robot.png, "
        + ("robot.gif, " if args.animate else "")
    )  # fmt: skip
    print(f"wrote {out}/: {_front_files()}, {samples}, trajectories.json, {drawn}summary.md")
    print(f"wall time {time.perf_counter() - _STARTED:.1f} s, from start to the last file")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
