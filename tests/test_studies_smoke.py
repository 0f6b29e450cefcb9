"""The studies run end to end on a small configuration and write what they promise."""

from __future__ import annotations

import dataclasses
import importlib.util
import re
import runpy
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from optim._compiled import use_compiled
from studies import pareto as pareto_study
from studies.tasks import load_task

TASK = "paper_joints123"


@pytest.fixture(scope="module")
def pareto_out(small_pareto_study) -> Path:
    """``python -m studies.pareto --task paper_joints123 --points 3``'s folder (conftest.py,
    shared with the README's export command)."""
    return small_pareto_study


def test_pareto_study_writes_table_figures_summary(pareto_out):
    front = pd.read_csv(pareto_out / "front.csv")
    assert len(front) == 6 and set(front["method"]) == {"weighted", "epsilon"}
    for column in ("weight", "max_time_s", "total_time_s", "energy_N2m2s", "mechanical_work_J",
                   "peak_velocity_ratio", "peak_acceleration_ratio", "peak_jerk_ratio",
                   "peak_torque_ratio", "status", "iterations", "solve_time_s", "duration_0_s",
                   "dominated", "on_front", "trajectory_file"):  # fmt: skip
        assert column in front.columns, column
    assert front["success"].all()
    if importlib.util.find_spec("pyarrow") is None:
        assert not (pareto_out / "front.parquet").exists()
    else:
        pd.testing.assert_frame_equal(pd.read_parquet(pareto_out / "front.parquet"), front,
                                      check_dtype=False, atol=1e-9)  # fmt: skip
    for name in ("pareto_front.png", "profiles.png", "profiles_normalised.png", "robot.png"):
        assert (pareto_out / name).stat().st_size > 10_000
    summary = (pareto_out / "summary.md").read_text()
    assert "torque limits NOT enforced" in summary or "torque limits enforced" in summary
    assert "peak τ/τ_max" in summary
    assert "time of the time-optimal 5-3-5 vs stop-and-go" in summary
    # a negative saving is printed as the cost it is
    assert not re.search(r"\| -\d+(\.\d+)? % saved", summary)
    assert "% saved |" in summary or "(a cost) |" in summary
    assert "stop at every waypoint" in summary and "cubic B-spline" in summary
    assert "zero velocity" not in summary  # rest to rest: the baselines solve the same problem
    # a baseline above its limits says so where it is named, not only in the note below
    names = ("| classical cubic B-spline", "| stop at every waypoint")
    rows = [line for line in summary.splitlines() if line.startswith(names)]
    assert len(rows) == 2
    for row in rows:
        worst = float(row.split("|")[5])  # the row's own worst limit ratio
        assert ("violates limits" in row) == (worst > 1.0 + 1e-6), row


