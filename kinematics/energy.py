"""Energy metrics of a joint trajectory — the one place where they are defined.

The optimiser's energy objective is the torque-squared proxy

.. math:: E = \\int_0^T \\sum_j \\tau_j(t)^2 \\, dt \\quad [\\mathrm{N^2\\,m^2\\,s}]

with τ from :func:`kinematics.dynamics.rne`. Integrals are evaluated by
Gauss–Legendre quadrature on every trajectory segment (between consecutive
breakpoints, where the trajectory is smooth), so a piecewise-polynomial
trajectory of degree ≤ 5 gives a smooth integrand per segment and the rule
converges fast. :func:`gauss_legendre` returns the reference nodes/weights on
[0, 1]; the optimiser places its collocation of the same integral on these nodes.

A trajectory is anything with

* ``breakpoints`` — ndarray (n_seg + 1,), s, increasing, first and last are 0 and T;
* ``evaluate(t, derivative)`` — ndarray (len(t), n_joints) of q (rad), q̇ (rad/s)
  or q̈ (rad/s²) for ``derivative`` 0, 1, 2;
* optionally ``evaluate_many(t, derivatives)`` — the same arrays for several orders at
  once (a piecewise polynomial shares its piece lookup), used when present.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from ._root_finding import (
    _ROUND_OFF,
    _illinois_steps,
    _lockstep,
    _on_column,
    _roots,
    _run,
)
from ._root_finding import ROOT_TOLERANCE_S as ROOT_TOLERANCE_S  # the pass's promise, s
from ._validation import as_finite_array
from .dynamics import rne

__all__ = [
    "EnergyMetrics",
    "EvaluableTrajectory",
    "TorquePeaks",
    "energy_metrics",
    "gauss_legendre",
    "segment_quadrature",
    "torque_squared_integral",
]

#: Sampling period of the dense grid on which peak torques are taken, s.
PEAK_SAMPLE_PERIOD_S = 2e-3


class EvaluableTrajectory(Protocol):
    """What :func:`energy_metrics` needs from a trajectory (duck-typed)."""

    breakpoints: np.ndarray

    def evaluate(self, t: np.ndarray, derivative: int) -> np.ndarray: ...


def gauss_legendre(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss–Legendre rule with ``n`` nodes mapped to the unit interval.

    .. math:: \\int_0^1 f(x)\\,dx \\approx \\sum_{i=1}^n w_i f(x_i)

    exact for polynomials of degree ≤ 2n − 1.

    Parameters
    ----------
    n : int
        Number of nodes, ≥ 1.

    Returns
    -------
    nodes : ndarray, shape (n,)
        Increasing, in the open interval (0, 1).
    weights : ndarray, shape (n,)
        Positive, summing to 1.
    """
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"number of Gauss-Legendre nodes must be an integer >= 1, got {n!r}")
    x, w = _gauss_legendre_unit(int(n))
    return x.copy(), w.copy()


def _check_breakpoints(breakpoints) -> np.ndarray:
    b = as_finite_array(breakpoints, "breakpoints")
    if b.ndim != 1 or b.shape[0] < 2:
        raise ValueError(f"breakpoints must be a 1-D array of >= 2 times, got shape {b.shape}")
    steps = np.diff(b)
    if np.any(steps <= 0.0):
        k = int(np.argmax(steps <= 0.0))
        raise ValueError(
            f"breakpoints must be strictly increasing: segment {k} runs from "
            f"{b[k]} s to {b[k + 1]} s"
        )
    return b


def segment_quadrature(breakpoints, nodes_per_segment: int = 16) -> tuple[np.ndarray, np.ndarray]:
    """Gauss–Legendre nodes and weights (in seconds) on every segment.

    Segment ``k`` = [t_k, t_{k+1}], h_k = t_{k+1} − t_k gets nodes t_k + h_k x_i and
    weights h_k w_i with (x, w) from :func:`gauss_legendre`.

    Parameters
    ----------
    breakpoints : array_like, shape (n_seg + 1,)
        Strictly increasing segment boundaries, s.
    nodes_per_segment : int

    Returns
    -------
    times : ndarray, shape (n_seg * nodes_per_segment,)
        s, segment-major order.
    weights : ndarray, shape (n_seg * nodes_per_segment,)
        s; they sum to the duration.
    """
    b = _check_breakpoints(breakpoints)
    x, w = gauss_legendre(nodes_per_segment)
    h = np.diff(b)
    times = b[:-1, None] + h[:, None] * x[None, :]
    return times.ravel(), (h[:, None] * w[None, :]).ravel()


