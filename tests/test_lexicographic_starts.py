"""The lexicographic stage 2 runs from two starts and keeps the least exact energy.

Oracle: the solves themselves, traced (their caps, starts and exact energies), and the
rule stated in :mod:`optim._lexicographic`: of the starts that succeed and hold
T ≤ T₁·(1 + δ) exactly, the least exact energy, stage 1's start on a tie within 1e-8.
Where the continuation wins by more than noise (random_1's septic, −0.088 %; the
``pick_and_place`` septic, −2.9e-5) a solve takes 20–30 s of CPU; no 4- or 5-waypoint
piece of random_1 or ``pick_and_place`` was found where it wins by more than 3e-8.
"""

from __future__ import annotations

import numpy as np

import optim._lexicographic as lexicographic
from optim import TimeEnergyProblem
from studies.tasks import load_task


def test_second_stage_from_stage_1_and_from_the_continuation_keeps_the_least(monkeypatch):
    pick = load_task("pick_and_place")
    problem = TimeEnergyProblem(pick.robot, pick.waypoints_rad[:5], pick.limits,
                                torque_limits=False, family="quintic")  # fmt: skip
    calls, solve = [], lexicographic.solve_rounds

    def traced(problem, w, t_ref, e_ref, t_cap, warm_start, **kwargs):
        solution = solve(problem, w, t_ref, e_ref, t_cap, warm_start, **kwargs)
        calls.append((t_cap, warm_start, solution))
        return solution

    monkeypatch.setattr(lexicographic, "solve_rounds", traced)
    solution = problem.solve_min_time()
    assert solution.success, solution.message
    (inf, _, first), (cap, start, direct), (wide, start_w, wider), (cap_f, start_f, final) = calls
    t1 = first.total_time_s
    assert inf == np.inf and solution.first_stage_time_s == t1
    assert cap == cap_f == t1 * (1 + 1e-9) and wide == t1 * (1 + 1e-6)
    assert start is first and start_w is first and start_f is wider
    assert solution.total_time_s <= cap  # exactly, not to a tolerance
    assert solution.iterations == sum(s.iterations for _, _, s in calls)
    counted = [s for s in (direct, final) if s.success and s.total_time_s <= cap]
    assert counted, (direct.message, final.message)
    least = min(s.objective_energy for s in counted)
    assert solution.objective_energy == least or (
        solution.objective_energy == direct.objective_energy
        and direct.objective_energy <= least * (1 + 1e-8)
    )
    assert solution.objective_energy <= solution.first_stage_energy
    # the problem's warm start is the returned point (later warm solves start there)
    np.testing.assert_array_equal(problem._warm["x0"], solution.warm_start["x0"])
    assert " won (E: " in solution.message
