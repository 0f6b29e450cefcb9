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
    so 1e-8 of it is worth 1e-4 of energy on the septic).

    Stage 2 is a local optimum, and which one depends on its start, so it runs from two
    (:func:`_second_stages`): stage 1's primal-dual point, and the continuation (least
    energy at T ≤ T₁·(1 + :data:`CONTINUATION_SLACK`) = T₁·(1 + 1e-6) first, then at the
    cap from that solution and its torque nodes). Of the starts that succeed *and* hold
    T ≤ T₁·(1 + δ) exactly (the continuation lands up to 2e-12 relative above it at
    times), the least exact energy wins; within :data:`ENERGY_TIE` (1e-8) of the first,
    stage 1's start is kept. Neither start alone is safe (one run, ``pick_and_place``,
    random_1, random_2 × hybrid535, quintic, septic, torque limits on): the continuation
    reaches 1.129228e6 instead of 1.130223e6 on random_1's septic (−0.088 %) and −2.9e-5
    on ``pick_and_place``'s septic, but +5.4e-4 on random_2's quintic; a first cap of
    T₁·(1 + 1e-5) was +2.6e-5 on ``pick_and_place``'s septic and failed on random_1's.
    The second start costs IPOPT iterations: stage 2 took 1.8–3.6× today's on those
    tasks, torque limits on and off (+19 to +92; ``pick_and_place``'s septic 76 → 167,
    hybrid535 15 → 43), about twice its CPU time. The winner is kept only when its
    exact energy is not above stage 1's; the Solution records T₁, stage 1's energy and
    δ (:attr:`optim.Solution.first_stage_time_s`, …), its message which start won,
    each start's energy and what :func:`optim._active_set.sliver_test` found.

    The continuation is skipped where it cannot reach another minimum
    (:data:`SKIP_WHEN_UNIQUE`; derivation in :mod:`optim._active_set`): where stage 1's
    point is a strict vertex (the strongly active rows fix every free direction to first
    order; the sliver is then O(δ) wide and its energy range is bounded below the tie),
    or a strict minimum of T whose few flat directions the limits curve (second-order
    sufficient condition: the sliver is an O(√δ) ellipsoid on which E, nearly linear,
    has a single minimum). The 5-3-5 hybrid is the latter on the three tasks below (1–2
    of its 7–9 directions flat, margin 22–96 against the 10 required) and a strict vertex
    on ``long_path`` (its 25 segments: cold 322 → 35 iterations, 43 → 3 s CPU, the same
    energy, the continuation had reached it after 287 iterations), the quintic and
    septic are neither: their free knot states leave dozens of directions along which
    no limit binds (49 of 79 and 82 of 127 on ``pick_and_place``: the minimum-time set
    is a manifold, where random_1's septic has two minima 0.088 % apart), so both starts
    run there. One run (``python benchmarks/bench_optimum.py --starts``: the three tasks
    × three families × torque limits on/off) gave the same exact energy as both starts
    on all 18 cases, the hybrid's stage 2 in 13–16 iterations instead of 32–43 (cold
    totals 22–29 instead of 41–54) and half its CPU time.

    What δ = 1e-9 can promise (``python benchmarks/bench_optimum.py --curve random_1
    septic``): near T₁ the least energy may fall *linearly* and steeply in the extra time.
    On random_1's septic (torque limits on) ε solves from stage 1's point at caps
    T₁·(1 + d) fall by about 1.3e-4 of E per 1e-9 of d from d = 1e-10 to 1.8e-9 and
    flatten beyond (2e-5 per 1e-9 up to 1e-8), so an ε solve at T₂·(1 + 1e-9) =
    T₁·(1 + 2e-9) saves 0.011 % even over the best point found at T₁·(1 + 1e-9): that
    is the front's slope, which no stage 2 with this δ can remove. T₁ itself is
    reproducible only to about 2e-9 relative (IPOPT's tol 1e-9: 5.556648302 s, and
    5.556648289 s with torque limits off or ``mu_oracle="probing"``). From stage 1's
    point stage 2 reaches 1.13022e6 there (so does an ε solve from stage 1 at d = 5e-10
    and 1e-9; an ε solve from it at its own cap gains < 1e-6), other starts 1.12923e6
    (−0.088 %): stage 1's multipliers scaled by 100, ``bound_relax_factor`` 1e-10, or the
    continuation, which is the second start (the scaled multipliers lost 5.4e-4 of
    energy on random_2's quintic).

Minimum energy (:func:`optima`)
    The energy optimum is where dE = 0 with T free: a local minimum of E alone, which
    is isolated where its reduced Hessian is positive definite, so "the fastest of the
    least-energy trajectories" is that point itself; it is solved from several starts
    (E is not convex in the durations) and the least exact energy wins, the spread
    recorded (:attr:`optim.Solution.energy_spread`).

The two ends of a front (:func:`front_ends`)
    Stage 1 is a local optimum, and of an NLP whose rows a refinement may have tightened
    more than another motion needs, so the minimum-energy solve can end at a checked
    motion that is faster than the minimum time *and* no costlier: along a two-corner
    path with a 0.25 m/s tool speed (``optim.PathProblem``) stage 1 ended at
    2.522973930 s, and the minimum energy, warm from it, at 2.522921500 s with less
    energy; minimum time warm from that motion ended at 2.522984694 s (its refinement
    tightened other rows). A front anchored at the slower end would be dominated by its
    own other end, so the fronts' time anchor is then the minimum-energy motion (both
    ends are that one motion), and its message gives the minimum-time solve's T and E.
    ``solve_min_time`` itself still returns its own result: it does not depend on
    whether a front was solved before.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ._active_set import sliver_test
