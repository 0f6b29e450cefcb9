"""Reference minimum-time solver: direct transcription with piecewise-constant jerk.

Problem
-------
Given joint waypoints :math:`w_0 \\dots w_n`, find segment durations :math:`h_i` and a
jerk :math:`u_{jk}` per joint, constant on each of N equal intervals of every segment
(:math:`\\Delta t_k = h_{i(k)}/N`), that minimise :math:`T = \\sum_i h_i` subject to

.. math::
    q_{k+1} = q_k + v_k \\Delta t + a_k \\Delta t^2/2 + u_k \\Delta t^3/6,\\quad
    v_{k+1} = v_k + a_k \\Delta t + u_k \\Delta t^2/2,\\quad
    a_{k+1} = a_k + u_k \\Delta t,

:math:`q = w_i` at the end of segment i (and :math:`q_0 = w_0`), rest with zero
acceleration at both ends, and for every joint and *every instant*
:math:`|\\dot q| \\le v_{max}`, :math:`|\\ddot q| \\le a_{max}`,
:math:`|\\dddot q| \\le j_{max}` and :math:`q_{min} \\le q \\le q_{max}`.

This contains every piecewise-constant-jerk trajectory on that grid, so as N grows its
optimum approaches the true minimum time of the limits (the bang-bang jerk switching
times of the true optimum are not on the grid; a finer grid gets closer).

Limits at every instant
-----------------------
Within an interval the jerk is constant, the acceleration linear (so node bounds bound
it everywhere), the velocity quadratic and the position cubic. The velocity and position
are bounded through their Bernstein coefficients on the interval (convex-hull property,
:func:`planning.bernstein_coefficients`): the velocity's middle coefficient
:math:`v_k + a_k \\Delta t/2` and the position's :math:`q_k + v_k \\Delta t/3` and
:math:`q_k + 2 v_k \\Delta t/3 + a_k \\Delta t^2/6` must lie within the limits, beside the
node values. This is conservative by :math:`O(j_{max} \\Delta t^2)` and smooth, and it
bounds the vertex of the velocity parabola, not only the nodes. The result is then
checked independently on its :class:`planning.PiecewisePolynomial` (exact extrema of
every piece), with the continuity defect between pieces.

Variables are scaled by the limits (v/v_max, a/a_max, u/j_max) for IPOPT.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from planning import PiecewisePolynomial, joint_stop_and_go

from ._validation import check_waypoints
from .lower_bound import _limits_of

__all__ = ["ReferenceSolution", "reference_min_time"]

_LIMIT_TOLERANCE = 1e-6  # relative: a success must satisfy every limit to this
_DEFECT_TOLERANCE = 1e-8  # relative to the limits (and rad for positions)
_MIN_DURATION_S = 1e-3


@dataclass(frozen=True)
class ReferenceSolution:
    """Outcome of :func:`reference_min_time` (a failed solve is a value too).

    ``success`` is True only if IPOPT converged *and* the independent check of the
    trajectory found every limit satisfied everywhere to 1e-6 relative and the pieces
    continuous (position, velocity, acceleration) to 1e-8 relative to the limits.

    Attributes
    ----------
    total_time_s : float
        T, s (NaN if IPOPT returned nothing usable).
    durations_s : ndarray, shape (n,)
        Segment durations, s.
    intervals_per_segment : int
        N, the constant-jerk intervals per segment.
    peak_*_ratio : ndarray, shape (dof,)
        Exact peak |q̇|, |q̈|, |q⃛| over the trajectory / limit; position: max
        |q − mid-range| / half-range (1 = at a position limit).
    max_defect : float
        Largest jump between consecutive pieces, relative (rad; v/v_max; a/a_max).
    trajectory : planning.PiecewisePolynomial or None
        The trajectory, one cubic piece per interval; breakpoints every Δt.
    """

    success: bool
    status: str
    message: str
    total_time_s: float
    durations_s: np.ndarray
    intervals_per_segment: int
    peak_position_ratio: np.ndarray
    peak_velocity_ratio: np.ndarray
    peak_acceleration_ratio: np.ndarray
    peak_jerk_ratio: np.ndarray
    max_defect: float
    iterations: int
    build_time_s: float
    solve_time_s: float
    trajectory: PiecewisePolynomial | None = field(default=None, repr=False)

    @property
    def worst_limit_ratio(self) -> float:
        """Largest of the peak ratios (≤ 1 + 1e-6 on success)."""
        return float(
            np.max(
                np.concatenate(
                    [
                        self.peak_position_ratio,
                        self.peak_velocity_ratio,
                        self.peak_acceleration_ratio,
                        self.peak_jerk_ratio,
                    ]
                )
            )
        )


def _ipopt_options(extra: dict | None) -> dict:
    options = {
        "ipopt.print_level": 0,
        "ipopt.sb": "yes",
        "print_time": False,
        "ipopt.tol": 1e-10,
        "ipopt.constr_viol_tol": 1e-10,
        "ipopt.acceptable_tol": 1e-7,
        "ipopt.max_iter": 3000,
        "ipopt.mu_strategy": "adaptive",
        "error_on_fail": False,
    }
    options.update(
        {f"ipopt.{k}" if not k.startswith("ipopt.") else k: v for k, v in (extra or {}).items()}
    )
    return options


def _initial_guess(W, limits, N):
    """Node states of the stop-at-every-waypoint plan (feasible) on the interval grid."""
    plan = joint_stop_and_go(W, limits)
    h = plan.segment_durations_s
    frac = np.arange(N) / N
    t = np.concatenate(
        [plan.waypoint_times_s[:-1, None] + h[:, None] * frac, [[plan.duration]]], axis=None
    )
    t = np.minimum(t, plan.duration)
    q, v, a = (plan.evaluate(t, k).T for k in range(3))  # (dof, K+1)
    dt = np.repeat(h / N, N)
    u = np.diff(a, axis=1) / dt / limits.jerk[:, None]
    vn, an = v / limits.velocity[:, None], a / limits.acceleration[:, None]
    return h, q, np.clip(vn, -1, 1), np.clip(an, -1, 1), np.clip(u, -1, 1)


def reference_min_time(
    limits_or_robot,
    waypoints,
    intervals_per_segment: int = 20,
    *,
    ipopt_options: dict | None = None,
) -> ReferenceSolution:
    """Minimum-time trajectory through the waypoints by direct transcription (reference).

    Parameters
    ----------
    limits_or_robot : kinematics.JointLimits or kinematics.Robot
        Position (rad), velocity, acceleration and jerk limits (rad/s, rad/s², rad/s³).
    waypoints : array_like, shape (n+1, dof)
        Joint waypoints, rad, within the position limits, consecutive ones distinct.
    intervals_per_segment : int
        N ≥ 1 constant-jerk intervals per segment.
    ipopt_options : dict, optional
        Extra IPOPT options (e.g. ``{"max_iter": 100}``).

    Returns
    -------
    ReferenceSolution
        With ``success=False`` and IPOPT's status when the solve or the check fails.
    """
    limits = _limits_of(limits_or_robot)
    W = check_waypoints(
        waypoints, limits.velocity.shape[0], limits, 2, "at least 2 waypoints are needed"
    )
    if int(intervals_per_segment) != intervals_per_segment or intervals_per_segment < 1:
        raise ValueError(
            f"intervals_per_segment must be a positive integer, got {intervals_per_segment!r}"
        )
    N = int(intervals_per_segment)
    n, dof = W.shape[0] - 1, W.shape[1]
    K = n * N
    V, A, J = (col[:, None] for col in (limits.velocity, limits.acceleration, limits.jerk))
    lo_q, hi_q = limits.position[:, :1], limits.position[:, 1:]
    start = time.perf_counter()

    # -- decision variables: node states X = [q; v/V; a/A] (3 dof, K+1), jerks U/J, h --
    X = ca.SX.sym("x", 3 * dof, K + 1)
    U = ca.SX.sym("u", dof, K)
    h = ca.SX.sym("h", n)
    q, vn, an = X[:dof, :], X[dof : 2 * dof, :], X[2 * dof :, :]
    dt = ca.repmat(ca.kron(h.T, ca.DM.ones(1, N)) / N, dof, 1)  # (dof, K)
    v, a, u = vn * ca.DM(V), an * ca.DM(A), U * ca.DM(J)
    q0, v0, a0 = q[:, :-1], v[:, :-1], a[:, :-1]

    # -- constraints: exact constant-jerk integration; hull bounds inside each interval --
    rows = [
        q[:, 1:] - (q0 + v0 * dt + a0 * dt**2 / 2 + u * dt**3 / 6),
        vn[:, 1:] - (v0 + a0 * dt + u * dt**2 / 2) / ca.DM(V),
        an[:, 1:] - (a0 + u * dt) / ca.DM(A),
        (v0 + a0 * dt / 2) / ca.DM(V),  # middle Bernstein coefficient of the velocity
        q0 + v0 * dt / 3,  # middle Bernstein coefficients of the position
        q0 + 2 * v0 * dt / 3 + a0 * dt**2 / 6,
    ]
    zeros = np.zeros((dof, K))
    ones = np.ones((dof, K))
    lbg = [zeros, zeros, zeros, -ones, lo_q + zeros, lo_q + zeros]
    ubg = [zeros, zeros, zeros, ones, hi_q + zeros, hi_q + zeros]
    g = ca.vec(ca.vertcat(*rows))
    lbg = np.vstack(lbg).ravel(order="F")
    ubg = np.vstack(ubg).ravel(order="F")

    # -- bounds: limits at the nodes, waypoints at segment ends, rest at both ends --
    x_lo = np.vstack([np.tile(lo_q, K + 1), -np.ones((2 * dof, K + 1))])
    x_hi = np.vstack([np.tile(hi_q, K + 1), np.ones((2 * dof, K + 1))])
    ends = np.arange(n + 1) * N
    x_lo[:dof, ends] = x_hi[:dof, ends] = W.T
    x_lo[dof:, [0, K]] = x_hi[dof:, [0, K]] = 0.0
    lbx = np.concatenate([x_lo.ravel(order="F"), -np.ones(dof * K), np.full(n, _MIN_DURATION_S)])
    ubx = np.concatenate([x_hi.ravel(order="F"), np.ones(dof * K), np.full(n, np.inf)])

    z = ca.vertcat(ca.vec(X), ca.vec(U), h)
    solver = ca.nlpsol(
        "reference_min_time",
        "ipopt",
        {"x": z, "f": ca.sum1(h), "g": g},
        _ipopt_options(ipopt_options),
    )
    h_init, q_init, vn_init, an_init, u_init = _initial_guess(W, limits, N)
    x0 = np.concatenate(
        [
            np.vstack([q_init, vn_init, an_init]).ravel(order="F"),
            u_init.ravel(order="F"),
            h_init,
        ]
    )
    build_time = time.perf_counter() - start

    start = time.perf_counter()
    result = solver(x0=np.clip(x0, lbx, ubx), lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
    stats = solver.stats()
    zs = np.asarray(result["x"]).ravel()
    status = str(stats.get("return_status", "unknown"))
    converged = bool(stats.get("success", False))
    iterations = int(stats.get("iter_count", -1))

    n_x = 3 * dof * (K + 1)
    Xs = zs[:n_x].reshape((3 * dof, K + 1), order="F")
    Us = zs[n_x : n_x + dof * K].reshape((dof, K), order="F")
    hs = zs[n_x + dof * K :]
    nodes = (Xs[:dof], Xs[dof : 2 * dof] * V, Xs[2 * dof :] * A)
    return _verified(limits, hs, nodes, Us * J, N, converged, status, iterations, build_time, start)


def _verified(limits, h, nodes, u, N, converged, status, iterations, build_time, start):
    """Check the transcription's trajectory independently and package the result."""
    dof = u.shape[0]
    nan = np.full(dof, np.nan)
    q, v, a = nodes
    finite = all(np.all(np.isfinite(x)) for x in (h, q, v, a, u)) and np.all(h > 0)
    if not finite:
        return ReferenceSolution(
            False, status, "IPOPT returned non-finite or non-positive values",
            float("nan"), np.full(h.shape, np.nan), N, nan, nan, nan, nan, float("nan"),
            iterations, build_time, time.perf_counter() - start,
        )  # fmt: skip
    dt = np.repeat(h / N, N)
    breakpoints = np.concatenate([[0.0], np.cumsum(dt)])
    coefficients = np.stack([q[:, :-1], v[:, :-1], a[:, :-1] / 2, u / 6])  # (4, dof, K)
    trajectory = PiecewisePolynomial(breakpoints, coefficients.transpose(2, 0, 1))
    # continuity: each piece's end state against the next node, relative to the limits
    ends = [trajectory.evaluate(breakpoints[1:], k).T for k in range(3)]
    scale = (1.0, limits.velocity[:, None], limits.acceleration[:, None])
    defect = max(
        float(np.max(np.abs(end - node[:, 1:]) / s))
        for end, node, s in zip(ends, nodes, scale, strict=True)
    )
    ratios = {
        order: trajectory.peak_abs(order) / lim
        for order, lim in ((1, limits.velocity), (2, limits.acceleration), (3, limits.jerk))
    }
    lower, upper = limits.position[:, 0], limits.position[:, 1]
    middle, half = (upper + lower) / 2.0, (upper - lower) / 2.0
    q_min, q_max = trajectory.value_range(0)
    position = np.maximum(np.abs(q_min - middle), np.abs(q_max - middle)) / half
    worst = max(float(np.max(position)), *(float(np.max(r)) for r in ratios.values()))
    success = converged
    message = "converged; limits verified exactly on every piece, pieces continuous"
    if not converged:
        message = f"IPOPT did not converge ({status})"
    elif worst > 1.0 + _LIMIT_TOLERANCE:
        success, status = False, "Limit_Violation"
        message = f"independent check: peak/limit ratio {worst:.9f} > 1"
    elif defect > _DEFECT_TOLERANCE:
        success, status = False, "Continuity_Defect"
        message = f"independent check: pieces jump by {defect:.3g} (relative) > {_DEFECT_TOLERANCE}"
    return ReferenceSolution(
        success=success,
        status=status,
        message=message,
        total_time_s=float(np.sum(h)),
        durations_s=h.copy(),
        intervals_per_segment=N,
        peak_position_ratio=position,
        peak_velocity_ratio=ratios[1],
        peak_acceleration_ratio=ratios[2],
        peak_jerk_ratio=ratios[3],
        max_defect=defect,
        iterations=iterations,
        build_time_s=build_time,
        solve_time_s=time.perf_counter() - start,
        trajectory=trajectory,
    )
