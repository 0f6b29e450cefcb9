"""Trajectory files and ``python -m studies.export``: the exported samples are the spline."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

import planning
from studies import export
from studies._trajectories import definition, load_definitions, write_trajectories
from studies.tasks import load_task

yaml = pytest.importorskip("yaml")
#: libyaml's parser where PyYAML has it: the same SafeLoader constructors, 5× faster on the
#: 1.3 MB messages below (14 s of CPU); test_libyaml_reads_what_safe_load_reads
#: checks that both read the same message.
_SAFE = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


def _read_yaml(text: str):
    return yaml.load(text, Loader=_SAFE)


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    """A study folder with a 5-3-5 spline, the cubic B-spline and the stop-and-go plan."""
    task = load_task("paper_joints123")
    n = task.n_segments
    durations = np.linspace(0.9, 1.3, n)
    originals = {
        "hybrid": planning.HybridSpline535(task.waypoints_rad, durations),
        "cubic": planning.CubicBSpline(task.waypoints_rad, durations),
        "stop_and_go": planning.joint_stop_and_go(task.waypoints_rad, task.limits),
    }
    out = tmp_path_factory.mktemp("study")
    write_trajectories(out, originals, task.robot, "parquet")
    return out, originals, task


def _times(duration: float, period: float) -> np.ndarray:
    k = np.arange(int(np.floor(duration / period)) + 1)
    t = k * period
    t = t[t < duration]
    return np.append(t, duration) if duration - t[-1] > 1e-12 else t


def test_definitions_rebuild_the_splines_exactly(study):
    out, originals, _ = study
    rebuilt, meta = load_definitions(out)
    assert set(rebuilt) == set(originals)
    assert meta["joint_names"] == [f"joint_{j}" for j in range(1, 7)]
    rng = np.random.default_rng(3)
    for name, original in originals.items():
        t = np.sort(rng.uniform(0.0, original.duration, 500))
        for k in range(4):
            want = original.evaluate(t, k)
            got = rebuilt[name].evaluate(t, k)
            np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * max(1, np.abs(want).max()))


def test_definition_refuses_a_trajectory_that_is_not_piecewise_cubic():
    class Sine:
        breakpoints = np.array([0.0, 1.0, 2.0])

        def evaluate(self, t, k=0):
            return np.sin(np.atleast_1d(t) + k * np.pi / 2)[:, None] * np.ones((1, 2))

    with pytest.raises(ValueError, match="not a cubic polynomial between its breakpoints"):
        definition(Sine())


@pytest.mark.parametrize("period", [0.002, 0.0035])
def test_csv_and_parquet_exports_equal_the_spline(study, tmp_path, period):
    out, originals, _ = study
    assert export.main([str(out), "--format", "csv", "--period", str(period),
                        "--out", str(tmp_path / "csv")]) == 0  # fmt: skip
    assert export.main([str(out), "--format", "parquet", "--period", str(period),
                        "--out", str(tmp_path / "pq")]) == 0  # fmt: skip
    long = pd.read_parquet(tmp_path / "pq" / "trajectories.parquet")
    for name, original in originals.items():
        for frame in (pd.read_csv(tmp_path / "csv" / f"{name}.csv"),
                      long[long["trajectory"] == name]):  # fmt: skip
            t = frame["t_s"].to_numpy()
            np.testing.assert_array_equal(t, _times(original.duration, period))
            for k, (prefix, unit) in enumerate(
                (("q", "rad"), ("qd", "rad_s"), ("qdd", "rad_s2"), ("qddd", "rad_s3"))
            ):
                got = frame[[f"{prefix}{j}_{unit}" for j in range(1, 7)]].to_numpy()
                want = original.evaluate(t, k)
                np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * max(1, abs(want).max()))


def _check_joint_trajectory(message: dict, dof: int) -> None:
    """Structure of trajectory_msgs/msg/JointTrajectory (ROS 2), as ros2 topic pub reads it."""
    assert set(message) == {"header", "joint_names", "points"}
    header = message["header"]
    assert set(header) == {"stamp", "frame_id"} and isinstance(header["frame_id"], str)
    assert set(header["stamp"]) == {"sec", "nanosec"}
    names = message["joint_names"]
    assert len(names) == dof and len(set(names)) == dof
    assert all(isinstance(n, str) and n for n in names)
    previous = -1
    for point in message["points"]:
        assert set(point) == {"positions", "velocities", "accelerations", "effort",
                              "time_from_start"}  # fmt: skip
        for field in ("positions", "velocities", "accelerations"):
            values = point[field]
            assert len(values) == dof and all(type(v) is float for v in values), field
            assert np.all(np.isfinite(values))
        assert point["effort"] == []
        stamp = point["time_from_start"]
        assert set(stamp) == {"sec", "nanosec"}
        assert type(stamp["sec"]) is int and type(stamp["nanosec"]) is int
        assert stamp["sec"] >= 0 and 0 <= stamp["nanosec"] < 1_000_000_000
        ns = stamp["sec"] * 1_000_000_000 + stamp["nanosec"]
        assert ns > previous  # strictly increasing time_from_start
        previous = ns


def test_ros2_yaml_is_a_joint_trajectory_of_the_spline(study, tmp_path):
    out, originals, _ = study
    period = 0.002
    assert export.main([str(out), "--format", "ros2", "--trajectory", "hybrid",
                        "--trajectory", "stop_and_go", "--out", str(tmp_path)]) == 0  # fmt: skip
    assert sorted(p.name for p in tmp_path.iterdir()) == ["hybrid.yaml", "stop_and_go.yaml"]
    for name in ("hybrid", "stop_and_go"):
        message = _read_yaml((tmp_path / f"{name}.yaml").read_text())
        _check_joint_trajectory(message, 6)
        original = originals[name]
        t = _times(original.duration, period)
        points = message["points"]
        assert len(points) == t.size
        ns = [p["time_from_start"]["sec"] * 10**9 + p["time_from_start"]["nanosec"] for p in points]
        np.testing.assert_array_equal(ns, np.rint(t * 1e9).astype(np.int64))
        assert ns[-1] == round(original.duration * 1e9)
        for k, field in enumerate(("positions", "velocities", "accelerations")):
            got = np.array([p[field] for p in points])
            want = original.evaluate(t, k)
            np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * max(1, abs(want).max()))


def test_libyaml_reads_what_safe_load_reads(study):
    """``ros2 topic pub`` reads a message with ``yaml.safe_load`` (pure Python); the tests
    above read it with libyaml's parser: the same message, float for float."""
    _, originals, _ = study
    text = export.joint_trajectory_yaml(originals["hybrid"], ["a", 'b"', "c", "d", "e", "f"],
                                        0.05, note="a note")  # fmt: skip
    message = yaml.safe_load(text)
    assert len(message["points"]) > 100
    assert _read_yaml(text) == message
    _check_joint_trajectory(message, 6)


def test_unknown_trajectory_and_bad_schema_are_one_line_errors(study, tmp_path, capsys):
    out, _, _ = study
    with pytest.raises(SystemExit) as exit_info:
        export.main([str(out), "--trajectory", "nope", "--out", str(tmp_path)])
    assert exit_info.value.code == 2
    assert "no trajectory 'nope'" in capsys.readouterr().err
    (tmp_path / "trajectories.json").write_text(json.dumps({"schema": "other"}))
    with pytest.raises(SystemExit):
        export.main([str(tmp_path)])
    assert "key 'schema' must be" in capsys.readouterr().err
