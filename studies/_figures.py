"""Figures of the studies (matplotlib stays here, out of the core packages).

* :func:`plot_front`: the time–energy front, knee, and the baselines; a baseline that
  violates a limit is drawn hollow and grey with "violates limits ×r" beside it, so it
  never looks better than the front at a glance.
* :func:`plot_profiles`: joint profiles in their own units, limits dashed.
* :func:`plot_normalised_profiles`: q̇/v_max, q̈/a_max, q⃛/j_max and τ/τ_max, all
  within ±1 when the limits hold; intervals where a ratio exceeds ``BINDING`` are
  shaded, waypoint times are vertical lines.
* :func:`plot_family_fronts`: the ε fronts of several trajectory families beside the
  lower bound, the reference transcription and the baselines (``studies.families``).
* :func:`plot_jerk_profiles`: q⃛/j_max of several trajectories, knots marked: the
  5-3-5's jerk jumps at its interior knots, the septic's continuity.
* :func:`speed_figure` (``studies.cartesian``): ṡ along s against the speeds the joint
  velocity and tool speed limits allow, and below it every enforced limit's worst
  ratio over the joints along s, from the problem's own dense check.
* :func:`plot_robot`: a 3D stick figure of the robot at several instants of a
  trajectory, with its joint axes, tool frame and the traced tool path.

Every title says whether the torque limits were enforced and shows the peak torque
ratio.
"""

from __future__ import annotations

import textwrap
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.text import Annotation

from kinematics.energy_models import ENERGY_MODEL_UNITS
from optim.solution import energy_column
from studies._common import sample_times, trajectory_frame
from studies._trajectories import write_trajectories

__all__ = [
    "BINDING",
    "binding_intervals",
    "plot_family_fronts",
    "plot_front",
    "plot_jerk_profiles",
    "plot_normalised_profiles",
    "plot_profiles",
    "plot_robot",
    "save_trajectories_and_robot",
    "speed_figure",
]

BINDING = 0.99  # |ratio| above this marks a binding interval
_VIOLATION = 1.0 + 1e-6


def violation_note(worst_limit_ratio: float) -> str:
    """``"violates limits ×1.06"`` for a trajectory above its limits, else ``""``."""
    if worst_limit_ratio > _VIOLATION:
        return f"violates limits ×{worst_limit_ratio:.2f}"
    return ""


_PREFIX = {0: "q", 1: "qd", 2: "qdd", 3: "qddd", "tau": "tau"}


def _columns(frame, prefix: str) -> np.ndarray:
    """The (N, dof) block ``{prefix}{j}_*`` of a trajectory frame."""
    names = [c for c in frame.columns if c.split("_")[0].rstrip("0123456789") == prefix]
    return frame[names].to_numpy()


def _text_height(text: str, fontsize_pt: float) -> float:
    """Height in inches of ``text`` (its lines at matplotlib's 1.2 line spacing), a bit over."""
    return (text.count("\n") + 1) * 1.25 * fontsize_pt / 72.0


def _fixed_layout(fig, grid: tuple[int, int], *, left: float, right: float, top: float,
                  bottom: float, wspace: float, hspace: float) -> None:  # fmt: skip
    """Place a figure's ``grid`` (rows, columns) of axes with margins and gaps in inches.

    ``top`` is the space below the figure's suptitle (which sits 2 % of the height
    below the top edge, :func:`_text_height` tall).

    A fixed layout instead of matplotlib's constrained layout, which measures every
    tick label of every axes twice per draw (a third of a small ``studies.pareto`` run);
    the margins are sized for the texts each figure draws (titles, axis labels, tick
    labels of up to 6 characters), and ``tests/test_figures.py`` checks that no label is
    clipped or overlaps another.
    """
    width, height = fig.get_size_inches()
    title = fig._suptitle
    if title is not None:
        top += 0.02 * height + _text_height(title.get_text(), title.get_fontsize())
    rows, columns = grid
    axis_width = (width - left - right - (columns - 1) * wspace) / columns
    axis_height = (height - top - bottom - (rows - 1) * hspace) / rows
    fig.subplots_adjust(left=left / width, right=1.0 - right / width, top=1.0 - top / height,
                        bottom=bottom / height, wspace=wspace / axis_width,
                        hspace=hspace / axis_height)  # fmt: skip


def binding_intervals(t: np.ndarray, ratio: np.ndarray, level: float = BINDING) -> np.ndarray:
    """Time intervals where any column of ``|ratio|`` exceeds ``level``.

    Parameters
    ----------
    t : ndarray, shape (N,)
        Sorted sample times, s.
    ratio : ndarray, shape (N, dof)
        Quantity / limit at those times.

    Returns
    -------
    ndarray, shape (K, 2)
        ``[start, end]`` in s of each maximal run of consecutive samples above the level.
    """
    above = np.any(np.abs(ratio) > level, axis=1).astype(np.int8)
    edges = np.diff(np.concatenate([[0], above, [0]]))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
    return np.column_stack([t[starts], t[ends]]) if starts.size else np.empty((0, 2))


