"""Row screening of optim.PathProblem's warm front solves: the full problem's optimum, pure.

The reference is the same solve on all rows (``optim._screen.ENABLED = False``) from the
same warm start, on a second problem of the same path (its own solvers, never
screened): IPOPT's answer to the full NLP, computed without the screening. The path:
two corners (5 mm), 16 knots, jerk limits, a tool-speed limit and the middle rows (the
defaults), so every kind of row is there to be screened.
"""

from __future__ import annotations

import re

import numpy as np
import pandas as pd
import pytest

import optim._path_nlp as path_nlp
import optim._screen as screen
from optim import PathProblem, ProblemOptions, pareto_front
from optim._parallel import can_fork
from planning import smooth_corners

DOWN = np.diag([-1.0, 1.0, -1.0])
POINTS = np.array([[0.80, -0.25, 1.00], [0.95, -0.25, 1.00], [0.95, -0.12, 1.02]])
READY = np.radians([0.0, -90.0, 0.0, 0.0, -90.0, 0.0])
SLACK = 1 + 1e-6


def _problem(rb08a3):
    path = smooth_corners(POINTS, 5e-3, [DOWN] * len(POINTS))
    q_start = rb08a3.ik_nearest(path.pose(0.0)[0], READY)
    # the minimum energy from the minimum time only: from the slowed law too it ends at a
    # faster and cheaper motion, both ends of the front (optim._lexicographic.front_ends),
    # and no ε cap would be left to screen
    problem = PathProblem(rb08a3, path, q_start=q_start, grid_points=16, tool_speed_m_s=0.5,
                          options=ProblemOptions(energy_starts=("min_time",)))  # fmt: skip
    assert problem.solve_min_time().success  # cached (a cold start: its first round on all rows)
    return problem


@pytest.fixture(scope="module")
def problems(rb08a3):
    """(screened, reference): two problems of the same path with their minimum time."""
    return _problem(rb08a3), _problem(rb08a3)


def _without_anchors(problem):
    """``problem`` with its minimum-energy anchor forgotten (solved anew by the next front)."""
    problem._optima = problem._references = None
    return problem


@pytest.fixture
def calls(monkeypatch):
    """The stats of every screened IPOPT call (``Screening.solve``), in order."""
    out, inner = [], screen.Screening.solve

    def spy(self, full, args, extra=None):
        result, stats = inner(self, full, args, extra)
        out.append(stats)
        return result, stats

    monkeypatch.setattr(screen.Screening, "solve", spy)
    return out


def _unscreened(monkeypatch, fn, *args, **kwargs):
    monkeypatch.setattr(screen, "ENABLED", False)
    try:
        return fn(*args, **kwargs)
    finally:
        monkeypatch.setattr(screen, "ENABLED", True)


def _same(a, b, tol: float = 1e-9) -> None:
    assert a.success and b.success, (a.message, b.message)
    assert abs(a.total_time_s / b.total_time_s - 1.0) <= tol
    assert abs(a.energy_N2m2s / b.energy_N2m2s - 1.0) <= tol
    assert a.worst_limit_ratio <= SLACK and np.max(a.limit_ratios["tool_speed"]) <= SLACK


def test_screened_front_equals_the_unscreened_front(problems, monkeypatch, calls):
    problem, reference = map(_without_anchors, problems)
    full = _unscreened(monkeypatch, pareto_front, reference, 7, "epsilon")
    assert not calls  # screening off: no screened call
    screened = pareto_front(problem, 7, "epsilon")
    # every warm front solve (the 5 caps and the minimum-energy anchor) was screened,
    # on fewer rows than the NLP has
    rows = problem._nlp["g"].shape[0]
    assert len(calls) >= 6
    assert all(0 < c["screened_rows"] < rows and c["screen_rounds"] >= 1 for c in calls)
    assert screened["success"].all() and full["success"].all()
    for column in ("total_time_s", "energy_N2m2s"):
        np.testing.assert_allclose(screened[column], full[column], rtol=1e-9, atol=0)
    assert screened["worst_limit_ratio"].max() <= SLACK


