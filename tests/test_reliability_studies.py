"""Bad and edge inputs to the studies' entry points (issue 20, items 2, 5, 6, 7, 9).

One case per input. A refused input exits with status 2 and one argparse error line
naming the offending value (no traceback), or raises a clear exception; nothing is
written outside the folder the command was given (for a refusal: nothing at all).
Accepted edge inputs are checked against an independent reference (YAML parser, dense
sampling of the spline).
"""

from __future__ import annotations

import copy
import json
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import kinematics
import planning
from optim._compiled import CompileError, EnvironmentSettingError
from studies import energy_models, export, families, pareto, sweep
from studies._trajectories import DEFINITIONS_FILE, write_trajectories
from studies.tasks import TaskFileError, load_task

yaml = pytest.importorskip("yaml")

ROBOTS = Path(kinematics.__file__).parent / "robots"


def _files(root: Path) -> set[Path]:
    return {p for p in root.rglob("*") if p.is_file()}


def _refused(main, argv: list[str], capsys) -> str:
    """Run a CLI that must refuse: exit 2, no traceback; returns its one error line."""
    with pytest.raises(SystemExit) as info:
        main(argv)
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    last = err.strip().splitlines()[-1]
    assert ": error: " in last, err
    return last


# --- export: a study folder and its trajectories.json, edited per case ---------------


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    """A trajectories.json with a feasible 5-3-5 spline and one 3x too fast (infeasible)."""
    task = load_task("paper_joints123")
    n = task.n_segments
    trajectories = {
        "slow": planning.HybridSpline535(task.waypoints_rad, np.full(n, 1.2)),
        "fast": planning.HybridSpline535(task.waypoints_rad, np.full(n, 0.12)),
    }
    folder = tmp_path_factory.mktemp("study")
    write_trajectories(folder, trajectories, task.robot, "parquet", limits=task.limits)
    document = json.loads((folder / DEFINITIONS_FILE).read_text())
    return document, trajectories, task


def _study_folder(tmp_path: Path, document) -> Path:
    folder = tmp_path / "study"
    folder.mkdir()
    text = document if isinstance(document, str) else json.dumps(document)
    (folder / DEFINITIONS_FILE).write_text(text)
    return folder


def _rename(doc, old, new):
    doc["trajectories"][new] = doc["trajectories"].pop(old)


def _three_dof(doc, root):
    entry = copy.deepcopy(doc["trajectories"]["slow"])
    entry["coefficients"] = [[row[:3] for row in piece] for piece in entry["coefficients"]]
    doc["trajectories"]["three"] = entry


def _deep(doc, root):
    return json.dumps(doc)[:-1] + ', "deep": ' + "[" * 100_000 + "0" + "]" * 100_000 + "}"


def _edit(doc, key, value):
    doc["trajectories"]["slow"][key] = value


