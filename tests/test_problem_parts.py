"""The problem assembled from parts: sizes of the code, parts as objects, guards, ε cap."""

from __future__ import annotations

import ast
import dataclasses
from pathlib import Path

import numpy as np
import pytest
from test_input_hardening import no_build  # noqa: F401  (the fixture: errors come first)

from optim import (
    DerivativeLimit,
    Hybrid535,
    ProblemOptions,
    Quintic,
    Septic,
    TimeEnergyProblem,
    energy_objective,
)
from optim._verify import verified
from studies.tasks import load_task

OPTIM = Path(__file__).resolve().parents[1] / "optim"


def test_the_problem_class_and_every_optim_file_stay_small():
    tree = ast.parse((OPTIM / "problem.py").read_text(encoding="utf-8"))
    (cls,) = [n for n in tree.body if isinstance(n, ast.ClassDef) and n.name == "TimeEnergyProblem"]
    assert cls.end_lineno - cls.lineno + 1 <= 400
    lengths = {p.name: len(p.read_text(encoding="utf-8").splitlines()) for p in OPTIM.glob("*.py")}
    assert len(lengths) >= 10 and max(lengths.values()) <= 600, lengths


@pytest.fixture(scope="module")
def pick():
    return load_task("pick_and_place")


def _same_nlp(a: TimeEnergyProblem, b: TimeEnergyProblem) -> None:
    """Both problems see the same NLP, bit for bit, at the initial guess and near it."""
    assert a.n_var == b.n_var and a.blocks.names == b.blocks.names
    for x in (a._x_init, a._x_init * np.r_[1.05, np.ones(a.n_var - 1)]):
        left, right = a.evaluate(x), b.evaluate(x)
        assert (left.total_time_s, left.energy, left.worst_limit_ratio) == (
            right.total_time_s, right.energy, right.worst_limit_ratio)  # fmt: skip
    assert np.array_equal(a._x_init, b._x_init)


@pytest.mark.parametrize(
    "parts, shortcut",
    [
        ({"family": Hybrid535("dense")}, {"family": "hybrid535", "formulation": "dense"}),
        ({"family": Quintic(1)}, {"family": "quintic", "via_points_per_segment": 1}),
        ({"family": Septic()}, {"family": "septic"}),
        ({"options": ProblemOptions(quadrature_nodes=6, hull_subdivisions=3)},
         {"quadrature_nodes": 6, "hull_subdivisions": 3}),
        ({"objective": "mechanical_positive_work"}, {"energy": "mechanical_positive_work"}),
    ],
)  # fmt: skip
def test_a_part_passed_as_an_object_is_its_shortcut(pick, parts, shortcut):
    if "objective" in parts:  # also the object made by optim.energy_objective
        made = pick.problem(objective=energy_objective(pick.robot, parts["objective"]),
                            energy=None)  # fmt: skip
        _same_nlp(made, pick.problem(**shortcut))
    _same_nlp(pick.problem(**parts, **({"energy": None} if "objective" in parts else {})),
              pick.problem(**shortcut))  # fmt: skip


def test_keyword_beats_options_and_conflicts_are_refused(pick, rb08a3):
    W = pick.waypoints_rad
    p = TimeEnergyProblem(rb08a3, W, options=ProblemOptions(torque_nodes=5), torque_nodes=7)
    assert p.torque_nodes == 7 and p.options.torque_nodes == 7
    with pytest.raises(TypeError, match="via_points_per_segment= is an option of the family"):
        TimeEnergyProblem(rb08a3, W, family=Quintic(), via_points_per_segment=2)
    with pytest.raises(TypeError, match="either as objective= or as energy="):
        TimeEnergyProblem(rb08a3, W, objective="copper_loss", energy="torque_squared")
    with pytest.raises(TypeError, match="unexpected keyword argument 'quadrature_node'"):
        TimeEnergyProblem(rb08a3, W, quadrature_node=8)
    with pytest.raises(TypeError, match=r"is not a limit part .*no order, piece_rows, ratio"):
        TimeEnergyProblem(rb08a3, W, constraints=[type("L", (), {"name": "x"})()])
    with pytest.raises(ValueError, match=r"a limit named 'jerk' is already in the problem"):
        TimeEnergyProblem(rb08a3, W, constraints=[DerivativeLimit("jerk", 3, rb08a3.limits.jerk)])
    with pytest.raises(TypeError, match=r"options must be an optim\.ProblemOptions"):
        TimeEnergyProblem(rb08a3, W, options={"torque_nodes": 3})


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"family": "quintic", "via_points_per_segment": 10**6},
         r"via_points_per_segment is 1000000, above the limit 100 "),
        ({"family": Septic(via_points_per_segment=100), "waypoints": 300},
         r"pieces of the trajectory \(pieces\) is 30199, above the limit 20000"),
        ({"waypoints": 10_001}, r"number of waypoints \(waypoints\) is 10001, above the limit"),
        ({"quadrature_nodes": 10**6}, r"quadrature_nodes is 1000000, above the limit 64"),
        ({"hull_subdivisions": 10**5}, r"hull_subdivisions is 100000, above the limit 64"),
        ({"torque_nodes": 10**7}, r"torque_nodes is 10000000, above the limit 256"),
        ({"torque_refinement_nodes": 65}, r"torque_refinement_nodes is 65, above the limit 64"),
        ({"snap_limit_rad_s4": 1e-300},
         r"snap_limit_rad_s4 of joint \d is 1e-300: segment 0 would last about \S+e\+7\d s"),
        ({"snap_limit_rad_s4": [1e3] * 5 + [1e-40]}, r"snap_limit_rad_s4 of joint 6 is 1e-40"),
    ],
)  # fmt: skip
@pytest.mark.usefixtures("no_build")
def test_sizes_and_tiny_limits_are_refused_before_allocating(rb08a3, kwargs, message):
    waypoints = load_task("pick_and_place").waypoints_rad
    if "waypoints" in kwargs:  # a long path within the position limits, no repeats
        n = kwargs.pop("waypoints")
        s = np.linspace(0.0, 1.0, n)[:, None]
        waypoints = waypoints[0] + s * (waypoints[1] - waypoints[0])
    with pytest.raises(ValueError, match=message) as caught:
        TimeEnergyProblem(rb08a3, waypoints, **kwargs)
    assert "\n" not in str(caught.value)