def torque_squared_integral(tau_Nm, weights_s) -> float:
    """Quadrature of the torque-squared proxy from torques at quadrature nodes.

    .. math:: E \\approx \\sum_k W_k \\sum_j \\tau_j(t_k)^2

    Parameters
    ----------
    tau_Nm : array_like, shape (K, n_joints)
        Joint torques at the nodes returned by :func:`segment_quadrature`, N·m.
    weights_s : array_like, shape (K,)
        The matching weights, s.

    Returns
    -------
    float
        N²·m²·s.
    """
    tau = as_finite_array(tau_Nm, "tau_Nm")
    w = as_finite_array(weights_s, "weights_s")
    if tau.ndim != 2 or w.shape != (tau.shape[0],):
        raise ValueError(
            f"tau_Nm must be (K, n_joints) and weights_s (K,), got {tau.shape} and {w.shape}"
        )
    return float(w @ np.sum(tau * tau, axis=1))


@functools.lru_cache(maxsize=32)
def _gauss_legendre_unit(n: int) -> tuple[np.ndarray, np.ndarray]:
    x, w = np.polynomial.legendre.leggauss(n)
    x, w = (x + 1.0) / 2.0, w / 2.0
    x.setflags(write=False)
    w.setflags(write=False)
    return x, w


@dataclass(frozen=True)
class TorquePeaks:
    """Local maxima of |τⱼ(t)| along a trajectory, refined between the samples.

    Attributes
    ----------
    time_s : ndarray, shape (K,)
        Where each local maximum is, s.
    joint : ndarray of int, shape (K,)
        Which joint (0-based).
    abs_torque_Nm : ndarray, shape (K,)
        |τ| there, N·m.
    """

    time_s: np.ndarray
    joint: np.ndarray
    abs_torque_Nm: np.ndarray


@dataclass(frozen=True)
class EnergyMetrics:
    """Energy and torque figures of one trajectory on one robot.

    Attributes
    ----------
    torque_squared_N2m2s : float
        :math:`\\int_0^T \\sum_j \\tau_j^2\\,dt` with the exact (sign) friction model.
    mechanical_work_J : float
        :math:`\\int_0^T \\sum_j |\\tau_j \\dot q_j|\\,dt` (no regeneration).
    peak_torque_Nm : ndarray, shape (n_joints,)
        max |τ_j| over the trajectory: a dense grid (≤ 2 ms spacing, segment ends, the
        quadrature nodes, both sides of every velocity reversal) with every local
        maximum near the top refined by parabolic steps (see :func:`energy_metrics`).
    peak_torque_ratio : ndarray, shape (n_joints,)
        ``peak_torque_Nm / robot.limits.torque`` (NaN where the robot has no torque
        limits).
    duration_s : float
    torque_peaks : TorquePeaks
        The refined local maxima (the largest per joint gives ``peak_torque_Nm``; the
        others are where a torque limit can bind).
    """

    torque_squared_N2m2s: float
    mechanical_work_J: float
    peak_torque_Nm: np.ndarray
    peak_torque_ratio: np.ndarray
    duration_s: float
    torque_peaks: TorquePeaks | None = None

    def to_dict(self) -> dict[str, float]:
        """Flat dict of floats; per-joint arrays become ``..._j1`` … ``..._jn`` keys."""
        out: dict[str, float] = {
            "torque_squared_N2m2s": self.torque_squared_N2m2s,
            "mechanical_work_J": self.mechanical_work_J,
            "duration_s": self.duration_s,
        }
        for name in ("peak_torque_Nm", "peak_torque_ratio"):
            for j, value in enumerate(getattr(self, name), start=1):
                out[f"{name}_j{j}"] = float(value)
        return out