BAD_DOCUMENTS = {
    "parent traversal": (
        lambda d, root: _rename(d, "slow", "../../evil"),
        "'../../evil' is not safe",
    ),
    "absolute name": (lambda d, root: _rename(d, "slow", str(root / "evil")), "/evil' is not safe"),
    "sub-folder": (lambda d, root: _rename(d, "slow", "a/b"), "'a/b' is not safe"),
    "hidden file": (lambda d, root: _rename(d, "slow", ".hidden"), "'.hidden' is not safe"),
    "empty name": (lambda d, root: _rename(d, "slow", ""), "trajectory name '' is not safe"),
    "space": (lambda d, root: _rename(d, "slow", "a b"), "'a b' is not safe"),
    "300 characters": (lambda d, root: _rename(d, "slow", "x" * 300), r"\(300 characters\)"),
    "missing trajectories": (
        lambda d, root: d.pop("trajectories"),
        "key 'trajectories' must be a non-empty object of name → definition, got missing",
    ),
    "trajectories a list": (
        lambda d, root: d.update(trajectories=list(d["trajectories"].values())),
        "key 'trajectories' .* got list",
    ),
    "no trajectories": (
        lambda d, root: d.update(trajectories={}),
        "key 'trajectories' .* got dict",
    ),
    "missing joint_names": (lambda d, root: d.pop("joint_names"), "key 'joint_names' .* got None"),
    "3 joint names": (
        lambda d, root: d.update(joint_names=["a", "b", "c"]),
        "trajectory 'slow' has 6 joints but 'joint_names' has 3",
    ),
    "joint names not strings": (
        lambda d, root: d.update(joint_names=list(range(6))),
        "'joint_names'",
    ),
    "duplicate joint names": (lambda d, root: d.update(joint_names=["j"] * 6), "distinct"),
    "3-dof among 6-dof": (_three_dof, "trajectory 'three' has 3 joints but 'joint_names' has 6"),
    "entry a list": (lambda d, root: d["trajectories"].update(slow=[1, 2]), "trajectory 'slow': "),
    "no coefficients": (
        lambda d, root: d["trajectories"]["slow"].pop("coefficients"),
        "trajectory 'slow': no key 'coefficients'",
    ),
    "NaN coefficient": (
        lambda d, root: d["trajectories"]["slow"]["coefficients"][0][0].__setitem__(
            0, float("nan")
        ),
        "trajectory 'slow': breakpoints and coefficients must be finite",
    ),
    "coefficients overflowing": (
        lambda d, root: _edit(
            d,
            "coefficients",
            (np.array(d["trajectories"]["slow"]["coefficients"]) * 0 + 1e308).tolist(),
        ),
        r"trajectory 'slow': derivative 0 of joint 1 is inf at t = .* \(coefficients too large",
    ),
    "breakpoints [0, 1e8]": (
        lambda d, root: d["trajectories"]["slow"].update(
            breakpoints_s=[0.0, 1e8], coefficients=[[[0.0] * 6] * 4]
        ),
        r"sampling 1e\+08 s every 0.002 s gives 5e\+10 samples, more than the limit of 2,000,000",
    ),
    "deep nesting": (_deep, "JSON nested too deeply"),
    "not JSON": (lambda d, root: "{'single': quotes}", "not valid JSON"),
    "binary": (lambda d, root: "\x00\x01\x02", "not valid JSON"),
    "document a list": (lambda d, root: json.dumps([d]), "key 'schema' must be"),
    "joint_names a string": (lambda d, root: d.update(joint_names="j1 j2"), "'joint_names'"),
    "other schema": (lambda d, root: d.update(schema="other/1"), "key 'schema' must be"),
}


@pytest.mark.parametrize("case", BAD_DOCUMENTS)
def test_export_refuses_a_bad_trajectories_file(study, tmp_path, capsys, case):
    edit, message = BAD_DOCUMENTS[case]
    document = copy.deepcopy(study[0])
    edited = edit(document, tmp_path)
    folder = _study_folder(tmp_path, edited if isinstance(edited, str) else document)
    before = _files(tmp_path)
    for fmt in ("ros2", "csv", "parquet"):
        line = _refused(export.main, [str(folder), "--format", fmt], capsys)
        assert len(line) < 600
        assert re.search(message, line), line
    assert _files(tmp_path) == before  # nothing written, inside the folder or out of it


BAD_ARGUMENTS = {
    "--trajectory traversal": (
        ["--trajectory", "../../x"],
        "--trajectory: trajectory name '../../x' is not safe",
    ),
    "--trajectory absolute": (["--trajectory", "/etc/x"], "'/etc/x' is not safe"),
    "--trajectory unknown": (["--trajectory", "nope"], "no trajectory 'nope'"),
    "--trajectory infeasible": (
        ["--trajectory", "fast"],
        "trajectory 'fast' is not written: INFEASIBLE: exceeds its",
    ),
    "--period 1e-7": (
        ["--period", "1e-7"],
        r"every 1e-07 s gives \d\.\d+e\+07 samples, more than the limit",
    ),
    "--period 0": (["--period", "0"], "must be finite and > 0, got 0"),
    "--period -1": (["--period", "-1"], "must be finite and > 0, got -1"),
    "--period nan": (["--period", "nan"], "must be finite and > 0, got nan"),
    "--period inf": (["--period", "inf"], "must be finite and > 0, got inf"),
    "--period text": (["--period", "fast"], "must be a number, got 'fast'"),
    "--format": (["--format", "rosbag"], "invalid choice: 'rosbag'"),
}