def _baseline_marker(ax, x, y, marker, name, worst_limit_ratio, ms=10):
    """A baseline point: filled when within its limits, else hollow grey and labelled.

    A baseline that violates a limit is drawn hollow, grey, and both its legend entry
    and a note beside the marker say "violates limits ×r", so it never reads as a
    better trajectory than the (feasible) front it may lie below.
    """
    note = violation_note(worst_limit_ratio)
    if not note:
        ax.plot(x, y, marker, ms=ms, label=name)
        return
    ax.plot(x, y, marker, ms=ms, mfc="none", mec="grey", mew=1.5, color="grey",
            label=f"{name}: {note} (infeasible)")  # fmt: skip
    ax.annotate(f"{note}\n(infeasible)", (x, y), xytext=(10, 8), textcoords="offset points",
                color="dimgrey", fontsize=8, va="bottom")  # fmt: skip


def _keep_notes_inside(fig) -> None:
    """Move every annotation that sticks out of its axes to the other side of its point.

    :func:`_baseline_marker` writes its note up and to the right of the marker, which
    leaves the axes when the baseline is the rightmost (or topmost) point, e.g. the
    slow stop-and-go plan. Call once the layout is final (it draws the figure).
    """
    fig.canvas.draw()  # the final positions and text extents
    renderer = fig.canvas.get_renderer()
    for ax in fig.axes:
        box = ax.get_window_extent(renderer)
        for note in ax.texts:
            if not isinstance(note, Annotation):
                continue
            extent = note.get_window_extent(renderer)
            dx, dy = note.xyann  # offset points from the marker
            if extent.x1 > box.x1 or extent.x0 < box.x0:  # left of the marker instead
                dx = -dx
                note.set_horizontalalignment("right" if dx < 0 else "left")
            if extent.y1 > box.y1 or extent.y0 < box.y0:  # below it instead
                dy = -dy
                note.set_verticalalignment("top" if dy < 0 else "bottom")
            note.xyann = (dx, dy)


def _crowding(times: np.ndarray, span: tuple[float, float]) -> int:
    """How many of ``times`` lie in the fastest tenth of the front's time span."""
    low, high = span
    return int(np.sum(times <= low + 0.1 * (high - low)))


#: Each energy model in words, for labels (the unit from :func:`energy_unit`).
MODEL_NAMES = {
    "torque_squared": "∫Σ τ² dt",
    "copper_loss": "copper loss ∫Σ R i² dt",
    "electrical_regen": "electrical energy drawn, with regeneration",
    "electrical_no_regen": "electrical energy drawn, no regeneration",
    "mechanical_positive_work": "positive mechanical work ∫Σ max(τ q̇, 0) dt",
}


def energy_unit(model: str) -> str:
    """``"(N·m)²·s"`` for ``torque_squared``, else ``"J"``."""
    return "(N·m)²·s" if ENERGY_MODEL_UNITS[model] == "N2m2s" else "J"


def energy_label(model: str) -> str:
    """``"copper loss ∫Σ R i² dt [J]"``: the model in words, with its unit."""
    return f"{MODEL_NAMES.get(model, model)} [{energy_unit(model)}]"


def _energy_axis(model: str) -> tuple[float, str]:
    """(divisor, axis label) of a front's energy: ∫Στ² in 10³ (N·m)²·s, the J models in J."""
    scale = 1e3 if ENERGY_MODEL_UNITS[model] == "N2m2s" else 1.0
    unit = f"10³ {energy_unit(model)}" if scale > 1 else energy_unit(model)
    return scale, f"energy E = {MODEL_NAMES.get(model, model)} [{unit}]"