@pytest.mark.parametrize("max_rounds", [screen.MAX_ROUNDS, 1])
def test_violated_screened_rows_are_added_or_the_full_solver_takes_over(
    problems, monkeypatch, calls, max_rounds
):
    # MARGIN 0: at the warm start only the equalities are kept, so the first screened
    # solve drops every limit row and its result violates some: they are added and the
    # NLP re-solved (rounds ≥ 2), or with one round allowed the full solver takes over
    # (rounds 0) from the original start; either way the full problem's optimum
    problem, reference = problems
    fastest = problem.solve_min_time()
    cap = 1.02 * fastest.total_time_s
    full = _unscreened(monkeypatch, reference.solve_min_energy, cap,
                       warm_start=reference.solve_min_time())  # fmt: skip
    monkeypatch.setattr(screen, "MARGIN", 0.0)
    monkeypatch.setattr(screen, "MAX_ROUNDS", max_rounds)
    # IPOPT's own barrier start: from the small one, the solve on the equalities alone
    # stops at its iteration cap (the next test) before its result shows violated rows
    monkeypatch.setattr(path_nlp, "WARM_SCREENED_OPTIONS", {})
    screened = problem.solve_min_energy(cap, warm_start=fastest)
    assert calls
    first = calls[0]
    if max_rounds == 1:
        assert first["screen_rounds"] == 0 and first["screened_rows"] == problem._nlp["g"].shape[0]
    else:
        assert first["screen_rounds"] >= 2
    _same(screened, full)
    assert screened.total_time_s <= cap * SLACK


def test_a_screened_solve_stopped_at_its_iteration_cap_is_redone_by_the_full_solver(
    problems, monkeypatch, calls
):
    problem, reference = problems
    fastest = problem.solve_min_time()
    cap = 1.02 * fastest.total_time_s
    full = _unscreened(monkeypatch, reference.solve_min_energy, cap,
                       warm_start=reference.solve_min_time())  # fmt: skip
    capped = {**path_nlp.WARM_SCREENED_OPTIONS, "ipopt.max_iter": 1}
    monkeypatch.setattr(path_nlp, "WARM_SCREENED_OPTIONS", capped)
    screened = problem.solve_min_energy(cap, warm_start=fastest)
    first = calls[0]
    assert first["screen_rounds"] == 0 and first["screened_rows"] == problem._nlp["g"].shape[0]
    assert first["iter_count"] > 1  # the capped screened iteration, then the full solve's
    _same(screened, full)


def test_screened_weighted_solve_is_the_full_optimum(problems, monkeypatch, calls):
    problem, reference = map(_without_anchors, problems)
    full = _unscreened(monkeypatch, reference.solve, 0.5)
    screened = problem.solve(0.5)
    assert calls
    _same(screened, full)


def test_screened_path_solves_are_bit_identical_in_any_order(rb08a3, problems):
    problem = problems[0]
    fastest = problem.solve_min_time()
    caps = fastest.total_time_s * np.array([1.01, 1.05])
    first = [problem.solve_min_energy(c, warm_start=fastest) for c in caps]
    screen.screening(problem)._solvers.clear()  # the reduced solvers made anew
    again = [problem.solve_min_energy(c, warm_start=fastest) for c in caps[::-1]][::-1]
    other = _problem(rb08a3)  # a fresh problem: its own solvers and screening
    fresh = [other.solve_min_energy(c, warm_start=other.solve_min_time()) for c in caps]
    for a, b, c in zip(first, again, fresh, strict=True):
        assert a.success, a.message
        np.testing.assert_array_equal(a.durations_s, b.durations_s)
        np.testing.assert_array_equal(a.durations_s, c.durations_s)
        assert a.energy_N2m2s == b.energy_N2m2s == c.energy_N2m2s


@pytest.mark.skipif(not can_fork(), reason="no fork here: workers > 1 runs serially")
def test_a_front_on_two_forked_workers_is_the_same_bits(problems):
    # the adaptive placement on two processes forked from this one, against the serial
    # front of the other problem of the same path: of its 11 caps, the first pass's
    # bisection (3 between the ends) solves a guess beside its first pick, and uses it
    # (a wrong start for the guesses fails this test); the second pass solves the other 6
    problem, reference = map(_without_anchors, problems)
    parallel = pareto_front(problem, 11, "epsilon", workers=2)
    serial = pareto_front(reference, 11, "epsilon")
    assert parallel["success"].all() and len(parallel) == 11
    clocks = ["wall_time_s", "solve_time_s"]
    columns = [c for c in serial.columns if c not in clocks]
    pd.testing.assert_frame_equal(parallel[columns], serial[columns], check_exact=True)


@pytest.mark.parametrize("workers", [0, -1, 1.5, True, "2"])
def test_workers_must_be_a_positive_integer(problems, workers):
    expected = re.escape(f"workers must be a positive integer, got {workers!r}")
    with pytest.raises(ValueError, match=expected):
        pareto_front(problems[0], 3, "epsilon", workers=workers)


def test_the_minimum_time_s_warm_rounds_are_screened_and_reach_the_same_optimum(
    rb08a3, monkeypatch, calls
):
    # its refinement rounds after a tightening and its lexicographic stage 2 start from a
    # primal-dual point: screened, against the same minimum time on all rows
    reference = _unscreened(monkeypatch, _problem, rb08a3).solve_min_time()
    assert not calls
    fastest = _problem(rb08a3).solve_min_time()
    assert calls and fastest.iterations < reference.iterations
    _same(fastest, reference)
