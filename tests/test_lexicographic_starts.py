"""The lexicographic stage 2 runs from two starts and keeps the least exact energy.

Oracle: the solves themselves, traced (their caps, starts and exact energies), and the
rule stated in :mod:`optim._lexicographic`: of the starts that succeed and hold
T ≤ T₁·(1 + δ) exactly, the least exact energy, stage 1's start on a tie within 1e-8.
Where the continuation wins by more than noise (random_1's septic, −0.088 %; the
``pick_and_place`` septic, −2.9e-5) a solve takes 20–30 s of CPU; no 4- or 5-waypoint
piece of random_1 or ``pick_and_place`` was found where it wins by more than 3e-8.

Where :func:`optim._active_set.sliver_test` proves a single stage-2 minimum the
continuation is skipped: on a small 5-3-5 case against both starts (the oracle: the same
energy), and on two-variable NLPs whose stage 2 is known by construction (a strict vertex;
a curved limit with a linear energy, one minimum; the same limit with an energy falling
both ways, two minima found by IPOPT from either end; a flat minimum-time line).
"""

from __future__ import annotations

from types import SimpleNamespace

import casadi as ca
import numpy as np
import pytest
import scipy.linalg

import optim._active_set as _active_set
import optim._lexicographic as lexicographic
from optim import TimeEnergyProblem
from optim._active_set import sliver_test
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
    # a budget (what this case took: 19 in stage 1, 17 from stage 1's point, 16 + 21 in the
    # continuation's two legs), not a target: issue 23 asks for at most 40 in all, which
    # the two stage-2 starts alone exceed here (docs/benchmarks.md)
    assert first.iterations <= 19 and solution.iterations <= 73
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
    assert "manifold" in solution.message  # the free knot states: both starts run


def test_a_strict_minimum_skips_the_continuation_and_keeps_the_two_start_energy(monkeypatch):
    # the 5-3-5 hybrid: its free directions are the durations, fixed to first order by the
    # binding limits but for one, along which the limits curve (a strict minimum of T)
    pick = load_task("pick_and_place")
    energies, counts, messages = {}, {}, {}
    for skip in (False, True):
        monkeypatch.setattr(lexicographic, "SKIP_WHEN_UNIQUE", skip)
        problem = TimeEnergyProblem(pick.robot, pick.waypoints_rad[:5], pick.limits,
                                    torque_limits=False, family="hybrid535")  # fmt: skip
        solution = problem.solve_min_time()
        assert solution.success, solution.message
        energies[skip], counts[skip] = solution.objective_energy, solution.iterations
        messages[skip] = solution.message
    assert "strict minimum" in messages[True] and "one stage-2 minimum" in messages[True]
    assert "via T ≤ T₁" in messages[False] and "via T ≤ T₁" not in messages[True]
    assert energies[True] == energies[False]  # the two starts met: the oracle
    assert counts[True] < counts[False]


# --- the test itself, on two-variable NLPs whose stage 2 is known ----------------------


def _toy(rows, lbg, ubg, energy, slack):
    """Stage 1 (min T = z₀ + z₁) of a two-variable NLP in the interface that
    :func:`optim._active_set.sliver_test` reads; (problem, first, stage2(x0) -> z)."""
    z, p = ca.SX.sym("z", 2), ca.SX.sym("p", 3)
    total = z[0] + z[1]
    nlp = {"x": z, "p": p, "f": p[0] * total / p[1] + (1 - p[0]) * energy(z) / p[2],
           "g": rows(z)}  # fmt: skip
    quiet = {"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes", "ipopt.tol": 1e-12}
    solver = ca.nlpsol("toy", "ipopt", nlp, quiet)
    lbx, ubx = np.zeros(2), np.full(2, 10.0)
    result = solver(x0=[4.0, 4.0], p=[1.0, 1.0, 1.0], lbg=lbg, ubg=ubg, lbx=lbx, ubx=ubx)
    assert solver.stats()["success"]
    z1 = np.asarray(result["x"]).ravel()
    point = {"x0": z1, "lam_x0": np.asarray(result["lam_x"]).ravel(),
             "lam_g0": np.asarray(result["lam_g"]).ravel()}  # fmt: skip
    problem = SimpleNamespace(_solver=solver, _refinement=(np.zeros(0),), _z_lower=lbx,
                              _z_upper=ubx, _round_bounds=(np.array(lbg, float),
                                                           np.array(ubg, float)),
                              options=SimpleNamespace(ipopt_options={}))  # fmt: skip
    t1 = float(z1.sum())
    first = SimpleNamespace(warm_start=point, total_time_s=t1,
                            nlp_objective_energy=float(energy(z1)))  # fmt: skip
    capped = ca.nlpsol("toy2", "ipopt", {**nlp, "g": ca.vertcat(rows(z), total)}, quiet)

    def stage2(x0):
        out = capped(x0=x0, p=[0.0, 1.0, 1.0], lbg=[*lbg, -np.inf],
                     ubg=[*ubg, t1 * (1 + slack)], lbx=lbx, ubx=ubx)  # fmt: skip
        assert capped.stats()["success"]
        return np.asarray(out["x"]).ravel()

    return problem, first, stage2, z1