def plot_front(front, picks, bases, title: str, path: Path, lower_bound_s=None,
               model: str = "torque_squared") -> None:  # fmt: skip
    """The front (both methods), the knee and the baselines; left full, right zoomed.

    The ε-constraint points are the front drawn as a line; the weighted-sum points are
    drawn hollow on top, and their legend entry says how many crowd into the fastest
    tenth of the front (a weighted sum of T and E places its points unevenly on a
    curved front; the legend says whether the ε caps are evenly spaced in T or placed by
    hypervolume, from the caps' parameters). ``lower_bound_s``: the proven
    lower bound on T (:func:`optim.time_lower_bound`), drawn as a vertical line on the
    full view when finite. The legend sits below the two views, outside the data.
    ``model``: the energy the front minimised, drawn and labelled (its
    :func:`optim.solution.energy_column`; the baselines' ``objective_energy`` unless
    ``torque_squared``, their ``energy_N2m2s``).
    """
    energy, (scale, ylabel) = energy_column(model), _energy_axis(model)

    def base_energy(base) -> float:
        return base.energy_N2m2s if energy == "energy_N2m2s" else base.objective_energy

    fig, axes = plt.subplots(1, 2, figsize=(13, 6.6))
    knee = front.loc[picks["knee"]]
    ok_all = front[front["success"].astype(bool)]
    span = (float(ok_all["total_time_s"].min()), float(ok_all["total_time_s"].max()))
    style = {"epsilon": dict(fmt="s-", ms=4, lw=1.2, zorder=3),
             "weighted": dict(fmt="o", ms=7, mfc="none", mew=1.2, zorder=4)}  # fmt: skip
    for a, ax in enumerate(axes):
        for method in ("epsilon", "weighted"):
            part = front[front["method"] == method]
            ok = part[part["success"].astype(bool)].sort_values("total_time_s")
            if ok.empty:
                continue
            on = ok[ok["on_front"].astype(bool)]
            off = ok[~ok["on_front"].astype(bool)]
            kw = dict(style[method])
            fmt = kw.pop("fmt")
            times = on["total_time_s"].to_numpy()
            caps = np.sort(part["parameter"].to_numpy(dtype=float)) if "parameter" in part else []
            even = len(caps) < 3 or np.allclose(np.diff(caps), np.diff(caps)[0], rtol=1e-9)
            label = {
                "epsilon": f"5-3-5, ε-constraint: {len(on)} non-dominated points, T caps "
                + ("evenly spaced" if even else "where they add the most hypervolume"),
                "weighted": f"5-3-5, weighted sum: {len(on)} non-dominated points, "
                f"{_crowding(times, span)} of them in the fastest tenth of the front",
            }[method]
            ax.plot(times, on[energy] / scale, fmt, label=label if a == 0 else None, **kw)
            if len(off):
                ax.plot(off["total_time_s"], off[energy] / scale, "x", color="grey",
                        label=f"{method}: dominated" if a == 0 else None)  # fmt: skip
        ax.plot(knee["total_time_s"], knee[energy] / scale, "*", ms=16, color="crimson",
                label="knee" if a == 0 else None, zorder=5)  # fmt: skip
        ax.set_xlabel("total time T [s]")
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
        if a == 1:  # zoom on the front, baselines left out
            T, E = ok_all["total_time_s"], ok_all[energy] / scale
            pad_t, pad_e = 0.08 * max(np.ptp(T), 1e-3), 0.08 * max(np.ptp(E), 1e-3)
            ax.set_xlim(T.min() - pad_t, T.max() + pad_t)
            ax.set_ylim(E.min() - pad_e, E.max() + pad_e)
            ax.set_title("zoom on the front (baselines: left)", fontsize=9)
            continue
        for key, marker in (("cubic", "^"), ("stop_and_go", "D")):
            base = bases[key]
            _baseline_marker(ax, base.total_time_s, base_energy(base) / scale, marker,
                             base.name, base.worst_limit_ratio)  # fmt: skip
        if lower_bound_s is not None and np.isfinite(lower_bound_s):
            ax.axvline(lower_bound_s, color="k", ls=":", lw=1.2,
                       label=f"proven lower bound on T: {lower_bound_s:.3f} s "
                       "(v, a, j limits; optim.time_lower_bound)")  # fmt: skip
        ax.set_title("front and baselines", fontsize=9)
    fig.suptitle(title, fontsize=10)
    legend = fig.legend(loc="lower center", ncol=2, fontsize=8)
    below = legend.get_window_extent(fig.canvas.get_renderer()).height / fig.dpi  # inches
    _fixed_layout(fig, (1, 2), left=0.75, right=0.15, top=0.3, bottom=below + 0.6, wspace=0.85,
                  hspace=0.0)  # fmt: skip
    _keep_notes_inside(fig)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_family_fronts(front, table, title: str, path: Path, *, torque_limits: bool,
                       note: str = "") -> None:  # fmt: skip
    """Energy vs time of every family's front; bound and reference as vertical lines.

    ``front`` has a ``family`` column (rows of :func:`optim.pareto.solve_point`);
    ``table`` the ``studies.families`` rows (``kind`` bound / reference / baseline).
    ``torque_limits``: whether the families' NLPs enforced the torque limits; the
    reference transcription never does, and then its legend entry says so (it is no
    upper reference for the torque-limited problem). ``note`` is printed under the axes
    (e.g. what a feature of a front is).
    """
    fig, ax = plt.subplots(figsize=(9, 6.4), layout="constrained")
    for family, part in front.groupby("family", sort=False):
        ok = part[part["success"].astype(bool)].sort_values("total_time_s")
        ax.plot(ok["total_time_s"], ok["energy_N2m2s"] / 1e3, "o-", ms=4, lw=1.2,
                label=f"{family} (T_min {ok['total_time_s'].min():.3f} s)")  # fmt: skip
    styles = {"bound": ("k", "--"), "reference": ("tab:purple", ":")}
    for _, row in table[table["kind"].isin(list(styles))].iterrows():
        color, style = styles[row["kind"]]
        extra = ""
        if row["kind"] == "reference":
            extra = ", kinematic limits only" + (
                ": IGNORES the torque limits the families respect"
                if torque_limits
                else " (as the families here)"
            )
        elif row["kind"] == "bound":
            extra = ", v/a/j limits: no trajectory is faster"
        ax.axvline(row["T_min_s"], color=color, ls=style, lw=1.2,
                   label=f"{row['trajectory']}: {row['T_min_s']:.3f} s{extra}")  # fmt: skip
    for (_, row), marker in zip(table[table["kind"] == "baseline"].iterrows(), "^D", strict=False):
        _baseline_marker(ax, row["T_min_s"], row["E_at_T_min_N2m2s"] / 1e3, marker,
                         row["trajectory"], row["worst_limit_ratio"], ms=9)  # fmt: skip
    ax.set_xlabel("total time T [s]")
    ax.set_ylabel("energy E = ∫Σ τ² dt [10³ (N·m)²·s]")
    wrapped = [textwrap.fill(line, 120) for line in note.splitlines() if line]
    ax.set_title("\n".join([title, *wrapped]), fontsize=8)
    ax.grid(alpha=0.3)
    fig.legend(loc="outside lower center", fontsize=7, ncol=1)
    _keep_notes_inside(fig)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_jerk_profiles(trajectories: dict, jerk_limit, jumps: dict, title: str, path) -> None:
    """q⃛ⱼ/j_max,ⱼ of each trajectory (one panel each, all joints), knots dotted.

    ``jumps[name]`` is the largest jerk jump across an interior knot over the limit,
    shown in the panel title.
    """
    names = list(trajectories)
    fig, axes = plt.subplots(len(names), 1, figsize=(11, 2.4 * len(names) + 0.6),
                             sharey=True, squeeze=False, constrained_layout=True)  # fmt: skip
    for ax, name in zip(axes[:, 0], names, strict=True):
        trajectory = trajectories[name]
        t = np.union1d(np.linspace(0.0, trajectory.duration, 4001), trajectory.breakpoints)
        jerk = trajectory.evaluate(t, 3) / np.asarray(jerk_limit, float)
        for j in range(jerk.shape[1]):
            ax.plot(t, jerk[:, j], lw=1, label=f"J{j + 1}")
        for knot in trajectory.breakpoints[1:-1]:
            ax.axvline(knot, color="grey", ls=":", lw=0.7)
        ax.axhline(1.0, color="k", ls="--", lw=0.8)
        ax.axhline(-1.0, color="k", ls="--", lw=0.8)
        ax.set_ylabel("q⃛ / j_max")
        ax.set_title(f"{name}: T = {trajectory.duration:.3f} s, largest jerk jump at an "
                     f"interior knot {jumps[name]:.2e} × j_max", fontsize=9)  # fmt: skip
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=7, ncol=6, loc="upper right")
    axes[-1, 0].set_xlabel("t [s] (dotted: knots)")
    fig.suptitle(title, fontsize=9)
    fig.savefig(path, dpi=120)
    plt.close(fig)


