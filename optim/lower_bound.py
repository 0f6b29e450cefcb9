"""A proven lower bound on the duration of any trajectory through joint waypoints.

Statement
---------
Let :math:`q(t)`, :math:`t \\in [0, T]`, be any joint trajectory that starts and ends at
rest (:math:`\\dot q = \\ddot q = 0`), passes the waypoints :math:`w_0, \\dots, w_n` in
order (at times :math:`0 = t_0 \\le t_1 \\le \\dots \\le t_n = T`) and keeps
:math:`|\\dot q_j| \\le v_j`, :math:`|\\ddot q_j| \\le a_j`, :math:`|\\dddot q_j| \\le j_j`
(:math:`\\ddot q_j` Lipschitz; position limits play no role). Then

.. math:: T \\;\\ge\\; \\max_j \\sum_{i=0}^{m_j - 1} T^*_{ij}, \\qquad
          T^*_{ij} = T^*\\bigl(|p_{i+1} - p_i|;\\ v_j, a_j, j_j;\\ \\text{ends}\\bigr),

computed by :func:`time_lower_bound`.

Proof
-----
*Turning values.* For joint j, drop repeated consecutive waypoint values and keep the
first value, every strict direction reversal and the last: :math:`p_0, \\dots, p_m`
(with plateaus: turn i is the run of waypoints with value :math:`p_i`, the first of which
is waypoint :math:`f_i`). A joint that never moves contributes 0.

*Stop instants.* Put :math:`s_0 = 0` and, for i = 1 … m−1 in turn, let :math:`s_i` be a
maximiser (if :math:`p_i` is a local maximum; else a minimiser) of :math:`q_j` over
:math:`[s_{i-1}, t_{f_{i+1}}]`; :math:`s_m = T`. By induction :math:`s_{i-1} < t_{f_i}`,
so the interval contains :math:`t_{f_i}` where :math:`q_j = p_i`, while at both of its
ends :math:`q_j` is on the other side of :math:`p_i` (:math:`q_j(s_{i-1})` is at or beyond
:math:`p_{i-1}`, :math:`q_j(t_{f_{i+1}}) = p_{i+1}`). The extremum is therefore interior,
:math:`\\dot q_j(s_i) = 0`, :math:`q_j(s_i)` lies at or beyond :math:`p_i`, and
:math:`s_{i-1} < s_i < t_{f_{i+1}}`. So :math:`0 = s_0 < s_1 < \\dots < s_m = T`, the joint
is at rest (velocity 0) at every :math:`s_i`, with acceleration 0 at :math:`s_0` and
:math:`s_m` but *free* in :math:`[-a_j, a_j]` at the interior stops, and on
:math:`[s_i, s_{i+1}]` it moves by at least :math:`D_i = |p_{i+1} - p_i|` in the direction
of :math:`p_{i+1} - p_i`.

*One piece* (:func:`stop_to_stop_time`). Take D > 0 and a duration τ. The candidate
:math:`a^*` is the most aggressive acceleration: start at :math:`a^*(0) = 0` if the start is
at rest, else as high as the rest of the profile allows; hold :math:`a_j`; ramp down
with slope :math:`-j_j` through zero at the velocity peak :math:`v_p` (or to zero, cruise
at :math:`v_j`, then on); hold :math:`-a_j`; end at 0 (end at rest) or wherever the ramp
is (free end). Any feasible profile has :math:`v(t) \\le v^*(t)` for all t: on the rising
half, if :math:`a \\le a^*` on [0, t] then :math:`v(t) \\le v^*(t)`; otherwise there is
:math:`u \\le t` with :math:`a(u) > a^*(u)`. Since :math:`a \\le a_j` and (start at rest)
:math:`a(u) \\le j_j u`, the active branch of :math:`a^*` at u is its down-ramp, and the jerk
limit gives :math:`a(s) \\ge a(u) - j_j (s-u) > a^*(s)` along the whole ramp, while beyond
it :math:`a^*` equals a bound that a obeys too (:math:`-a_j`, or :math:`-j_j(τ - s)` with an end at
rest). Hence :math:`v(t) > v^*(t)` would give either :math:`v > v_j` at the cruise start or
:math:`v(τ) = v(t) + \\int_t^τ a > v^*(τ) = 0`: a contradiction. The falling half is the
mirror image (time reversal :math:`t \\to τ - t` with :math:`q \\to D - q` maps the problem to
itself, exchanging the two ends). So every feasible profile of duration τ moves at most
:math:`D^*(τ) = \\int_0^τ v^*`, which is continuous and strictly increasing, and the
minimum time to move D (or more) is the τ with :math:`D^*(τ) = D`, attained by
:math:`a^*`.

Summing over the disjoint intervals :math:`[s_i, s_{i+1}]` gives the bound for joint j,
and every joint must respect it. ∎

Parametrised by its peak velocity :math:`v_p`, the candidate is a *rise* from the
start state to (:math:`v_p`, a = 0), an optional cruise at :math:`v_p = v_j`, and a *fall*
(the mirror of a rise). A rise from rest with a = 0 is the usual S-curve transition
(:mod:`planning.scurve`); a rise from v = 0 with free acceleration starts at
:math:`a_0 = \\min(a_j, \\sqrt{2 v_p j_j})`:

.. math::
    t_r = \\begin{cases} v_p / a + a / (2 j), & 2 v_p j \\ge a^2 \\\\
                         \\sqrt{2 v_p / j}, & \\text{otherwise} \\end{cases}
    \\qquad
    d_r = \\begin{cases} a t_a^2/2 + a^2 t_a / j + a^3/(3 j^2),
                            \\ t_a = v_p/a - a/(2j), & 2 v_p j \\ge a^2 \\\\
                         (2 v_p j)^{3/2} / (3 j^2), & \\text{otherwise.} \\end{cases}

The peak :math:`v_p` solves :math:`d_r + d_f = D` (monotone; bisection to round-off) or
is :math:`v_j` with a cruise of :math:`(D - d_r - d_f)/v_j`.

Left open
---------
The bound treats every joint alone. Coupling through the shared waypoint times (a
joint that is slow before waypoint k and another that is slow after it) can tighten it;
that is not implemented. A route that the argument above already supports: with the
forward stops, :math:`t_{f_i} - s_{i-1}` is at least the minimum time to *reach* distance
:math:`D_{i-1}` from a stop with a free end state (the same dominance argument, rise then
cruise), so :math:`t_k \\ge F_j(k)` for every joint; with stops chosen backwards,
:math:`T - t_k \\ge B_j(k)`; hence :math:`T \\ge \\max_k [\\max_j F_j(k) + \\max_j B_j(k)]`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kinematics import JointLimits, Robot
from kinematics._validation import refuse_text

__all__ = ["LowerBound", "StopToStop", "lower_bound", "stop_to_stop_time", "time_lower_bound"]

_BISECTION_STEPS = 200


@dataclass(frozen=True)
class StopToStop:
    """Minimum-time 1-DoF moves between stops (arrays broadcast over the inputs).

    Attributes
    ----------
    duration_s : ndarray
        Minimum duration T* of a move by ``distance`` from v = 0 to v = 0, s.
    start_acceleration_rad_s2, end_acceleration_rad_s2 : ndarray
        Boundary accelerations of the minimum-time move (0 at an end at rest; at a free
        end, the optimal one), signed for a move in the direction of ``distance``.
    peak_velocity_rad_s : ndarray
        Peak |velocity| of that move.
    """

    duration_s: np.ndarray
    start_acceleration_rad_s2: np.ndarray
    end_acceleration_rad_s2: np.ndarray
    peak_velocity_rad_s: np.ndarray


@dataclass(frozen=True)
class LowerBound:
    """The lower bound of :func:`lower_bound` with its per-joint detail.

    Attributes
    ----------
    time_s : float
        max over joints of ``per_joint_s``, s: no feasible trajectory is faster.
    per_joint_s : ndarray, shape (dof,)
        Sum of the minimum stop-to-stop times of each joint, s.
    binding_joint : int
        Index (0-based) of the joint that sets the bound.
    turns : tuple of ndarray
        Per joint, its turning values p_0 … p_m, rad (one value if it never moves).
    """

    time_s: float
    per_joint_s: np.ndarray
    binding_joint: int
    turns: tuple[np.ndarray, ...]


# --- the 1-DoF piece ---------------------------------------------------------------


def _rise(vp, a, j, at_rest):
    """(time s, distance, start acceleration) of the fastest rise from v = 0 to (vp, 0)."""
    vp = np.maximum(vp, 0.0)
    # from rest with zero acceleration: the S-curve speed change (point-symmetric)
    reaches = vp * j >= a * a
    t_zero = np.where(reaches, vp / np.where(reaches, a, 1.0) + a / j, 2.0 * np.sqrt(vp / j))
    d_zero = 0.5 * vp * t_zero
    # from v = 0 with a free start acceleration a0 = min(a, sqrt(2 vp j))
    full = 2.0 * vp * j >= a * a
    t_a = np.maximum(vp / a - a / (2.0 * j), 0.0)
    t_free = np.where(full, vp / a + a / (2.0 * j), np.sqrt(2.0 * vp / j))
    d_free = np.where(
        full,
        0.5 * a * t_a**2 + a * a * t_a / j + a**3 / (3.0 * j * j),
        (2.0 * vp * j) ** 1.5 / (3.0 * j * j),
    )
    a0 = np.minimum(a, np.sqrt(2.0 * vp * j))
    return (
        np.where(at_rest, t_zero, t_free),
        np.where(at_rest, d_zero, d_free),
        np.where(at_rest, 0.0, a0),
    )


def _positive(name, value) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    bad = ~np.isfinite(arr) | (arr <= 0.0)
    if np.any(bad):
        raise ValueError(f"{name} must be finite and > 0, got {float(arr[bad].ravel()[0])!r}")
    return arr


def stop_to_stop_time(
    distance, v_max, a_max, j_max, *, start_at_rest=False, end_at_rest=False
) -> StopToStop:
    """Minimum time of a 1-DoF move between two stops, boundary accelerations optimised.

    The move goes from v = 0 to v = 0 over ``|distance|`` within
    :math:`|v| \\le v_{max}`, :math:`|a| \\le a_{max}`, :math:`|j| \\le j_{max}`. An end "at
    rest" also has a = 0; a free end has any :math:`|a| \\le a_{max}` (the minimum over it
    is taken exactly, see the module docstring for the proof). With both ends at rest
    this is the classical rest-to-rest S-curve time.

    Parameters
    ----------
    distance : array_like
        Signed move, rad (or m); broadcast with the other arguments.
    v_max, a_max, j_max : array_like
        Limits (> 0), rad/s, rad/s², rad/s³.
    start_at_rest, end_at_rest : bool or array_like of bool
        Whether that end also has zero acceleration.

    Returns
    -------
    StopToStop
    """
    for name, value in (("distance", distance), ("v_max", v_max), ("a_max", a_max),
                        ("j_max", j_max)):  # fmt: skip
        refuse_text(value, name, "a number or an array of numbers")  # "1" is not 1 rad
    D = np.asarray(distance, dtype=float)
    if not np.all(np.isfinite(D)):
        raise ValueError(f"distance must be finite, got {float(D[~np.isfinite(D)].ravel()[0])!r}")
    vm, a, j = _positive("v_max", v_max), _positive("a_max", a_max), _positive("j_max", j_max)
    s0, s1 = np.asarray(start_at_rest, dtype=bool), np.asarray(end_at_rest, dtype=bool)
    D, vm, a, j, s0, s1 = np.broadcast_arrays(D, vm, a, j, s0, s1)
    L = np.abs(D)

    def total(vp):
        tr, dr, a0 = _rise(vp, a, j, s0)
        tf, df, a1 = _rise(vp, a, j, s1)
        return tr + tf, dr + df, a0, a1

    d_top = total(vm)[1]
    cruise = d_top <= L
    # bisection on u = sqrt(vp / vm) in [0, 1]: distance is increasing in vp
    lo, hi = np.zeros_like(L), np.ones_like(L)
    for _ in range(_BISECTION_STEPS):
        mid = 0.5 * (lo + hi)
        below = total(vm * mid * mid)[1] <= L
        lo = np.where(below, mid, lo)
        hi = np.where(below, hi, mid)
        if np.all(hi - lo <= 4e-16 * hi):
            break
    vp = np.where(cruise, vm, vm * lo * lo)
    t_move, _, a0, a1 = total(vp)
    t_cruise = np.where(cruise, (L - d_top) / vm, 0.0)
    duration = np.where(L > 0, t_move + t_cruise, 0.0)
    sign = np.sign(D)
    return StopToStop(
        duration_s=duration,
        start_acceleration_rad_s2=sign * a0,
        end_acceleration_rad_s2=-sign * a1 + 0.0,
        peak_velocity_rad_s=np.where(L > 0, vp, 0.0),
    )


# --- the waypoint bound --------------------------------------------------------------


def _limits_of(limits_or_robot) -> JointLimits:
    if isinstance(limits_or_robot, Robot):
        return limits_or_robot.limits
    if isinstance(limits_or_robot, JointLimits):
        return limits_or_robot
    raise TypeError(
        "limits_or_robot must be a kinematics.JointLimits or kinematics.Robot, got "
        f"{type(limits_or_robot).__name__}"
    )


def _check_waypoints(waypoints, dof: int) -> np.ndarray:
    try:
        W = np.array(waypoints, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"waypoints must be a numeric (n+1, dof) array: {waypoints!r}") from None
    if W.ndim not in (2, 3) or W.shape[-1] != dof or W.shape[-2] < 2:
        raise ValueError(
            f"waypoints must have shape (n+1, {dof}) or (batch, n+1, {dof}) with n+1 >= 2, "
            f"got {W.shape}"
        )
    if not np.all(np.isfinite(W)):
        idx = tuple(int(i) for i in np.argwhere(~np.isfinite(W))[0])
        raise ValueError(f"waypoints must be finite, got {W[idx]!r} at index {idx}")
    return W


def _runs(W: np.ndarray):
    """Monotone runs of every joint sequence, flattened.

    ``W`` is (B, n+1, dof). Returns (distance, owner, first, last) per run: the signed
    move between consecutive turning values, the flat (batch·dof) sequence it belongs
    to, and whether it is the first / last run of that sequence.
    """
    B, n1, dof = W.shape
    d = np.moveaxis(np.diff(W, axis=1), 2, 1).reshape(B * dof, n1 - 1)  # (S, n)
    s = np.sign(d)
    # a zero step continues the current run: forward-fill signs (leading zeros take the
    # first nonzero sign; an all-zero sequence stays 0 and yields one run of length 0)
    idx = np.where(s != 0, np.arange(s.shape[1])[None, :], 0)
    np.maximum.accumulate(idx, axis=1, out=idx)
    filled = np.take_along_axis(s, idx, axis=1)
    first_nonzero = np.take_along_axis(s, np.argmax(s != 0, axis=1)[:, None], axis=1)
    filled = np.where(filled == 0, first_nonzero, filled)
    new_run = np.ones_like(filled, dtype=bool)
    new_run[:, 1:] = filled[:, 1:] != filled[:, :-1]
    flat_new = new_run.ravel()
    run_id = np.cumsum(flat_new) - 1
    n_runs = int(run_id[-1]) + 1
    distance = np.bincount(run_id, weights=d.ravel(), minlength=n_runs)
    owner = np.repeat(np.arange(B * dof), n1 - 1)[flat_new]
    first = np.ones(n_runs, dtype=bool)
    first[1:] = owner[1:] != owner[:-1]
    last = np.ones(n_runs, dtype=bool)
    last[:-1] = owner[1:] != owner[:-1]
    return distance, owner, first, last


def _per_joint(limits: JointLimits, W: np.ndarray) -> np.ndarray:
    """(B, dof) per-joint bounds of waypoint sets ``W`` (B, n+1, dof)."""
    B, _, dof = W.shape
    distance, owner, first, last = _runs(W)
    joint = owner % dof
    piece = stop_to_stop_time(
        distance,
        limits.velocity[joint],
        limits.acceleration[joint],
        limits.jerk[joint],
        start_at_rest=first,
        end_at_rest=last,
    )
    return np.bincount(owner, weights=piece.duration_s, minlength=B * dof).reshape(B, dof)


def time_lower_bound(limits_or_robot, waypoints) -> float | np.ndarray:
    """A proven lower bound on the duration of any trajectory through the waypoints, s.

    Any trajectory that starts and ends at rest (zero velocity and acceleration),
    passes ``waypoints`` in order and stays within the velocity, acceleration and jerk
    limits lasts at least this long (proof in :mod:`optim.lower_bound`): the largest,
    over the joints, of the sum of the minimum 1-DoF times between the stops that each
    joint must make where its own waypoint sequence turns.

    Parameters
    ----------
    limits_or_robot : kinematics.JointLimits or kinematics.Robot
        Velocity, acceleration and jerk limits (rad/s, rad/s², rad/s³); positions unused.
    waypoints : array_like, shape (n+1, dof) or (batch, n+1, dof)
        Joint waypoints, rad; n+1 >= 2. A batch is bounded in one vectorised pass.

    Returns
    -------
    float, or ndarray of shape (batch,)
        The bound, s.
    """
    limits = _limits_of(limits_or_robot)
    W = _check_waypoints(waypoints, limits.velocity.shape[0])
    bound = _per_joint(limits, W if W.ndim == 3 else W[None]).max(axis=1)
    return float(bound[0]) if W.ndim == 2 else bound


def lower_bound(limits_or_robot, waypoints) -> LowerBound:
    """:func:`time_lower_bound` of one waypoint set, with the per-joint detail."""
    limits = _limits_of(limits_or_robot)
    W = _check_waypoints(waypoints, limits.velocity.shape[0])
    if W.ndim != 2:
        raise ValueError(f"waypoints must have shape (n+1, dof) here, got {W.shape}")
    per_joint = _per_joint(limits, W[None])[0]
    turns = []
    for column in W.T:
        values = column[np.concatenate([[True], np.diff(column) != 0])]
        step = np.sign(np.diff(values))
        keep = (
            np.concatenate([[True], step[1:] != step[:-1], [True]]) if values.size > 1 else [True]
        )
        turns.append(values[np.asarray(keep, dtype=bool)])
    per_joint.setflags(write=False)
    return LowerBound(
        time_s=float(per_joint.max()),
        per_joint_s=per_joint,
        binding_joint=int(np.argmax(per_joint)),
        turns=tuple(turns),
    )