@pytest.mark.parametrize("case", BAD_ARGUMENTS)
def test_export_refuses_a_bad_argument(study, tmp_path, capsys, case):
    argv, message = BAD_ARGUMENTS[case]
    folder = _study_folder(tmp_path, study[0])
    before = _files(tmp_path)
    line = _refused(export.main, [str(folder), *argv], capsys)
    assert re.search(message, line), line
    assert _files(tmp_path) == before


def test_export_of_a_missing_folder_or_to_a_file(tmp_path, capsys):
    line = _refused(export.main, [str(tmp_path / "nothing")], capsys)
    assert "nothing: no trajectories.json" in line
    (tmp_path / "file").write_text("x")
    line = _refused(export.main, [str(tmp_path), "--out", str(tmp_path / "file")], capsys)
    assert "exists and is not a folder" in line


@pytest.mark.parametrize("name", ["it's", 'say "hi"', "back\\slash", "ü-joint", "a: b # c"])
def test_joint_names_with_quotes_read_back_exactly(study, tmp_path, name):
    document = copy.deepcopy(study[0])
    document["joint_names"] = [f"{name}{j}" for j in range(6)]
    folder = _study_folder(tmp_path, document)
    argv = [str(folder), "--trajectory", "slow", "--period", "0.5", "--out", str(tmp_path / "o")]
    assert export.main(argv) == 0
    message = yaml.safe_load((tmp_path / "o" / "slow.yaml").read_text(encoding="utf-8"))
    assert message["joint_names"] == document["joint_names"]


def _peak_by_sampling(trajectory, task) -> dict[str, float]:
    """Independent reference: the worst ratio of each kinematic limit on a 20 µs grid."""
    t = np.linspace(0.0, trajectory.duration, int(trajectory.duration / 2e-5) + 1)
    limits = task.limits
    return {
        kind: float(np.max(np.abs(trajectory.evaluate(t, k)) / getattr(limits, kind)))
        for k, kind in ((1, "velocity"), (2, "acceleration"), (3, "jerk"))
    }


def test_default_export_leaves_out_the_infeasible_and_says_so(study, tmp_path, capsys):
    folder = _study_folder(tmp_path, study[0])
    assert export.main([str(folder), "--out", str(tmp_path / "o")]) == 0
    assert sorted(p.name for p in (tmp_path / "o").iterdir()) == ["slow.yaml"]
    err = capsys.readouterr().err
    assert "not written: fast: INFEASIBLE: exceeds its" in err


@pytest.mark.parametrize("fmt", ["csv", "parquet"])
def test_a_study_marks_its_infeasible_samples_as_the_export_does(study, tmp_path, fmt):
    # the study wrote fast.csv unmarked, which studies.export refuses to write unmarked
    _, trajectories, task = study
    files = write_trajectories(tmp_path / "s", trajectories, task.robot, fmt, limits=task.limits)
    out = tmp_path / "o"
    export.main([str(tmp_path / "s"), "--format", fmt, "--out", str(out), "--include-infeasible"])
    exported = sorted(p.name for p in out.iterdir())
    assert sorted({path.name for path in files.values()}) == exported  # the same names
    if fmt == "csv":
        assert files["fast"] == tmp_path / "s" / "trajectories" / "fast.INFEASIBLE.csv"
        first = (out / "fast.INFEASIBLE.csv").read_text().splitlines()[0]
        assert files["fast"].read_text().splitlines()[0] == first  # "# INFEASIBLE: exceeds its"
        assert first.startswith("# INFEASIBLE: exceeds its ")
        assert not files["slow"].read_text().startswith("#")
    else:
        marked = pd.read_parquet(files["fast"])
        assert files["fast"].name == "trajectories.INFEASIBLE.parquet"
        assert set(marked["trajectory"]) == {"fast"}
        note = pd.read_parquet(out / "trajectories.INFEASIBLE.parquet")["limit_note"].iloc[0]
        assert (marked["limit_note"] == note).all() and note.startswith("INFEASIBLE: exceeds")
        assert "limit_note" not in pd.read_parquet(files["slow"])
    # the definitions say it too, beside their limit ratios (none on the feasible one)
    entries = json.loads((tmp_path / "s" / "trajectories.json").read_text())["trajectories"]
    assert entries["fast"]["limit_note"].startswith("INFEASIBLE: exceeds its ")
    assert "limit_note" not in entries["slow"]