#: The ratio panel of :func:`speed_figure`: dense-check name, legend label, colour (the
#: tool speed red as the top panel's tool speed limit)
_LIMIT_LINES = (
    ("velocity", "velocity |q̇|/q̇_max", "C2"),
    ("acceleration", "acceleration |q̈|/q̈_max", "C1"),
    ("jerk", "jerk |q⃛|/q⃛_max", "C4"),
    ("torque", "torque |τ|/τ_max", "C5"),
    ("position", "position |q − mid|/half range", "C7"),
    ("tool_speed", "tool speed |ṗ|/v_tool", "C3"),
)
_OFF = {"jerk": "jerk limits off", "torque": "torque limits off",
        "tool_speed": "no tool speed limit"}  # fmt: skip


def speed_figure(problem, solution, name: str):
    """ṡ along s over the speeds the limits allow (top), every limit's ratio (bottom).

    Top: the path speed ṡ (m/s) of ``solution`` (an :class:`optim.PathProblem`
    solution) against the ṡ the joint velocity limits allow, min over joints of
    v_max/|q′(s)|, and the tool speed limit, v_tool/|p′(s)| (s is not arc length inside
    a septic blend). Bottom, sharing s (m): for each limit ``problem`` enforces,
    max over joints of |value|/limit from its independent dense check
    (:meth:`optim.PathProblem.check`: every ``check_period_s`` and both sides of every
    knot), the sample times mapped to s by the solution's time law; a limit the problem
    does not enforce is named in the legend's title instead. ``name``: the task's, in
    the title. Returns the Figure (the caller saves and closes it).
    """
    fig, (ax, low) = plt.subplots(2, 1, figsize=(8, 8), sharex=True, layout="constrained",
                                  height_ratios=(1.0, 1.15))  # fmt: skip
    law = solution.trajectory.law
    path, g = problem.joints.path, problem.joints.grid
    t = np.linspace(0.0, law.duration, 3000)
    cap = np.min(problem.limits.velocity / np.maximum(np.abs(g.dq_rad_m), 1e-12), axis=1)
    ax.plot(law.derivative(t, 0), law.derivative(t, 1), label="ṡ (minimum time)")
    top = 1.2 * max(np.max(law.v_m_s), 1e-9)
    above = f" (≥ {np.min(cap):.3g} m/s: above the plot)" if np.min(cap) > top else ""
    ax.plot(g.s_m, cap, "k:", label=f"joint velocity limits allow{above}")
    if problem.tool_speed_m_s is not None:  # s is not arc length inside a blend: ṡ ≠ |ṗ|
        s = np.linspace(0.0, path.length_m, 1500)
        tool = problem.tool_speed_m_s / np.linalg.norm(path.derivative(s, 1), axis=1)
        ax.plot(s, tool, color="C3", ls="--", label="tool speed limit allows (v_tool / |p′(s)|)")
    ax.set_ylim(0, top)
    ax.set_ylabel("ṡ (m/s)")
    ax.set_title(f"{name}: T_min = {solution.total_time_s:.3f} s")
    ax.legend()
    _limit_ratio_panel(low, problem, solution)
    return fig