from ._parallel import map_forked
from ._solve import solve_rounds
from .lower_bound import stop_to_stop_time
from .pareto import nearest_anchor
from .solution import Solution

TIME_SLACK = 1e-9  # δ: stage 2 caps T at T₁·(1 + δ)

# stage 2's second start: the least energy at T ≤ T₁·(1 + this) first (the continuation)
CONTINUATION_SLACK = 1e-6

# stage 2's starts tie when their exact energies are within this (stage 2's IPOPT tol is
# 1e-8): the earlier start (stage 1's point) is kept
ENERGY_TIE = 1e-8

# whether the continuation is skipped where optim._active_set finds a single stage-2
# minimum (False: both starts always, for benchmarks/bench_optimum.py --starts)
SKIP_WHEN_UNIQUE = True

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
    cap = t1 * (1.0 + TIME_SLACK)  # held exactly (optim._solve.solve_rounds)
    sliver = sliver_test(problem, first, TIME_SLACK, ENERGY_TIE)
    runs = _second_stages(problem, t1, cap, first, problem.__dict__.get("_refinement"),
                          sliver)  # fmt: skip
    stamp = {"first_stage_time_s": t1, "first_stage_energy": e1, "time_slack": TIME_SLACK,
             "first_stage_iterations": first.iterations}  # fmt: skip
    seconds = sum(s.solve_time_s for s, _, _ in runs)
    total = {"iterations": first.iterations + sum(s.iterations for s, _, _ in runs),
             "solve_time_s": first.solve_time_s + seconds}  # fmt: skip
    good = [run for run in runs if run[0].success and run[0].total_time_s <= cap]
    best = None
    for run in good:  # the least exact energy; within ENERGY_TIE the earlier start
        if best is None or run[0].objective_energy < best[0].objective_energy * (1 - ENERGY_TIE):
            best = run
    if best is not None and best[0].objective_energy <= e1:
        second, state, how = best
        problem._warm, problem._refinement = second.warm_start, state
        saved = 1.0 - second.objective_energy / e1
        energies = ", ".join(f"{h} {_outcome(s, cap)}" for s, _, h in runs)
        message = (f"{second.message}; lexicographic: stage 1 T₁ = {t1:.12g} s, stage 2 "
                   f"least energy at T ≤ T₁·(1 + {TIME_SLACK:g}) saved {saved:.3%}, the start "
                   f"{how} won (E: {energies}); stage 1's point: {sliver.describe()}")  # fmt: skip
        return dataclasses.replace(
            second, message=message, max_time_s=None, time_cap_ratio=float("nan"), **stamp, **total
        )
    problem._warm = first.warm_start
    second = runs[0][0]
    why = "gained nothing" if second.success else f"failed ({second.status}: {second.message})"
    message = f"{first.message}; lexicographic stage 2 {why}: stage 1 kept"
    return dataclasses.replace(first, message=message, **stamp, **total)


def _second_stages(problem, t1: float, cap: float, first: Solution, state, sliver) -> list:
    """Stage 2 from each of its starts: [(Solution, its torque refinement state, label)].

    Directly from stage 1's point and torque nodes ``state``; and the continuation: first
    at T ≤ T₁·(1 + :data:`CONTINUATION_SLACK`), then at ``cap`` from that solution and
    its nodes (its cost counted in the iterations either way), unless ``sliver``
    (:func:`optim._active_set.sliver_test`) found a single minimum and the first start
    succeeded within the cap.
    """

    def stage(time_cap, start, nodes):
        solution = solve_rounds(problem, 0.0, 1.0, problem._energy_scale, time_cap, start,
                                weight=1.0, refinement=nodes, second_stage=True)  # fmt: skip
        return solution, problem.__dict__.get("_refinement")

    direct, direct_state = stage(cap, first, state)
    runs = [(direct, direct_state, "from stage 1's point")]
    if SKIP_WHEN_UNIQUE and sliver.unique and direct.success and direct.total_time_s <= cap:
        return runs  # the continuation would meet it
    wider, wider_state = stage(t1 * (1.0 + CONTINUATION_SLACK), first, state)
    if wider.success:
        final, final_state = stage(cap, wider, wider_state)
        counts = {"iterations": wider.iterations + final.iterations,
                  "solve_time_s": wider.solve_time_s + final.solve_time_s}  # fmt: skip
        wider, wider_state = dataclasses.replace(final, **counts), final_state
    runs.append((wider, wider_state, f"via T ≤ T₁·(1 + {CONTINUATION_SLACK:g})"))
    return runs


