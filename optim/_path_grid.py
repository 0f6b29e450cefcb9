"""Grid refinement of :class:`optim.PathProblem`: knots given by the caller, the pieces
where a time law has slack bisected, and a law carried onto new knots.

A minimum-time law is bang-bang in its limits: at almost every instant some enforced limit
is active. Where none is, the grid's family, not the robot, is what holds the motion
back (a constant or linear jerk per piece cannot follow a joint jerk limit along a blend
whose q''' changes inside the piece). The *slack time* of a piece,
:math:`\\int_{piece} (1 - \\max_{limit, joint} r(t))^+ dt` over the dense check's
samples (r the ratio to the limit: a second with every limit at half its value counts
half a second; the position and the ṡ ≥ 0 check left out, the first does not depend on
the timing and the second is no limit), measures that room; bisecting the pieces with
the most of it puts new knots where the grid costs time. The paper's 12-point contour,
quintic blends, linear jerk: T_min 3.955592 s on the default 236 knots; the half of the
pieces with the most slack bisected (354 knots) 3.948097 s, where the default placement
with 400 points (412 knots) gives 3.948951 s.

Knots are used as given: pieces far shorter than their neighbours in time scale the NLP
badly (one knot 1e-9 m beside another on a 16-point test grid: a feasible motion 52 %
slower), so :func:`check_knots` refuses only pieces below round-off (1e-12 of the
path's length); the default grid's shortest are 1e-7 of it (glue_contour's rest knots).
"""

from __future__ import annotations

import numpy as np

from kinematics._validation import refuse_text
from planning import TimeLaw

from .solution import Solution

#: the share of the pieces :meth:`optim.PathProblem.refined` bisects by default
REFINE_FRACTION = 0.5
#: the slowdown of the coarse law that starts the refined problem's solves: from the law
#: itself (on the active limits) IPOPT pushed it inside first and took 210 iterations, from
#: it slowed by 1.02, 1.1, 1.3: 75, 55, 54; from the smoothstep 83 (the contour above, the
#: same T_min to 7 digits from every start)
REFINE_START_SLOWDOWN = 1.1
_FLAT = ("position", "s_dot")  # ratios the timing does not change, or no limit
MIN_PIECE = 1e-12  # the shortest knot piece, relative to the path's length (round-off)


def check_knots(knots_m, joints) -> np.ndarray:
    """``knots_m`` as a float array: finite, strictly increasing, from 0 to the path's
    length (to 1e-12 of it) and containing the path's piece boundaries, else a ValueError
    naming the offending value."""
    refuse_text(knots_m, "knots_m", "path parameters in m")
    if np.iscomplexobj(knots_m):
        raise TypeError("knots_m must be real path parameters in m, got complex numbers")
    knots = np.array(knots_m, dtype=float)  # a copy: the caller's array stays the caller's
    length = joints.length_m
    if knots.ndim != 1 or knots.size < 3:
        raise ValueError(f"knots_m must be a 1-D array of at least 3 path parameters (m), "
                         f"got shape {knots.shape}")  # fmt: skip
    if not np.all(np.isfinite(knots)):
        bad = float(knots[~np.isfinite(knots)][0])
        raise ValueError(f"knots_m must be finite, got {bad!r}")
    steps = np.diff(knots)
    if np.any(steps <= MIN_PIECE * length):
        k = int(np.argmax(steps <= MIN_PIECE * length))
        raise ValueError(f"knots_m must increase by more than {MIN_PIECE:g} of the path's "
                         f"length: knots_m[{k + 1}] = {float(knots[k + 1])!r} m after "
                         f"{float(knots[k])!r} m")  # fmt: skip
    if knots[0] != 0.0 or abs(knots[-1] - length) > 1e-12 * max(length, 1.0):
        raise ValueError(f"knots_m must run from 0 to the path's length {length!r} m, got "
                         f"{float(knots[0])!r} … {float(knots[-1])!r} m")  # fmt: skip
    knots[-1] = length
    boundaries = np.asarray(getattr(joints.path, "boundaries_m", [0.0, length]), float)
    missing = boundaries[~np.isin(boundaries, knots)]
    if missing.size:
        raise ValueError(f"knots_m must contain the path's piece boundaries (where q''' "
                         f"jumps): s = {float(missing[0])!r} m is missing")  # fmt: skip
    return knots


def check_initial_law(law, joints):
    """``law`` if None or a :class:`planning.TimeLaw` of the path's length, else an error
    (a law of another path of the same length cannot be told apart: it is the caller's)."""
    if law is None:
        return None
    if not isinstance(law, TimeLaw):
        raise TypeError(f"initial_law must be a planning.TimeLaw, got {type(law).__name__}")
    if not np.isclose(law.length_m, joints.length_m, rtol=1e-12, atol=0.0):
        raise ValueError(f"initial_law runs {law.length_m!r} m, the path {joints.length_m!r} m")
    return law


