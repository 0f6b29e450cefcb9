"""Minimum time with via points: from an optimum with fewer, via times fixed, then free.

``Quintic(via_points_per_segment=k)`` / ``Septic(k)`` split every segment into k+1 pieces
at free knots: their duration and their state (q, q̇, q̈(, q⃛)) are decision variables.
Solved directly — even from the family's optimum without via points, which the via
family reproduces exactly (a Hermite piece restricted to a sub-interval is the Hermite
piece of its end states) — the minimum time did not converge on ``pick_and_place`` nor
on held-out tasks (``benchmarks/bench_via_points.py``): the septic with one via point
per segment ran 101 iterations in 90 s (``Maximum_WallTime_Exceeded``) and ended at
T = 2.961 s, *slower* than its 2.859 s start, with a primal infeasibility of 1e1–2e3 in
the rows scaled to [−1, 1], the Hessian regularised by 1e-4 … 1e3 in nearly every
iteration (IPOPT's ``lg(rg)``) and the adaptive barrier stuck at 3e-4.

Why: at that start the split time of every via knot is not determined — the same
trajectory is represented for *every* split time, the via state sliding along the
polynomial — so the start lies on a continuum of equivalent points, the reduced Hessian
is singular along it, and the Newton steps along it change the piece durations (each
bound row scales as 1/dⁱ for the i-th derivative) and so the rows by orders of
magnitude. Scaling the knot variables by their limits alone did not cure it (42
iterations in 95 s, infeasibility 2e2, T 2.874 s); a weighted objective w = 0.9 that
adds the energy's curvature did not either.

What converges: phase 1 fixes the via times (the rows ``via_timing`` at the start's
piece differences, :meth:`set_via_timing`: equal pieces from a start without via
points), which removes that freedom — the via knot states and the segment durations
stay free, so phase 1 still contains the start; phase 2 frees the via times that matter
and solves the lexicographic minimum time (that of
:meth:`optim.TimeEnergyProblem.solve_min_time`) warm from phase 1's primal-dual point,
the multipliers of the freed rows at 0, and with its extra torque nodes (the NLP is
the same, only the bounds of ``via_timing`` change). The via family contains the start,
so its minimum time can never be slower: the result is the fastest of the two phases
and the start itself (checked as a solution of this problem), and its message says
which.

Which via times phase 2 frees: those whose phase-1 multiplier (dT/dΔd, the time gained
per second the via knot moves) is at least ``RELEASE_FRACTION`` = 5 % of the largest;
the others stay at phase 1's differences; after that minimum-time solve the held rows
whose multiplier reached the same threshold are freed too (at most ``_RELEASE_STEPS``
solves), and the message gives the held rows' largest multiplier (their first-order
price). Freeing all of them at once, from phase 1, puts the knots
whose time does not matter (multipliers 3e-10 and 9e-5 against 0.17 on
``pick_and_place``) back on a continuum of nearly equivalent points: IPOPT regularises
the Hessian in most iterations at steps of 0.01–0.3 and ends with iterations of ‖d‖
1–5 at an unchanged T, and its iteration count is chaotic (the quintic with one via
point per segment: 185, 94 and 458 stage-1 iterations in three runs that differ only in
round-off, 27–133 s CPU). Freeing 4 of its 7 via times instead: 38 stage-1 iterations,
T = 2.791848 s against 2.791349 s all free (+0.018 %), 22 s CPU for both phases. The
local optimum can differ: on held-out ``random_1`` (septic, k = 1) the partial release
ends at 5.443143 s, and all freed from there at 5.443086 s (16 iterations, 1.0155× the
reference), where all freed from phase 1 had reached 1.0128× (in more CPU time). That
last step (all freed from the partial optimum) was not kept: on ``pick_and_place``
(quintic, k = 1) it took 93 s CPU in all, against 18 s, and gained nothing.

A continuation in the number of via points: a start with fewer via points (k − 1) is
put into the family with its via knots kept and its longest pieces halved
(:func:`_start_pieces`, exact), so k = 2 starts from the optimum of k = 1, whose via
times are already placed, instead of from k = 0 with all of them at equal fractions.
On ``pick_and_place`` (quintic, torque limits on) that took the k = 2 phase 1 from
T = 2.776469 s (95 iterations in 5 refinement rounds) to 2.773217 s (47 iterations, one
round), and its phase 2, which from k = 0 ended ``Infeasible_Problem_Detected`` after
398 iterations (238 s CPU; phase 1 returned, 1.0105× the reference), to 2.769080 s
(1.0078×; 2.766262 s with all via times free, in more than 4 min), 42 s CPU for both
phases (``benchmarks/bench_via_points.py``, load 5–6; the septic there: k = 1 2.771336 s,
1.0086×, in 159 s CPU, 213 of its 535 iterations the lexicographic stage 2; k = 2 phase
1 2.764474 s, 1.0061×, in 81 s CPU, its phase 2 not done after 5 min). Each phase
starts with a torque node at every torque maximum of its start within 2 % of the
limit: a refinement round re-solves (74 of phase 2's 149 stage-1 iterations on the
k = 1 quintic were the round after two nodes were added); seeded, one round sufficed
in one run and not in another.

Where the time goes, apart from that: each IPOPT iteration costs 0.2–0.3 s CPU, most
in the linear algebra of ~5000 inequality rows (MUMPS, and the adaptive barrier's extra
solves: 2.7 of phase 1's 4.9 s), the NLP functions 17 %. Tried and not kept: a weighted
phase 2a (w = 1 − 1e-3) before the minimum time (slower than phase 2 itself); phase 1
from :func:`optim.reference_min_time` mapped into the family (held-out ``random_1``,
septic, k = 1: 1.0142× the reference against 1.0128× from k = 0).

What limits T and the solve time (septic, torque limits on; CPU s at load 5–7; scratch
runs of this function with its solves logged):

* The held-out tasks' torque does not bind (peaks 0.03–0.64 of the limit on
  ``random_1`` and ``random_2``), so their gap to the kinematic reference is kinematic.
* The Bernstein hull's conservatism costs 0.15–0.2 % of T at k = 1: phase 1 on
  ``random_2`` ends at 6.188664 s with ``hull_subdivisions`` 4 (the default), 6.176395 s
  with 8 (within 1e-4 of phase 2's 6.175410 s with 4) and 6.228996 s with 2; on
  ``random_1``, with 8 and every via time freed (``release_fraction=0``), 5.420889 s =
  1.0114× the reference (with 4: 1.0128× all freed, 1.0155× partly, the last
  session's runs), 148 s CPU. No setting
  tried reaches 1 % there with one via point per segment: the via fractions of that
  optimum spread over 0.31–0.67 of their segments, and every velocity or acceleration
  limit that binds is at 1.00000 exactly, so the rest is the two septic pieces'
  shape. Two via points per segment do (``random_1``, from that k = 1 optimum, the
  defaults): phase 1 5.389503 s (1.0055×, 65 iterations, 44 s CPU), phase 2
  5.375621 s (1.0029×), 389 iterations and 193 s CPU in all.
* An iteration costs 0.3–0.7 s CPU at k = 1 (9199 rows: 7560 hull, 1188 torque; 390
  variables): IPOPT's linear algebra (MUMPS, in the adaptive barrier's update, 8 of
  11 s of phase 1), the NLP's functions 13 %; no inertia correction in phase 1.
  ``mu_strategy`` monotone (72 instead of 34 iterations), SPRAL (threads: 69 s CPU
  instead of 15), MUMPS orderings AMD/METIS (within the load's noise) and 6 torque
  nodes per piece instead of 12 (52 iterations: more refinement rounds) were not
  better. Of k = 1's 312 iterations on ``random_2`` (155 s CPU), 129 were stage 1
  (phase 1 34, the partial releases 47 + 45 + 3) and 183 the lexicographic stage 2
  from its two starts (77 s CPU), so a minute needs a cheaper stage 2 and a cheaper
  iteration, not only fewer phase-2 iterations.
"""

