"""The study figures: binding intervals, the robot's stick geometry, the files written."""

from __future__ import annotations

import numpy as np
import pytest
from dh_reference import naive_fk, naive_frames

import kinematics
import planning
from studies import _figures
from studies.pareto import _figure_title, _pick
from studies.pareto import main as pareto_main
from studies.tasks import load_task


def test_binding_intervals_are_the_runs_above_the_level():
    t = np.arange(10) * 0.1
    ratio = np.zeros((10, 2))
    ratio[2:4, 0] = 0.995  # run 1: samples 2-3 (joint 1)
    ratio[3:6, 1] = -1.0  # overlaps: merged with run 1 into samples 2-5
    ratio[9, 0] = 0.999  # run 2: the last sample alone
    ratio[7, 1] = 0.99  # exactly the level: not binding
    np.testing.assert_allclose(_figures.binding_intervals(t, ratio), [[0.2, 0.5], [0.9, 0.9]])
    assert _figures.binding_intervals(t, 0.5 * np.ones((10, 2))).shape == (0, 2)


@pytest.mark.parametrize("name", ["rb08a3", "puma560"])
def test_robot_sticks_join_the_dh_frame_origins_and_end_at_the_tool(name):
    robot = kinematics.load_robot(name)
    rng = np.random.default_rng(0)
    q = rng.uniform(-1.0, 1.0, (3, 6))
    links, axes, tool = _figures._robot_geometry(robot, q, axis_length_m=0.1)
    assert links.shape == (3, 8, 3) and axes.shape == (3, 6, 2, 3)
    for k in range(3):
        frames = naive_frames(robot, q[k])  # independent product of DH matrices
        np.testing.assert_allclose(links[k, :7], [f[:3, 3] for f in frames], atol=1e-12)
        np.testing.assert_allclose(tool[k], naive_fk(robot, q[k]), atol=1e-12)
        np.testing.assert_allclose(links[k, 7], tool[k][:3, 3], atol=0)
        for i in range(6):  # joint i+1 turns about z of frame i, centred on its origin
            segment = axes[k, i]
            np.testing.assert_allclose(segment.mean(axis=0), frames[i][:3, 3], atol=1e-12)
            np.testing.assert_allclose(segment[1] - segment[0], 0.1 * frames[i][:3, 2], atol=1e-12)


def test_plot_robot_writes_the_still_and_the_gif(tmp_path):
    task = load_task("paper_joints123")
    trajectory = planning.HybridSpline535(task.waypoints_rad, np.full(task.n_segments, 0.3))
    t = np.linspace(0.0, trajectory.duration, 200)
    q = trajectory.evaluate(t, 0)
    gif = _figures.plot_robot(task.robot, t, q, "test", tmp_path / "robot.png",
                              animation_path=tmp_path / "robot.gif", frames=4)  # fmt: skip
    assert (tmp_path / "robot.png").stat().st_size > 20_000
    if gif is not None:  # Pillow installed
        from PIL import Image

        with Image.open(gif) as image:
            assert image.n_frames == 4


# --- what a reader relies on, as far as matplotlib can tell ------------------------------

from dataclasses import dataclass  # noqa: E402

import matplotlib  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.text import Text  # noqa: E402


@pytest.fixture
def figures(monkeypatch):
    """Every figure the code under test saves, kept open for introspection."""
    saved: list[Figure] = []
    original = Figure.savefig

    def savefig(self, *args, **kwargs):
        saved.append(self)
        return original(self, *args, **kwargs)

    monkeypatch.setattr(Figure, "savefig", savefig)
    yield saved
    for fig in saved:
        matplotlib.pyplot.close(fig)


