"""studies.cartesian end to end on a small task, and its task-file errors."""

from __future__ import annotations

import pandas as pd
import pytest

from studies.cartesian import CartesianTaskError, load_cartesian_task, main

TASK = """
[cartesian]
name = "tiny"
points_mm = [[800, -250, 1000], [950, -250, 1000], [950, -120, 1020]]
orientation = "down"
tolerance_mm = 5.0
tool_speed_mm_s = 300.0
grid_points = 16
front_points = 3
"""


def test_study_runs_end_to_end(tmp_path, capsys):
    task = tmp_path / "tiny.toml"
    task.write_text(TASK)
    out = tmp_path / "out"
    main(["--task", str(task), "--out", str(out)])
    for name in ("front.parquet", "front.csv", "knee.csv", "baselines.csv", "path3d.png",
                 "speed.png", "joints.png"):  # fmt: skip
        assert (out / name).is_file(), name
    front = pd.read_parquet(out / "front.parquet")
    assert len(front) == 3 and front["success"].all()
    assert (front["peak_tool_speed_ratio"] <= 1 + 1e-6).all()
    baselines = pd.read_csv(out / "baselines.csv")
    assert baselines["success"].all()
    fast, free = baselines["total_time_s"].iloc[0], baselines["total_time_s"].iloc[1]
    assert free <= fast  # dropping the jerk limits cannot make the motion slower
    stops = baselines.set_index("plan").loc["stop-and-go at every corner, v/a/j/τ"]
    assert stops["worst_limit_ratio"] <= 1 + 1e-6
    assert stops["total_time_s"] > fast  # two stops at the corner cost time the blend saves
    assert "minimum time" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("edit", "key"),
    [
        (("tolerance_mm = 5.0", "tolerance_mm = -1"), "tolerance_mm"),
        (("tool_speed_mm_s = 300.0", "tool_speed_mm_s = 'fast'"), "tool_speed_mm_s"),
        (("grid_points = 16", "grid_points = 2"), "grid_points"),
        (('orientation = "down"', 'orientation = "up"'), "orientation"),
        (("[950, -120, 1020]]", "[950, -120]]"), "points_mm"),
    ],
)
def test_bad_task_files_name_the_key(tmp_path, edit, key):
    task = tmp_path / "bad.toml"
    task.write_text(TASK.replace(*edit))
    with pytest.raises(CartesianTaskError, match=key):
        load_cartesian_task(task)