def _evaluate(trajectory: Any, t: np.ndarray, n: int, orders=(0, 1, 2)):
    many = getattr(trajectory, "evaluate_many", None)  # optional: one piece lookup
    values = many(t, orders) if many is not None else [trajectory.evaluate(t, o) for o in orders]
    states = []
    for order, value in zip(orders, values, strict=True):
        value = np.asarray(value, dtype=float)
        if value.shape != (t.shape[0], n):
            raise ValueError(
                f"trajectory.evaluate(t, {order}) must return shape ({t.shape[0]}, {n}), "
                f"got {value.shape}"
            )
        if not np.all(np.isfinite(value)):
            raise ValueError(f"trajectory.evaluate(t, {order}) returned a non-finite value")
        states.append(value)
    return states


def _brackets(segment, values):
    """(grid index k, column) of every strict sign change of ``values`` (grid × column)
    between grid points k and k + 1 of the same segment (never across a breakpoint)."""
    same = segment[1:] == segment[:-1]
    return np.nonzero((values[1:] * values[:-1] < 0.0) & same[:, None])


def _per_joint(t, values, joint, roots, *, run_ends_only: bool = False) -> list[np.ndarray]:
    """Per column: the exact zeros of ``values`` on the grid ``t`` and the refined roots.

    With ``run_ends_only``, a zero whose two grid neighbours are zeros too is dropped:
    a run of exact zeros (a joint at rest, q̇ ≡ 0) keeps only its ends, since an
    integrand with that factor vanishes identically in between (splitting it at every
    grid point would only multiply the quadrature nodes, e.g. 28 k instead of 1 k).
    """
    zero = values == 0.0
    if run_ends_only:
        inner = np.zeros_like(zero)
        inner[1:-1] = zero[:-2] & zero[2:]
        zero &= ~inner
    return [np.concatenate([t[zero[:, j]], roots[joint == j]]) for j in range(values.shape[1])]


def _gauss_on_cuts(cuts: np.ndarray, nodes_per_segment: int):
    """Gauss–Legendre nodes and weights (s) on every interval between sorted ``cuts``."""
    gauss_legendre(nodes_per_segment)  # checks the count
    x, w = _gauss_legendre_unit(int(nodes_per_segment))
    h = np.diff(cuts)
    keep = h > 0.0
    times = (cuts[:-1, None] + h[:, None] * x[None, :])[keep].ravel()
    return times, (h[:, None] * w[None, :])[keep].ravel()


def _dense_grid(b: np.ndarray):
    """Uniform grid on every segment (spacing ≤ PEAK_SAMPLE_PERIOD_S, both ends).

    Segment k gets m_k = max(2, ⌈h_k / PEAK_SAMPLE_PERIOD_S⌉ + 1) points, the floats of
    ``np.linspace(b[k], b[k + 1], m_k)`` (i·step + b[k], step = h_k/(m_k − 1), the last
    point b[k + 1]), for all segments at once.
    """
    h = np.diff(b)
    m = np.maximum(2, np.ceil(h / PEAK_SAMPLE_PERIOD_S).astype(int) + 1)
    step = h / (m - 1)
    segment = np.repeat(np.arange(h.size), m)
    first = np.cumsum(m) - m
    grid = (np.arange(segment.size) - first[segment]).astype(float) * step[segment]
    grid += b[:-1][segment]
    grid[first + m - 1] = b[1:]
    return grid, segment


def _parabola_vertex(centre, d_left, d_right, left, mid, right, lo, hi):
    """Abscissa of the vertex of the parabola through three points, clipped to [lo, hi]."""
    num = d_right**2 * (mid - left) - d_left**2 * (mid - right)
    den = d_right * (mid - left) + d_left * (mid - right)
    safe = np.where(den != 0.0, den, 1.0)
    return np.clip(centre + np.where(den != 0.0, 0.5 * num / safe, 0.0), lo, hi)