def _labels(fig) -> list[Text]:
    """Titles, axis labels, annotations, legend entries, figure texts (not tick labels)."""
    texts = [fig._suptitle] if fig._suptitle is not None else []
    texts += list(fig.texts)
    for legend in fig.legends:
        texts += legend.get_texts()
    for ax in fig.axes:
        texts += [ax.title, ax._left_title, ax._right_title, ax.xaxis.label, ax.yaxis.label]
        texts += [t for t in ax.texts]
        if ax.get_legend() is not None:
            texts += ax.get_legend().get_texts()
    unique = list({id(t): t for t in texts}.values())
    return [t for t in unique if t.get_visible() and t.get_text().strip()]


def _renderer(fig):
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    return canvas.get_renderer()


def assert_readable(fig):
    """Every text inside the figure, the labels pairwise disjoint, axes labelled."""
    renderer = _renderer(fig)
    box = fig.bbox
    labels = _labels(fig)
    extents = [t.get_window_extent(renderer) for t in labels]
    drawn = list(labels)
    for ax in fig.axes:
        for axis in (ax.xaxis, ax.yaxis):
            drawn += [tick.label1 for tick in axis._update_ticks() if tick.label1.get_visible()]
    for text in drawn:
        if not text.get_text().strip():
            continue
        e = text.get_window_extent(renderer)
        assert e.x0 >= box.x0 - 1 and e.x1 <= box.x1 + 1, f"clipped: {text.get_text()!r}"
        assert e.y0 >= box.y0 - 1 and e.y1 <= box.y1 + 1, f"clipped: {text.get_text()!r}"
    for ax in fig.axes:  # a note beside a point stays in its panel, not between two
        inside = ax.get_window_extent(renderer)
        for note in ax.texts:
            e = note.get_window_extent(renderer)
            assert e.x0 >= inside.x0 - 1 and e.x1 <= inside.x1 + 1, f"outside: {note.get_text()!r}"
            assert e.y0 >= inside.y0 - 1 and e.y1 <= inside.y1 + 1, f"outside: {note.get_text()!r}"
    for i in range(len(labels)):
        for k in range(i + 1, len(labels)):
            assert not extents[i].overlaps(extents[k]), (
                f"{labels[i].get_text()!r} overlaps {labels[k].get_text()!r}"
            )
    for ax in fig.axes:
        if ax.get_xlabel():  # every labelled axis states its unit
            assert "[" in ax.get_xlabel() or "/" in ax.get_xlabel(), ax.get_xlabel()
        ylabel = ax.get_ylabel() or next(  # a shared y axis is labelled once
            (a.get_ylabel() for a in ax.get_shared_y_axes().get_siblings(ax) if a.get_ylabel()),
            "",
        )
        assert "[" in ylabel or "/" in ylabel, f"no unit on the y axis of {ax.get_title()!r}"


@dataclass(frozen=True)
class _Base:
    name: str
    total_time_s: float
    energy_N2m2s: float
    worst_limit_ratio: float


def _synthetic_front() -> pd.DataFrame:
    rows = []
    for method in ("weighted", "epsilon"):
        t = (
            np.linspace(3.0, 3.5, 21)
            if method == "epsilon"
            else 3.0 + 0.5 * np.linspace(0, 1, 21) ** 4
        )
        for ti in t:
            rows.append({"method": method, "success": True, "on_front": True,
                         "total_time_s": ti, "energy_N2m2s": 6e5 + 2e4 / (ti - 2.5)})  # fmt: skip
    return pd.DataFrame(rows)


