"""Time-optimal jerk-limited (S-curve) and trapezoidal speed profiles along a path.

A profile moves a scalar path coordinate :math:`s` from 0 to ``distance`` (m) with
start speed :math:`v_0`, end speed :math:`v_1`, zero start and end acceleration and

.. math::
    0 \\le \\dot s \\le v_{max}, \\quad |\\ddot s| \\le a_{max},
    \\quad |\\dddot s| \\le j_{max}.

The time-optimal solution (bang-bang in jerk) is "accelerate :math:`v_0 \\to v_p`,
cruise at :math:`v_p`, decelerate :math:`v_p \\to v_1`", each speed change being the
time-optimal zero-to-zero-acceleration transition. A speed change :math:`\\Delta v`
takes

.. math::
    T(\\Delta v) = \\begin{cases} \\Delta v / a_{max} + a_{max} / j_{max},
        & \\Delta v \\ge a_{max}^2 / j_{max} \\\\
        2 \\sqrt{\\Delta v / j_{max}}, & \\text{otherwise (}a_{max}\\text{ not reached)}
    \\end{cases}

and, its speed curve being point-symmetric about its mid-point, covers
:math:`(v_{from} + v_{to}) T / 2`. The peak :math:`v_p \\ge \\max(v_0, v_1)` is
:math:`v_{max}` when the two transitions to it fit into ``distance`` (a cruise phase
fills the rest), else the root of :math:`D(v_p) = L`, which is increasing and convex
in :math:`u = \\sqrt{v_p - \\max(v_0, v_1)}`: bracketed in closed form (a quadratic
and a cubic bound, each the exact root in its regime) and polished by Newton's method
(see :func:`_plan`). This single case analysis covers the 7-phase profile, no cruise,
:math:`a_{max}` not reached, accelerate-only, decelerate-only and very short moves.
It is written once, on arrays for many cases (:func:`scurve_durations`) and on Python
floats for one :class:`SCurve` (same source, see :class:`_Ops`).

A path-speed profile must keep :math:`\\dot s \\ge 0` (no backing up). When the
requested end speed cannot be reached within ``distance`` (too far to accelerate, or
too short to decelerate) the request is infeasible and a :class:`ValueError` says
which end speeds are reachable; :func:`max_reachable_speed` gives the bound used by
the look-ahead of :mod:`planning.blended`.
"""

from __future__ import annotations

import math
import operator
from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from kinematics._validation import refuse_text

__all__ = [
    "SCurve",
    "TrapezoidalProfile",
    "max_reachable_speed",
    "scurve_durations",
]

# Relative slack on the distance when deciding feasibility: a request whose direct
# speed change needs at most (1 + _DIST_RTOL) * distance is accepted (and moves
# that distance, i.e. s(T) is off by at most this relative amount). It absorbs the
# last-bit rounding of a speed produced by max_reachable_speed.
_DIST_RTOL = 1e-10
# Relative slack on the higher boundary speed when deciding feasibility (a few ulp):
# the end speed v_end = max_reachable_speed(L, v_start) is always accepted. In such a
# marginal case the direct speed change is computed from v_end - v_start, which
# carries an absolute rounding error of ~1e-16 * v; the profile then moves
# L * (1 + O(1e-16 * v / (v_end - v_start))) instead of L.
_SPEED_RTOL = 1e-14


# --- validation -----------------------------------------------------------------


def _check_positive(name: str, value) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    bad = ~np.isfinite(arr) | (arr <= 0.0)
    if np.any(bad):
        raise ValueError(f"{name} must be finite and > 0, got {float(arr[bad].ravel()[0])!r}")
    return arr


