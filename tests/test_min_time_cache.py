"""The cold minimum time is solved once per problem and reused by the fronts' anchor.

Oracle: a second problem built from the same inputs, which solves everything afresh; the
cached answers must be those bit for bit, whatever was solved on the first problem in
between (a warm solve changes the torque nodes in place).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

import optim._lexicographic as lexicographic
from optim import TimeEnergyProblem
from studies.tasks import load_task

TASK = Path(__file__).resolve().parent / "data" / "paper_joints123_first4.toml"


def _problem():
    task = load_task(TASK)
    return TimeEnergyProblem(task.robot, task.waypoints_rad, task.limits, torque_limits=True)


def _same(a, b):
    assert a.total_time_s == b.total_time_s and a.objective_energy == b.objective_energy
    np.testing.assert_array_equal(a.durations_s, b.durations_s)


def test_the_cold_minimum_time_is_solved_once_and_the_front_anchor_reuses_it(monkeypatch):
    calls, solve = [], lexicographic.min_time

    def counted(problem, warm_start, refinement=None):
        calls.append(warm_start)
        return solve(problem, warm_start, refinement)

    monkeypatch.setattr(lexicographic, "min_time", counted)
    monkeypatch.setattr("optim.problem.min_time", counted)
    problem, fresh = _problem(), _problem()
    first = problem.solve_min_time()
    assert first.success and calls == [False]
    # a warm ε solve in between changes the problem's torque nodes in place
    warm = problem.solve_min_energy(first.total_time_s * 1.05, warm_start=first)
    assert warm.success
    fastest, _ = problem.single_objective_optima()
    again = problem.solve_min_time(warm_start=False)
    assert calls == [False], "the cold minimum time was solved again"
    assert again is first and fastest is first
    _same(first, fresh.solve_min_time())
    # what a history-dependent warm_start=True continues from is the minimum time's point
    _same(problem.solve_min_energy(first.total_time_s * 1.02, warm_start=True),
          fresh.solve_min_energy(first.total_time_s * 1.02, warm_start=True))  # fmt: skip
    assert len(calls) == 2  # the fresh problem's one cold solve; warm ones are not cached
