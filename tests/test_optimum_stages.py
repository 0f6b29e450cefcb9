"""The lexicographic minimum time's second stage and the minimum energy's starts.

Oracles: hand-computed refinement states (:func:`optim._solve.refine_torque`), an
independent ε solve with the default tolerance at the second stage's own cap (the
looser stage-2 tolerance must not stop short of the optimum), the extra torque nodes
stage 1 ended with, and one minimum-energy solve per start (the best must win).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import optim._lexicographic as lexicographic
from optim import ProblemOptions, TimeEnergyProblem
from optim._solve import refine_torque
from optim.options import ENERGY_STARTS
from studies.tasks import load_task


@pytest.fixture(scope="module")
def pick():
    return load_task("pick_and_place")


def _refined(again):
    """Two 1 s pieces, 4 slots; piece 0 holds one node at 0.25; violations at
    t = 0.5 s (ratio 1.001) and t = 1.5 s (ratio 1.002)."""
    fractions, used, bound = np.zeros((2, 4)), np.array([1, 0]), np.ones(2)
    fractions[0, 0] = 0.25
    violations = (np.array([0.5, 1.5]), np.array([1.001, 1.002]))
    refine_torque(violations, np.array([1.0, 1.0]), fractions, used, bound, 4, again=again)
    return fractions, used, bound


def test_refinement_adds_nodes_and_tightens_only_pieces_violated_again():
    fractions, used, bound = _refined(None)  # every other solve: nodes only
    np.testing.assert_array_equal(used, [2, 1])
    np.testing.assert_array_equal(fractions[:, :2], [[0.25, 0.5], [0.5, 0.0]])
    np.testing.assert_array_equal(bound, [1.0, 1.0])
    again = np.array([True, False])  # piece 0 was given a node earlier in this solve
    fractions, used, bound = _refined(again)
    np.testing.assert_array_equal(used, [2, 1])  # a node in both pieces
    np.testing.assert_array_equal(fractions[:, :2], [[0.25, 0.5], [0.5, 0.0]])
    np.testing.assert_allclose(bound, [1 / (1.001 * (1 + 1e-8)), 1.0], rtol=1e-15)
    np.testing.assert_array_equal(again, [True, True])  # piece 1 now has one too


def test_second_stage_starts_from_the_first_stages_torque_nodes(pick, monkeypatch):
    """A tight torque limit and 2 nodes per segment: stage 1 adds nodes, and stage 2
    begins with exactly those from both its starts (stage 1's point and the continuation's
    wider cap; it does not redo stage 1's refinement rounds)."""
    tight = dataclasses.replace(pick.limits, torque=0.6 * pick.limits.torque)
    problem = TimeEnergyProblem(pick.robot, pick.waypoints_rad, tight, torque_nodes=2,
                                **pick.boundary_kwargs())  # fmt: skip
    calls, solve = [], lexicographic.solve_rounds

    def traced(problem, *args, **kwargs):
        solution = solve(problem, *args, **kwargs)
        state = tuple(np.array(a) for a in problem._refinement)
        calls.append((kwargs.get("refinement"), state, solution))
        return solution

    monkeypatch.setattr(lexicographic, "solve_rounds", traced)
    solution = problem.solve_min_time()
    assert solution.success, solution.message
    (none, after_first, first), (given, _, _), (given_wider, _, _), *_ = calls
    assert none is None and first.extra_torque_nodes >= 1
    for nodes in (given, given_wider):
        for a, b in zip(nodes, after_first, strict=True):
            np.testing.assert_array_equal(a, b)


def test_second_stage_is_the_optimum_at_its_cap(pick, monkeypatch):
    """Stage 2 stops at IPOPT tolerance 1e-8 (its sliver's dual noise stays above 1e-9),
    within 30 iterations per solve: a solve with the default 1e-9 at the same cap from
    its result gains < 1e-7."""
    problem = TimeEnergyProblem(pick.robot, pick.waypoints_rad[:5], pick.limits,
                                torque_limits=False, family="quintic")  # fmt: skip
    calls, solve = [], lexicographic.solve_rounds

    def traced(*args, **kwargs):
        calls.append(solve(*args, **kwargs))
        return calls[-1]

    monkeypatch.setattr(lexicographic, "solve_rounds", traced)
    solution = problem.solve_min_time()
    assert solution.success and "lexicographic" in solution.message, solution.message
    assert "_second_stage_solver" in problem.__dict__
    # each stage-2 solve (from stage 1, and both legs of the continuation) stops early
    assert len(calls) == 4 and all(s.iterations <= 30 for s in calls[1:])
    cap = solution.first_stage_time_s * (1 + solution.time_slack)
    again = problem.solve_min_energy(cap, warm_start=solution)
    assert again.success, again.message
    assert again.energy_N2m2s >= solution.energy_N2m2s * (1 - 1e-7)


def test_minimum_energy_starts_by_default_from_all_four_and_keeps_the_best(pick):
    assert ProblemOptions().energy_starts == ENERGY_STARTS
    assert set(ENERGY_STARTS) == {"min_time", "initial", "stretched", "stop_and_go"}
    problem = TimeEnergyProblem(pick.robot, pick.waypoints_rad[:5], pick.limits,
                                torque_limits=False)  # fmt: skip
    fastest, cheapest = problem.single_objective_optima()
    assert cheapest.success, cheapest.message
    starts = lexicographic._energy_starts(problem, fastest)
    assert len(starts) == 4
    energies = [problem.solve_min_energy(None, warm_start=s).objective_energy for s in starts]
    assert cheapest.objective_energy <= min(energies) * (1 + 1e-12)
    spread = (max(energies) - min(energies)) / min(energies)
    assert cheapest.energy_spread == pytest.approx(spread, rel=1e-6, abs=1e-12)