from __future__ import annotations

import dataclasses
import itertools
import time

import numpy as np

from kinematics.energy_models import energy_metrics_and_values

from ._lexicographic import min_time
from ._solve import refine_torque, solve_rounds
from ._verify import verified
from .solution import Solution

__all__ = ["via_point_min_time"]

# torque maxima of the start within this of their limit get a torque node in phase 1
_SEED_MARGIN = 0.02

# phase 2 frees the via-timing rows whose phase-1 multiplier (dT/d(difference), s/s) is
# at least this fraction of the largest; the others stay at phase 1's differences
RELEASE_FRACTION = 0.05
# ... re-checked after each minimum-time solve with some held, at most this many solves
_RELEASE_STEPS = 3


def via_point_min_time(problem, start: Solution, *, seed_torque_nodes: bool = True,
                       release_multipliers: bool = True,
                       release_fraction: float = RELEASE_FRACTION) -> Solution:  # fmt: skip
    """The minimum time of a via-point ``problem``, from ``start`` (module docstring).

    ``problem``: a :class:`optim.TimeEnergyProblem` of ``Quintic(k)`` or ``Septic(k)``,
    k ≥ 1; ``start``: a successful :class:`optim.Solution` through the same waypoints
    (best: the same family's minimum time with fewer via points, which the via family
    reproduces exactly: its knots are kept and its longest pieces split in halves).
    Returns the fastest of phase 2 (via times free, lexicographic), phase 1 (via times
    at the start's, minimum time only) and ``start`` checked in this problem;
    ``iterations`` and ``solve_time_s`` (s) count both phases.
    ``seed_torque_nodes``: phase 1 starts with a torque node at every torque maximum of
    the start within 2 % of its limit; ``release_multipliers``: phase 2 starts with the
    multipliers of the freed via-timing rows at 0 (their bounds are gone);
    ``release_fraction``: phase 2 frees the via times whose phase-1 multiplier is at
    least this fraction of the largest (0: all of them, the method before).
    """
    if not 0.0 <= release_fraction < 1.0:
        raise ValueError(f"release_fraction must be in [0, 1), got {release_fraction!r}")
    family = problem.family
    if getattr(family, "via", 0) < 1 or "via_timing" not in problem.blocks:
        raise ValueError(f"via_point_min_time needs a quintic or septic problem with via points, "
                         f"got family {problem.family_name!r} without")  # fmt: skip
    if not isinstance(start, Solution) or not start.success or start.trajectory is None:
        raise ValueError("start must be a successful Solution (e.g. the minimum time without "
                         "via points) to start from")  # fmt: skip
    problem.decision_vector(start)  # raises for other waypoints
    pieces = _start_pieces(problem, start)
    x_start = family.x_from_trajectory(start.trajectory, start.durations_s, pieces)
    seed = _torque_seed(problem, start, pieces, None) if seed_torque_nodes else None
    clock = time.perf_counter()
    try:
        family.set_via_timing(True, np.diff(pieces.reshape(-1, family.via + 1), axis=1))
        fixed = solve_rounds(problem, 1.0, 1.0, 1.0, np.inf, x_start, weight=1.0,
                             refinement=seed)  # fmt: skip
    finally:
        family.set_via_timing(False)
    phases = [(fixed, "phase 1 (via times fixed)")]
    if fixed.success:
        lam = _via_multipliers(problem, fixed)
        threshold = release_fraction * np.max(lam, initial=0.0)
        release = lam >= threshold if release_fraction else np.ones(lam.size, dtype=bool)
        # phase 1's torque nodes too: without them its point violates torque between the
        # nodes again and the refinement rounds start over
        state = problem.__dict__.get("_refinement")
        pieces = problem.family.piece_durations(problem.decision_vector(fixed))
        if seed_torque_nodes:  # and at phase 1's own near-binding torque maxima
            state = _torque_seed(problem, fixed, pieces, state) or state
        held = np.diff(pieces.reshape(-1, family.via + 1), axis=1).ravel()
        point, lam, released_iterations = fixed, lam, 0
        try:
            for _ in range(_RELEASE_STEPS):  # free more where the held times' price grew
                family.set_via_timing(True, np.where(release, np.nan, held))
                warm = _released(problem, point, release) if release_multipliers else point
                if np.all(release):
                    break
                step = solve_rounds(problem, 1.0, 1.0, 1.0, np.inf, warm, weight=1.0,
                                    refinement=state)  # fmt: skip
                released_iterations += step.iterations
                if not step.success:
                    break
                point, state = step, problem.__dict__.get("_refinement")
                lam = _via_multipliers(problem, step)
                more = release | (lam >= threshold)
                if np.array_equal(more, release):
                    break
                release = more
            family.set_via_timing(True, np.where(release, np.nan, held))
            warm = _released(problem, point, release) if release_multipliers else point
            free = min_time(problem, warm, state)
        finally:
            family.set_via_timing(False)
        free = dataclasses.replace(free, iterations=free.iterations + released_iterations)
        name = "phase 2 (via times free, lexicographic)"
        if not np.all(release):
            still = float(np.max(lam[~release]))  # held in the last solve too
            name = (f"phase 2 (lexicographic; {int(release.sum())} of {release.size} via times "
                    f"free, whose multiplier reached {release_fraction:g} of phase 1's largest; "
                    f"the others held, their largest multiplier dT/dΔd {still:.2g})")  # fmt: skip
        phases.insert(0, (free, name))
    iterations = sum(s.iterations for s, _ in phases)
    kept, _ = verified(problem, np.clip(x_start, *problem.bounds), True, start.status, 0, 1.0,
                       None, np.inf, clock, 0)  # fmt: skip
    kept = dataclasses.replace(kept, warm_start=None)  # its point is not of this NLP
    candidates = [c for c in [*phases, (kept, "the start")] if c[0].success]
    summary = "; ".join(f"{name}: {s.status}, T = {s.total_time_s:.9g} s, {s.iterations} it"
                        for s, name in phases)  # fmt: skip
    if not candidates:  # the start itself failed the check here (other limits)
        best, name = phases[0]
    else:
        best, name = min(candidates, key=lambda c: c[0].total_time_s)
    message = f"via points: {summary}; returned {name}"
    if name == "the start":
        message += (f" (T = {kept.total_time_s:.9g} s, no via-point phase was faster; "
                    f"{kept.message})")  # fmt: skip
    else:
        message += f": {best.message}"
    return dataclasses.replace(best, message=message, iterations=iterations,
                               solve_time_s=time.perf_counter() - clock)  # fmt: skip


