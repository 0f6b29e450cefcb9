"""Row screening of the warm front solves (optim._screen): the full problem's optimum, pure.

The reference is the same solve on all rows (``_screen.ENABLED = False``), from the same
warm start: IPOPT's answer to the full NLP, computed independently of the screening.
"""

from __future__ import annotations

import numpy as np
import pytest

import optim._screen as screen


@pytest.fixture
def unscreened(monkeypatch):
    """Run a call with screening off: ``unscreened(fn, *args, **kwargs)``."""

    def run(fn, *args, **kwargs):
        monkeypatch.setattr(screen, "ENABLED", False)
        try:
            return fn(*args, **kwargs)
        finally:
            monkeypatch.setattr(screen, "ENABLED", True)

    return run


def _cap(problem, fraction: float) -> float:
    fastest, cheapest = problem.single_objective_optima()
    return fastest.total_time_s + fraction * (cheapest.total_time_s - fastest.total_time_s)


def _same_optimum(a, b, tol: float) -> None:
    assert a.success and b.success, (a.message, b.message)
    assert abs(a.energy_N2m2s / b.energy_N2m2s - 1.0) < tol
    assert abs(a.total_time_s / b.total_time_s - 1.0) < tol
    np.testing.assert_allclose(a.durations_s, b.durations_s, rtol=1e-6)


def test_slack_fractions_by_hand():
    g = np.array([0.5, -1.0, 2.0, 0.0, np.nan, 3.0])
    lbg = np.array([-1.0, -1.0, -np.inf, 0.0, -1.0, -np.inf])
    ubg = np.array([1.0, 1.0, 1.5, 0.0, 1.0, np.inf])
    slack = screen.slack_fractions(g, lbg, ubg)
    # 0.5 in [-1, 1]: 0.5 from the upper bound over the range 2; -1: at its bound;
    # 2 > 1.5 one-sided: -0.5 (violated); an equality: 0; NaN stays NaN; no bound: inf
    np.testing.assert_array_equal(slack[[0, 1, 2, 3, 5]], [0.25, 0.0, -0.5, 0.0, np.inf])
    assert np.isnan(slack[4])


@pytest.mark.parametrize("fraction", [0.3, 0.7])
def test_screened_epsilon_solve_is_the_full_optimum(shipped_problem, unscreened, fraction):
    problem = shipped_problem("pick_and_place")
    cap = _cap(problem, fraction)
    fastest = problem.single_objective_optima()[0]
    full = unscreened(problem.solve_min_energy, cap, warm_start=fastest)
    screened = problem.solve_min_energy(cap, warm_start=fastest)
    _same_optimum(screened, full, 1e-9)
    assert screened.total_time_s <= cap * (1 + 1e-6)


def test_screened_weighted_solve_is_the_full_optimum(shipped_problem, unscreened):
    problem = shipped_problem("pick_and_place")
    full = unscreened(problem.solve, 0.6)
    screened = problem.solve(0.6)
    _same_optimum(screened, full, 1e-9)


def test_screened_solves_are_bit_identical_with_a_fresh_solver(shipped_problem):
    problem = shipped_problem("pick_and_place")
    cap = _cap(problem, 0.4)
    first = problem.solve_min_energy(cap)
    problem.solve_min_energy(_cap(problem, 0.8))  # another row set in between
    screen.screening(problem)._solvers.clear()  # the reduced solvers made anew
    again = problem.solve_min_energy(cap)
    np.testing.assert_array_equal(first.durations_s, again.durations_s)
    assert first.energy_N2m2s == again.energy_N2m2s


def test_left_out_rows_that_bind_are_added(shipped_problem, unscreened, monkeypatch):
    """With no margin only the equalities start: every binding row must come back."""
    problem = shipped_problem("pick_and_place")
    cap = _cap(problem, 0.5)
    fastest = problem.single_objective_optima()[0]
    full = unscreened(problem.solve_min_energy, cap, warm_start=fastest)
    seen = []
    solve = screen.Screening.solve

    def spy(self, solver, args, extra=None):
        result, stats = solve(self, solver, args, extra)
        seen.append(stats)
        return result, stats

    monkeypatch.setattr(screen, "MARGIN", 1e-12)
    monkeypatch.setattr(screen.Screening, "solve", spy)
    screened = problem.solve_min_energy(cap, warm_start=fastest)
    assert any(stats["screen_rounds"] > 1 for stats in seen)
    _same_optimum(screened, full, 1e-8)


def test_too_many_rounds_fall_back_to_the_full_solve(shipped_problem, unscreened, monkeypatch):
    problem = shipped_problem("pick_and_place")
    cap = _cap(problem, 0.5)
    fastest = problem.single_objective_optima()[0]
    full = unscreened(problem.solve_min_energy, cap, warm_start=fastest)
    monkeypatch.setattr(screen, "MARGIN", 1e-12)
    monkeypatch.setattr(screen, "MAX_ROUNDS", 1)
    fallback = problem.solve_min_energy(cap, warm_start=fastest)
    # the full solver from the same start: the unscreened bits, more iterations counted
    np.testing.assert_array_equal(fallback.durations_s, full.durations_s)
    assert fallback.iterations > full.iterations


def test_hermite_families_are_not_screened():
    """Screened, their warm solves took 1.3-3.4x the iterations (optim._hermite_family)."""
    from studies.tasks import load_task

    problem = load_task("pick_and_place").problem(family="quintic", torque_limits=False)
    assert screen.screening(problem) is None