def _valid_floats(values) -> tuple[float, ...] | None:
    """The six inputs as floats when all are valid Python numbers, else None.

    Fast path for one profile; anything else (arrays, a bad value) goes through the
    array checks, which raise the messages.
    """
    if not all(isinstance(x, (float, int)) for x in values):
        return None
    L, vm, a, j, v0, v1 = (float(x) for x in values)
    if not all(map(math.isfinite, (L, vm, a, j, v0, v1))):
        return None
    if L >= 0.0 and vm > 0.0 and a > 0.0 and j > 0.0 and 0.0 <= v0 <= vm and 0.0 <= v1 <= vm:
        return L, vm, a, j, v0, v1
    return None


_INPUT_NAMES = ("distance", "v_max", "a_max", "j_max", "v_start", "v_end")


def _check_inputs(distance, v_max, a_max, j_max, v_start, v_end):
    """Validated inputs: six floats for Python-number inputs, else broadcast arrays."""
    values = (distance, v_max, a_max, j_max, v_start, v_end)
    for name, value in zip(_INPUT_NAMES, values, strict=True):
        refuse_text(value, name, "a number or an array of numbers")  # "1" is not 1 m
    floats = _valid_floats(values)
    if floats is not None:
        return floats
    v_max = _check_positive("v_max", v_max)
    a_max = _check_positive("a_max", a_max)
    j_max = _check_positive("j_max", j_max)
    distance = np.asarray(distance, dtype=float)
    bad = ~np.isfinite(distance) | (distance < 0.0)
    if np.any(bad):
        raise ValueError(
            f"distance must be finite and >= 0 m, got {float(distance[bad].ravel()[0])!r}"
        )
    out = [distance, v_max, a_max, j_max]
    for name, v in (("v_start", v_start), ("v_end", v_end)):
        v = np.asarray(v, dtype=float)
        bad = ~np.isfinite(v) | (v < 0.0)
        if np.any(bad):
            raise ValueError(
                f"{name} must be finite and >= 0 m/s, got {float(v[bad].ravel()[0])!r}"
            )
        over = v > np.broadcast_to(v_max, np.broadcast_shapes(v.shape, v_max.shape))
        if np.any(over):
            vv = float(np.broadcast_to(v, over.shape)[over].ravel()[0])
            vm = float(np.broadcast_to(v_max, over.shape)[over].ravel()[0])
            raise ValueError(f"{name}={vv!r} m/s exceeds v_max={vm!r} m/s")
        out.append(v)
    return np.broadcast_arrays(*out)


# --- elementwise operations: one formula for one profile (floats) or many (arrays) ----


@dataclass(frozen=True)
class _Ops:
    """The few non-arithmetic operations the case analysis needs.

    The formulas below use only arithmetic and these, so the same source runs on Python
    floats (one :class:`SCurve`: no array overhead) and on arrays
    (:func:`scurve_durations`). Both arguments of ``where`` are always evaluated, so
    every formula keeps its denominators and square-root arguments safe in both branches.
    """

    where: Callable
    maximum: Callable
    minimum: Callable
    sqrt: Callable
    cbrt: Callable
    asinh: Callable
    sinh: Callable
    not_: Callable
    any: Callable


def _float_cbrt(x: float) -> float:
    return math.copysign(abs(x) ** (1.0 / 3.0), x)


_FLOAT = _Ops(
    where=lambda c, x, y: x if c else y,
    maximum=max,
    minimum=min,
    sqrt=math.sqrt,
    cbrt=_float_cbrt,
    asinh=math.asinh,
    sinh=math.sinh,
    not_=operator.not_,
    any=bool,
)
_ARRAY = _Ops(
    where=np.where,
    maximum=np.maximum,
    minimum=np.minimum,
    sqrt=np.sqrt,
    cbrt=np.cbrt,
    asinh=np.arcsinh,
    sinh=np.sinh,
    not_=np.logical_not,
    any=np.any,
)
_TINY = np.finfo(float).tiny