def _outcome(solution: Solution, cap: float) -> str:
    """A stage-2 start's exact energy, or why it does not count."""
    if not solution.success:
        return solution.status
    if solution.total_time_s > cap:
        return f"T above the cap by {solution.total_time_s / cap - 1:.1e}"
    return f"{solution.objective_energy:.10g}"


def optima(problem, fastest: Solution | None = None, workers: int = 1
           ) -> tuple[Solution, Solution]:  # fmt: skip
    """(minimum time, minimum energy): the lexicographic minimum time (cold) and the least
    exact energy of the minimum-energy solves from the starts of
    ``problem.options.energy_starts`` (:func:`least_energy`), the two ends as
    :func:`front_ends` makes them. ``fastest``: the minimum time when already solved
    (cold). The starts are independent solves: on ``workers`` forked processes
    (:func:`optim._parallel.map_forked`), the same bits."""
    fastest = problem.solve_min_time(warm_start=False) if fastest is None else fastest
    starts = map_forked(lambda start: problem.solve_min_energy(None, warm_start=start),
                        _energy_starts(problem, fastest), workers)  # fmt: skip
    return front_ends(fastest, least_energy(starts))


def least_energy(starts: list[Solution]) -> Solution:
    """The successful solve of least exact energy among the minimum-energy solves from
    several starts (the first on a tie; the first start if none succeeded), with their
    spread (max − min) / min in ``energy_spread``, said in the message beyond
    :data:`ENERGY_AGREEMENT`."""
    good = [s for s in starts if s.success]
    if not good:
        return starts[0]
    energies = np.array([s.objective_energy for s in good])
    best = good[int(np.argmin(energies))]
    spread = float((energies.max() - energies.min()) / energies.min())
    if spread > ENERGY_AGREEMENT:
        best = dataclasses.replace(
            best,
            message=f"{best.message}; the best of {len(good)} starts, whose energies spread "
            f"{spread:.2e} relative (the optimum may be local)",
        )
    return dataclasses.replace(best, energy_spread=spread)


def front_ends(fastest: Solution, cheapest: Solution) -> tuple[Solution, Solution]:
    """(time anchor, energy anchor) of a front from its minimum-time and minimum-energy
    solves, both successful: ``fastest`` at both ends where ``cheapest`` ended with no
    less exact energy (a local minimum of its own NLP: 0.003 % more on glue_contour's
    path), ``cheapest`` at both ends where it is faster and no costlier (it dominates
    ``fastest``; module docstring), else the two as they are."""
    if not (fastest.success and cheapest.success):
        return fastest, cheapest
    if cheapest.objective_energy >= fastest.objective_energy:
        note = (f"; also the least-energy motion found: the minimum-energy solve ended at "
                f"exact {fastest.energy_model} {cheapest.objective_energy:.12g}, no less "
                f"than this motion's")  # fmt: skip
        return fastest, dataclasses.replace(fastest, message=fastest.message + note)
    if cheapest.total_time_s >= fastest.total_time_s:
        return fastest, cheapest
    note = (f"; the front's time anchor too: faster than the minimum-time solve's motion "
            f"(T = {fastest.total_time_s:.12g} s, exact {fastest.energy_model} "
            f"{fastest.objective_energy:.12g}, a local optimum of its refined NLP) and no "
            f"costlier, so it dominates that motion")  # fmt: skip
    anchor = dataclasses.replace(cheapest, message=cheapest.message + note, weight=fastest.weight)
    return anchor, cheapest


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


def min_energy_start(anchors: tuple[Solution, Solution], cap: float) -> Solution:
    """The warm start of ``solve_min_energy(cap)`` without one (both problem classes): the
    end of the front nearer the cap (:func:`nearest_anchor`), or without a finite cap (or
    an anchor failed) the energy anchor, else the time anchor."""
    fastest, cheapest = anchors
    if fastest.success and cheapest.success and np.isfinite(cap):
        span = max(cheapest.total_time_s - fastest.total_time_s, 0.0)
        fraction = (cap - fastest.total_time_s) / span if span > 0 else 1.0
        return nearest_anchor("epsilon", fraction, anchors)
    return cheapest if cheapest.success else fastest


def cheaper_of(result: Solution, anchor: Solution) -> Solution:
    """An uncapped minimum energy re-solved from the front's energy ``anchor``: ``result``,
    or the anchor where the re-solve failed or ended costlier in the minimised exact energy
    (it can leave the anchor for a worse local minimum: +2.7e-5 on a two-corner path,
    slower too), its message saying so."""
    if not anchor.success or (result.success
                              and result.objective_energy <= anchor.objective_energy):  # fmt: skip
        return result
    ended = f"E {result.objective_energy:.9g}" if result.success else result.status
    note = f"the front's energy anchor: re-solved from it the minimum energy ended at {ended}"
    return dataclasses.replace(anchor, message=f"{anchor.message}; {note}")