def _refined_torque_maxima(t, abs_tau, near):
    """Refine the grid local maxima of |τⱼ| (at least ``near[j]``) by two parabolic steps.

    ``t`` sorted (K,), ``abs_tau`` (K, n). Each candidate's vertex is first taken
    through the candidate and its grid neighbours, then through that vertex ± 10 µs
    (clipped to the neighbours' bracket); the largest value seen is kept, so the result
    never exceeds the true local maximum and, on a smooth |τ|, reaches it to round-off
    (the first vertex is off by O(Δt²), the second by O(Δt⁴)). At a jump (Coulomb
    friction) the steps close in on the jump from the larger side.

    A generator for :func:`_lockstep`: it yields its two rounds of times, is sent
    (q̇, τ) there for each, and returns the :class:`TorquePeaks`.
    """
    a = abs_tau
    last = t.size - 1
    is_max = np.ones_like(a, dtype=bool)
    is_max[1:] &= a[1:] >= a[:-1]
    is_max[:-1] &= a[:-1] >= a[1:]
    idx, joint = np.nonzero(is_max & (a >= near[None, :]))
    best_t, best_a = t[idx], a[idx, joint]
    lo, hi = t[np.maximum(idx - 1, 0)], t[np.minimum(idx + 1, last)]
    if idx.size == 0:
        return TorquePeaks(best_t, joint, best_a)
    vertex = _parabola_vertex(
        best_t, best_t - lo, hi - best_t,
        a[np.maximum(idx - 1, 0), joint], best_a, a[np.minimum(idx + 1, last), joint], lo, hi,
    )  # fmt: skip
    delta = np.minimum(1e-5, 0.25 * (hi - lo))
    centre = np.clip(vertex, lo + delta, hi - delta)
    probe = np.concatenate([vertex, centre - delta, centre, centre + delta])
    _, tau = yield probe
    values = np.abs(tau[np.arange(probe.size), np.tile(joint, 4)]).reshape(4, -1)
    second = _parabola_vertex(centre, delta, delta, values[1], values[2], values[3], lo, hi)
    probe = np.concatenate([probe.reshape(4, -1), second[None, :]])
    _, tau = yield second
    values = np.concatenate([values, np.abs(tau[np.arange(second.size), joint])[None, :]])
    pick = np.argmax(values, axis=0)
    cols = np.arange(idx.size)
    better = values[pick, cols] > best_a
    best_t = np.where(better, probe[pick, cols], best_t)
    best_a = np.maximum(best_a, values[pick, cols])
    return TorquePeaks(best_t, joint, best_a)


def _without_noise(values: np.ndarray) -> np.ndarray:
    """Kink-function samples (K, m) with every |value| ≤ ``_ROUND_OFF`` × the largest of
    all columns set to exactly 0.

    A column at that level is round-off, and so are its sign changes (e.g. the RB08A3's
    τ₆ along a path at fixed tool orientation: link 6 does not turn and the model has no
    armature or friction, so |τ₆| ~ 1e-17 N·m changes sign at every other sample).
    Bracketed and split at, they made the pieces depend on that noise (1 273 pieces
    instead of 226 on ``contour12``, each refined and given its nodes), while the
    integrals they split change by less than ``_ROUND_OFF`` relative. Exact zeros are
    not brackets; a run of them adds only its ends as cuts (:func:`_per_joint`), an
    isolated one is a cut itself (within |f|/|f′| of the root).
    """
    scale = np.max(np.abs(values), initial=0.0)
    return np.where(np.abs(values) <= _ROUND_OFF * scale, 0.0, values)


def _power(qd, tau):
    """Joint powers τⱼ q̇ⱼ, W (the kink functions of the mechanical work)."""
    return tau * qd


@dataclass(frozen=True)
class _Rule:
    """One Gauss–Legendre rule on the kink-split pieces, with the states at its nodes."""

    weights_s: np.ndarray
    qd: np.ndarray
    tau: np.ndarray


@dataclass(frozen=True)
class _Pass:
    """What one pass over a trajectory found (see :func:`_analysis`)."""

    metrics: EnergyMetrics
    cuts: np.ndarray  # breakpoints and every kink (q̇ⱼ, τⱼq̇ⱼ, the extra columns), s
    rules: dict  # nodes per piece -> _Rule on ``cuts``
    state: Any  # t -> (q̇, τ), for further rules