def _limit_ratio_panel(ax, problem, solution) -> None:
    """Each enforced limit's worst ratio over the joints along s (:func:`speed_figure`)."""
    enforced = {"jerk": problem.jerk_limits, "torque": problem.torque_limits,
                "tool_speed": problem.tool_speed_m_s is not None}  # fmt: skip
    law = solution.trajectory.law
    dense = problem.check(solution.trajectory)
    peak = 1.0
    for name, label, color in _LIMIT_LINES:
        if not enforced.get(name, True):
            continue
        times, ratios = dense[name]
        s = law.derivative(times, 0)
        order = np.argsort(s, kind="stable")
        worst = np.max(ratios, axis=1)[order]
        peak = max(peak, float(np.max(worst)))
        over = " (max over joints)" if ratios.shape[1] > 1 else ""
        ax.plot(s[order], worst, color=color, lw=1.0,
                label=f"{label}{over}, peak {np.max(worst):.3f}")  # fmt: skip
    ax.axhline(1.0, color="k", ls="--", lw=0.9, zorder=5, label="limit (ratio 1)")
    off = [note for name, note in _OFF.items() if not enforced[name]]
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2, fontsize=8,
              title=f"not drawn: {'; '.join(off)}" if off else None,
              title_fontsize=8)  # fmt: skip
    ax.set_ylim(0.0, 1.08 * peak)
    ax.set_xlabel("s (m)")
    ax.set_ylabel("ratio (1 = limit)")
    ax.set_title(f"worst |value| / limit over the joints, dense check (every "
                 f"{problem.check_period_s * 1e3:g} ms, both sides of every knot)",
                 fontsize=10)  # fmt: skip


def _waypoint_times(row) -> np.ndarray:
    columns = sorted(
        (c for c in row.index if c.startswith("duration_") and c.endswith("_s")),
        key=lambda c: int(c.split("_")[1]),
    )
    return np.cumsum(np.r_[0.0, row[columns].to_numpy(dtype=float)])


def _column_title(label: str, row) -> str:
    """Name, T and the energy the row minimised (:func:`optim.solution.energy_column`)."""
    energy = energy_column(row)
    shown = (f"{row[energy] / 1e3:.1f}·10³ (N·m)²·s" if energy == "energy_N2m2s"
             else f"{row[energy]:.1f} J ({row['energy_model']})")  # fmt: skip
    return (
        f"{label.replace('_', '-')}: T = {row['total_time_s']:.3f} s\n"
        f"E = {shown}, peak τ/τ_max {row['peak_torque_ratio']:.3f}"
    )


def _profile_panels(task, trajectories, front, picks, axes, rows):
    """Yield (ax, t, values, bound, row, ylabel, first column) for every profile panel.

    Columns are the picked trajectories (their title set here), rows the quantities
    ``(ylabel, derivative or "tau", bound)``; ``values`` are the 2 ms samples, (N, dof).
    """
    for c, (label, trajectory) in enumerate(trajectories.items()):
        frame = trajectory_frame(trajectory, task.robot)
        t = frame["t_s"].to_numpy()
        row = front.loc[picks[label]]
        axes[0, c].set_title(_column_title(label, row), fontsize=8)
        for r, (ylabel, derivative, bound) in enumerate(rows):
            values = _columns(frame, _PREFIX[derivative])
            yield axes[r, c], t, values, bound, row, derivative, c == 0 and ylabel
        axes[-1, c].set_xlabel("t [s]")


