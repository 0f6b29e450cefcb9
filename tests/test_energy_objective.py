"""The optimiser takes the energy model (issue 12 item 3): ``TimeEnergyProblem(energy=...)``.

Oracles: optimality against the other model's optimum (each optimum is feasible for the
other problem, so it cannot beat that problem's own optimum), an independent dense
Simpson integral of Σ c_j τ_j² from ``robot.rne``, the NLP's own quadrature against the
exact split quadrature, and the bad-input paths.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import simpson

import kinematics
from kinematics.energy_models import ENERGY_MODELS
from optim import TimeEnergyProblem
from studies.tasks import TaskFileError, load_task

# the first four waypoints of pick_and_place (RB08A3): three segments, all six joints
_DEG = np.array(
    [
        [-30.0686, -68.8775, 3.1759, 0.0, -114.2984, -0.0686],
        [-30.0686, -61.0373, 12.3328, 0.0, -131.2955, -0.0686],
        [-30.0686, -68.8775, 3.1759, 0.0, -114.2984, -0.0686],
        [8.1301, -73.8730, -1.7079, 0.0, -104.4191, -11.8699],
    ]
)
_KEYS = {
    "energy_torque_squared_N2m2s",
    "energy_copper_loss_J",
    "energy_electrical_regen_J",
    "energy_electrical_no_regen_J",
    "energy_mechanical_positive_work_J",
}


@pytest.fixture(scope="module")
def problems(rb08a3):
    W = np.radians(_DEG)
    # one solve per model: compiling its node derivatives would cost more than it saves
    # (the bits are the same, tests/test_compiled.py)
    return {m: TimeEnergyProblem(rb08a3, W, energy=m, compiled=False)
            for m in ("torque_squared", "copper_loss")}  # fmt: skip


@pytest.fixture(scope="module")
def cheapest(problems):
    return {m: p.solve_min_energy() for m, p in problems.items()}


def test_default_model_is_the_proxy_and_every_model_is_reported(problems, cheapest):
    p, s = problems["torque_squared"], cheapest["torque_squared"]
    assert p.energy_model == "torque_squared" and s.energy_model == "torque_squared"
    assert s.success
    assert set(s.energy_values) == _KEYS
    # two independent quadratures of ∫Στ² (energy_metrics and energy_values)
    assert s.energy_values["energy_torque_squared_N2m2s"] == pytest.approx(s.energy_N2m2s, rel=1e-8)
    assert s.objective_energy == s.energy_N2m2s
    row = s.to_dict()
    assert _KEYS <= set(row) and row["energy_model"] == "torque_squared"


def test_each_optimum_beats_the_other_under_its_own_model(cheapest):
    a, b = cheapest["torque_squared"], cheapest["copper_loss"]
    assert a.success and b.success and b.energy_model == "copper_loss"
    va, vb = a.energy_values, b.energy_values
    assert vb["energy_copper_loss_J"] <= va["energy_copper_loss_J"] * (1 + 1e-6)
    assert va["energy_torque_squared_N2m2s"] <= vb["energy_torque_squared_N2m2s"] * (1 + 1e-6)
    # and they are different trajectories: the joints' weights c_j differ by orders
    assert not np.allclose(a.durations_s, b.durations_s, rtol=1e-3)
    assert b.objective_energy == vb["energy_copper_loss_J"]


def test_copper_loss_against_a_dense_simpson_integral(cheapest, rb08a3):
    s = cheapest["copper_loss"]
    t = np.linspace(0.0, s.trajectory.duration, 40001)
    q, qd, qdd = (s.trajectory.evaluate(t, k) for k in range(3))
    tau = rb08a3.rne(q, qd, qdd)
    c = rb08a3.drives.copper_coefficient_W_per_Nm2
    dense = simpson((c * tau**2).sum(axis=1), x=t)
    assert s.energy_values["energy_copper_loss_J"] == pytest.approx(dense, rel=1e-6)
    # the NLP's own value (8 Gauss nodes per segment, tanh friction) is close to it
    assert s.nlp_objective_energy == pytest.approx(dense, rel=1e-3)
    assert np.isnan(s.nlp_energy_N2m2s)


def test_evaluate_reports_the_models_energy(problems, cheapest):
    p, s = problems["copper_loss"], cheapest["copper_loss"]
    ev = p.evaluate(s.durations_s)
    assert ev.energy_model == "copper_loss" and np.isnan(ev.energy_N2m2s)
    assert ev.energy == pytest.approx(s.nlp_objective_energy, rel=1e-12)
    batch = p.evaluate(np.vstack([s.durations_s, 1.1 * s.durations_s]))
    assert np.all(np.isnan(batch.energy_N2m2s)) and batch.energy.shape == (2,)


def test_electrical_model_without_drives_fails_at_construction():
    robot = kinematics.load_robot("kr16_2")
    assert robot.drives is None
    W = np.zeros((4, 6))
    W[:, 0] = np.radians([0.0, 10.0, 20.0, 30.0])
    for model in ("copper_loss", "electrical_regen", "electrical_no_regen"):
        with pytest.raises(ValueError, match=r"needs drive data.*kr16_2.*\[drives\]"):
            TimeEnergyProblem(robot, W, energy=model)
    s = TimeEnergyProblem(robot, W, energy="mechanical_positive_work", compiled=False)
    s = s.solve_min_time()
    assert s.success
    assert set(s.energy_values) == {
        "energy_torque_squared_N2m2s",
        "energy_mechanical_positive_work_J",
    }


@pytest.mark.parametrize(
    ("value", "error", "match"),
    [
        ("joules", ValueError, "energy must be one of"),
        (3, TypeError, "energy must be a model name"),
    ],
)
def test_bad_energy_argument(rb08a3, value, error, match):
    with pytest.raises(error, match=match):
        TimeEnergyProblem(rb08a3, np.radians(_DEG), energy=value)


def test_bad_smoothing(rb08a3):
    with pytest.raises(ValueError, match="energy_smoothing_W must be finite and > 0"):
        TimeEnergyProblem(rb08a3, np.radians(_DEG), energy="electrical_regen",
                          energy_smoothing_W=0.0)  # fmt: skip


def _task_file(tmp_path, robot: str, energy: str):
    text = f"""