def _analysis(
    trajectory, robot, *, friction: bool, torque_limits_Nm, nodes_per_segment: int,
    kink_columns=None, rules=(),
) -> _Pass:  # fmt: skip
    """The one pass behind :func:`energy_metrics` and :func:`kinematics.energy_values`.

    It evaluates the trajectory on the dense grid (2 ms), finds every zero of q̇ⱼ (no
    dynamics), and then calls the dynamics four times in all: (1) the dense grid, the
    quadrature nodes of E and both sides of every velocity reversal; (2, 3) the two
    rounds that refine the torque maxima and every root of τⱼ q̇ⱼ and of the columns of
    ``kink_columns(q̇, τ)`` (K, m), together (:func:`_roots`); (4) the work nodes that the
    E nodes do not cover and the nodes of every rule in ``rules`` (nodes per piece) on
    the pieces between the breakpoints and all those roots. The roots of the extra
    columns are bracketed on the dense grid and both sides of every velocity reversal,
    so no bracket straddles a Coulomb jump (a sign change across the jump itself is the
    reversal). A refinement that needs more than two rounds adds rounds.
    """
    n = robot.n_joints
    b = _check_breakpoints(trajectory.breakpoints)
    limits = robot.limits.torque if torque_limits_Nm is None else torque_limits_Nm
    if limits is not None:
        limits = as_finite_array(limits, "torque_limits_Nm", last_dims=(n,))

    def state(t):  # q̇ and τ of every joint at t
        q, qd, qdd = _evaluate(trajectory, t, n)
        return qd, rne(robot, q, qd, qdd, friction=friction)

    # -- the states: dense grid, then every zero of q̇ⱼ (no dynamics needed) --
    t_dense, seg_dense = _dense_grid(b)
    q_dense, qd_dense, qdd_dense = _evaluate(trajectory, t_dense, n)
    k_vel, j_vel = _brackets(seg_dense, qd_dense)
    # Illinois steps on q̇ alone (cheap rounds without dynamics). Near a rest-to-rest
    # end q̇ is round-off and its "zeros" there depend on the root finder: keep this one.
    t_vel = np.empty(0)
    if k_vel.size:
        t_vel = _run(
            _illinois_steps(t_dense[k_vel], t_dense[k_vel + 1], qd_dense[k_vel, j_vel],
                            qd_dense[k_vel + 1, j_vel]),
            lambda t: _evaluate(trajectory, t, n, (1,))[0][np.arange(t.size), j_vel],
        )  # fmt: skip
    cuts, reversals = b, np.empty(0)
    if friction and _has_coulomb(robot):
        reversals = np.unique(np.concatenate(_per_joint(t_dense, qd_dense, j_vel, t_vel)))
        cuts = np.unique(np.concatenate([b, reversals]))
    times, weights = _gauss_on_cuts(cuts, nodes_per_segment)
    sides = np.clip(np.concatenate([reversals - 1e-9, reversals + 1e-9]), b[0], b[-1])

    # -- one dynamics evaluation: dense grid, quadrature nodes, both sides of reversals --
    q, qd, qdd = _evaluate(trajectory, np.concatenate([times, sides]), n)
    tau = rne(robot, np.concatenate([q_dense, q]), np.concatenate([qd_dense, qd]),
              np.concatenate([qdd_dense, qdd]), friction=friction)  # fmt: skip
    tau_dense = tau[: t_dense.size]
    tau_nodes, qd_nodes = tau[t_dense.size : t_dense.size + times.size], qd[: times.size]
    energy = torque_squared_integral(tau_nodes, weights)

    # -- peaks: dense grid ∪ quadrature nodes ∪ both sides of every reversal, refined --
    t_all = np.concatenate([t_dense, times, sides])
    order = np.argsort(t_all, kind="stable")
    abs_tau = np.abs(tau)[order]
    sampled = np.max(abs_tau, axis=0)
    near = 0.99 * (sampled if limits is None else np.minimum(sampled, limits))
    tasks = [_refined_torque_maxima(t_all[order], abs_tau, near)]

    # -- power roots, the kinks of |τⱼ q̇ⱼ|. In a bracket exactly one factor changes
    # -- sign; where it is q̇ⱼ, the root is the zero of q̇ⱼ found above (with Coulomb
    # -- friction a reversal, where a root search on the product would crawl) --
    power = _without_noise(_power(qd_dense, tau_dense))
    k_pow, j_pow = _brackets(seg_dense, power)
    at_velocity = qd_dense[k_pow, j_pow] * qd_dense[k_pow + 1, j_pow] < 0.0
    roots_pow = np.empty(k_pow.size)
    found = np.searchsorted(k_vel * n + j_vel, k_pow[at_velocity] * n + j_pow[at_velocity])
    roots_pow[at_velocity] = t_vel[found]
    k, j = k_pow[~at_velocity], j_pow[~at_velocity]
    floor = _ROUND_OFF * np.max(np.abs(power), axis=0, initial=0.0)
    tasks.append(_on_column(
        _roots(t_dense[k], t_dense[k + 1], power[k, j], power[k + 1, j], floor[j]), _power, j
    ))  # fmt: skip

    # -- the extra kink functions, bracketed on the dense grid and the reversal sides --
    if kink_columns is not None:
        t_aug = np.concatenate([t_dense, sides])
        order = np.argsort(t_aug, kind="stable")
        t_aug = t_aug[order]
        seg_aug = np.clip(np.searchsorted(b, t_aug, side="right") - 1, 0, b.size - 2)
        seg_aug[order < t_dense.size] = seg_dense[order[order < t_dense.size]]
        extra = kink_columns(
            np.concatenate([qd_dense, qd[times.size :]]),
            np.concatenate([tau_dense, tau[t_dense.size + times.size :]]),
        )
        extra = _without_noise(extra[order])
        k_x, j_x = _brackets(seg_aug, extra)
        # a bracket from one reversal's left side to its right side: the jump is the root
        r = order - t_dense.size  # index into sides, < 0 for the grid
        n_rev = reversals.size
        jump = (r[k_x] >= 0) & (r[k_x] < n_rev) & (r[k_x + 1] == r[k_x] + n_rev)
        roots_x = np.empty(k_x.size)
        roots_x[jump] = reversals[r[k_x[jump]]]
        k, j = k_x[~jump], j_x[~jump]
        floor = _ROUND_OFF * np.max(np.abs(extra), axis=0, initial=0.0)
        tasks.append(_on_column(
            _roots(t_aug[k], t_aug[k + 1], extra[k, j], extra[k + 1, j], floor[j]),
            kink_columns, j,
        ))  # fmt: skip
    peaks, torque_roots, *extra_roots = _lockstep(state, tasks)
    roots_pow[~at_velocity] = torque_roots
    peak = sampled.copy()
    np.maximum.at(peak, peaks.joint, peaks.abs_torque_Nm)

    # -- mechanical work, split at every kink of |τⱼ q̇ⱼ|: per joint its own pieces --
    power_roots = _per_joint(t_dense, power, j_pow, roots_pow, run_ends_only=True)
    node_t, node_w, node_j = [], [], []
    for j in range(n):
        t_j, w_j = _gauss_on_cuts(np.unique(np.concatenate([cuts, power_roots[j]])),
                                  nodes_per_segment)  # fmt: skip
        node_t.append(t_j)
        node_w.append(w_j)
        node_j.append(np.full(t_j.size, j))
    t_work, w_work, j_work = (np.concatenate(a) for a in (node_t, node_w, node_j))
    # a piece that no power root splits is a piece of the energy quadrature: its nodes
    # are the same floats, whose τ and q̇ are known; only the split pieces need dynamics
    pos = np.minimum(np.searchsorted(times, t_work), times.size - 1)
    unknown = np.nonzero(times[pos] != t_work)[0]
    tau_w, qd_w = tau_nodes[pos, j_work], qd_nodes[pos, j_work]

    # -- the finer pieces for ``rules``: breakpoints, q̇ⱼ zeros, power and extra roots --
    fine = b
    if rules:
        kinks = [*_per_joint(t_dense, qd_dense, j_vel, t_vel, run_ends_only=True), *power_roots]
        if kink_columns is not None:
            roots_x[~jump] = extra_roots[0]
            kinks += _per_joint(t_aug, extra, j_x, roots_x, run_ends_only=True)
        fine = np.unique(np.concatenate([b, *kinks]))
    rule_nodes = {m: _gauss_on_cuts(fine, m) for m in rules}

    # -- one dynamics evaluation for the work nodes left and every rule's nodes (a work
    # -- piece that is also a rule's piece has the same node floats: evaluated once) --
    rule_states = {}
    final = [t_work[unknown], *(t for t, _ in rule_nodes.values())]
    if sum(t.size for t in final):
        distinct, inverse = np.unique(np.concatenate(final), return_inverse=True)
        qd_f, tau_f = state(distinct)
        qd_f, tau_f = qd_f[inverse], tau_f[inverse]
        u = unknown.size
        tau_w[unknown] = tau_f[np.arange(u), j_work[unknown]]
        qd_w[unknown] = qd_f[np.arange(u), j_work[unknown]]
        start = u
        for m, (t_m, w_m) in rule_nodes.items():
            rows = slice(start, start + t_m.size)
            rule_states[m] = _Rule(w_m, qd_f[rows], tau_f[rows])
            start += t_m.size
    work = float(w_work @ np.abs(tau_w * qd_w))

    for array in (peak, peaks.time_s, peaks.joint, peaks.abs_torque_Nm):
        array.setflags(write=False)
    ratio = np.full(n, np.nan) if limits is None else peak / limits
    ratio.setflags(write=False)
    metrics = EnergyMetrics(
        torque_squared_N2m2s=energy,
        mechanical_work_J=work,
        peak_torque_Nm=peak,
        peak_torque_ratio=ratio,
        duration_s=float(b[-1] - b[0]),
        torque_peaks=peaks,
    )
    return _Pass(metrics, fine, rule_states, state)


