"""Which energy proxy to trust: the time–energy front under every energy model of one task.

Run::

    python -m studies.energy_models --task pick_and_place [--points 9]
        [--method epsilon|weighted] [--models MODEL ...] [--robot ARM] [--out DIR]

For every energy model the robot supports (:data:`kinematics.energy_models.ENERGY_MODELS`:
``torque_squared`` ∫Στ² dt, ``copper_loss``, ``electrical_regen``, ``electrical_no_regen``
(these three need ``robot.drives``) and ``mechanical_positive_work``) it builds the task's
problem with ``energy=<model>`` and sweeps its front. Every point carries the exact value
of every model (``Solution.energy_values``), so the study can ask of the trajectory that
is optimal for model A what it costs under model B. It writes to ``DIR`` (default
``results/energy_models/<task>/``):

* ``fronts.csv``: every point of every front (``optimised_model`` column; its
  ``dominated``/``on_front`` flags and the knee use that model's own energy);
* ``cross_table.csv``: rows = (model A, knee or minimum energy), columns = the value
  under every model B and the loss against B's own minimum (the minimum-energy point of
  B's front), in %;
* ``stop_and_go.csv``: each model's front against stopping at every waypoint, at each
  one's own cycle time (knee vs stop-and-go) and **within a common time cap** (the
  stop-and-go slowed to the knee's T when the knee is slower, else the front's
  least-energy point with T ≤ the stop-and-go's T, which may finish earlier);
* ``energy_models.png``: one panel per model, its front, knee, the stop-and-go and
  the ∫Στ²-optimal front evaluated under that model;
* ``summary.md``: the tables and which proxy the numbers support.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pandas as pd

import planning
from kinematics.energy import energy_metrics
from kinematics.energy_models import ENERGY_MODEL_UNITS, ENERGY_MODELS, energy_values
from optim.objective import energy_key
from optim.pareto import flag_dominated, knee_point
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
    fronts_with_progress,
    saving_or_cost,
    write_atomic,
    write_frame_atomic,
)
from studies.tasks import Task

__all__ = ["TimeScaled", "main", "run_study", "supported_models"]

_PICKS = ("knee", "min_energy")
_STOP_FORMATS = {
    "model": "", "unit": "", "knee_T_s": ".4f", "knee_energy": ".1f", "stop_and_go_T_s": ".4f",
    "stop_and_go_energy": ".1f", "saved_own_time_pct": "saving", "time_cap_s": ".4f",
    "capped_optimised_T_s": ".4f", "capped_optimised_energy": ".1f",
    "capped_stop_and_go_T_s": ".4f", "capped_stop_and_go_energy": ".1f",
    "saved_within_cap_pct": "saving", "within_cap_how": "",
}  # fmt: skip
# Readable names of the models, for axis labels and table headers
MODEL_NAMES = _figures.MODEL_NAMES  # each model in words (for labels)


def supported_models(task: Task) -> tuple[str, ...]:
    """The models the task's robot can evaluate (the electrical ones need drives)."""
    if task.robot.drives is None:
        return ("torque_squared", "mechanical_positive_work")
    return ENERGY_MODELS


class TimeScaled:
    """``trajectory`` slowed uniformly by ``factor`` ≥ 1: q_c(t) = q(t/c), rates /cᵏ.

    Slowing a rest-to-rest plan keeps every rate limit (v/c, a/c², j/c³); torque is
    checked by whoever uses it.
    """

    def __init__(self, trajectory, factor: float) -> None:
        if not factor >= 1.0:
            raise ValueError(f"factor must be >= 1 (slower), got {factor}")
        self._trajectory, self._c = trajectory, float(factor)
        self.breakpoints = np.asarray(trajectory.breakpoints, dtype=float) * self._c
        self.duration = float(trajectory.duration) * self._c

    def evaluate(self, t, derivative: int = 0) -> np.ndarray:
        t = np.asarray(t, dtype=float) / self._c
        return self._trajectory.evaluate(t, derivative) / self._c**derivative


_unit = _figures.energy_unit
_label = _figures.energy_label  # "copper loss ∫Σ R i² dt [J]": the model in words, its unit


_saving = saving_or_cost