def test_a_strict_vertex_is_unique():
    # z₀ ≥ 1 and z₁ − z₀/2 ≥ 1 meet at (1, 1.5): both rows bind, the minimum time is a point
    problem, first, stage2, z1 = _toy(lambda z: ca.vertcat(z[0], z[1] - 0.5 * z[0]),
                                      [1.0, 1.0], [np.inf, np.inf],
                                      lambda z: 10 + z[0] ** 2 + 3 * z[1] ** 2, 1e-9)  # fmt: skip
    np.testing.assert_allclose(z1, [1.0, 1.5], atol=1e-7)
    test = sliver_test(problem, first, 1e-9, 1e-8)
    assert test.kind == "vertex" and test.unique and test.energy_range <= 1e-8
    ends = [stage2(x0) for x0 in ([1.0, 1.5], [3.0, 0.5], [0.5, 3.0])]
    assert max(np.abs(e - ends[0]).max() for e in ends) < 1e-7


_DISK = (lambda z: (z[0] - 3) ** 2 + (z[1] - 3) ** 2, [-np.inf], [1.0])  # in a unit disk


def test_a_strict_minimum_on_a_curved_limit_is_unique_for_a_tilted_energy():
    # T is least at the disk's corner (3 - 1/√2)·(1, 1); the sliver T ≤ T₁(1 + 1e-5) is a
    # small (convex) cap, flat to first order along (1, -1): a linear E has one minimum
    problem, first, stage2, z1 = _toy(*_DISK, lambda z: 2 * z[0] + z[1], 1e-5)
    test = sliver_test(problem, first, 1e-5, 1e-8)
    assert test.kind == "strict minimum" and test.flat_directions == 1 and test.unique
    ends = [stage2(z1 + offset * np.array([1.0, -1.0])) for offset in (-0.003, 0.0, 0.003)]
    assert max(np.abs(e - ends[0]).max() for e in ends) < 1e-6


def test_a_strict_minimum_with_two_stage_2_minima_is_not_unique():
    # the same cap, but E falls away from the diagonal both ways: two minima, one at each
    # end of the cap (E differs between them by the small tilt)
    problem, first, stage2, z1 = _toy(*_DISK, lambda z: 5 - (z[0] - z[1]) ** 2
                                      + 0.01 * (z[0] - z[1]), 1e-3)  # fmt: skip
    test = sliver_test(problem, first, 1e-3, 1e-8)
    assert test.kind == "strict minimum" and not test.unique
    left, right = (stage2(z1 + offset * np.array([1.0, -1.0])) for offset in (-0.03, 0.03))
    assert np.abs(left - right).max() > 0.05  # distinct local minima


def test_a_flat_minimum_time_set_is_a_manifold():
    # z₀ + z₁ ≥ 2: every point of that line has the minimum time
    problem, first, _, _ = _toy(lambda z: z[0] + z[1], [2.0], [np.inf],
                                lambda z: (z[0] - 1.5) ** 2 + z[1] ** 2, 1e-9)  # fmt: skip
    test = sliver_test(problem, first, 1e-9, 1e-8)
    assert test.kind == "manifold" and not test.unique


def test_the_null_space_basis_spans_scipy_s(rng):
    # a rank-deficient wide matrix (rank 7 of 9 rows, 15 columns) and an empty one
    a = rng.standard_normal((9, 7)) @ rng.standard_normal((7, 15))
    basis, reference = _active_set._null_space(a), scipy.linalg.null_space(a)
    assert basis.shape == reference.shape == (15, 8)
    np.testing.assert_allclose(basis.T @ basis, np.eye(8), atol=1e-12)
    np.testing.assert_allclose(basis @ basis.T, reference @ reference.T, atol=1e-12)
    np.testing.assert_array_equal(_active_set._null_space(np.zeros((0, 4))), np.eye(4))
    assert _active_set._null_space(np.zeros((3, 0))).shape == (0, 0)


@pytest.mark.parametrize(
    ("energy", "slack"),
    [
        # the two-minima cap with a tilt along the sharp direction (full margin −1.7)
        (lambda z: 5 - (z[0] - z[1]) ** 2 + 0.01 * (z[0] - z[1]) + (z[0] + z[1]), 1e-3),
        # the curved limit's linear energy, tilted until the margin falls below 10 (8.55)
        (lambda z: 7 * z[0] + 6 * z[1], 1e-5),
    ],
)
def test_a_bounded_margin_is_above_the_margin_it_skips(monkeypatch, energy, slack):
    # where the bound on the margin's second term already fails the test, it is reported
    # instead of the margin; with the early exit off (MARGIN = -inf) the full margin is
    # computed, and it is below that bound
    problem, first, _, _ = _toy(*_DISK, energy, slack)
    bounded = sliver_test(problem, first, slack, 1e-8)
    assert bounded.margin_is_bound and not bounded.unique, bounded
    assert "margin ≤" in bounded.describe()
    monkeypatch.setattr(_active_set, "MARGIN", -np.inf)
    full = sliver_test(problem, first, slack, 1e-8)
    assert not full.margin_is_bound and np.isfinite(full.margin)
    assert full.margin <= bounded.margin