def _start_pieces(problem, start: Solution) -> np.ndarray:
    """(n·(k+1),) piece durations, s, in which ``start`` is put into ``problem``'s family.

    The start's own knots inside every segment are kept (a start with fewer via points:
    its via knots), and its longest pieces are split in halves until the segment has
    k+1 pieces; a Hermite piece restricted to a sub-interval is the Hermite piece of its
    end states, so the same family's start is reproduced exactly. A segment with more
    pieces than k+1 (another family) is split evenly instead.
    """
    k1 = problem.family.via + 1
    edges = np.concatenate([[0.0], np.cumsum(start.durations_s)])
    breaks = start.trajectory.breakpoints
    pieces = []
    for a, b in itertools.pairwise(edges):
        gap = 1e-9 * max(1.0, b)
        inner = breaks[(breaks > a + gap) & (breaks < b - gap)]
        d = list(np.diff(np.concatenate([[a], inner, [b]])))
        if len(d) > k1:
            d = [(b - a) / k1] * k1
        while len(d) < k1:
            j = int(np.argmax(d))
            d[j : j + 1] = [d[j] / 2.0, d[j] / 2.0]
        pieces.extend(d)
    return np.asarray(pieces, dtype=float)


def _torque_seed(problem, start: Solution, pieces: np.ndarray, state):
    """A phase's first torque nodes: (fractions, used, bound) for :func:`solve_rounds`,
    ``state`` (None: none yet) and a node at every torque maximum of ``start`` within
    ``_SEED_MARGIN`` of its limit (worst first, up to the problem's
    ``torque_refinement_nodes`` per piece; a full piece gets none, and its nodal bound
    stays); None without torque limits or such maxima. ``pieces``: the piece durations
    (s) in which ``start`` lies in ``problem``'s family."""
    torque_part, slots = problem.torque_constraint, problem._slots
    if torque_part is None or not slots:
        return None
    metrics, _ = energy_metrics_and_values(start.trajectory, problem.robot,
                                           friction=problem.friction,
                                           torque_limits_Nm=torque_part.limit_Nm)  # fmt: skip
    times, ratios = torque_part.violations(metrics, -_SEED_MARGIN)
    if times.size == 0:
        return None
    n = pieces.size
    fractions, used, bound = np.zeros((n, slots)), np.zeros(n, dtype=int), np.ones(n)
    if state is not None:
        fractions, used, bound = (np.array(a) for a in state)
    edges = np.concatenate([[0.0], np.cumsum(pieces)])
    piece = np.clip(np.searchsorted(edges, times, side="right") - 1, 0, n - 1)
    room = used[piece] < slots  # refine_torque would tighten a full piece's bound
    if not np.any(room):
        return None
    refine_torque((times[room], ratios[room]), pieces, fractions, used, bound, slots)
    return fractions, used, bound


def _via_multipliers(problem, solution: Solution) -> np.ndarray:
    """|multipliers| of the via-timing rows at ``solution`` (dT/dΔd of a minimum-time
    solve, s/s); all 0 (free them all) when it has no primal-dual point of this NLP."""
    rows = problem.blocks.slice("via_timing")
    point = solution.warm_start
    if point is None or point["lam_g0"].shape != (problem.blocks.size,):
        return np.zeros(rows.stop - rows.start)
    return np.abs(np.asarray(point["lam_g0"], dtype=float)[rows])


def _released(problem, fixed: Solution, release) -> Solution:
    """``fixed`` with the multipliers of the ``release``d via-timing rows at 0 in its warm
    start."""
    if fixed.warm_start is None or fixed.warm_start["lam_g0"].shape != (problem.blocks.size,):
        return fixed
    point = {key: np.array(value, dtype=float) for key, value in fixed.warm_start.items()}
    lam = point["lam_g0"][problem.blocks.slice("via_timing")]
    point["lam_g0"][problem.blocks.slice("via_timing")] = np.where(release, 0.0, lam)
    return dataclasses.replace(fixed, warm_start=point)