def _front_of(problem, model: str, points: int, method: str, progress: bool) -> pd.DataFrame:
    (front,) = fronts_with_progress(problem, points, (method,), model, None, progress)
    front = front.copy()
    front["optimised_model"] = model
    # dominance under the model's exact value, energy_key(model) for every model as in
    # the cross table (optim.pareto's energy_column takes energy_N2m2s for torque_squared)
    own = front.assign(energy_N2m2s=front.get(energy_key(model), np.nan))
    flag_dominated(own)
    front["dominated"], front["on_front"] = own["dominated"], own["on_front"]
    return front


def _durations(row: pd.Series, n_segments: int) -> np.ndarray:
    """The segment durations (s) of a front row."""
    return np.array([row[f"duration_{i}_s"] for i in range(n_segments)], dtype=float)


def _picks(front: pd.DataFrame, model: str) -> dict[str, pd.Series]:
    ok = front[front["success"].astype(bool)]
    if ok.empty:
        raise RuntimeError(f"no point of the {model} front was solved successfully")
    own = front.assign(energy_N2m2s=front[energy_key(model)])
    cheapest = ok.sort_values([energy_key(model), "total_time_s"]).index[0]
    return {"knee": front.loc[knee_point(own).name], "min_energy": front.loc[cheapest]}


def cross_table(picks: dict[str, dict[str, pd.Series]], models) -> pd.DataFrame:
    """Rows (A, pick), columns the value under each B and the loss vs B's own minimum, %."""
    optimum = {b: float(picks[b]["min_energy"][energy_key(b)]) for b in models}
    rows = []
    for a in models:
        for pick in _PICKS:
            row = picks[a][pick]
            out = {"optimised_model": a, "point": pick, "total_time_s": row["total_time_s"]}
            for b in models:
                value = float(row[energy_key(b)])
                out[energy_key(b)] = value
                out[f"loss_vs_{b}_optimum_pct"] = 100.0 * (value / optimum[b] - 1.0)
            rows.append(out)
    return pd.DataFrame(rows)


def _stop_and_go_rows(task, problems, picks, models) -> tuple[pd.DataFrame, dict]:
    """Each model's knee vs the stop-and-go plan, at own and at equal cycle time."""
    stop = planning.joint_stop_and_go(task.waypoints_rad, task.limits)
    t_stop = float(stop.duration)
    values = energy_values(stop, task.robot, models).to_dict()
    rows = []
    for m in models:
        key, knee = energy_key(m), picks[m]["knee"]
        t_knee = float(knee["total_time_s"])
        own = {"knee_T_s": t_knee, "knee": float(knee[key]),
               "stop_T_s": t_stop, "stop": values[f"{m}_{ENERGY_MODEL_UNITS[m]}"]}  # fmt: skip
        if t_knee >= t_stop:  # slow the stop-and-go down to the knee's cycle time
            slowed = TimeScaled(stop, t_knee / t_stop)
            cap, t_opt, t_base = t_knee, t_knee, t_knee
            e_opt = float(knee[key])
            e_stop = energy_values(slowed, task.robot, m).value(m)
            how = "stop-and-go slowed to the knee's T"
            if task.limits.torque is not None:
                metrics = energy_metrics(slowed, task.robot, torque_limits_Nm=task.limits.torque)
                ratio = float(np.max(metrics.peak_torque_ratio))
                how += f" (peak τ/τ_max {ratio:.3f}{', VIOLATES' if ratio > 1 + 1e-6 else ''})"
        else:  # the front's point (ε: min E under T ≤ T_stop) within the stop-and-go's T
            point = problems[m].solve_min_energy(t_stop)
            cap, t_base = t_stop, t_stop
            t_opt = float(point.total_time_s) if point.success else np.nan
            e_opt = float(point.energy_values[key]) if point.success else np.nan
            e_stop = own["stop"]
            how = "least-energy front point with T ≤ the stop-and-go's T (ε-constraint)"
        rows.append({
            "model": m,
            "unit": _unit(m),
            "knee_T_s": t_knee,
            "knee_energy": own["knee"],
            "stop_and_go_T_s": t_stop,
            "stop_and_go_energy": own["stop"],
            "saved_own_time_pct": 100.0 * (1.0 - own["knee"] / own["stop"]),
            "time_cap_s": cap,
            "capped_optimised_T_s": t_opt,
            "capped_optimised_energy": e_opt,
            "capped_stop_and_go_T_s": t_base,
            "capped_stop_and_go_energy": e_stop,
            "saved_within_cap_pct": 100.0 * (1.0 - e_opt / e_stop),
            "within_cap_how": how,
        })  # fmt: skip
    return pd.DataFrame(rows), {"trajectory": stop, "values": values}