name = "t"
robot = "{robot}"
description = "energy key check"
energy = "{energy}"
[joint_waypoints]
unit = "deg"
rows = [[0, 0, 0, 0, 0, 0], [10, 0, 0, 0, 0, 0], [20, 0, 0, 0, 0, 0], [30, 0, 0, 0, 0, 0]]
"""
    path = tmp_path / "t.toml"
    path.write_text(text, encoding="utf-8")
    return path


def test_task_energy_key(tmp_path):
    for model in ENERGY_MODELS:
        task = load_task(_task_file(tmp_path, "puma560", model))
        assert task.energy == model
    with pytest.raises(TaskFileError, match=r"key 'energy'.*must be one of"):
        load_task(_task_file(tmp_path, "puma560", "joules"))
    with pytest.raises(TaskFileError, match=r"key 'energy'.*needs drive data"):
        load_task(_task_file(tmp_path, "kr16_2", "copper_loss"))
    assert load_task("pick_and_place").energy == "torque_squared"


def test_energy_models_study_smoke(tmp_path, monkeypatch):
    import dataclasses

    from studies.energy_models import run_study

    monkeypatch.setenv("TIME_ENERGY_COMPILE", "0")  # a few solves per model: not worth compiling

    task = dataclasses.replace(load_task("pick_and_place"), waypoints_rad=np.radians(_DEG))
    models = ("torque_squared", "copper_loss")
    out = run_study(task, 2, tmp_path, models=models, progress=False)
    for name in ("fronts.csv", "cross_table.csv", "stop_and_go.csv", "energy_models.png",
                 "summary.md", "robot.png", "trajectories.parquet",
                 "trajectories.json"):  # fmt: skip
        assert (tmp_path / name).is_file(), name
    cross = out["cross_table"].set_index(["optimised_model", "point"])
    for b in models:  # B's own minimum has no loss; nobody beats it (beyond round-off)
        assert cross.loc[(b, "min_energy"), f"loss_vs_{b}_optimum_pct"] == 0.0
        assert (cross[f"loss_vs_{b}_optimum_pct"] >= -1e-4).all()
    stop = out["stop_and_go"].set_index("model")
    # the knee's own-time saving, recomputed from the two energies it reports
    row = stop.loc["copper_loss"]
    assert row["saved_own_time_pct"] == pytest.approx(
        100 * (1 - row["knee_energy"] / row["stop_and_go_energy"]), rel=1e-12
    )
    assert "Cross table" in (tmp_path / "summary.md").read_text(encoding="utf-8")