def test_front_marks_an_infeasible_baseline_below_the_front(tmp_path, figures):
    front = _synthetic_front()
    knee = int(front["energy_N2m2s"].sub(front["energy_N2m2s"].median()).abs().idxmin())
    bases = {  # the cubic at T_min below the front (infeasible), stop-and-go above it
        "cubic": _Base("classical cubic B-spline", 3.0, 6.2e5, 1.0634),
        "stop_and_go": _Base("stop at every waypoint", 4.6, 9.0e5, 1.0),
    }
    _figures.plot_front(front, {"knee": knee}, bases, "task (robot, limits ×1)\nline two",
                        tmp_path / "front.png", lower_bound_s=1.9)  # fmt: skip
    (fig,) = figures
    assert_readable(fig)
    ok = front[front["success"]]
    checked = 0
    for line in fig.axes[0].get_lines():
        x, y = line.get_xdata(), line.get_ydata()
        if len(x) != 1:
            continue
        better = np.any((x[0] <= ok["total_time_s"]) & (y[0] * 1e3 < ok["energy_N2m2s"]))
        if better and line.get_label() != "knee":  # looks better than a feasible point
            checked += 1
            assert line.get_markerfacecolor() == "none", line.get_label()
            assert "violates limits ×1.06" in line.get_label()
    assert checked == 1  # the cubic
    notes = [t.get_text() for t in fig.axes[0].texts]
    assert any("violates limits ×1.06" in n for n in notes)  # beside the marker too
    legend = " ".join(t.get_text() for t in fig.legends[0].get_texts())
    # the weighted sum's crowding at T_min is stated, not hidden
    assert "weighted sum: 21 non-dominated points, 12 of them in the fastest tenth" in legend


@dataclass(frozen=True)
class _ModelBase(_Base):
    objective_energy: float = float("nan")


def test_the_picks_and_the_front_figure_follow_the_minimised_model(tmp_path, figures):
    # with energy="copper_loss" the energy-optimal pick and the drawn front were ∫Στ²'s
    front = _synthetic_front()
    front["energy_copper_loss_J"] = front["energy_N2m2s"] / 1e3  # falls with T, in J
    front["energy_N2m2s"] = 1e5 * front["total_time_s"]  # rises with T
    front["energy_model"] = "copper_loss"
    picks = _pick(front)
    assert front.loc[picks["energy_optimal"], "total_time_s"] == front["total_time_s"].max()
    assert picks["knee"] not in (picks["time_optimal"], picks["energy_optimal"])
    bases = {"cubic": _ModelBase("classical cubic B-spline", 3.0, 9e5, 1.06, 610.0),
             "stop_and_go": _ModelBase("stop at every waypoint", 4.6, 9e5, 1.0, 900.0)}  # fmt: skip
    _figures.plot_front(front, picks, bases, "task (robot, limits ×1)\nline two",
                        tmp_path / "front.png", model="copper_loss")  # fmt: skip
    (fig,) = figures
    ax = fig.axes[0]
    assert ax.get_ylabel() == "energy E = copper loss ∫Σ R i² dt [J]"
    drawn = {line.get_label(): line.get_ydata() for line in ax.get_lines()}
    assert drawn["knee"][0] == front.loc[picks["knee"], "energy_copper_loss_J"]
    assert any(len(y) == 1 and y[0] == 900.0 for y in drawn.values())  # the stop-and-go's J


def test_a_study_of_another_model_names_it_in_its_titles_table_and_description(tmp_path):
    # the figure titles said "E drawn is ∫Στ²" where the front drawn is the minimised
    # model's; the table had no column of that model and "W [J]" (∫Σ|τq̇| dt, twice the
    # positive work) undefined; the task file's "narrow trade-off" was printed unqualified
    out = tmp_path / "mpw"
    pareto_main(["--task", "pick_and_place", "--points", "3", "--energy",
                 "mechanical_positive_work", "--out", str(out), "--no-figures"])  # fmt: skip
    summary = (out / "summary.md").read_text()
    assert ("(The task file's description, written for its energy model torque_squared; this "
            "run minimises mechanical_positive_work.)") in summary  # fmt: skip
    header = next(line for line in summary.splitlines() if line.startswith("| trajectory |"))
    assert header.split(" | ")[1:5] == ["T [s]", "E [(N·m)²·s]", "mechanical_positive_work [J]",
                                        "W_abs [J]"]  # fmt: skip
    assert "W_abs = ∫Σ abs(τ·q̇) dt the absolute mechanical work" in summary
    front = pd.read_csv(out / "front.csv")
    lowest = front["energy_mechanical_positive_work_J"].min()
    assert f"| {lowest:.6g} |" in summary  # the energy-optimal row shows the minimised energy
    # an energy compared across times says both (13.57 s against the cubic's 3.375 s)
    slow = front.loc[front["energy_mechanical_positive_work_J"].idxmin(), "total_time_s"]
    fast = front["total_time_s"].min()
    assert (f"| energy of the min-energy 5-3-5 vs the cubic B-spline ({slow:.4g} s against "
            f"{fast:.4g} s; it violates limits") in summary  # fmt: skip
    task, problem = load_task("pick_and_place"), _Titled("mechanical_positive_work")
    title = _figure_title(task, problem, front)
    assert title.endswith("; minimised and drawn: mechanical_positive_work [J]")
    assert "∫Στ²" not in title