def _plot(fronts, picks, stop, models, title: str, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(models)
    cols = min(n, 3)
    rows = int(np.ceil(n / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(5.6 * cols, 4.4 * rows + 0.6), squeeze=False,
                             layout="constrained")  # fmt: skip
    proxy = fronts["torque_squared"]
    proxy = proxy[proxy["success"].astype(bool)].sort_values("total_time_s")
    for ax, m in zip(axes.ravel(), models, strict=False):
        key = energy_key(m)
        f = fronts[m]
        on = f[f["on_front"].astype(bool)].sort_values("total_time_s")
        ax.plot(on["total_time_s"], on[key], "o-", color="tab:blue", label=f"front optimising {m}")
        if m != "torque_squared":
            ax.plot(proxy["total_time_s"], proxy[key], "x--", color="tab:orange",
                    label="front optimising ∫Στ², valued here")  # fmt: skip
        knee = picks[m]["knee"]
        ax.plot(knee["total_time_s"], knee[key], "*", ms=14, color="crimson", label="knee")
        ax.plot(stop["trajectory"].duration, stop["values"][f"{m}_{ENERGY_MODEL_UNITS[m]}"], "s",
                color="grey", label="stop at every waypoint")  # fmt: skip
        ax.set_xlabel("cycle time T [s]")
        ax.set_ylabel(_label(m))
        ax.set_title(f"energy model: {m}", fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    for ax in axes.ravel()[n:]:
        ax.axis("off")
    fig.suptitle(title, fontsize=10)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _markdown_table(frame: pd.DataFrame, formats: dict[str, str]) -> list[str]:
    cols = list(formats)
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for _, row in frame.iterrows():
        cells = [
            _saving(row[c]) if formats[c] == "saving"
            else format(row[c], formats[c]) if formats[c] else str(row[c])
            for c in cols
        ]  # fmt: skip
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def _summary(task, cross, stop_rows, models, timings) -> str:
    short = {m: m.replace("electrical_", "el_").replace("mechanical_positive_work", "mech_pos")
             for m in models}  # fmt: skip
    header = {b: f"{short[b]} [{_unit(b)}]" for b in models}
    table = cross.rename(columns={energy_key(b): header[b] for b in models})
    table = table.rename(columns={f"loss_vs_{b}_optimum_pct": f"{short[b]} loss %" for b in models})
    fmt = {"optimised_model": "", "point": "", "total_time_s": ".4f"}
    for b in models:
        fmt[header[b]] = ".1f"
    for b in models:
        fmt[f"{short[b]} loss %"] = "+.3f"
    proxy_rows = cross[cross["optimised_model"] == "torque_squared"].set_index("point")
    left = {b: float(proxy_rows.loc["min_energy", f"loss_vs_{b}_optimum_pct"]) for b in models}
    worst = max((b for b in models if b != "torque_squared"), key=lambda b: left[b], default=None)
    lines = [
        f"# Energy models on {task.name} ({task.robot.name}, {task.limits_note})",
        "",
        task.description,
        "",
        f"Fronts: {', '.join(models)}; {timings['points']} {timings['method']} points each, "
        f"{timings['total_s']:.1f} s in all. Values are exact (kinematics.energy_values, "
        "quadrature split at every kink, 1e-6 relative); the NLP optimises the smoothed "
        "integrand (max(x,0) ≈ (x+√(x²+s²))/2, s = 1 W). Units: torque_squared (N·m)²·s, "
        "the others J.",
        "",
        "## Cross table: the trajectory optimal for A (rows) valued under B (columns)",
        "",
        "Loss: against B's own minimum over its front (its minimum-energy point).",
        "",
        *_markdown_table(table, fmt),
        "",
    ]
    if worst is not None:
        lines += [
            f"Optimising ∫Στ² to its minimum leaves {left[worst]:+.2f} % on the table under "
            f"{worst} (worst of the real-energy models); "
            + ", ".join(f"{b} {left[b]:+.2f} %" for b in models if b != "torque_squared")
            + ".",
            "",
        ]
    lines += [
        "## Against stopping at every waypoint",
        "",
        "Energies in each row's unit. At its own time: the knee against the stop-and-go. "
        "Within a time cap: both trajectories finish within `time_cap_s` (the later of the "
        "two cycle times); the optimised one may finish earlier when that is cheaper "
        "(`capped_optimised_T_s`), so this is not an equal-time comparison in general. "
        "A negative saving is printed as the cost it is.",
        "",
        *_markdown_table(stop_rows, _STOP_FORMATS),
        "",
    ]
    if task.robot.drives is not None:
        lines += [
            "Caveat: the electrical constants are assumptions (RB08A3: the whole drive "
            "train; Puma 560: k_t and R), see the [drives] notes of the robot file "
            f"({task.robot.source}).",
            "",
        ]
    return "\n".join(lines)


def run_study(
    task: Task,
    points: int,
    out: Path,
    *,
    method: str = "epsilon",
    models=None,
    progress: bool = True,
) -> dict:
    """Fronts under every model, the cross table, the stop-and-go comparison; writes ``out``.

    Returns ``{"markdown", "cross_table", "stop_and_go", "fronts"}``.
    """
    start = time.perf_counter()
    models = supported_models(task) if models is None else tuple(models)
    problems, fronts, picks = {}, {}, {}
    for m in models:
        problems[m] = task.problem(energy=m)
        fronts[m] = _front_of(problems[m], m, points, method, progress)
        picks[m] = _picks(fronts[m], m)
    cross = cross_table(picks, models)
    stop_rows, stop = _stop_and_go_rows(task, problems, picks, models)
    out.mkdir(parents=True, exist_ok=True)
    all_fronts = pd.concat(list(fronts.values()), ignore_index=True)
    write_frame_atomic(all_fronts, out / "fronts.csv")
    write_frame_atomic(cross, out / "cross_table.csv")
    write_frame_atomic(stop_rows, out / "stop_and_go.csv")
    title = (f"{task.name} ({task.robot.name}, {task.limits_note}): time–energy fronts under "
             "each energy model; values exact (kinematics.energy_values)")  # fmt: skip
    _plot(fronts, picks, stop, models, title, out / "energy_models.png")
    knees = {  # each model's knee, rebuilt from its durations (the rows keep no spline)
        f"{m}_knee": problems[m].trajectory(_durations(picks[m]["knee"], task.n_segments))
        for m in models
    }
    _figures.save_trajectories_and_robot(
        out, task.robot, knees, f"{models[0]}_knee",
        f"{task.name}: {task.robot.name} along the {models[0]} knee",
    )  # fmt: skip
    timings = {"points": points, "method": method, "total_s": time.perf_counter() - start}
    markdown = _summary(task, cross, stop_rows, models, timings)
    write_atomic(out / "summary.md", markdown)
    return {"markdown": markdown, "cross_table": cross, "stop_and_go": stop_rows,
            "fronts": fronts}  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    parser = make_parser("python -m studies.energy_models", __doc__)
    parser.add_argument("--task", required=True, type=task_spec, help="task name or TOML file")
    parser.add_argument("--points", type=front_points, default=9, help="points per front")
    parser.add_argument("--method", choices=["epsilon", "weighted"], default="epsilon",
                        help="sweep of every front")  # fmt: skip
    parser.add_argument(
        "--out", type=output_dir, help="output folder (default results/energy_models/<task>)"
    )
    parser.add_argument("--models", nargs="+", choices=ENERGY_MODELS,
                        help="energy models to compare (default: every model the robot "
                        "supports; the electrical ones need a robot with drives)")  # fmt: skip
    add_robot_option(parser)
    args = parser.parse_args(argv)
    task = load_task_or_exit(parser, args.task, args.robot)
    out = args.out or Path("results/energy_models") / run_tag(task, args.robot)
    supported = supported_models(task)
    models = supported if args.models is None else tuple(dict.fromkeys(args.models))
    missing = [m for m in models if m not in supported]
    if missing:
        parser.error(
            f"argument --models: robot {task.robot.name!r} has no drive data for "
            f"{', '.join(missing)} (it supports {', '.join(supported)})"
        )
    print(f"{task.name}: {len(models)} energy models × {args.points} points, writing to {out}/")
    numbers = run_study(task, args.points, out, method=args.method, models=models)
    print(numbers["markdown"])
    print(f"wrote {out}/: fronts.csv, cross_table.csv, stop_and_go.csv, energy_models.png, "
          "trajectories.json, trajectories.parquet (.INFEASIBLE.parquet: any outside its "
          "limits), robot.png, summary.md")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