@pytest.mark.parametrize("fmt", ["ros2", "csv", "parquet"])
def test_include_infeasible_marks_the_file_name_and_header(study, tmp_path, fmt):
    _, trajectories, task = study
    folder = _study_folder(tmp_path, study[0])
    out = tmp_path / "o"
    assert export.main([str(folder), "--format", fmt, "--out", str(out),
                        "--include-infeasible"]) == 0  # fmt: skip
    names = sorted(p.name for p in out.iterdir())
    if fmt == "parquet":  # the feasible one where it always goes, not in the INFEASIBLE file
        assert names == ["trajectories.INFEASIBLE.parquet", "trajectories.parquet"]
        frame = pd.read_parquet(out / names[0])
        notes = frame.groupby("trajectory", observed=True)["limit_note"].first()
        assert list(notes.index) == ["fast"] and notes["fast"].startswith("INFEASIBLE: exceeds")
        feasible = pd.read_parquet(out / names[1])
        assert set(feasible["trajectory"]) == {"slow"} and "limit_note" not in feasible
        note = notes["fast"]
    else:
        suffix = "yaml" if fmt == "ros2" else "csv"
        assert names == [f"fast.INFEASIBLE.{suffix}", f"slow.{suffix}"]
        assert not (out / f"slow.{suffix}").read_text().startswith("#")
        note = (out / names[0]).read_text().splitlines()[0].removeprefix("# ")
    # which limit, by how much: against dense sampling of the spline (a lower bound)
    sampled = _peak_by_sampling(trajectories["fast"], task)
    worst = max(sampled, key=sampled.get)
    assert f"exceeds its {worst} limit, peak " in note
    peak = float(note.split("peak ")[1].split("x the limit")[0])
    assert sampled[worst] <= peak * (1 + 1e-3) and peak <= sampled[worst] * 1.01
    assert peak > 2.0  # 10x faster than the feasible one: far outside


def test_a_study_written_without_limit_ratios_is_unchecked(study, tmp_path, capsys):
    document = copy.deepcopy(study[0])
    for entry in document["trajectories"].values():
        entry.pop("limit_ratios")
    folder = _study_folder(tmp_path, document)
    line = _refused(export.main, [str(folder)], capsys)
    assert "every trajectory is outside its limits or unchecked" in line
    assert export.main([str(folder), "--include-infeasible", "--out", str(tmp_path / "o")]) == 0
    assert sorted(p.name for p in (tmp_path / "o").iterdir()) == [
        "fast.UNCHECKED.yaml", "slow.UNCHECKED.yaml"]  # fmt: skip


def test_write_trajectories_refuses_an_unsafe_name(tmp_path):
    task = load_task("paper_joints123")
    spline = planning.HybridSpline535(task.waypoints_rad, np.full(task.n_segments, 1.0))
    with pytest.raises(ValueError, match=r"trajectory name '\.\./x' is not safe"):
        write_trajectories(tmp_path / "s", {"../x": spline}, task.robot, "csv")
    assert not (tmp_path / "s").exists() and not (tmp_path / "x.csv").exists()


# --- tasks and robots given to the optimising CLIs ---------------------------------

WAYPOINTS = [[0, -90, 0, 0, -90, 0], [10, -80, 10, 0, -90, 0], [20, -70, 15, 5, -80, 3]]


def _task_file(tmp_path: Path, rows: int) -> Path:
    path = tmp_path / f"rows{rows}.toml"
    path.write_text(
        f'robot = "rb08a3"\ntorque_limits = false\ndescription = "x"\n'
        f'[joint_waypoints]\nunit = "deg"\nrows = {WAYPOINTS[:rows]}\n'
    )
    return path


@pytest.mark.parametrize("rows", [2, 3])
@pytest.mark.parametrize("cli", ["pareto", "sweep"])
def test_too_few_waypoints_for_the_5_3_5_name_the_file(tmp_path, capsys, rows, cli):
    task = _task_file(tmp_path, rows)
    out = tmp_path / "out"
    argv = (["--task", str(task)] if cli == "pareto" else ["--tasks", str(task)]) + [
        "--out", str(out)]  # fmt: skip
    line = _refused({"pareto": pareto.main, "sweep": sweep.main}[cli], argv, capsys)
    assert f"{task}: key 'joint_waypoints.rows': needs at least 4 waypoints" in line
    assert f"got {rows}" in line and not out.exists()