def _cubic_root(p, q, o: _Ops):
    """Real root x >= 0 of x³ + p x - q = 0 for p, q >= 0 (closed form + Newton polish).

    Cardano in hyperbolic form, :math:`x = 2\\sqrt{p/3}\\,
    \\sinh(\\tfrac13 \\operatorname{asinh}(\\tfrac{3q}{2p}\\sqrt{3/p}))`, and
    :math:`x = q^{1/3}` when :math:`p` is negligible (``arg > 1e100``: then
    :math:`p / x^2 < 10^{-66}`).
    """
    p_safe = o.where(p > 0, p, 1.0)
    # 3 sqrt(3) / 2 * q / p^1.5, overflowing to inf (not NaN) for a tiny p
    arg = 2.598076211353316 * q / o.maximum(p_safe * o.sqrt(p_safe), _TINY)
    small_p = (p <= 0) | (arg > 1e100)
    arg = o.minimum(arg, 1e100)
    x = o.where(small_p, o.cbrt(q), 2.0 * o.sqrt(p_safe / 3.0) * o.sinh(o.asinh(arg) / 3.0))
    for _ in range(2):  # Newton polish
        x = x - (x * x * x + p * x - q) / o.maximum(3.0 * x * x + p, _TINY)
    return x


# --- the one case analysis -------------------------------------------------------


def _transition_time(dv, a, j):
    """Time-optimal duration of a speed change dv >= 0 with zero end accelerations."""
    dv = np.maximum(dv, 0.0)
    return np.where(dv * j >= a * a, dv / a + a / j, 2.0 * np.sqrt(dv / j))


def _peak_distance(u, v0, v1, g0, g1, a, sj, r_a, o: _Ops):
    """D(v_p) of the header, its slope dD/du and the two transition times.

    With :math:`v_p = \\max(v_0, v_1) + u^2`, :math:`r_i = \\sqrt{v_p - v_i}` and
    :math:`r_a = a/\\sqrt{j}` (the :math:`\\sqrt{\\Delta v}` at which :math:`a_{max}`
    is just reached), the transition time of the header is, without a case split,

    .. math:: T(r) = 2 r / \\sqrt{j} + \\max(r - r_a, 0)^2 / a

    (C¹ in :math:`r`), and :math:`D = \\tfrac12 (v_0 + v_p) T(r_0) + \\tfrac12 (v_1 + v_p)
    T(r_1)`. ``g_i = max(v0, v1) - v_i`` (one of them is 0).
    """
    u2 = u * u
    vp = (v0 + g0) + u2
    r0 = o.sqrt(u2 + g0)
    r1 = o.sqrt(u2 + g1)
    e0 = o.maximum(r0 - r_a, 0.0)
    e1 = o.maximum(r1 - r_a, 0.0)
    t0 = 2.0 * r0 / sj + e0 * e0 / a
    t1 = 2.0 * r1 / sj + e1 * e1 / a
    dist = 0.5 * (v0 + vp) * t0 + 0.5 * (v1 + vp) * t1
    # dr/du = u / r, whose limit is 1 where r = u = 0 (g = 0)
    q0 = o.where(r0 > 0, u / o.maximum(r0, _TINY), 1.0)
    q1 = o.where(r1 > 0, u / o.maximum(r1, _TINY), 1.0)
    slope = u * (t0 + t1) + (v0 + vp) * (1.0 / sj + e0 / a) * q0
    slope = slope + (v1 + vp) * (1.0 / sj + e1 / a) * q1
    return dist, slope, t0, t1, vp


# Newton steps on D(u) = L after the closed-form start: the loop stops as soon as every
# case has converged (a step below _NEWTON_RTOL relative); the cap is a safeguard only
# (tests/test_scurve.py checks the count on stress cases).
_NEWTON_MAX_STEPS = 30
_NEWTON_RTOL = 1e-11


class _Plan(NamedTuple):
    """Peak speed, phase times and feasibility per case (arrays or floats; immutable)."""

    v_peak: np.ndarray
    dv_acc: np.ndarray  # v_peak - v_start, without the rounding of that difference
    dv_dec: np.ndarray  # v_peak - v_end
    t_acc: np.ndarray
    t_dec: np.ndarray
    t_cruise: np.ndarray
    feasible: np.ndarray
    direct_distance: np.ndarray

    @property
    def duration(self) -> np.ndarray:
        return self.t_acc + self.t_cruise + self.t_dec