def energy_metrics(
    trajectory: EvaluableTrajectory,
    robot,
    *,
    nodes_per_segment: int = 16,
    friction: bool = True,
    torque_limits_Nm=None,
) -> EnergyMetrics:
    """Torque-squared energy, mechanical work and peak torques of a trajectory.

    Parameters
    ----------
    trajectory : EvaluableTrajectory
        ``.breakpoints`` (n_seg + 1,) in s and ``.evaluate(t, derivative)``; see the
        module docstring.
    robot : Robot
        Model with dynamics.
    nodes_per_segment : int
        Gauss–Legendre nodes per smooth piece (16 integrate a degree-31 polynomial
        exactly).
    friction : bool
        Include the model's friction in τ: the exact model, Coulomb torque T_c·sign(q̇),
        not the tanh surrogate that the optimiser differentiates.
    torque_limits_Nm : array_like, shape (n_joints,), optional
        The limits of ``peak_torque_ratio`` (default ``robot.limits.torque``; pass the
        limits a study really uses when they differ from the model's).

    Returns
    -------
    EnergyMetrics

    Notes
    -----
    * :math:`E = \\int\\sum_j\\tau_j^2\\,dt`. The integrand is smooth between the
      breakpoints except where Coulomb friction jumps, at the zeros of each q̇ⱼ. These
      zeros are located on the dense grid below and refined to ``ROOT_TOLERANCE_S``
      (1e-10 s, checked by a sign change, :func:`_roots`); with Coulomb friction every
      segment is split there and each smooth piece gets ``nodes_per_segment``
      Gauss–Legendre nodes, so the rule converges as for a smooth integrand (without
      the split it stalls near 1e-3 relative).
    * :math:`W = \\int\\sum_j|\\tau_j\\dot q_j|\\,dt`: the integrand also has kinks
      where a joint power changes sign; they are found the same way and split likewise
      (two sign changes closer than the grid spacing are not split; their contribution
      is O(h³)). Where the sign change is q̇ⱼ's, the root is the zero of q̇ⱼ (found on
      the trajectory alone, no dynamics); a joint at rest (q̇ⱼ ≡ 0 on the grid) adds no
      split inside its rest, nor does a joint power at round-off (≤ 1e-13 of the
      largest joint power on the grid, :func:`_without_noise`).
    * Peaks: |τ_j| on a dense grid, uniform per segment with spacing h ≤ 2 ms and both
      segment ends, plus the quadrature nodes and both sides (± 1 ns) of every velocity
      reversal; then every local maximum within 1 % of the joint's sampled peak or of
      its torque limit is refined by two parabolic steps (:class:`TorquePeaks`). Two
      maxima closer than one grid step count as one.
    * Cost: four :func:`~kinematics.dynamics.rne` calls in all (see :func:`_analysis`,
      which :func:`kinematics.energy_metrics_and_values` shares with the exact energy
      models).
    """
    return _analysis(
        trajectory, robot, friction=friction, torque_limits_Nm=torque_limits_Nm,
        nodes_per_segment=nodes_per_segment,
    ).metrics  # fmt: skip


def _has_coulomb(robot) -> bool:
    """Whether the model's friction has Coulomb terms (τ jumps where q̇ changes sign)."""
    dyn = getattr(robot, "dynamics", None)
    if dyn is None:
        return False
    return bool(np.any(dyn.coulomb_positive_Nm != 0.0) or np.any(dyn.coulomb_negative_Nm != 0.0))