@dataclass
class _Titled:
    """What ``studies.pareto._figure_title`` reads of a problem."""

    energy_model: str
    torque_limits: bool = True


def test_the_note_of_an_infeasible_slowest_baseline_stays_inside_its_panel(tmp_path, figures):
    # the stop-and-go plan is the rightmost point: its "violates limits ×1.18" note was
    # drawn to its right, outside the left panel (between the two)
    front = _synthetic_front()
    bases = {
        "cubic": _Base("classical cubic B-spline", 3.0, 6.2e5, 1.04),
        "stop_and_go": _Base("stop at every waypoint", 4.6, 9.0e5, 1.18),
    }
    _figures.plot_front(front, {"knee": 0}, bases, "task (robot, limits ×1)\nline two",
                        tmp_path / "front.png")  # fmt: skip
    (fig,) = figures
    notes = [t.get_text() for t in fig.axes[0].texts]
    assert any("violates limits ×1.18" in n for n in notes) and len(notes) == 2
    assert_readable(fig)  # every note inside its own axes


def _profile_inputs():
    task = load_task("paper_joints123")
    durations = np.full(task.n_segments, 0.2)  # short: few samples to draw
    trajectory = planning.HybridSpline535(task.waypoints_rad, durations)
    row = {"total_time_s": trajectory.duration, "energy_N2m2s": 1e5, "peak_torque_ratio": 0.5}
    row.update({f"duration_{i}_s": d for i, d in enumerate(durations)})
    front = pd.DataFrame([row, row, row])
    picks = {"time_optimal": 0, "knee": 1, "energy_optimal": 2}
    return task, dict.fromkeys(picks, trajectory), front, picks


def test_profiles_draw_every_limit_within_a_readable_axis(tmp_path, figures):
    task, trajectories, front, picks = _profile_inputs()
    _figures.plot_profiles(task, trajectories, front, picks, "a long title\nsecond line",
                           tmp_path / "profiles.png")  # fmt: skip
    (fig,) = figures
    assert_readable(fig)
    limits = task.limits
    bounds = [limits.position, None, None, None, None]
    axes = np.array(fig.axes).reshape(task.robot.n_joints, 5)
    for j in range(task.robot.n_joints):
        bounds = [limits.position[j], *[(-b[j], b[j]) for b in
                  (limits.velocity, limits.acceleration, limits.jerk, limits.torque)]]  # fmt: skip
        for c, (low, high) in enumerate(bounds):
            ax = axes[j, c]
            dashed = sorted(
                line.get_ydata()[0] for line in ax.get_lines()
                if line.get_linestyle() == "--" and np.ptp(line.get_ydata()) == 0
            )  # fmt: skip
            np.testing.assert_allclose(dashed, [low, high], rtol=1e-12)
            y0, y1 = ax.get_ylim()
            assert y0 < low and high < y1  # visible
            assert (y1 - y0) <= 1.5 * (high - low)  # not squashed to the axis' edge


def test_normalised_profiles_are_readable(tmp_path, figures):
    task, trajectories, front, picks = _profile_inputs()
    _figures.plot_normalised_profiles(task, trajectories, front, picks, "title\nline",
                                      tmp_path / "n.png")  # fmt: skip
    assert_readable(figures[0])


