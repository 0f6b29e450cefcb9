"""studies.families end to end on a small task, and its pieces against independent references."""

from __future__ import annotations

import dataclasses

import numpy as np
import pandas as pd
import pytest

from optim import time_lower_bound
from planning import PiecewisePolynomial
from studies import families as study
from studies.tasks import load_task


@pytest.fixture(scope="module")
def small_task():
    """The last 5 of paper_joints123's 7 waypoints: 4 segments, so the 5-3-5 has two
    middle cubics (the jerk jump below). Its solves take 14 s of CPU, the first 5
    waypoints' 35 s."""
    task = load_task("paper_joints123")
    return dataclasses.replace(task, name="small", waypoints_rad=task.waypoints_rad[2:7])


@pytest.fixture(scope="module")
def study_out(tmp_path_factory, small_task):
    out = tmp_path_factory.mktemp("families")
    numbers = study.run_study(small_task, points=2, out=out, torque_limits=False, progress=False)
    return out, numbers


def test_study_writes_its_files_and_says_which_limits_held(study_out):
    out, numbers = study_out
    assert numbers["success"]
    for name in ("fronts.png", "jerk.png", "robot.png"):
        assert (out / name).stat().st_size > 10_000
    assert (out / "trajectories.parquet").is_file() and (out / "trajectories.json").is_file()
    front = pd.read_csv(out / "front.csv")
    assert set(front["family"]) == {"hybrid535", "quintic", "septic"}
    assert front["success"].all() and len(front) == 3 * 2
    summary = (out / "summary.md").read_text()
    assert "torque limits NOT enforced" in summary
    assert "lower bound" in summary and "reference transcription" in summary
    # the reference's worst ratio is over the limits it enforces, and the note says so
    assert ("but for the reference transcription's: over velocity, acceleration and jerk, "
            "the limits it enforces") in " ".join(summary.split())  # fmt: skip
    assert "stop at every waypoint" in summary and "cubic B-spline" in summary
    # a row above its limits says so in the table itself, not only in the legend below it
    table = pd.read_csv(out / "families.csv")
    for _, row in table.dropna(subset=["worst_limit_ratio"]).iterrows():
        line = next(x for x in summary.splitlines() if x.startswith(f"| {row['trajectory']}"))
        assert ("violates limits ×" in line) == (row["worst_limit_ratio"] > 1 + 1e-6), line


def test_family_times_are_bracketed_and_the_quintic_never_slower(study_out, small_task):
    table = pd.read_csv(study_out[0] / "families.csv").set_index("trajectory")
    bound = time_lower_bound(small_task.limits, small_task.waypoints_rad)  # recomputed
    t = table["T_min_s"]
    for name in ("hybrid535", "quintic", "septic"):
        assert bound <= t[name] and table.loc[name, "success"]  # success: limits verified
    assert t["quintic"] <= t["hybrid535"] * (1 + 1e-9)  # it contains the 5-3-5 it starts at
    reference = next(n for n in t.index if n.startswith("reference"))
    assert bound <= t[reference]
    assert np.isclose(table.loc["septic", "optimality_gap"], t["septic"] / bound - 1, rtol=1e-12)
    # the septic is C³; the 5-3-5 jumps in jerk between its middle cubics
    assert table.loc["septic", "jerk_jump_ratio"] <= 1e-9
    assert table.loc["hybrid535", "jerk_jump_ratio"] > 1e-3


def test_jerk_jump_of_two_hand_made_pieces():
    # piece 0: q = t³ on [0, 1] (jerk 6); piece 1: q = 1 + 3τ + 3τ² + 2τ³ (C², jerk 12)
    c = np.zeros((2, 4, 2))
    c[0, 3] = [1.0, 1.0]
    c[1, :, 0] = [1.0, 3.0, 3.0, 2.0]
    c[1, :, 1] = [1.0, 3.0, 3.0, 1.0]  # no jump in joint 2
    trajectory = PiecewisePolynomial([0.0, 1.0, 2.0], c)
    jump = study.jerk_jump_ratio(trajectory, [2.0, 1.0])
    assert jump == pytest.approx(abs(12.0 - 6.0) / 2.0, rel=1e-12)
    # against one-sided samples of the trajectory itself
    eps = 1e-7
    sampled = np.abs(trajectory.evaluate([1.0 + eps], 3) - trajectory.evaluate([1.0 - eps], 3))
    assert np.max(sampled / [2.0, 1.0]) == pytest.approx(jump, rel=1e-6)


def test_random_task_is_reproducible_and_inside_the_limits():
    a, b = study.random_task(7), study.random_task(7)
    np.testing.assert_array_equal(a.waypoints_rad, b.waypoints_rad)
    assert 6 <= a.waypoints_rad.shape[0] <= 10
    lo, hi = a.limits.position[:, 0], a.limits.position[:, 1]
    assert np.all((a.waypoints_rad > lo) & (a.waypoints_rad < hi))
    assert not np.array_equal(study.random_task(8).waypoints_rad[:6], a.waypoints_rad[:6])


@pytest.mark.parametrize(
    "argv",
    [[], ["--task", "pick_and_place", "--random-seed", "1"], ["--task", "nope"],
     ["--random-seed", "1", "--families", "cubic"], ["--random-seed", "1", "--points", "1"],
     ["--random-seed", "1", "--torque-limits", "--no-torque-limits"]],
)  # fmt: skip
def test_bad_arguments_are_one_line_errors(argv, capsys):
    with pytest.raises(SystemExit) as exc:
        study.main(argv)
    assert exc.value.code == 2
    assert "usage: python -m studies.families" in capsys.readouterr().err