PROFILE_QUANTITIES = (
    ("q [rad]", 0),
    ("q̇ [rad/s]", 1),
    ("q̈ [rad/s²]", 2),
    ("q⃛ [rad/s³]", 3),
    ("τ [N·m]", "tau"),
)


def _limit_band(limits, derivative, joint: int):
    """(lower, upper) limit of one joint and quantity, or None when the robot has none."""
    if derivative == 0:
        return tuple(limits.position[joint])
    bound = {1: limits.velocity, 2: limits.acceleration, 3: limits.jerk, "tau": limits.torque}[
        derivative
    ]
    return None if bound is None else (-float(bound[joint]), float(bound[joint]))


_GRID = {"axes.grid": True, "grid.alpha": 0.3}  # as rcParams: no per-axes tick resets


@matplotlib.rc_context({**_GRID, "xtick.labelsize": 7, "ytick.labelsize": 7})
def plot_profiles(task, trajectories, front, picks, title: str, path: Path) -> None:
    """Position, velocity, acceleration, jerk, torque in their units, one panel per joint.

    One row per joint, one column per quantity; the picked trajectories (time-optimal,
    knee, energy-optimal) overlaid in one colour each. Each panel draws that joint's
    limits (position range, ±velocity, ±acceleration, ±jerk, ±torque) as black dashed
    lines, and its vertical axis spans the limits with a 12 % margin, so every limit is
    visible and the distance of the motion from it reads at a glance.
    """
    limits = task.limits
    dof = task.robot.n_joints
    fig, axes = plt.subplots(dof, len(PROFILE_QUANTITIES), figsize=(16, 2.0 * dof + 1.6),
                             sharex=True, squeeze=False)  # fmt: skip
    colors = ("tab:blue", "tab:orange", "tab:green", "tab:red")
    for k, (label, trajectory) in enumerate(trajectories.items()):
        frame = trajectory_frame(trajectory, task.robot)
        t = frame["t_s"].to_numpy()
        row = front.loc[picks[label]]
        name = _column_title(label, row).replace("\n", ", ")
        for c, (_, derivative) in enumerate(PROFILE_QUANTITIES):
            values = _columns(frame, _PREFIX[derivative])
            for j in range(dof):
                ax = axes[j, c]
                ax.plot(t, values[:, j], color=colors[k % len(colors)], lw=1,
                        label=name if (j, c) == (0, 0) else None)  # fmt: skip
                if derivative == 0:
                    ax.plot(_waypoint_times(row), task.waypoints_rad[:, j], ".",
                            color=colors[k % len(colors)], ms=3)  # fmt: skip
    for j in range(dof):
        for c, (ylabel, derivative) in enumerate(PROFILE_QUANTITIES):
            ax = axes[j, c]
            band = _limit_band(limits, derivative, j)
            if band is not None:
                low, high = band
                for level in band:
                    ax.axhline(level, color="k", ls="--", lw=0.9)
                margin = 0.12 * (high - low)
                ax.set_ylim(low - margin, high + margin)
            ax.set_ylabel(f"J{j + 1} {ylabel}", fontsize=8)
    for c in range(len(PROFILE_QUANTITIES)):
        axes[-1, c].set_xlabel("t [s]")
    no_torque = "" if limits.torque is not None else " (the robot has no torque limits)"
    fig.suptitle(
        f"{title}\njoint profiles; black dashed: the joint's limits{no_torque}; dots: waypoints",
        fontsize=10,
    )
    fig.legend(loc="lower center", ncol=len(trajectories), fontsize=8)
    _fixed_layout(fig, axes.shape, left=0.65, right=0.12, top=0.08, bottom=0.78, wspace=0.65,
                  hspace=0.12)  # fmt: skip
    fig.savefig(path, dpi=90)
    plt.close(fig)