def test_a_binary_task_file_names_the_file(tmp_path, capsys):
    task = tmp_path / "binary.toml"
    task.write_bytes(b"\x00\x01\xff\xfe binary")
    line = _refused(pareto.main, ["--task", str(task), "--out", str(tmp_path / "o")], capsys)
    assert f"{task}: not a text (UTF-8) TOML file: byte 2 is 0xff" in line
    with pytest.raises(TaskFileError, match=r"binary\.toml: not a text"):
        load_task(task)


def test_robot_without_dynamics_is_refused_naming_it(tmp_path, capsys):
    text = (ROBOTS / "rb08a3.toml").read_text()
    robot = tmp_path / "nodyn.toml"
    robot.write_text(text[: text.index("[dynamics]")])
    argv = ["--task", "pick_and_place", "--robot", str(robot), "--out", str(tmp_path / "o")]
    line = _refused(pareto.main, argv, capsys)
    assert f"robot 'GSK RB08A3' ({robot}) has no dynamics" in line
    assert not (tmp_path / "o").exists()


ENVIRONMENTS = {
    "compile switch": (
        {"TIME_ENERGY_COMPILE": "banana"},
        "$TIME_ENERGY_COMPILE must be '0' or '1', got 'banana'",
    ),
    "compile level": (
        {"TIME_ENERGY_COMPILE_LEVEL": "-O9"},
        "$TIME_ENERGY_COMPILE_LEVEL must be one of -O0, -O1, -O2, got '-O9'",
    ),
    "no compiler": (
        {"TIME_ENERGY_COMPILE": "1", "CC": "no-such-cc-h4"},
        "'no-such-cc-h4' was not found",
    ),
}


@pytest.mark.parametrize("cli", ["pareto", "sweep", "families", "energy_models"])
@pytest.mark.parametrize("case", ENVIRONMENTS)
def test_bad_environment_is_refused_before_any_work(tmp_path, monkeypatch, capsys, cli, case):
    variables, message = ENVIRONMENTS[case]
    for name, value in variables.items():
        monkeypatch.setenv(name, value)
    out = tmp_path / "out"
    argv = {
        "pareto": ["--task", "paper_joints123"],
        "sweep": ["--tasks", "paper_joints123"],
        "families": ["--task", "paper_joints123"],
        "energy_models": ["--task", "paper_joints123"],
    }[cli] + ["--out", str(out)]
    main = {"pareto": pareto.main, "sweep": sweep.main, "families": families.main,
            "energy_models": energy_models.main}[cli]  # fmt: skip
    assert message in _refused(main, argv, capsys)
    assert not out.exists()


# --- sweeps: a failure of the machine is never saved as a failed point -------------


def _compile_fails(task):
    raise CompileError("compiling node_first with cc failed (exit 1): no space left")


def _import_fails(task):
    raise ModuleNotFoundError("No module named 'casadi'")


def _setting_fails(task):
    raise EnvironmentSettingError("$TIME_ENERGY_COMPILE must be '0' or '1', got 'banana'")


@pytest.mark.parametrize("factory", [_compile_fails, _import_fails, _setting_fails])
def test_an_environment_failure_is_not_saved_and_a_rerun_computes_the_points(tmp_path, factory):
    from test_sweep import counting_factory

    with pytest.raises(sweep.SweepEnvironmentError, match="not a property of the point"):
        sweep.run_sweep(["paper_joints123"], points=2, methods=["weighted"], out=tmp_path,
                        factory=factory, progress=False)  # fmt: skip
    assert not list(tmp_path.rglob("*.json"))  # no point recorded as failed
    frame = sweep.run_sweep(
        ["paper_joints123"],
        points=2,
        methods=["weighted"],
        out=tmp_path,
        factory=counting_factory,
        progress=False,
    )  # no --retry-failed
    assert len(frame) == 2 and frame["success"].all()


def test_run_sweep_checks_the_environment_before_writing(tmp_path, monkeypatch):
    monkeypatch.setenv("TIME_ENERGY_COMPILE", "banana")
    with pytest.raises(EnvironmentSettingError, match="got 'banana'"):
        sweep.run_sweep(["paper_joints123"], points=2, out=tmp_path / "out", progress=False)
    assert not (tmp_path / "out").exists()