def _plan(L, vm, a, j, v0, v1, o: _Ops = _ARRAY) -> _Plan:
    """The case analysis of the module header, for floats (``o=_FLOAT``) or arrays.

    The peak speed solves :math:`D(u) = L` in :math:`u = \\sqrt{v_p - \\max(v_0, v_1)}`.
    :math:`D` is increasing and convex in :math:`u` (each term is a product of positive,
    increasing, convex functions of :math:`u`), and bracketed in closed form:

    * since :math:`2\\sqrt{\\Delta v / j} \\le T(\\Delta v) \\le \\Delta v / a + a / j`
      (AM–GM), the quadratic :math:`D_{lin}(v_p) = v_p^2/a + v_p a/j - (v_0^2 + v_1^2)/(2a)
      + (v_0 + v_1) a/(2j) = L` gives a lower bound :math:`u_{lo}`, which is the root
      when :math:`u_{lo} \\ge r_a` (both transitions reach :math:`a_{max}`);
    * :math:`r_i \\ge u` gives :math:`D \\ge (2u^3 + (v_{lo} + 3 v_{hi}) u)/\\sqrt{j}`, a
      depressed cubic whose root is an upper bound :math:`u_{hi}`, and the root when
      :math:`v_0 = v_1` and :math:`a_{max}` is not reached.

    The bracket is narrowed at :math:`u_b`, where the larger speed change starts to
    reach :math:`a_{max}`. Newton's method on :math:`D(u)` itself then polishes from the
    upper end (root below :math:`u_b`) or the lower end (its first step lands above the
    root): monotone by convexity, quadratic, and stopped once every step is below
    ``_NEWTON_RTOL`` (1e-11) relative, which leaves an error of order 1e-22. Cruise and
    infeasible cases take no step.
    """
    v_hi = o.maximum(v0, v1)
    v_lo = o.minimum(v0, v1)
    g0, g1 = v_hi - v0, v_hi - v1
    sj = o.sqrt(j)
    r_a = a / sj
    u_max = o.sqrt(o.maximum(vm - v_hi, 0.0))
    zero = 0.0 * u_max

    d_direct = _peak_distance(zero, v0, v1, g0, g1, a, sj, r_a, o)[0]
    # Feasible when the direct speed change fits. Compared in speed, with a few ulp of
    # slack, as well: a speed difference of a few ulp makes the distance test
    # ill-conditioned (see _SPEED_RTOL); only needed where the distance test fails.
    feasible = d_direct <= L * (1.0 + _DIST_RTOL)
    if o.any(o.not_(feasible)):
        v_reach = _max_reachable(L, v_lo, o.maximum(vm, v_hi), a, j, o)
        feasible = feasible | (v_hi <= v_reach * (1.0 + _SPEED_RTOL))
    d_top = _peak_distance(u_max, v0, v1, g0, g1, a, sj, r_a, o)[0]
    cruise = d_top <= L

    # closed-form bracket [u_lo, u_hi] of the root
    rhs = o.maximum(L - (0.5 * (v0 + v1) * a / j - 0.5 * (v0 * v0 + v1 * v1) / a), 0.0)
    vp_lin = 2.0 * rhs / (a / j + o.sqrt((a / j) ** 2 + 4.0 * rhs / a))
    u_lo = o.minimum(o.sqrt(o.maximum(vp_lin - v_hi, 0.0)), u_max)
    u_hi = _cubic_root(0.5 * (v_lo + 3.0 * v_hi), 0.5 * L * sj, o)
    u_hi = o.maximum(o.minimum(u_hi, u_max), u_lo)
    # narrowed by u_b, where the larger speed change (from v_lo) starts to reach a_max:
    # below it neither change reaches a_max (the cubic bound is exact there if v0 = v1),
    # above it the quadratic bound errs only on the shorter change
    u_b = o.sqrt(o.maximum(a * a / j - (v_hi - v_lo), 0.0))
    below_b = _peak_distance(u_b, v0, v1, g0, g1, a, sj, r_a, o)[0] >= L
    both_reach = u_lo >= r_a  # then u_lo is the root up to the rounding of vp_lin - v_hi
    lo = o.where(below_b, u_lo, o.maximum(u_lo, u_b))
    hi = o.where(both_reach, u_max, o.where(below_b, o.minimum(u_hi, u_b), o.minimum(u_hi, r_a)))
    hi = o.maximum(hi, lo)
    # Newton from the upper end converges monotonically (convexity); from the lower end
    # its first step lands above the root, then likewise. The iterates use D(u) itself,
    # which keeps v_p - v_i accurate (the closed forms lose it to v_p - v_hi).
    u = o.where(cruise, u_max, o.where(both_reach | o.not_(below_b), lo, hi))
    done = cruise | o.not_(feasible)
    # the bracket only guards against wild steps: widened past the rounding of its ends
    lo = o.where(done, u, lo * (1.0 - 1e-9))
    hi = o.where(done, u, hi * (1.0 + 1e-9))
    for _ in range(_NEWTON_MAX_STEPS):
        dist, slope, *_ = _peak_distance(u, v0, v1, g0, g1, a, sj, r_a, o)
        step = o.where(done | (slope <= 0.0), 0.0, (dist - L) / o.maximum(slope, _TINY))
        u_new = o.minimum(o.maximum(u - step, lo), hi)
        # converged when a step is 1e-11 relative: quadratic convergence leaves an error
        # of order 1e-22 after it (and rounding noise is ~1e-15)
        moving = o.any(o.not_(done) & (abs(u_new - u) > _NEWTON_RTOL * u_new))
        u = u_new
        if not moving:
            break
    u = o.where(feasible, u, 0.0)
    _, _, t_acc, t_dec, vp = _peak_distance(u, v0, v1, g0, g1, a, sj, r_a, o)
    vp_safe = o.where(vp > 0, vp, 1.0)
    t_cruise = o.where(cruise & (vp > 0), o.maximum(L - d_top, 0.0) / vp_safe, 0.0)
    u2 = u * u
    return _Plan(vp, u2 + g0, u2 + g1, t_acc, t_dec, t_cruise, feasible, d_direct)