@matplotlib.rc_context(_GRID)
def plot_normalised_profiles(task, trajectories, front, picks, title: str, path: Path) -> None:
    """q̇/v_max, q̈/a_max, q⃛/j_max, τ/τ_max (±1 = the limit); binding intervals shaded."""
    limits = task.limits
    rows = [("q̇ / v_max", 1, limits.velocity), ("q̈ / a_max", 2, limits.acceleration),
            ("q⃛ / j_max", 3, limits.jerk)]  # fmt: skip
    if limits.torque is not None:
        rows.append(("τ / τ_max", "tau", limits.torque))
    fig, axes = plt.subplots(len(rows), 3, figsize=(14, 2.6 * len(rows) + 1.4), sharex="col",
                             sharey=True)  # fmt: skip
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    panels = _profile_panels(task, trajectories, front, picks, axes, rows)
    for ax, t, values, bound, row, _, ylabel in panels:
        ratio = values / bound
        for start, end in binding_intervals(t, ratio):
            ax.axvspan(start, max(end, start + 0.004), color="orange", alpha=0.25, lw=0)
        for j in range(ratio.shape[1]):
            ax.plot(t, ratio[:, j], color=colors[j % len(colors)], lw=1, label=f"J{j + 1}")
        for x in _waypoint_times(row):
            ax.axvline(x, color="k", lw=0.6, alpha=0.35)
        ax.axhline(1.0, color="k", ls="--", lw=0.8)
        ax.axhline(-1.0, color="k", ls="--", lw=0.8)
        ax.set_ylim(-1.15, 1.15)
        peak = float(np.max(np.abs(ratio)))
        ax.text(0.99, 0.03, f"peak {peak:.3f} (2 ms samples)", transform=ax.transAxes,
                ha="right", fontsize=7)  # fmt: skip
        if ylabel:
            ax.set_ylabel(ylabel)
    axes[0, 0].legend(fontsize=7, ncol=6, loc="upper left")
    fig.suptitle(
        f"{title}\nprofiles / limits (±1 dashed); shaded: |ratio| > {BINDING} (binding); "
        "vertical lines: waypoint times",
        fontsize=10,
    )
    column_titles = _text_height("\n", 8) + 0.08
    _fixed_layout(fig, axes.shape, left=0.75, right=0.12, top=0.02 + column_titles, bottom=0.55,
                  wspace=0.15, hspace=0.12)  # fmt: skip
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _robot_geometry(robot, q: np.ndarray, axis_length_m: float):
    """Link polylines (K, n+2, 3), joint-axis segments (K, n, 2, 3), tool frames (K, 4, 4)."""
    frames = robot.fk_frames(q)  # (K, n+1, 4, 4), frame i after joint i
    tool = robot.fk(q)  # (K, 4, 4), with the tool transform
    links = np.concatenate([frames[:, :, :3, 3], tool[:, None, :3, 3]], axis=1)
    origins = frames[:, :-1, :3, 3]  # joint i turns about z of frame i-1 (standard DH)
    axes = frames[:, :-1, :3, 2]
    half = 0.5 * axis_length_m * axes
    return links, np.stack([origins - half, origins + half], axis=2), tool


def _draw_robot(ax, links, axis_segments, tool, alpha: float, axis_length_m: float) -> list:
    """One pose: links, joint axes, tool frame (x red, y green, z blue); returns artists."""
    artists = ax.plot(*links.T, "-o", color="0.25", lw=2.5, ms=3.5, alpha=alpha)
    for segment in axis_segments:
        artists += ax.plot(*segment.T, color="tab:purple", lw=1.2, alpha=alpha)
    for k, color in enumerate(("tab:red", "tab:green", "tab:blue")):
        end = tool[:3, 3] + axis_length_m * tool[:3, k]
        artists += ax.plot(*np.stack([tool[:3, 3], end]).T, color=color, lw=1.8, alpha=alpha)
    return artists


def _joint_labels(robot, links, tool, axis_length_m: float) -> list[tuple[str, np.ndarray]]:
    """Names at one pose: "base", the joints (coinciding origins share one label), "tool".

    ``links`` (n+2, 3) are the frame origins and the tool point of one pose (from
    :func:`_robot_geometry`); joint i+1 sits at origin i. Joints whose origins lie
    within ``axis_length_m / 2`` of each other (a spherical wrist) get one label
    ``"J4–J6"``; every label is offset from its point by ``axis_length_m / 2``.
    """
    labels, start = [], 0
    n = robot.n_joints
    while start < n:
        stop = start + 1
        while stop < n and np.linalg.norm(links[stop] - links[start]) < 0.5 * axis_length_m:
            stop += 1
        name = f"J{start + 1}" if stop == start + 1 else f"J{start + 1}–J{stop}"
        labels.append((name, links[start] + [0.5 * axis_length_m, 0.0, 0.5 * axis_length_m]))
        start = stop
    base = links[0] - [0.0, 0.0, 1.5 * axis_length_m]
    labels.append(("base", base))
    labels.append(("tool", tool[:3, 3] + [0.0, 0.0, -1.2 * axis_length_m]))
    return labels


