"""Every robot source through every public entry point that takes a robot, end to end.

Sources: the built-in TOML model (the reference), its URDF + sidecar export, the same arm
as a DH table written in code, and the KUKA KR 16-2 URDF of ``tests/data`` (written from
the ROS-Industrial numbers) against the built-in ``kr16_2`` TOML.

Entry points: :class:`optim.TimeEnergyProblem` with every family and every energy model,
:func:`optim.pareto_front`, and the command lines ``studies.pareto``, ``studies.families``,
``studies.energy_models``, ``studies.sweep`` with ``--robot``, then ``studies.export`` of
what they wrote.

Reference: each non-TOML source is the *same arm* as its TOML model, so every number must
be the TOML model's: the NLP's evaluation at the same decision vector to 1e-9 relative
(only the operation order of FK/RNE differs), solved optima to the solver's tolerance.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

import kinematics
import optim
from kinematics import ENERGY_MODELS, Robot
from optim.families import FAMILIES
from studies import energy_models as energy_models_study
from studies import export, families, pareto, sweep
from studies.tasks import load_task

pytest.importorskip("yourdfpy")

DATA = Path(__file__).resolve().parent / "data"

#: Four joint waypoints of the RB08A3 (deg): the smallest task the 5-3-5 takes.
WAYPOINTS_DEG = [
    [0.0, -90.0, 0.0, 0.0, -90.0, 0.0],
    [20.0, -80.0, 15.0, 10.0, -80.0, 20.0],
    [45.0, -70.0, 25.0, 0.0, -95.0, 40.0],
    [60.0, -75.0, 10.0, -10.0, -90.0, 30.0],
]


def _task_file(folder: Path, robot: str = "rb08a3", rows_deg=WAYPOINTS_DEG) -> Path:
    rows = ",\n  ".join(str(list(row)) for row in rows_deg)
    path = folder / "four_waypoints.toml"
    path.write_text(
        f'name = "four_waypoints"\nrobot = "{robot}"\ntorque_limits = true\n'
        f'description = "four joint waypoints, rest to rest"\n\n'
        f'[joint_waypoints]\nunit = "deg"\nrows = [\n  {rows},\n]\n',
        encoding="utf-8",
    )
    return path


@pytest.fixture(scope="module")
def folder(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("sources")


@pytest.fixture(scope="module")
def toml_robot() -> Robot:
    return kinematics.load_robot("rb08a3")


@pytest.fixture(scope="module")
def urdf_path(toml_robot, folder) -> Path:
    return toml_robot.to_urdf(folder / "rb08a3_export.urdf")


@pytest.fixture(scope="module")
def sources(toml_robot, urdf_path) -> dict[str, Robot]:
    """The same arm from a URDF file and from a DH table in code."""
    in_code = Robot.from_dh(
        "RB08A3 in code",
        kinematics.DHParameters(
            toml_robot.dh.a_m, toml_robot.dh.alpha_rad, toml_robot.dh.d_m,
            toml_robot.dh.theta_offset_rad,
        ),
        toml_robot.limits,
        dynamics=toml_robot.dynamics,
        drives=toml_robot.drives,
    )  # fmt: skip
    return {"urdf": kinematics.load_robot(urdf_path), "code": in_code}


def _waypoints() -> np.ndarray:
    return np.radians(WAYPOINTS_DEG)


def _midpoint(problem) -> np.ndarray:
    lower, upper = problem.bounds
    return 0.5 * (lower + upper)


def _assert_same_evaluation(problem, reference, attribute: str) -> None:
    x = _midpoint(reference)
    np.testing.assert_array_equal(_midpoint(problem), x)
    got, want = problem.evaluate(x), reference.evaluate(x)
    assert got.total_time_s == want.total_time_s
    np.testing.assert_allclose(getattr(got, attribute), getattr(want, attribute), rtol=1e-9)
    np.testing.assert_allclose(got.worst_limit_ratio, want.worst_limit_ratio, rtol=1e-9)


@pytest.mark.parametrize("family", FAMILIES)
@pytest.mark.parametrize("source", ["urdf", "code"])
def test_every_family_on_every_source_is_the_toml_problem(sources, toml_robot, source, family):
    build = lambda robot: optim.TimeEnergyProblem(robot, _waypoints(), family=family)  # noqa: E731
    _assert_same_evaluation(build(sources[source]), build(toml_robot), "energy_N2m2s")


@pytest.mark.parametrize("model", ENERGY_MODELS)
def test_every_energy_model_on_the_urdf_robot_is_the_toml_problem(sources, toml_robot, model):
    """The electrical models too: the URDF sidecar carries the drives' [drives] data."""
    build = lambda robot: optim.TimeEnergyProblem(robot, _waypoints(), energy=model)  # noqa: E731
    _assert_same_evaluation(build(sources["urdf"]), build(toml_robot), "energy")


def _kr16_waypoints(robot: Robot) -> np.ndarray:
    """The first four waypoints of the shipped kr16_2_pick_and_place task, rad."""
    return load_task("kr16_2_pick_and_place", robot=robot).waypoints_rad[:4]


def test_kr16_2_urdf_problem_is_the_toml_problem():
    urdf, toml = kinematics.load_robot(DATA / "kr16_2.urdf"), kinematics.load_robot("kr16_2")
    waypoints = _kr16_waypoints(toml)
    build = lambda robot: optim.TimeEnergyProblem(robot, waypoints)  # noqa: E731
    _assert_same_evaluation(build(urdf), build(toml), "energy_N2m2s")