def _transition_phases(dv, a, j, o: _Ops = _ARRAY):
    """(jerk time, constant-acceleration time) of a speed change."""
    dv = o.maximum(dv, 0.0)
    reaches = dv * j >= a * a
    tj = o.where(reaches, a / j, o.sqrt(dv / j))
    ta = o.where(reaches, dv / a - a / j, 0.0)
    return tj, o.maximum(ta, 0.0)


# --- reachable speeds ---------------------------------------------------------------


def _transition_distance(v_from, v_to, a, j):
    return 0.5 * (v_from + v_to) * _transition_time(v_to - v_from, a, j)


def max_reachable_speed(distance, v_start, v_max, a_max, j_max) -> np.ndarray:
    """Largest speed reachable from ``v_start`` within ``distance`` (zero end accelerations).

    By time reversal it is also the largest speed from which one can brake to
    ``v_start`` within ``distance``. Closed form, vectorised over broadcast inputs.

    With :math:`\\Delta = a^2/j` and :math:`d^* = (2 v_0 + \\Delta)\\, a / j` (distance of
    the change that just reaches :math:`a_{max}`):

    * :math:`L \\le d^*`: :math:`v = v_0 + j x^2`, :math:`x` the real root of
      :math:`j x^3 + 2 v_0 x - L = 0`;
    * else the positive root of :math:`v^2 + \\Delta v + \\Delta v_0 - v_0^2 - 2 a L = 0`.

    Parameters
    ----------
    distance : array_like
        Path length available, m (>= 0).
    v_start : array_like
        Speed at the start of the distance, m/s (0 <= v_start <= v_max).
    v_max, a_max, j_max : array_like
        Limits, m/s, m/s², m/s³ (> 0).

    Returns
    -------
    ndarray
        Largest reachable speed, m/s, capped at ``v_max``.
    """
    L, vm, a, j, v0, _ = _check_inputs(distance, v_max, a_max, j_max, v_start, 0.0)
    with np.errstate(over="ignore"):
        return _max_reachable(*(np.asarray(x) for x in (L, v0, vm, a, j)))