def plot_robot(
    robot,
    t_s: np.ndarray,
    q_rad: np.ndarray,
    title: str,
    path: Path,
    *,
    instants: int = 5,
    animation_path: Path | None = None,
    frames: int = 60,
) -> Path | None:
    """A 3D stick figure of ``robot`` at ``instants`` samples of a joint trajectory.

    ``t_s`` (N,) are sorted sample times in s and ``q_rad`` (N, n) the joint positions
    there (e.g. a trajectory at the 2 ms controller period); the instants are the
    samples nearest ``instants`` evenly spaced times, first and last included.

    Links join the DH frame origins (``robot.fk_frames``) and the tool point
    (``robot.fk``); joint axes are the z axes of frames 0…n−1 (purple), the tool frame
    is drawn x/y/z = red/green/blue; the tool path is traced over the whole motion
    (all samples). Later instants are drawn darker.

    With ``animation_path``, also writes a GIF of ``frames`` evenly spaced instants
    through matplotlib's PillowWriter and returns its path; returns ``None`` (and
    writes no GIF) when Pillow is not installed.
    """
    t = np.asarray(t_s, dtype=float)
    q = np.asarray(q_rad, dtype=float)
    if t.ndim != 1 or q.shape != (t.size, robot.n_joints) or t.size < 2:
        raise ValueError(
            f"t_s (N,) and q_rad (N, {robot.n_joints}) needed, got {t.shape}, {q.shape}"
        )
    duration = float(t[-1] - t[0])

    def nearest(count: int) -> np.ndarray:
        return np.searchsorted(t, np.linspace(t[0], t[-1], count)).clip(0, t.size - 1)

    path_xyz = robot.fk(q)[:, :3, 3]
    reach = float(np.max(np.linalg.norm(robot.fk_frames(q[:: max(1, t.size // 50)])[..., :3, 3],
                                         axis=-1)))  # fmt: skip
    axis_length = 0.08 * max(reach, 1e-3)
    index = nearest(instants)
    times = t[index]
    links, segments, tool = _robot_geometry(robot, q[index], axis_length)

    points = np.concatenate([links.reshape(-1, 3), path_xyz, segments.reshape(-1, 3)])
    low, high = points.min(axis=0), points.max(axis=0)
    pad = 0.08 * max(float(np.max(high - low)), 1e-3)
    low, high = low - pad, high + pad

    def canvas():
        fig = plt.figure(figsize=(7.5, 6.5))
        ax = fig.add_subplot(projection="3d")
        ax.plot(*path_xyz.T, color="tab:orange", lw=1.5, label="tool path")
        ax.set(xlabel="x [m]", ylabel="y [m]", zlabel="z [m]", xlim=(low[0], high[0]),
               ylim=(low[1], high[1]), zlim=(low[2], high[2]))  # fmt: skip
        ax.set_box_aspect(tuple(high - low))
        return fig, ax

    fig, ax = canvas()
    for k in range(instants):
        alpha = 0.25 + 0.75 * k / max(instants - 1, 1)
        _draw_robot(ax, links[k], segments[k], tool[k], alpha, axis_length)
    for text, position in _joint_labels(robot, links[-1], tool[-1], axis_length):
        ax.text(*position, text, fontsize=8, color="black")
    ax.plot(
        [], [], "-o", color="0.25", label=f"links at t = {', '.join(f'{x:.2f}' for x in times)} s"
    )
    axes_label = f"joint axes (J1…J{robot.n_joints}, named at the last instant)"
    ax.plot([], [], color="tab:purple", label=axes_label)
    ax.plot([], [], color="tab:red", label="tool frame x / y / z: red / green / blue")
    ax.legend(fontsize=7, loc="upper left")
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    if animation_path is None:
        return None
    try:
        import PIL  # noqa: F401  (PillowWriter needs it)
        from matplotlib.animation import FuncAnimation, PillowWriter
    except ImportError:
        print(f"skipped {animation_path.name}: Pillow is not installed (pip install pillow)")
        return None
    links, segments, tool = _robot_geometry(robot, q[nearest(frames)], axis_length)
    fig, ax = canvas()
    ax.set_title(title, fontsize=9)
    drawn: list = []

    def update(k):
        for artist in drawn:
            artist.remove()
        drawn[:] = _draw_robot(ax, links[k], segments[k], tool[k], 1.0, axis_length)
        return drawn

    animation = FuncAnimation(fig, update, frames=frames, blit=False)
    animation.save(
        animation_path, writer=PillowWriter(fps=max(1, round(frames / max(duration, 1e-3))))
    )
    plt.close(fig)
    return animation_path


def save_trajectories_and_robot(
    out: Path, robot, trajectories: dict, drawn: str, title: str, fmt: str = "parquet"
) -> None:
    """What every study with a robot leaves beside its summary.

    ``trajectories.json`` + ``trajectories.parquet`` (:func:`studies._trajectories.
    write_trajectories`, the exporter's input; ``trajectories.INFEASIBLE.parquet`` for
    those outside their limits) for ``trajectories`` (name → trajectory), and
    ``robot.png``: the robot along the trajectory named ``drawn``.
    """
    write_trajectories(out, trajectories, robot, fmt)
    trajectory = trajectories[drawn]
    t = sample_times(trajectory.duration)
    plot_robot(robot, t, trajectory.evaluate(t, 0), title, Path(out) / "robot.png")