def test_pareto_front_on_the_urdf_robot_is_the_toml_front(sources, toml_robot):
    fronts = [
        optim.pareto_front(optim.TimeEnergyProblem(robot, _waypoints()), 3, "epsilon")
        for robot in (sources["urdf"], toml_robot)
    ]
    for front in fronts:
        assert front["success"].all()
    for column in ("total_time_s", "energy_N2m2s"):
        np.testing.assert_allclose(fronts[0][column], fronts[1][column], rtol=1e-6)


# --- the command lines, as a user runs them -------------------------------------------


def _run(main, argv: list[str]) -> int:
    try:
        return main(argv)
    except SystemExit as exc:  # argparse errors
        return int(exc.code)


@pytest.fixture(scope="module")
def task(folder) -> Path:
    return _task_file(folder)


@pytest.fixture(scope="module")
def pareto_out(task, urdf_path, folder) -> Path:
    out = folder / "pareto"
    argv = ["--task", str(task), "--robot", str(urdf_path), "--points", "2"]
    assert _run(pareto.main, [*argv, "--method", "epsilon", "--out", str(out)]) == 0
    return out


def test_pareto_cli_on_a_urdf_robot_writes_every_output(pareto_out, urdf_path):
    for name in ("front.csv", "summary.md", "trajectories.json", "pareto_front.png"):
        assert (pareto_out / name).is_file(), name
    summary = (pareto_out / "summary.md").read_text(encoding="utf-8")
    assert "GSK RB08A3" in summary
    recorded = json.loads((pareto_out / "trajectories.json").read_text(encoding="utf-8"))
    assert recorded["trajectories"], "no trajectory recorded"


def test_export_of_a_urdf_robot_study(pareto_out, folder):
    out = folder / "export"
    assert _run(export.main, [str(pareto_out), "--format", "csv", "--out", str(out)]) == 0
    written = sorted(p.name for p in out.iterdir())
    assert written and all(name.endswith(".csv") for name in written), written
    assert not any("INFEASIBLE" in name for name in written)  # refused, not written


def test_families_cli_on_a_urdf_robot(task, urdf_path, folder):
    out = folder / "families"
    argv = ["--task", str(task), "--robot", str(urdf_path), "--families", "hybrid535"]
    assert _run(families.main, [*argv, "--points", "2", "--out", str(out)]) == 0
    assert (out / "families.csv").is_file()


def test_energy_models_cli_on_a_urdf_robot(task, urdf_path, folder):
    """A mechanical and an electrical model (the sidecar's [drives] make it possible);
    every model on the URDF robot is the TOML problem, see above."""
    out = folder / "energy_models"
    models = ["torque_squared", "electrical_regen"]
    argv = ["--task", str(task), "--robot", str(urdf_path), "--points", "2", "--models"]
    assert _run(energy_models_study.main, [*argv, *models, "--out", str(out)]) == 0
    fronts = (out / "fronts.csv").read_text(encoding="utf-8")
    for model in models:
        assert model in fronts, model


def test_energy_models_cli_refuses_a_model_the_robot_cannot_evaluate(kr16_task, capsys):
    """The KR 16-2 model has no drive data: an electrical model is refused in one line."""
    argv = ["--task", str(kr16_task), "--models", "copper_loss"]
    assert _run(energy_models_study.main, argv) == 2
    assert "has no drive data for copper_loss" in capsys.readouterr().err


def test_sweep_cli_on_a_urdf_robot(task, urdf_path, folder):
    out = folder / "sweep"
    argv = ["--tasks", str(task), "--robot", str(urdf_path), "--points", "2"]
    assert (
        _run(sweep.main, [*argv, "--method", "epsilon", "--workers", "1", "--out", str(out)]) == 0
    )
    assert any(out.rglob("*.json")) or any(out.rglob("*.csv"))


@pytest.fixture(scope="module")
def kr16_task(folder) -> Path:
    """Four of the shipped kr16_2_pick_and_place waypoints (the whole task takes minutes)."""
    arm = folder / "kr16"
    arm.mkdir()
    rows = np.degrees(_kr16_waypoints(kinematics.load_robot("kr16_2"))).round(9).tolist()
    return _task_file(arm, "kr16_2", rows)


def test_pareto_cli_on_the_kr16_2_urdf(kr16_task, folder):
    """The ROS-Industrial arm as a URDF + sidecar through the main job, without its
    figures (two thirds of its time; the URDF run above draws them)."""
    for name in ("kr16_2.urdf", "kr16_2.limits.toml"):
        shutil.copy(DATA / name, kr16_task.parent / name)
    out = folder / "pareto_kr16"
    argv = ["--task", str(kr16_task), "--robot", str(kr16_task.parent / "kr16_2.urdf")]
    argv += ["--points", "2", "--method", "epsilon", "--no-figures", "--out", str(out)]
    assert _run(pareto.main, argv) == 0
    assert "Robot kuka_kr16_2," in (out / "summary.md").read_text(encoding="utf-8")
    assert (out / "front.csv").is_file() and (out / "trajectories.json").is_file()
    assert not list(out.glob("*.png"))  # --no-figures


def test_a_sweep_fingerprint_follows_the_urdf_sidecar(task, folder, toml_robot):
    """A rerun after editing the sidecar must not reuse the old points: the fingerprint
    hashes the robot as loaded, not only the URDF file."""
    arm = folder / "fingerprint"
    arm.mkdir()
    urdf = toml_robot.to_urdf(arm / "arm.urdf")
    before = load_task(task, robot=str(urdf)).fingerprint
    assert load_task(task, robot=str(urdf)).fingerprint == before  # a pure function
    sidecar = arm / "arm.limits.toml"
    text = sidecar.read_text(encoding="utf-8")
    jerk = text.split("jerk = [", 1)[1].split("]", 1)[0]
    sidecar.write_text(text.replace(jerk, ", ".join(["1.0"] * 6), 1), encoding="utf-8")
    assert load_task(task, robot=str(urdf)).fingerprint != before