@pytest.mark.usefixtures("no_build")
def test_a_tiny_rate_limit_of_the_robot_is_named(rb08a3):
    slow = dataclasses.replace(rb08a3.limits, jerk=np.r_[1e-30, rb08a3.limits.jerk[1:]])
    with pytest.raises(ValueError, match=r"jerk limit of joint 1 is 1e-30: segment \d would last"):
        TimeEnergyProblem(rb08a3, load_task("pick_and_place").waypoints_rad, slow)


@pytest.mark.usefixtures("no_build")
def test_a_robot_without_dynamics_fails_in_the_constructor_in_one_line(rb08a3):
    with pytest.raises(ValueError, match="has no dynamics") as caught:
        TimeEnergyProblem(dataclasses.replace(rb08a3, dynamics=None),
                          load_task("pick_and_place").waypoints_rad)  # fmt: skip
    assert "\n" not in str(caught.value)


@pytest.mark.xdist_group("shipped_pick_and_place")  # tests/conftest.py
def test_the_time_cap_is_part_of_success(shipped_problem):
    """T ≤ cap is held by IPOPT to ~1e-8 only: reported as met to 1e-6 (the tolerance of
    every limit) with T/cap; beyond that tolerance the solution is not a success."""
    problem = shipped_problem("pick_and_place")
    t_min = problem.single_objective_optima()[0].total_time_s
    cap = t_min * (1 + 1e-9)
    capped = problem.solve_min_energy(cap)
    assert capped.success, capped.message
    assert capped.time_cap_ratio == capped.total_time_s / cap
    assert capped.time_cap_ratio <= 1 + 1e-6
    assert "T ≤ cap to 1e-06 relative" in capped.message
    # the same durations against a cap 0.1 % below their T: a violation, said so
    x = problem.decision_vector(capped)
    tight = capped.total_time_s * (1 - 1e-3)
    verdict, _ = verified(problem, x, True, "Solve_Succeeded", 0, None, tight, tight, 0.0, 0)
    assert not verdict.success and verdict.status == "Limit_Violation"
    assert "exceeds the time cap" in verdict.message
    assert verdict.time_cap_ratio == pytest.approx(1 / (1 - 1e-3), rel=1e-12)
    # without a cap there is no ratio
    assert np.isnan(problem.single_objective_optima()[0].time_cap_ratio)


def test_the_minimum_energy_from_several_starts_reports_their_spread(pick):
    with pytest.raises(ValueError, match="energy_starts must be a non-empty tuple"):
        ProblemOptions(energy_starts=("min_time", "random"))
    problem = TimeEnergyProblem(pick.robot, pick.waypoints_rad[:5], pick.limits,
                                torque_limits=False,
                                energy_starts=("initial", "stretched", "stop_and_go"))  # fmt: skip
    fastest, cheapest = problem.single_objective_optima()
    assert fastest.success and cheapest.success
    assert 0.0 <= cheapest.energy_spread < 1e-6  # the three starts agree here
    assert cheapest.to_dict()["energy_spread"] == cheapest.energy_spread
    assert np.isnan(fastest.energy_spread)
    # the best start is no worse than the plain start from the initial guess
    plain = problem.solve_min_energy(None, warm_start=False)
    assert cheapest.energy_N2m2s <= plain.energy_N2m2s * (1 + 1e-9)