def slack_time(trajectory, dense: dict, enforced) -> np.ndarray:
    """Slack time of each piece of ``trajectory``'s law, s (module docstring): the
    trapezoidal integral over the dense check's samples ``dense`` (
    :meth:`optim.PathProblem.check`) of 1 minus the largest ratio of the limits
    ``enforced``, where positive."""
    names = [name for name in enforced if name not in _FLAT]
    times = dense[names[0]][0]
    worst = np.max([np.max(dense[name][1], axis=1) for name in names], axis=0)
    order = np.argsort(times, kind="stable")
    t, gap = times[order], np.clip(1.0 - worst[order], 0.0, None)
    b = trajectory.breakpoints
    piece = np.clip(np.searchsorted(b, t[:-1], side="right") - 1, 0, b.size - 2)
    return np.bincount(piece, weights=0.5 * (gap[1:] + gap[:-1]) * np.diff(t),
                       minlength=b.size - 1)  # fmt: skip


def bisected_knots(knots_m: np.ndarray, slack_s: np.ndarray, fraction: float) -> np.ndarray:
    """``knots_m`` with the ``fraction`` of the pieces of most ``slack_s`` split at their
    middle in s: round(fraction × pieces) of them (Python's rounding, half to even), at
    least one; ties to the earlier piece (a stable order)."""
    count = max(1, round(fraction * slack_s.size))
    chosen = np.argsort(-slack_s, kind="stable")[:count]
    return np.union1d(knots_m, 0.5 * (knots_m[chosen] + knots_m[chosen + 1]))


def check_fraction(fraction) -> float:
    """A bisected share of the pieces: a number in (0, 1]."""
    refuse_text(fraction, "fraction", "a number in (0, 1]")
    if not isinstance(fraction, (int, float, np.integer, np.floating)) or not 0 < fraction <= 1:
        raise ValueError(f"fraction must be a number in (0, 1], got {fraction!r}")
    return float(fraction)


def check_rounds(rounds, minimum: int = 1, name: str = "rounds") -> int:
    """A number of refinement rounds: an int ≥ ``minimum``, else a ValueError naming it."""
    if isinstance(rounds, bool) or not isinstance(rounds, (int, np.integer)) or rounds < minimum:
        raise ValueError(f"{name} must be an int >= {minimum}, got {rounds!r}")
    return int(rounds)


def law_point(knots_m: np.ndarray, law, jerks_per_piece: int) -> np.ndarray:
    """The decision variables (ṡ, s̈ at the knots; durations; start jerks and, with two
    per piece, end jerks) of the time law ``law`` at the knots ``knots_m`` of the same
    path: t(s) at each knot, ṡ and s̈ there, s⃛ just after each knot and (linear jerk)
    just before the next one. Exact where every new piece lies inside one of the law's
    pieces and the family holds it (knots that include the law's, e.g.
    :func:`bisected_knots`); otherwise an initial guess: with one jerk per piece it is
    Δs̈/h, the equations of s and ṡ then hold to the law's change of jerk."""
    t = law.time_at(knots_m)
    on_old = np.isin(knots_m, law.s_m)
    t[on_old] = law.breakpoints[np.searchsorted(law.s_m, knots_m[on_old])]  # the knots exactly
    t[0], t[-1] = 0.0, law.duration
    v, a = (law.derivative(t, order) for order in (1, 2))
    h = np.diff(t)
    if jerks_per_piece == 1:
        return np.concatenate([v, a, h, np.diff(a) / h])
    start, end = law.derivative(t[:-1], 3, "right"), law.derivative(t[1:], 3, "left")
    return np.concatenate([v, a, h, start, end])


def refine(problem, solution, fraction: float, rounds: int):
    """:meth:`optim.PathProblem.refined` (its docstring; ``fraction`` and ``rounds``
    checked): each round the problem of the same class and arguments on the
    :func:`bisected_knots` of the :func:`slack_time` of the solution (or of the grid's own
    first-stage minimum time), started from its law slowed by :data:`REFINE_START_SLOWDOWN`."""
    refined = problem
    for done in range(1, rounds + 1):
        if solution is None:
            solution = refined.solve_min_time(lexicographic=False, exact=False)
        if not isinstance(solution, Solution) or not solution.success:
            why = getattr(solution, "message", f"got {type(solution).__name__}")
            raise ValueError(f"refined(): the minimum time to refine from must be a "
                             f"successful Solution of this problem: {why}")  # fmt: skip
        trajectory = solution.trajectory
        if not np.array_equal(trajectory.law.s_m, refined.knots_m):
            raise ValueError("refined(): the solution is not on this problem's knots")
        slack = slack_time(trajectory, refined.check(trajectory), refined._enforced())
        knots = bisected_knots(refined.knots_m, slack, fraction)
        start = trajectory.law.slowed(REFINE_START_SLOWDOWN)
        refined = type(problem)(refined.robot, refined.joints, **refined._arguments,
                                knots_m=knots, initial_law=start)  # fmt: skip
        refined.grid_refinements, solution = problem.grid_refinements + done, None
        refined.grid_points = problem.grid_points
    return refined