def test_pareto_trajectories_are_controller_ready_and_within_limits(pareto_out):
    task = load_task(TASK)
    front = pd.read_csv(pareto_out / "front.csv")
    assert not (pareto_out / "trajectories").exists()  # one parquet file, not dozens of CSVs
    samples = pd.read_parquet(pareto_out / "trajectories.parquet")
    names = set(samples["trajectory"].astype(str))
    marked = pd.read_parquet(pareto_out / "trajectories.INFEASIBLE.parquet")  # as the export
    assert set(marked["trajectory"]) == {"baseline_cubic"} and "limit_note" not in samples
    assert marked["limit_note"].str.startswith("INFEASIBLE: exceeds its ").all()
    assert {"time_optimal", "knee", "energy_optimal", "baseline_stop_and_go"} <= names
    assert len(names) == 6 + 4 and set(front["trajectory"]) <= names
    assert (front["trajectory_file"] == "trajectories.parquet").all()  # the file written
    fastest = front.loc[front["total_time_s"].idxmin()]
    traj = samples[samples["trajectory"] == "time_optimal"]
    t = traj["t_s"].to_numpy()
    assert np.allclose(np.diff(t)[:-1], 0.002) and t[-1] == pytest.approx(fastest["total_time_s"])
    q = traj[[f"q{j}_rad" for j in range(1, 7)]].to_numpy()
    qd = traj[[f"qd{j}_rad_s" for j in range(1, 7)]].to_numpy()
    qdd = traj[[f"qdd{j}_rad_s2" for j in range(1, 7)]].to_numpy()
    qddd = traj[[f"qddd{j}_rad_s3" for j in range(1, 7)]].to_numpy()
    tau = traj[[f"tau{j}_Nm" for j in range(1, 7)]].to_numpy()
    np.testing.assert_allclose(q[0], task.waypoints_rad[0], atol=1e-10)
    np.testing.assert_allclose(q[-1], task.waypoints_rad[-1], atol=1e-9)
    for values, bound in ((qd, task.limits.velocity), (qdd, task.limits.acceleration),
                          (qddd, task.limits.jerk)):  # fmt: skip
        assert np.max(np.abs(values) / bound) <= 1 + 1e-6
    # velocity is the derivative of the position samples (trapezoid rule on 2 ms)
    dq = np.diff(q[:-1], axis=0)
    np.testing.assert_allclose(dq, 0.001 * (qd[1:-1] + qd[:-2]), atol=1e-5)
    # parquet keeps full float64: τ recomputed from the stored states agrees to round-off
    np.testing.assert_allclose(tau, task.robot.rne(q, qd, qdd), rtol=1e-12, atol=1e-9)


def test_sweep_cli_small(tmp_path):
    from studies import sweep

    code = sweep.main(["--tasks", TASK, "--points", "2", "--method", "weighted",
                       "--workers", "1", "--out", str(tmp_path)])  # fmt: skip
    assert code == 0
    front = pd.read_csv(tmp_path / TASK / "front.csv")
    np.testing.assert_allclose(front["weight"], [1.0, 0.0])
    assert front["success"].all()


