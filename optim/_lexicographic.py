"""The two ends of every front, each lexicographic: least energy at the minimum time.

Minimum time (:func:`min_time`)
    Many trajectories of the quintic and septic families reach the same minimum time
    (the limits that bind leave knot states free), and IPOPT's minimum-time solve
    returns any of them: an ε solve capped at T_min·(1 + 1e-9) found 0.6–10 % less
    energy on ``pick_and_place`` and two random tasks. So the minimum time is solved in
    two stages: stage 1 minimises T (T₁); stage 2 minimises the energy subject to
    T ≤ T₁·(1 + δ), δ = :data:`TIME_SLACK` = 1e-9, warm from stage 1's primal-dual
    point and its torque nodes (:func:`optim._solve.solve_rounds` with
    ``second_stage``: IPOPT's tolerance 1e-8, the degenerate sliver's dual noise stays
    above 1e-9; a piece violated again after a new node is also tightened).
    IPOPT relaxes every bound by its ``bound_relax_factor``
    (1e-8 relative; the limits in both stages alike, so T₁ is the minimum over the
    same relaxed set), so every time cap handed to IPOPT is lowered by that relaxation
    (:func:`optim._solve.solve_rounds`) and T₂ ≤ T₁·(1 + δ) holds (without it T₂/T₁ − 1 =
    1.1e-8 was seen: near T_min the energy falls as the square root of the extra time,
    so 1e-8 of it is worth 1e-4 of energy on the septic). Stage 2 is kept only when
    it succeeds and its exact energy is not above stage 1's; the Solution records
    T₁, stage 1's energy and δ (:attr:`optim.Solution.first_stage_time_s`, …).

    What δ = 1e-9 can promise (``python benchmarks/bench_optimum.py --curve random_1
    septic``): near T₁ the least energy may fall *linearly* and steeply in the extra time.
    On random_1's septic (torque limits on) ε solves from stage 1's point at caps
    T₁·(1 + d) fall by about 1.3e-4 of E per 1e-9 of d from d = 1e-10 to 1.8e-9 and
    flatten beyond (2e-5 per 1e-9 up to 1e-8), so an ε solve at T₂·(1 + 1e-9) =
    T₁·(1 + 2e-9) saves 0.011 % even over the best point found at T₁·(1 + 1e-9): that
    is the front's slope, which no stage 2 with this δ can remove. T₁ itself is
    reproducible only to about 2e-9 relative (IPOPT's tol 1e-9: 5.556648302 s, and
    5.556648289 s with torque limits off or ``mu_oracle="probing"``). Stage 2 is a local
    optimum: there its start reaches 1.13022e6 (so does an ε solve from stage 1 at
    d = 5e-10 and 1e-9) and an ε solve from it at its own cap gains < 1e-6, but other
    starts (stage 1's multipliers scaled by 100, ``bound_relax_factor`` 1e-10, a cap of
    T₁·(1 + 1e-6) first) reach 1.12923e6 (−0.088 %); the scaled multipliers, measured
    on four more cases, lost 5.4e-4 of energy on random_2's quintic, so none is adopted.

Minimum energy (:func:`optima`)
    The energy optimum is where dE = 0 with T free: a local minimum of E alone, which
    is isolated where its reduced Hessian is positive definite, so "the fastest of the
    least-energy trajectories" is that point itself; it is solved from several starts
    (E is not convex in the durations) and the least exact energy wins, the spread
    recorded (:attr:`optim.Solution.energy_spread`).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ._solve import solve_rounds
from .lower_bound import stop_to_stop_time
from .solution import Solution

TIME_SLACK = 1e-9  # δ: stage 2 caps T at T₁·(1 + δ)

# the starts of the minimum energy agree when their exact energies are within this
ENERGY_AGREEMENT = 1e-6


def min_time(problem, warm_start, refinement=None) -> Solution:
    """The least-energy trajectory among the minimum-time ones (two stages, see above).

    ``refinement``: the torque nodes to start stage 1 with (:func:`optim._solve.solve_rounds`).
    """
    first = solve_rounds(problem, 1.0, 1.0, 1.0, np.inf, warm_start, weight=1.0,
                         refinement=refinement)  # fmt: skip
    if not first.success:
        return first
    t1, e1 = first.total_time_s, first.objective_energy
    state = problem.__dict__.get("_refinement")
    cap = t1 * (1.0 + TIME_SLACK)  # held exactly (optim._solve.solve_rounds)
    second = solve_rounds(problem, 0.0, 1.0, problem._energy_scale, cap, first, weight=1.0,
                          refinement=state, second_stage=True)  # fmt: skip
    stamp = {"first_stage_time_s": t1, "first_stage_energy": e1, "time_slack": TIME_SLACK,
             "first_stage_iterations": first.iterations}  # fmt: skip
    total = {"iterations": first.iterations + second.iterations,
             "solve_time_s": first.solve_time_s + second.solve_time_s}  # fmt: skip
    if second.success and second.objective_energy <= e1:
        saved = 1.0 - second.objective_energy / e1
        message = (f"{second.message}; lexicographic: stage 1 T₁ = {t1:.12g} s, stage 2 "
                   f"least energy at T ≤ T₁·(1 + {TIME_SLACK:g}) saved {saved:.3%}")  # fmt: skip
        return dataclasses.replace(
            second, message=message, max_time_s=None, time_cap_ratio=float("nan"), **stamp, **total
        )
    problem._warm = first.warm_start
    why = "gained nothing" if second.success else f"failed ({second.status}: {second.message})"
    message = f"{first.message}; lexicographic stage 2 {why}: stage 1 kept"
    return dataclasses.replace(first, message=message, **stamp, **total)


def optima(problem, fastest: Solution | None = None) -> tuple[Solution, Solution]:
    """(minimum time, minimum energy): the lexicographic minimum time (cold) and the least
    exact energy of the minimum-energy solves from the starts of
    ``problem.options.energy_starts`` (the first on a tie), with their spread in
    ``energy_spread``. ``fastest``: the minimum time when already solved (cold)."""
    fastest = problem.solve_min_time(warm_start=False) if fastest is None else fastest
    starts = [problem.solve_min_energy(None, warm_start=start)
              for start in _energy_starts(problem, fastest)]  # fmt: skip
    good = [s for s in starts if s.success]
    if not good:
        return fastest, starts[0]
    energies = np.array([s.objective_energy for s in good])
    best = good[int(np.argmin(energies))]
    spread = float((energies.max() - energies.min()) / energies.min())
    if spread > ENERGY_AGREEMENT:
        best = dataclasses.replace(
            best,
            message=f"{best.message}; the best of {len(good)} starts, whose energies spread "
            f"{spread:.2e} relative (the optimum may be local)",
        )
    return fastest, dataclasses.replace(best, energy_spread=spread)


def _energy_starts(problem, fastest) -> list:
    """The warm starts of the minimum energy named in ``problem.options.energy_starts``."""
    starts = []
    for name in problem.options.energy_starts:
        if name == "min_time":
            starts.append(fastest)
        elif name == "initial":
            starts.append(False)
        else:
            if name == "stretched":
                if not fastest.success:
                    continue
                durations = 1.15 * fastest.durations_s
            else:  # stop_and_go: each segment's slowest joint, rest to rest
                dq, limits = np.diff(problem.waypoints, axis=0), problem.limits
                moves = stop_to_stop_time(dq, limits.velocity, limits.acceleration, limits.jerk,
                                          start_at_rest=True, end_at_rest=True)  # fmt: skip
                durations = np.max(moves.duration_s, axis=1)
            lo, hi = problem._segment_lower, problem._segment_upper
            x = problem.family.initial_guess(np.clip(durations, lo, hi))
            starts.append(np.clip(x, *problem.bounds))
    return starts