def _max_reachable(L, v0, vm, a, j, o: _Ops = _ARRAY):
    delta = a * a / j
    d_star = (2.0 * v0 + delta) * a / j
    # cubic regime: x^3 + p x - q = 0, p = 2 v0 / j >= 0, q = L / j
    v_cubic = v0 + j * _cubic_root(2.0 * v0 / j, L / j, o) ** 2
    c = delta * v0 - v0 * v0 - 2.0 * a * L  # < 0 in this regime
    v_quad = -2.0 * c / (delta + o.sqrt(o.maximum(delta * delta - 4.0 * c, 0.0)))
    v = o.where(L <= d_star, v_cubic, v_quad)
    return o.minimum(o.maximum(v, v0), vm)


def _min_reachable_end_speed(distance, v_start, a_max, j_max) -> float:
    """Smallest end speed reachable by braking from v_start within distance (NaN: none)."""
    if _transition_distance(0.0, v_start, a_max, j_max) > distance:
        return math.nan
    lo, hi = 0.0, float(v_start)  # d(w -> v_start) decreasing in w
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if _transition_distance(mid, v_start, a_max, j_max) <= distance:
            hi = mid
        else:
            lo = mid
    return hi


def _infeasible_message(L, vm, a, j, v0, v1) -> str:
    if v1 > v0:
        reach = float(max_reachable_speed(L, v0, vm, a, j))
        return (
            f"v_end={v1!r} m/s cannot be reached from v_start={v0!r} m/s within "
            f"distance={L!r} m (a_max={a!r}, j_max={j!r}); the largest reachable end "
            f"speed is {reach!r} m/s"
        )
    low = _min_reachable_end_speed(L, v0, a, j)
    tail = (
        f"the lowest reachable end speed is {low!r} m/s"
        if math.isfinite(low)
        else "the path is too short to brake at all (it would need to back up); the "
        f"largest start speed that can stop is {float(max_reachable_speed(L, 0.0, vm, a, j))!r} m/s"
    )
    return (
        f"v_end={v1!r} m/s cannot be reached by braking from v_start={v0!r} m/s within "
        f"distance={L!r} m (a_max={a!r}, j_max={j!r}); {tail}"
    )


def scurve_durations(distance, v_max, a_max, j_max, v_start=0.0, v_end=0.0) -> np.ndarray:
    """Durations (s) of the time-optimal S-curves of many cases at once.

    Same case analysis as :class:`SCurve` (one source of truth), vectorised over
    broadcast inputs (m, m/s, m/s², m/s³).

    Raises
    ------
    ValueError
        On a bad limit, or naming the first infeasible case (index, values and the
        reachable end speed).
    """
    args = [np.asarray(x) for x in _check_inputs(distance, v_max, a_max, j_max, v_start, v_end)]
    with np.errstate(over="ignore"):
        plan = _plan(*args)
    if not np.all(plan.feasible):
        idx = tuple(
            int(i) for i in np.unravel_index(int(np.argmin(plan.feasible)), plan.feasible.shape)
        )
        vals = [float(x[idx]) for x in args]
        raise ValueError(f"case {idx}: " + _infeasible_message(*vals))
    return plan.duration


# --- profile objects ------------------------------------------------------------------