def test_example_notebook_runs(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("EXAMPLE_POINTS", "3")
    namespace = runpy.run_path(
        str(Path(__file__).resolve().parents[1] / "studies" / "example_notebook.py")
    )
    assert namespace["solution"].success
    assert len(namespace["front"]) == 3


def test_compare_nsga2_small(tmp_path):
    pytest.importorskip("pymoo")
    from studies import compare_nsga2

    args = ["--task", TASK, "--generations", "5", "--population", "12", "--points", "3",
            "--spacing", "hypervolume", "--out", str(tmp_path)]  # fmt: skip
    assert compare_nsga2.main(args) == 0
    table = pd.read_csv(tmp_path / "nsga2_comparison.csv")
    assert (
        set(table["source"]) <= {"framework", "nsga2"}
        and (table["source"] == "framework").sum() == 3
    )
    summary = (tmp_path / "nsga2_summary.md").read_text()
    assert "hypervolume" in summary and (tmp_path / "nsga2_comparison.png").is_file()
    derivatives = "compiled" if use_compiled(None) else "CasADi VM"
    assert f"| framework ε caps / derivatives | hypervolume / {derivatives} |" in summary


def test_compare_nsga2_says_why_there_is_no_energy_excess(tmp_path):
    """NSGA-II points all slower than the front: no T to compare E at. The summary said
    "nan %"; it now says why, and no number in it is NaN."""
    from studies import compare_nsga2

    task = load_task(TASK)
    problem = compare_nsga2.nsga2_problem(task)
    X = np.full((2, task.n_segments), 3.0) * [[1.0], [1.5]]  # slow: far beyond the front
    ev = problem.evaluate(X)
    slow = (np.column_stack([ev.total_time_s, ev.energy_N2m2s]), X, 0.1)
    numbers = compare_nsga2.compare(task, 1, 2, 2, ("epsilon",), tmp_path, spacing="even",
                                    nsga2=slow)  # fmt: skip
    assert numbers["nsga2_points_in_front_time_range"] == 0
    summary = (tmp_path / "nsga2_summary.md").read_text()
    assert "nan" not in summary.lower()
    low, high = numbers["front_time_range_s"]
    assert (f"| NSGA-II energy above the framework front at equal T (median) | | n/a (no NSGA-II "
            f"point within the front's time range {low:.4f}–{high:.4f} s; NSGA-II's fastest: "
            f"{ev.total_time_s.min():.4f} s) | |") in summary  # fmt: skip
    assert "| NSGA-II points below the framework's chords | | 0 of the 0 within" in summary


def test_reference_point_and_common_hypervolume():
    from studies.compare_nsga2 import reference_point

    a, b = np.array([[1.0, 4.0], [2.0, 2.0]]), np.array([[1.5, 3.0], [3.0, 1.0]])
    np.testing.assert_allclose(reference_point(a, b), [3.2, 4.3])


def test_pareto_study_keeps_failed_points_when_nothing_succeeds(tmp_path, monkeypatch):
    # durations capped far below what the velocity limits allow: every point fails
    monkeypatch.setattr(pareto_study, "build_problem",
                        lambda task: task.problem(max_duration_s=0.01))  # fmt: skip
    assert pareto_study.main(["--task", TASK, "--points", "2", "--out", str(tmp_path)]) == 1
    front = pd.read_csv(tmp_path / "front.csv")
    assert len(front) == 4 and not front["success"].any()
    assert set(front["status"]) == {"Infeasible_Limits"}
    assert "no point of the front was solved successfully" in (tmp_path / "summary.md").read_text()


def test_pareto_summary_says_when_a_baseline_is_not_compared_as_an_equal(tmp_path, monkeypatch):
    """Every row or line comparing with a baseline names what makes it unequal.

    A task moving at its ends: the baselines start and end at rest (they solve another
    problem). A stop-and-go plan above its limits: the headline rows against it carry the
    same "it violates limits ×r" as the cubic rows (they carried no mark).
    """
    text = (Path(pareto_study.__file__).parent / "tasks" / f"{TASK}.toml").read_text()
    moving = tmp_path / "moving.toml"
    moving.write_text(text.replace("start_velocity = 0.0", "start_velocity = 0.3"))
    real = pareto_study.baselines

    def infeasible_stops(task, durations_s, model="torque_squared"):
        bases = real(task, durations_s, model)
        bases["stop_and_go"] = dataclasses.replace(bases["stop_and_go"], worst_limit_ratio=1.18)
        return bases

    monkeypatch.setattr(pareto_study, "baselines", infeasible_stops)
    out = pareto_study.run_study(load_task(moving), 2, ("epsilon",), tmp_path / "out",
                                 progress=False, figures=False)  # fmt: skip
    lines = out["markdown"].splitlines()
    at_rest = "starts and ends at zero velocity, where the task has start_velocity up to 0.3 rad/s"
    names = ("stop at every", "vs stop-and-go", "cubic B-spline")
    compared = [line for line in lines if line.startswith("|") and any(n in line for n in names)]
    assert len(compared) == 6
    for line in compared:
        assert at_rest in line, line
        if "stop-and-go" in line or "stop at every" in line:
            assert "violates limits ×1.18" in line, line
    assert "Both baselines start and end at zero velocity, unlike this task" in out["markdown"]


def test_pareto_says_every_file_it_wrote(tmp_path, capsys):
    # the last "wrote" line left out front.parquet, which is written (with pyarrow)
    out = tmp_path / "out"
    argv = ["--task", TASK, "--points", "2", "--method", "epsilon", "--no-figures"]
    assert pareto_study.main([*argv, "--out", str(out)]) == 0
    line = next(x for x in capsys.readouterr().out.splitlines() if x.startswith("wrote "))
    listed = set(line.split(": ", 1)[1].split(", "))
    assert listed == {p.name for p in out.iterdir()}, line