def test_robot_figure_names_its_joints_and_axes(tmp_path, figures):
    task = load_task("pick_and_place")
    trajectory = planning.HybridSpline535(task.waypoints_rad, np.full(task.n_segments, 0.4))
    t = np.linspace(0.0, trajectory.duration, 100)
    _figures.plot_robot(task.robot, t, trajectory.evaluate(t, 0), "robot\nline",
                        tmp_path / "robot.png")  # fmt: skip
    (fig,) = figures
    (ax,) = fig.axes
    assert (ax.get_xlabel(), ax.get_ylabel(), ax.get_zlabel()) == ("x [m]", "y [m]", "z [m]")
    names = [t.get_text() for t in ax.texts]
    assert {"base", "tool"} <= set(names)
    joints = []  # "J4–J6" names joints 4, 5 and 6 (coinciding origins)
    for name in names:
        if name.startswith("J"):
            first, _, last = name[1:].partition("–J")
            joints += range(int(first), int(last or first) + 1)
    assert joints == [1, 2, 3, 4, 5, 6]
    title = ax.title.get_window_extent(_renderer(fig))
    assert fig.bbox.x0 <= title.x0 and title.x1 <= fig.bbox.x1 and title.y1 <= fig.bbox.y1


def test_energy_model_labels_and_a_negative_saving_is_a_cost():
    from studies import energy_models

    assert energy_models._label("copper_loss") == "copper loss ∫Σ R i² dt [J]"
    assert energy_models._label("torque_squared") == "∫Σ τ² dt [(N·m)²·s]"
    assert energy_models._saving(3.7) == "3.70 % saved"
    assert energy_models._saving(-1.9) == "1.90 % more (a cost)"
    frame = pd.DataFrame([{"model": "m", "saved_own_time_pct": -1.9, "knee_energy": 12.0}])
    lines = energy_models._markdown_table(
        frame, {"model": "", "saved_own_time_pct": "saving", "knee_energy": ".1f"}
    )
    assert lines[-1] == "| m | 1.90 % more (a cost) | 12.0 |"
    # no column claims an equal time its rows do not have
    assert not any("equal_time" in c for c in energy_models._STOP_FORMATS)


def test_hybrid_vs_cubic_is_at_equal_time_and_says_the_cubic_is_infeasible(tmp_path, capsys):
    from studies import hybrid_vs_cubic

    df = hybrid_vs_cubic.main(["--out", str(tmp_path)])
    assert np.ptp(df["duration_s"].to_numpy()) == 0.0  # equal time
    assert bool(df.loc["hybrid 5-3-5 (C3 joins)", "feasible"])
    assert not bool(df.loc["cubic B-spline", "feasible"])  # acceleration step at rest
    # its jerk ratio is the step's unbounded one (it read 0.083, its pieces' own), and the
    # feasibility covers every limit (it left out position and torque)
    assert df.loc["cubic B-spline", "max_jerk_ratio"] == np.inf
    ratios = ["max_position_ratio", "max_vel_ratio", "max_acc_ratio", "max_jerk_ratio",
              "max_torque_ratio"]  # fmt: skip
    assert (df["feasible"] == (df[ratios].max(axis=1) <= 1 + 1e-9)).all()
    assert (df[["max_position_ratio", "max_torque_ratio"]] > 0.1).all().all()
    e = df["torque_squared_N2m2s"]
    expected = 100 * (e["hybrid 5-3-5 (C3 joins)"] / e["cubic B-spline"] - 1)
    assert df.loc["hybrid 5-3-5 (C3 joins)", "energy_vs_cubic_pct"] == pytest.approx(expected)
    said = capsys.readouterr().out
    assert "comparison at equal time" in said and "infeasible" in said
    word = "costs" if expected > 0 else "saves"
    assert f"{word} {abs(expected):.2f} %" in said


