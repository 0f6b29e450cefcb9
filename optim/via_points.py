"""Minimum time with via points: from the optimum without them, via times fixed, then free.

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

What converges: phase 1 fixes the via times (the rows ``via_timing``: equal pieces in
every segment, :meth:`set_via_timing`), which removes that freedom — the via knot
states and the segment durations stay free, so phase 1 still contains the start; phase
2 frees the times and solves the lexicographic minimum time (that of
:meth:`optim.TimeEnergyProblem.solve_min_time`) warm from phase 1's primal-dual point
and with its extra torque nodes (the NLP is the same, only the bounds of
``via_timing`` change). The via family contains
the start, so its minimum time can never be slower: the result is the fastest of the
two phases and the start itself (checked as a solution of this problem), and its
message says which.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from ._lexicographic import min_time
from ._solve import solve_rounds
from ._verify import verified
from .solution import Solution

__all__ = ["via_point_min_time"]


def via_point_min_time(problem, start: Solution) -> Solution:
    """The minimum time of a via-point ``problem``, from ``start`` (module docstring).

    ``problem``: a :class:`optim.TimeEnergyProblem` of ``Quintic(k)`` or ``Septic(k)``,
    k ≥ 1; ``start``: a successful :class:`optim.Solution` through the same waypoints
    (best: the same family's minimum time without via points, which the via family
    reproduces exactly). Returns the fastest of phase 2 (via times free, lexicographic),
    phase 1 (via times at equal fractions, minimum time only) and ``start`` checked in
    this problem; ``iterations`` and ``solve_time_s`` (s) count both phases.
    """
    family = problem.family
    if getattr(family, "via", 0) < 1 or "via_timing" not in problem.blocks:
        raise ValueError(f"via_point_min_time needs a quintic or septic problem with via points, "
                         f"got family {problem.family_name!r} without")  # fmt: skip
    if not isinstance(start, Solution) or not start.success or start.trajectory is None:
        raise ValueError("start must be a successful Solution (e.g. the minimum time without "
                         "via points) to start from")  # fmt: skip
    x_start = problem.decision_vector(start)  # raises for other waypoints
    clock = time.perf_counter()
    try:
        family.set_via_timing(True)
        fixed = solve_rounds(problem, 1.0, 1.0, 1.0, np.inf, start, weight=1.0)
    finally:
        family.set_via_timing(False)
    phases = [(fixed, "phase 1 (via times fixed)")]
    if fixed.success:
        # phase 1's torque nodes too: without them its point violates torque between the
        # nodes again and the refinement rounds start over
        free = min_time(problem, fixed, problem.__dict__.get("_refinement"))
        phases.insert(0, (free, "phase 2 (via times free, lexicographic)"))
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
