"""The independent dense check of a path motion and the row tightening it drives (private).

:class:`optim.PathProblem` imposes its limits at the knots of an s-grid; these functions
check a result between the knots (every ``check_period_s``, exact s-derivatives from
:class:`planning.JointPath`, joint rates by the chain rule, torque by ``robot.rne``) and
turn a violation into tighter rows on the pieces where it happened.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from planning import JointPath, TimedJointPath, chain_rule, intervals_per_piece, joint_path

from ._verify import LIMIT_TOLERANCE
from .options import ProblemOptions
from .solution import Solution

__all__ = [
    "default_grid_points",
    "dense_ratios",
    "fine_samples",
    "finite_positive",
    "knot_grid",
    "sample_rows",
    "start_joints",
    "tighten_used",
    "tightening",
]


def start_joints(robot, path, q_start) -> JointPath:
    """The joint path of ``PathProblem(robot, path, q_start=)``: ``path`` itself when it is a
    :class:`planning.JointPath` (``q_start``, if given, must be its start), else the IK
    branch of the pose path from ``q_start`` (required); ValueError naming the value."""
    start = None if q_start is None else np.asarray(q_start, dtype=float)
    if start is not None and (start.shape != (robot.n_joints,) or not np.all(np.isfinite(start))):
        raise ValueError(f"q_start must be {robot.n_joints} finite joint angles (rad), "
                         f"got {q_start!r}")  # fmt: skip
    if isinstance(path, JointPath):
        _check_same_kinematics(robot, path)
        if start is not None and np.max(np.abs(path.grid.q_rad[0] - start)) > 1e-6:
            raise ValueError("q_start is not the start of the joint path (another IK branch?): "
                             f"{np.round(start, 6)} vs {np.round(path.grid.q_rad[0], 6)} "
                             "rad")  # fmt: skip
        return path
    if start is None:
        raise ValueError("q_start is required to follow a pose path (it picks the IK branch)")
    return joint_path(robot, path, start)


def _check_same_kinematics(robot, joints: JointPath) -> None:
    """ValueError unless ``robot``'s FK at ``joints``' grid (first, middle, last sample)
    is on the path there to 1e-6 m (and its orientation, where the path has one, to 1e-6):
    a joint path made for another arm would be timed along a path its tool misses."""
    if joints.robot is robot:
        return
    g, path = joints.grid, joints.path
    rows = np.unique([0, g.s_m.size // 2, g.s_m.size - 1])
    tool = robot.fk(g.q_rad[rows])
    gap = np.max(np.linalg.norm(tool[:, :3, 3] - path.position(g.s_m[rows]), axis=1))
    turn, turned = 0.0, ""
    if getattr(path, "has_orientation", False):
        turn = np.max(np.abs(tool[:, :3, :3] - path.pose(g.s_m[rows])[:, :3, :3]))
        turned = f", its rotation matrix {turn:.3g} off"
    if not (gap <= 1e-6 and turn <= 1e-6):
        raise ValueError(
            f"the joint path was made for {joints.robot.name}, not for {robot.name}: "
            f"{robot.name}'s tool is {gap:.3g} m from the path there{turned} (make the joint "
            "path with planning.joint_path(robot, ...))"
        )


#: The knot counts ``PathProblem(grid_points=)`` accepts (and task files may ask for)
GRID_POINTS_RANGE = (8, 5000)


def check_arguments(*, jerk_limits, torque_limits, mid_rows, refinement_rounds, options,
                    time_law, time_laws) -> None:  # fmt: skip
    """:class:`optim.PathProblem`'s flags, counts, options and time law, checked before any
    IK: each error names the argument and the value."""
    for name, flag in (("jerk_limits", jerk_limits), ("mid_rows", mid_rows)):
        if not isinstance(flag, (bool, np.bool_)):
            raise TypeError(f"{name} must be True or False, got {flag!r}")
    if torque_limits is not None and not isinstance(torque_limits, (bool, np.bool_)):
        raise TypeError(f"torque_limits must be True, False or None, got {torque_limits!r}")
    count = isinstance(refinement_rounds, (int, np.integer)) and not isinstance(
        refinement_rounds, (bool, np.bool_)
    )
    if not count or refinement_rounds < 0:
        raise ValueError(f"refinement_rounds must be an integer >= 0, got {refinement_rounds!r}")
    if options is not None and not isinstance(options, ProblemOptions):
        raise TypeError(f"options must be an optim.ProblemOptions, got {options!r}")
    if time_law not in time_laws:
        raise ValueError(f"time_law must be one of {', '.join(time_laws)}, got {time_law!r}")


def check_grid_points(grid_points) -> None:
    """``grid_points`` is None or an int in :data:`GRID_POINTS_RANGE`, else ValueError."""
    low, high = GRID_POINTS_RANGE
    if grid_points is not None and (
        not isinstance(grid_points, (int, np.integer))
        or isinstance(grid_points, bool)
        or not low <= grid_points <= high
    ):
        raise ValueError(f"grid_points must be an int in [{low}, {high}], got {grid_points!r}")


def check_warm_start(warm_start) -> None:
    """A :class:`optim.PathProblem` solve's ``warm_start``: None, a Solution of the problem
    or its ``warm_start`` dict (anything else, e.g. True, would start cold unsaid)."""
    if warm_start is None or isinstance(warm_start, (Solution, dict)):
        return
    raise TypeError(f"warm_start must be None, a Solution or its warm_start dict, got "
                    f"{type(warm_start).__name__} {warm_start!r}")  # fmt: skip


#: The dense check's longest period, s: the controller period (a coarser one is no check)
MAX_CHECK_PERIOD_S = 2e-3


def checked_limits(robot, torque_limits, tool_speed_m_s, check_period_s) -> tuple:
    """(limits, torque flag, tool speed m/s or None, check period s) of
    :class:`optim.PathProblem`: torque limits on (None) whenever the robot has them, the
    velocity, acceleration and jerk limits finite and > 0, the period at most
    :data:`MAX_CHECK_PERIOD_S`; each error names the value."""
    limits = robot.limits
    if torque_limits is None:
        torque_limits = limits.torque is not None
    if torque_limits and limits.torque is None:
        raise ValueError("torque_limits=True but the robot has no torque limits")
    for name in ("velocity", "acceleration", "jerk"):
        values = np.asarray(getattr(limits, name), float)
        if not (np.all(np.isfinite(values)) and np.all(values > 0)):
            raise ValueError(f"robot {name} limits must be finite and > 0, got {values}")
    speed = None if tool_speed_m_s is None else finite_positive(tool_speed_m_s, "tool_speed_m_s")
    period = finite_positive(check_period_s, "check_period_s")
    if period > MAX_CHECK_PERIOD_S:
        raise ValueError(f"check_period_s must be at most {MAX_CHECK_PERIOD_S:g} s (the "
                         f"controller period), got {check_period_s!r}")  # fmt: skip
    return limits, bool(torque_limits), speed, period


def check_static(robot, sample, limits, torque_limits: bool, knots_m) -> None:
    """Raise when no motion along the path can hold the limits: the gravity torque at a
    knot (``sample``: the joint path there) at or beyond its limit."""
    if not torque_limits:
        return
    q = sample.q_rad
    ratio = np.abs(robot.rne(q, 0 * q, 0 * q, friction=False)) / limits.torque
    if np.max(ratio) >= 1.0:
        k, j = np.unravel_index(np.argmax(ratio), ratio.shape)
        raise ValueError(f"the gravity torque of joint {j + 1} at s = {knots_m[k]:.4g} m "
                         f"is {ratio[k, j]:.3g}× its limit: no motion along the path "
                         "holds it")  # fmt: skip


def finite_positive(value, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise TypeError(f"{name} must be a number, got {type(value).__name__} {value!r}")
    value = float(value)
    if not (np.isfinite(value) and value > 0):
        raise ValueError(f"{name} must be finite and > 0, got {value!r}")
    return value


def _cumulative_time(joints: JointPath, limits, jerk: bool, tool_speed_m_s) -> np.ndarray:
    """∫ density ds at the joint path's grid (:func:`knot_grid`'s density), s."""
    g = joints.grid
    dq, d2q, d3q = np.abs(g.dq_rad_m), np.abs(g.d2q_rad_m2), np.abs(g.d3q_rad_m3)
    with np.errstate(divide="ignore"):
        cap = np.minimum(
            np.min(limits.velocity / np.maximum(dq, 1e-12), axis=1),
            np.min(np.sqrt(limits.acceleration / np.maximum(d2q, 1e-12)), axis=1),
        )
        jerk_cap = np.min(np.cbrt(limits.jerk / np.maximum(d3q, 1e-12)), axis=1)
    if tool_speed_m_s is not None:
        speed = np.linalg.norm(joints.path.derivative(g.s_m, 1), axis=1)
        cap = np.minimum(cap, tool_speed_m_s / np.maximum(speed, 1e-12))
    density = 1.0 / cap + (1.0 / jerk_cap if jerk else 0.0)
    density = np.maximum(density, 0.25 * np.mean(density))
    return np.concatenate([[0.0], np.cumsum(0.5 * (density[1:] + density[:-1]) * np.diff(g.s_m))])


#: Knots per second of :func:`knot_grid`'s density integral (with the jerk term), and the
#: range, of :func:`default_grid_points`: the 5-corner seam of
#: ``benchmarks/bench_cartesian.py`` (2.94 s) keeps its 120 knots; the paper's 12-point
#: contour (4.94 s, ten corners on short segments) gets 202.
KNOTS_PER_S = 41.0
DEFAULT_GRID_RANGE = (40, 400)


def default_grid_points(joints: JointPath, limits, tool_speed_m_s=None) -> int:
    """Knots for ``grid_points=None``: :data:`KNOTS_PER_S` times the time the joint limits
    allow locally, ∫ (1/v_cap + 1/j_cap) ds (:func:`knot_grid`, jerk term on), within
    :data:`DEFAULT_GRID_RANGE`: the same knot density in time on every path, so a path
    with many corners gets more knots (a grid too coarse for the corners is slow: its
    rows are tightened between the knots).
    """
    estimate = _cumulative_time(joints, limits, True, tool_speed_m_s)[-1]
    low, high = DEFAULT_GRID_RANGE
    return int(np.clip(round(KNOTS_PER_S * estimate), low, high))


#: The knots next to each end, × the mean knot spacing: without jerk limits (knots of an
#: acceleration-limited start, s_k = A (kτ)²/2, cost the seam's T_min 1.8700 -> 1.8718 s)
#: and where a start from rest does not end within half the path (:func:`_rest_knots`)
GEOMETRIC_ENDS = np.geomspace(0.02, 0.5, 5)
#: The time between rest knots (:func:`_rest_knots`) as a fraction of the density's time
#: per knot (1/41 s), which overestimates the solved pieces' (on the 5-corner seam a
#: median of 14 ms): with 1 the seam's rest pieces took 24.5 ms each and weld_seam's quintic
#: T_min was 5.108577 s against 5.108157 s before; with 2/3, 16.4 ms and 5.107814 s
REST_KNOT_TIME = 2 / 3


def knot_grid(
    joints: JointPath, limits, points: int, jerk: bool = True, tool_speed_m_s=None
) -> np.ndarray:
    """Knots: the path's piece boundaries plus ``points`` knots equidistributed in the time
    the joint limits allow locally, and at both ends the knots of a start from rest
    (:func:`_rest_knots`).

    The density is 1/v_cap(s), v_cap = min over joints of v_max/|q'| and √(a_max/|q''|)
    and, with a tool speed limit, v_tool/|p'| (the tiny study task at 0.3 m/s: solved
    with 12 knots, 1.1852 s, where without it the jerk term alone gave 1.3013 s),
    plus (``jerk``) 1/j_cap(s), j_cap = min over joints of ∛(j_max/|q⁽³⁾|): the path
    speed at which q⁽³⁾ṡ³ alone reaches the jerk limit. The rows bound the joint jerk
    only at the knots, and inside a corner blend q⁽³⁾ changes fast: with the v/a density
    alone the 12-point contour task's jerk between the knots was 2.25× its limit, its
    rows tightened to 0.45 (T_min 4.1645 s; its 21-point ε front: 4 of 21 points
    solved); with the jerk term 4.1077 s, 21 of 21 (``benchmarks/bench_cartesian.py``).
    """
    g = joints.grid
    cum = _cumulative_time(joints, limits, jerk, tool_speed_m_s)
    base = np.interp(np.linspace(0.0, cum[-1], points), cum, g.s_m)
    length = joints.length_m
    step = length / points
    rest = [None, None]  # distances from the start and from the stop; None: geometric
    if jerk:
        tau, room = REST_KNOT_TIME * cum[-1] / points, 0.5 * length - step
        middle, spacing = 0.5 * (base[1:] + base[:-1]), np.diff(base)

        def spacing_at(s_m):
            return np.interp(s_m, middle, spacing)

        rest = [_rest_knots(g.dq_rad_m[0], limits, tau, room, spacing_at),
                _rest_knots(g.dq_rad_m[-1], limits, tau, room,
                            lambda d: spacing_at(length - d))]  # fmt: skip
    start, stop = (step * GEOMETRIC_ENDS if d is None else d for d in rest)
    stop = length - stop[::-1]
    boundaries = np.asarray(getattr(joints.path, "boundaries_m", [0.0, length]), float)
    fixed = np.unique(np.concatenate([start, stop, boundaries, [0.0, length]]))
    # a base knot next to a fixed one would make a sliver piece (its row (Δs − …)/Δs is
    # then scaled by 1/Δs: IPOPT declared the seam infeasible with a 1e-8 m piece)
    near = np.min(np.abs(base[:, None] - fixed[None, :]), axis=1) < 0.3 * np.min(np.diff(base))
    if rest[0] is not None:  # the rest knots' own zones
        near |= base < start[-1]
    if rest[1] is not None:
        near |= base > stop[0]
    return np.union1d(fixed, base[~near])


def _rest_knots(dq_end, limits, tau: float, room: float, base_spacing) -> np.ndarray | None:
    """Distances (m) from a rest end of the knots of a jerk-limited start from rest, one
    every ``tau`` seconds: s_k = J (kτ)³/6 with J = min over joints of j_max/|q'_j| at that
    end (at rest the joint jerk is q' s⃛), up to the last one spaced within the base
    knots there (``base_spacing(d)``, d the distance from the end); None where that start
    does not end within ``room`` (m) of the end (a path too short to reach the speed of its
    base knots: a 10 mm chord of glue_contour's stop-and-go took 317 pieces instead of 49
    with its rest knots run to the middle, and 23.5 s CPU instead of 3.3 s).

    From rest ṡ grows like t², so knots equidistributed in s there (and geometric ones)
    made the first pieces 1.5–5× longer in time than the median (on the 5-corner seam the
    first six 0.0114–0.0774 s, the median 0.014 s) and the start and stop slower. With
    these at about the same number of pieces, T_min 2.60617 -> 2.59899 s on the seam
    (152, 154 pieces), 4.03387 -> 4.02777 s on the 12-point contour (236, 240), septic
    blends of ``benchmarks/bench_cartesian.py``.
    """
    path_jerk = np.min(limits.jerk / np.maximum(np.abs(dq_end), 1e-12))
    s = path_jerk * (np.arange(1, 1001) * tau) ** 3 / 6
    wide = np.flatnonzero(np.diff(np.concatenate([[0.0], s])) > base_spacing(s))
    if wide.size == 0 or wide[0] == 0 or s[wide[0] - 1] > room:
        return None
    return s[: wide[0]]


#: Largest step of the fine samples, m: the Hermite interpolant between them
#: (planning.DenseJointPath) is then within ~1e-8 of q'' (its error ∝ h⁴)
FINE_STEP_M = 1e-4
#: The fewest fine intervals in each piece of the pose path: a blend shorter than a few
#: FINE_STEP_M (a tight tolerance, a short segment) is resolved too
MIN_PIECE_INTERVALS = 16
#: The most fine samples a problem makes (about 200 MB of q and its derivatives): 400 s
#: of motion at the velocity limits, checked every 0.5 ms
MAX_FINE_SAMPLES = 1_000_000


def fine_samples(joints: JointPath, limits, knots_m, check_period_s: float, tool_speed_m_s):
    """q and its s-derivatives (exact) at the knots and at fine path parameters spaced so
    that a motion within the velocity (and tool speed) limits passes them at most
    0.8·``check_period_s`` apart (∫ ds / v_cap(s)), at most :data:`FINE_STEP_M`
    apart, and at least :data:`MIN_PIECE_INTERVALS` in each piece of the pose path;
    computed once per problem."""
    g = joints.grid
    cap = np.min(limits.velocity / np.maximum(np.abs(g.dq_rad_m), 1e-12), axis=1)
    if tool_speed_m_s is not None:
        speed = np.linalg.norm(joints.path.derivative(g.s_m, 1), axis=1)
        cap = np.minimum(cap, tool_speed_m_s / np.maximum(speed, 1e-12))
    rate = 1.0 / cap
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (rate[1:] + rate[:-1]) * np.diff(g.s_m))])
    m = int(np.ceil(cum[-1] / (0.8 * check_period_s))) + 1
    if not m <= MAX_FINE_SAMPLES:  # before anything is allocated (NaN too)
        speed = "" if tool_speed_m_s is None else f", tool_speed_m_s = {tool_speed_m_s:g} m/s"
        raise ValueError(f"the motion along this path takes at least {cum[-1]:.4g} s at the "
                         f"velocity limits{speed}: its dense check every check_period_s = "
                         f"{check_period_s:g} s would need {m:.3g} samples, more than "
                         f"{MAX_FINE_SAMPLES:,} (a faster tool speed, a longer period up to "
                         f"2 ms, or a shorter path)")  # fmt: skip
    s = np.union1d(np.interp(np.linspace(0.0, cum[-1], m), cum, g.s_m), knots_m)
    ends = np.asarray(getattr(joints.path, "boundaries_m", [0.0, joints.length_m]), float)
    short = intervals_per_piece(s, ends)[1][1:-1] < MIN_PIECE_INTERVALS
    if np.any(short):  # those pieces, evenly divided too
        u = np.arange(1, MIN_PIECE_INTERVALS) / MIN_PIECE_INTERVALS
        s = np.union1d(s, (ends[:-1][short, None] + np.diff(ends)[short, None] * u).ravel())
    gaps = np.diff(s)  # no gap longer than FINE_STEP_M (the interpolant's accuracy)
    s = np.union1d(s, _fill(s, FINE_STEP_M)) if np.any(gaps > FINE_STEP_M) else s
    return joints.evaluate(s, "right")


#: Fill samples whose ratio by the interpolant, plus its error bound, is above 1 − this
#: (or whose torque ratio is) are solved exactly by IK (:func:`dense_ratios`).
SCREEN = 1e-3


def dense_ratios(
    trajectory: TimedJointPath, fine, left, knots_m, robot, limits, *, friction: bool,
    tool_speed_m_s, check_period_s: float, path=None, interpolant=None,
) -> dict[str, tuple[np.ndarray, np.ndarray]]:  # fmt: skip
    """Every limit's ratio at dense samples: {name: (times s (M,), ratios (M, n))}.

    The samples: the fine path parameters (:func:`fine_samples`) at their times
    t(s), both sides of every knot, and every ``check_period_s`` inside any gap
    between them longer than that (the slow start and stop), so no two consecutive
    samples are more than ``check_period_s`` apart. Joint rates by the chain rule
    (:func:`planning.chain_rule`), torque by :func:`kinematics.dynamics.rne`, the tool
    speed as |p'(s)| ṡ. The fine samples and the knots are exact (IK). The gap samples
    are exact too without an ``interpolant`` (:class:`planning.DenseJointPath` of the
    fine samples); with one, they are screened by it: each ratio plus the bound of the
    interpolation error carried through the chain rule (:func:`_interpolation_margin`)
    is reported, and every sample where that is above 1 − :data:`SCREEN` or its torque
    ratio is (the torque error from q, q̇, q̈ within ~1e-12, 1e-12, 1e-8 relative is
    far below it) is solved exactly by IK instead. A ratio above 1 − ``SCREEN`` is
    thus always exact, and no reported ratio is below the exact one.
    """
    law = trajectory.law
    t_fine = law.time_at(fine.s_m)
    t_fine[np.searchsorted(fine.s_m, knots_m)] = law.breakpoints  # knots exactly
    t_fill = _fill(t_fine, check_period_s)
    parts = [
        (chain_rule(fine, t_fine, *law.derivatives(t_fine, (1, 2, 3))), "right", None),
        (chain_rule(sample_rows(left, slice(1, None)), law.breakpoints[1:],
                    *law.derivatives(law.breakpoints[1:], (1, 2, 3), "left")), "left", None),
    ]  # fmt: skip
    lim = limits
    middle, half = lim.position.mean(axis=1), np.diff(lim.position, axis=1).ravel() / 2

    def ratios(m, side, margin=None):
        values = {"velocity": np.abs(m.qd_rad_s) / lim.velocity,
                  "acceleration": np.abs(m.qdd_rad_s2) / lim.acceleration,
                  "jerk": np.abs(m.qddd_rad_s3) / lim.jerk,
                  "position": np.abs(m.q_rad - middle) / half}  # fmt: skip
        if margin is not None:
            values = {k: r + margin[k] for k, r in values.items()}
        if lim.torque is not None:
            tau = robot.rne(m.q_rad, m.qd_rad_s, m.qdd_rad_s2, friction=friction)
            values["torque"] = np.abs(tau) / lim.torque
        s_dot = law.derivative(m.time_s, 1, side)
        if tool_speed_m_s is not None:
            speed = np.linalg.norm(path.derivative(m.s_m, 1, side), axis=1)
            values["tool_speed"] = (speed * s_dot / tool_speed_m_s)[:, None]
        values["s_dot"] = -s_dot[:, None]
        return values

    out: dict[str, list] = {}
    for m, side, _ in parts:
        for name, r in ratios(m, side).items():
            out.setdefault(name, []).append((m.time_s, r))
    if t_fill.size and interpolant is None:
        for name, r in ratios(trajectory.motion(t_fill), "right").items():
            out.setdefault(name, []).append((t_fill, r))
    elif t_fill.size:
        approx = TimedJointPath(interpolant, law).motion(t_fill)
        margin = _interpolation_margin(interpolant.error_bound, law, t_fill, lim, half)
        values = ratios(approx, "right", margin)
        near = np.zeros(t_fill.size, bool)
        for name in ("velocity", "acceleration", "jerk", "position", "torque"):
            if name in values:
                near |= np.max(values[name], axis=1) > 1.0 - SCREEN
        if np.any(near):
            exact = ratios(trajectory.motion(t_fill[near]), "right")
            for name in values:
                values[name][near] = exact[name]
        for name, r in values.items():
            out.setdefault(name, []).append((t_fill, r))
    return {
        k: (np.concatenate([a for a, _ in v]), np.concatenate([b for _, b in v]))
        for k, v in out.items()
    }


def _interpolation_margin(bound, law, t, lim, half) -> dict[str, np.ndarray]:
    """Bounds of the ratio errors from q^(k) errors ``bound`` (4, n) by the chain rule:
    |Δq̇| ≤ e₁|ṡ|, |Δq̈| ≤ e₂ṡ² + e₁|s̈|, |Δq⃛| ≤ e₃|ṡ|³ + 3e₂|ṡ s̈| + e₁|s⃛|, |Δq| ≤ e₀."""
    v, a, j = (np.abs(d)[:, None] for d in law.derivatives(t, (1, 2, 3)))
    e0, e1, e2, e3 = bound
    return {
        "velocity": e1 * v / lim.velocity,
        "acceleration": (e2 * v**2 + e1 * a) / lim.acceleration,
        "jerk": (e3 * v**3 + 3 * e2 * v * a + e1 * j) / lim.jerk,
        "position": np.broadcast_to(e0 / half, (t.size, e0.size)),
    }


def _fill(t: np.ndarray, period: float) -> np.ndarray:
    """Times that split every gap of ``t`` longer than ``period`` into equal parts of at
    most ``period`` (the interior points only), as one vectorised linspace."""
    gaps = np.diff(t)
    i = np.flatnonzero(gaps > period)
    parts = np.ceil(gaps[i] / period).astype(int)  # equal parts per gap
    counts = parts - 1  # interior points per gap
    gap = np.repeat(np.arange(i.size), counts)
    first = np.concatenate([[0], np.cumsum(counts)[:-1]]) if i.size else np.zeros(0, int)
    j = np.arange(gap.size) - first[gap] + 1  # 1 … parts − 1 within its gap
    return t[i][gap] + gaps[i][gap] * (j / parts[gap])


def tightening(trajectory, dense, enforced) -> dict[str, np.ndarray]:
    """New row factors: for each violated enforced limit, the rows of every piece with a
    sample above 1 + tolerance get 1 / (its worst ratio there), with a margin, joint by
    joint (rows × joints; the tool speed: rows × 1). Joint by joint: a factor per piece
    tightened every joint's rows for one joint's violation, and the motion was slower
    (T_min of glue_contour 5.99589 -> 5.99078 s, contour12 4.08421 -> 4.08294 s)."""
    b = trajectory.breakpoints
    n_pieces = b.size - 1
    out = {}
    for name in enforced:
        if name == "position":
            continue
        times, r = dense[name]
        worst = np.max(r, axis=1)
        over = worst > 1.0 + LIMIT_TOLERANCE
        if not np.any(over):
            continue
        piece = np.clip(np.searchsorted(b, times[over], side="right") - 1, 0, n_pieces - 1)
        per_piece = np.ones((n_pieces, r.shape[1]))
        np.maximum.at(per_piece, piece, r[over])
        factor = 1.0 / (1.0 + 2.0 * (per_piece - 1.0) + 10 * LIMIT_TOLERANCE)  # overshoot 2x
        factor[per_piece <= 1.0 + LIMIT_TOLERANCE] = 1.0
        if name == "jerk":  # rows: every piece's start, then every piece's end
            out[name] = np.concatenate([factor, factor])
        else:  # rows per knot: both knots of a piece
            knot = np.ones((n_pieces + 1, r.shape[1]))
            knot[:-1] = np.minimum(knot[:-1], factor)
            knot[1:] = np.minimum(knot[1:], factor)
            out[name] = knot
    return out


def tighten_used(tighten: dict) -> list[bool]:
    """Whether any row of each limit has been tightened."""
    return [bool(np.any(f < 1.0)) for f in tighten.values()]


def sample_rows(sample, rows):
    """The rows ``rows`` of a :class:`planning.JointPathSample`."""
    fields = ("s_m", "q_rad", "dq_rad_m", "d2q_rad_m2", "d3q_rad_m3", "min_singular_value")
    return replace(sample, **{f: getattr(sample, f)[rows] for f in fields})