def test_a_task_on_another_arm_says_whose_limits_are_scaled(capsys):
    import argparse

    from studies._cli import load_task_or_exit

    own = load_task("pick_and_place_fast")
    assert own.written_for == "" and own.limits_note == "limits ×2"
    task = load_task_or_exit(argparse.ArgumentParser(), "pick_and_place_fast", "irb2400")
    assert task.written_for == "rb08a3" and task.limit_scale == 2.0
    name = task.robot.name
    assert task.limits_note == f"{name}'s limits ×2 (the limit_scale of a task written for rb08a3)"
    np.testing.assert_allclose(task.limits.velocity, 2.0 * task.robot.limits.velocity)
    assert "written for rb08a3" in capsys.readouterr().out


def test_nonconvex_points_are_the_bends_above_their_neighbours_chord():
    from studies.families import nonconvex_points

    t = np.array([1.0, 2.0, 3.0, 4.0, 5.0])
    convex = 1.0 / t  # convex and decreasing: no bend
    assert nonconvex_points(t, convex).size == 0
    bent = convex.copy()
    bent[2] = 0.5  # above the chord of 0.5 and 0.25 (0.375)
    np.testing.assert_array_equal(nonconvex_points(t, bent), [2])


def test_families_figure_says_the_reference_ignores_torque_and_explains_a_bend(tmp_path, figures):
    rows = [{"family": f, "success": True, "total_time_s": t, "energy_N2m2s": 6e5 / t}
            for f in ("hybrid535", "septic") for t in (3.0, 3.2, 3.4)]  # fmt: skip
    table = pd.DataFrame([
        {"trajectory": "lower bound", "kind": "bound", "T_min_s": 1.9},
        {"trajectory": "reference transcription (N = 20)", "kind": "reference", "T_min_s": 2.7},
        {"trajectory": "classical cubic", "kind": "baseline", "T_min_s": 3.0,
         "E_at_T_min_N2m2s": 1.5e5, "worst_limit_ratio": 1.3},
    ])  # fmt: skip
    note = "septic: front not convex at T = 3.816, 4.135 s; re-solved there from a cold start"
    _figures.plot_family_fronts(pd.DataFrame(rows), table, "task (robot, limits ×1)",
                                tmp_path / "f.png", torque_limits=True, note=note)  # fmt: skip
    (fig,) = figures
    assert_readable(fig)
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    (reference,) = [t for t in legend if t.startswith("reference")]
    assert "IGNORES the torque limits" in reference
    assert "front not convex" in fig.axes[0].get_title()
    (cubic,) = [
        line for line in fig.axes[0].get_lines() if line.get_label().startswith("classical")
    ]
    assert cubic.get_markerfacecolor() == "none" and "violates limits ×1.30" in cubic.get_label()


def test_energy_models_figure_names_each_model_with_its_unit(tmp_path, figures):
    from types import SimpleNamespace

    from kinematics.energy_models import ENERGY_MODEL_UNITS
    from optim.objective import energy_key
    from studies import energy_models

    models = ("torque_squared", "copper_loss", "electrical_regen")
    t = np.linspace(3.0, 4.0, 5)
    fronts, picks = {}, {}
    for k, m in enumerate(models):
        frame = pd.DataFrame({"total_time_s": t, "success": True, "on_front": True})
        for b in models:
            frame[energy_key(b)] = (1.0 + 0.1 * k) * 1e3 / (t - 2.0)
        fronts[m], picks[m] = frame, {"knee": frame.iloc[2]}
    stop = {"trajectory": SimpleNamespace(duration=4.6),
            "values": {f"{m}_{ENERGY_MODEL_UNITS[m]}": 2e3 for m in models}}  # fmt: skip
    energy_models._plot(fronts, picks, stop, models, "task (robot, limits ×1): fronts",
                        tmp_path / "e.png")  # fmt: skip
    (fig,) = figures
    assert_readable(fig)
    shown = [ax for ax in fig.axes if ax.get_visible() and ax.axison]
    assert [ax.get_ylabel() for ax in shown] == [energy_models._label(m) for m in models]
    assert [ax.get_title() for ax in shown] == [f"energy model: {m}" for m in models]