class _PiecewisePolynomialProfile:
    """Shared evaluation of a profile made of constant-jerk phases."""

    _t_bounds: np.ndarray  # (P+1,)
    _state: np.ndarray  # (P, 3): s, v, a at each phase start
    _jerk: np.ndarray  # (P,)
    distance: float
    duration: float

    def _init_phases(self, durations, jerks, v_start) -> None:
        # Python floats for a handful of phases, then one array: P jerks, P + 1 bounds,
        # 3 P states (cheaper than array element access per phase)
        jerks = [float(x) for x in jerks]
        n = len(jerks)
        t_bounds, state = [0.0], []
        s, v, acc = 0.0, float(v_start), 0.0
        for dt, jk in zip(map(float, durations), jerks, strict=True):
            state += (s, v, acc)
            s = s + v * dt + acc * dt**2 / 2 + jk * dt**3 / 6
            v = v + acc * dt + jk * dt**2 / 2
            acc = acc + jk * dt
            t_bounds.append(t_bounds[-1] + dt)
        packed = np.array(jerks + t_bounds + state)
        self._jerk = packed[:n]
        self._t_bounds = packed[n : 2 * n + 1]
        self._state = packed[2 * n + 1 :].reshape(n, 3)
        self._end_state = (s, v, acc)
        self.duration = t_bounds[-1]

    def sample(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Path coordinate and its derivatives at times ``t``.

        Parameters
        ----------
        t : array_like, shape (N,) or scalar
            Times, s; clamped to ``[0, duration]``.

        Returns
        -------
        s, v, a, j : ndarray, shape like ``t``
            Position (m), speed (m/s), acceleration (m/s²), jerk (m/s³). At a phase
            boundary the jerk of the phase that starts there is returned.
        """
        t = np.clip(np.asarray(t, dtype=float), 0.0, self.duration)
        k = np.clip(np.searchsorted(self._t_bounds, t, side="right") - 1, 0, self._jerk.size - 1)
        tau = t - self._t_bounds[k]
        s0, v0, a0 = self._state[k, 0], self._state[k, 1], self._state[k, 2]
        jk = self._jerk[k]
        s = s0 + v0 * tau + a0 * tau**2 / 2 + jk * tau**3 / 6
        v = v0 + a0 * tau + jk * tau**2 / 2
        a = a0 + jk * tau
        return s, v, a, jk.astype(float)

    def evaluate(self, t, derivative: int = 0) -> np.ndarray:
        """Value of derivative ``derivative`` (0: s, 1: v, 2: a, 3: j) at ``t``: (N, 1)."""
        if derivative not in (0, 1, 2, 3):
            raise ValueError(f"derivative must be 0, 1, 2 or 3, got {derivative!r}")
        return np.atleast_1d(self.sample(t)[derivative]).reshape(-1, 1)

    __call__ = evaluate

    @property
    def phase_durations_s(self) -> np.ndarray:
        return np.diff(self._t_bounds)


class SCurve(_PiecewisePolynomialProfile):
    """Time-optimal jerk-limited 7-phase speed profile along a path of length ``distance``.

    Parameters
    ----------
    distance : float
        Path length, m (>= 0).
    v_max, a_max, j_max : float
        Speed (m/s), acceleration (m/s²) and jerk (m/s³) limits, finite and > 0.
    v_start, v_end : float
        Boundary speeds, m/s, in ``[0, v_max]``. Boundary accelerations are zero.

    Attributes
    ----------
    duration : float
        Minimum time, s.
    v_peak : float
        Highest speed reached, m/s.
    phase_durations_s : ndarray, shape (7,)
        Jerk +j, const a, jerk -j, cruise, jerk -j, const -a, jerk +j.

    Raises
    ------
    ValueError
        For a bad limit (named) or an unreachable ``v_end`` (message gives the
        reachable end speed).
    """

    def __init__(self, distance, v_max, a_max, j_max, v_start=0.0, v_end=0.0):
        args = _check_inputs(distance, v_max, a_max, j_max, v_start, v_end)
        if np.ndim(args[0]) != 0:
            raise ValueError("SCurve takes scalars; use scurve_durations for many cases")
        L, vm, a, j, v0, v1 = (float(x) for x in args)
        plan = _plan(L, vm, a, j, v0, v1, _FLOAT)
        if not plan.feasible:
            raise ValueError(_infeasible_message(L, vm, a, j, v0, v1))
        vp = plan.v_peak
        tj1, ta1 = _transition_phases(plan.dv_acc, a, j, _FLOAT)
        tj2, ta2 = _transition_phases(plan.dv_dec, a, j, _FLOAT)
        durations = [tj1, ta1, tj1, plan.t_cruise, tj2, ta2, tj2]
        self._init_phases(durations, [j, 0.0, -j, 0.0, -j, 0.0, j], v0)
        self.distance, self.v_max, self.a_max, self.j_max = L, vm, a, j
        self.v_start, self.v_end, self.v_peak = v0, v1, vp

    def __repr__(self) -> str:
        return (
            f"SCurve(distance={self.distance!r}, v_max={self.v_max!r}, a_max={self.a_max!r}, "
            f"j_max={self.j_max!r}, v_start={self.v_start!r}, v_end={self.v_end!r}) "
            f"# duration={self.duration:.6g} s"
        )


class TrapezoidalProfile(_PiecewisePolynomialProfile):
    """Time-optimal acceleration-limited (jerk-unlimited) profile, same interface as SCurve.

    Phases: accelerate at ``a_max`` to :math:`v_p = \\min(v_{max},
    \\sqrt{a L + (v_0^2 + v_1^2)/2})`, cruise, decelerate at ``a_max``. Its jerk is
    impulsive at phase boundaries; :meth:`sample` returns 0 for it.
    """

    def __init__(self, distance, v_max, a_max, v_start=0.0, v_end=0.0):
        L, vm, a, _, v0, v1 = (
            float(x) for x in _check_inputs(distance, v_max, a_max, 1.0, v_start, v_end)
        )
        if abs(v1 * v1 - v0 * v0) > 2.0 * a * L * (1.0 + _DIST_RTOL):
            reach = (
                math.sqrt(v0 * v0 + 2.0 * a * L)
                if v1 > v0
                else math.sqrt(max(v0 * v0 - 2.0 * a * L, 0.0))
            )
            raise ValueError(
                f"v_end={v1!r} m/s cannot be reached from v_start={v0!r} m/s within "
                f"distance={L!r} m at a_max={a!r} m/s^2 (reachable end speed bound "
                f"{reach!r} m/s)"
            )
        vp = min(vm, math.sqrt(max(a * L + 0.5 * (v0 * v0 + v1 * v1), max(v0, v1) ** 2)))
        t1, t3 = (vp - v0) / a, (vp - v1) / a
        d13 = (vp * vp - v0 * v0 + vp * vp - v1 * v1) / (2.0 * a)
        t2 = max(L - d13, 0.0) / vp if vp > 0 else 0.0
        self._t_bounds = np.array([0.0, t1, t1 + t2, t1 + t2 + t3])
        self._state = np.array(
            [[0.0, v0, a], [v0 * t1 + a * t1**2 / 2, vp, 0.0], [L - (vp + v1) / 2 * t3, vp, -a]]
        )
        self._jerk = np.zeros(3)
        self.duration = float(self._t_bounds[-1])
        self.distance, self.v_max, self.a_max = L, vm, a
        self.v_start, self.v_end, self.v_peak = v0, v1, vp

    def sample(self, t):
        t = np.clip(np.asarray(t, dtype=float), 0.0, self.duration)
        k = np.clip(np.searchsorted(self._t_bounds, t, side="right") - 1, 0, 2)
        tau = t - self._t_bounds[k]
        s0, v0, a0 = self._state[k, 0], self._state[k, 1], self._state[k, 2]
        return s0 + v0 * tau + a0 * tau**2 / 2, v0 + a0 * tau, a0 + 0.0 * tau, 0.0 * tau

    sample.__doc__ = _PiecewisePolynomialProfile.sample.__doc__
