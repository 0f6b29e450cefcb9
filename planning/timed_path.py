"""A joint path timed by a piecewise-polynomial time law s(t): a joint trajectory of time.

The time law has a path jerk linear in t on each piece, from :math:`j_k` at its start to
:math:`j_k^e` at its end (constant, :math:`j_k^e = j_k`, in the law of Constantinescu &
Croft 2000): on piece k, :math:`t \\in [t_k, t_{k+1}]`, :math:`h_k = t_{k+1} - t_k`,
:math:`\\tau = t - t_k`, :math:`\\sigma_k = (j_k^e - j_k)/h_k` (the path snap),

.. math::

    s(t) = s_k + v_k \\tau + a_k \\tau^2/2 + j_k \\tau^3/6 + \\sigma_k \\tau^4/24,

so :math:`\\dot s` and :math:`\\ddot s` are continuous and :math:`\\dddot s` may jump at the
knots. The joint motion follows by the chain rule (:func:`planning.joint_motion`):
:math:`\\dot q = q'\\dot s`, :math:`\\ddot q = q''\\dot s^2 + q'\\ddot s`,
:math:`\\dddot q = q'''\\dot s^3 + 3q''\\dot s\\ddot s + q'\\dddot s`, with q and its
s-derivatives exact on the IK branch of the :class:`planning.JointPath`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .joint_path import JointMotion, JointPath, chain_rule_order, joint_motion

__all__ = ["TimeLaw", "TimedJointPath", "piece_law"]


def piece_law(v0, a0, jerk, snap, t):
    """(s − s_k, ṡ, s̈, s⃛) at time ``t`` into a piece of the law (module docstring) that
    starts at ṡ = ``v0``, s̈ = ``a0`` with jerk ``jerk`` and snap d⁴s/dt⁴ ``snap`` (None:
    a constant jerk), SI units, by Horner's rule. Arithmetic only, so the one formula of
    the law for numpy arrays (:class:`TimeLaw`) and CasADi expressions (the path NLP's
    rows) alike."""
    if snap is None:
        return (t * (v0 + t * (a0 / 2 + t * jerk / 6)), v0 + t * (a0 + t * jerk / 2),
                a0 + t * jerk, jerk)  # fmt: skip
    return (t * (v0 + t * (a0 / 2 + t * (jerk / 6 + t * snap / 24))),
            v0 + t * (a0 + t * (jerk / 2 + t * snap / 6)), a0 + t * (jerk + t * snap / 2),
            jerk + t * snap)  # fmt: skip


@dataclass(frozen=True, eq=False)
class TimeLaw:
    """s(t) with a jerk linear in t on each piece (module docstring); SI units (m, s).

    Attributes
    ----------
    breakpoints : ndarray (N + 1,)
        Knot times t_k, s, from 0, strictly increasing.
    s_m, v_m_s, a_m_s2 : ndarray (N + 1,)
        s, ṡ, s̈ at the knots (the start values of each piece).
    jerk_m_s3 : ndarray (N,)
        s⃛ at the start of each piece.
    length_m : float
        s is clipped to [0, length_m] (the law reaches it to the solver's tolerance).
    end_jerk_m_s3 : ndarray (N,), optional
        s⃛ at the end of each piece; None (default): ``jerk_m_s3``, a constant jerk.
    """

    breakpoints: np.ndarray
    s_m: np.ndarray
    v_m_s: np.ndarray
    a_m_s2: np.ndarray
    jerk_m_s3: np.ndarray
    length_m: float
    end_jerk_m_s3: np.ndarray | None = None

    def __post_init__(self) -> None:
        b = np.asarray(self.breakpoints, float)
        n = b.size - 1
        arrays = (self.s_m, self.v_m_s, self.a_m_s2)
        if (
            n < 1
            or any(np.shape(x) != (n + 1,) for x in arrays)
            or np.shape(self.jerk_m_s3) != (n,)
            or np.shape(self.end_jerks) != (n,)
        ):
            raise ValueError("TimeLaw needs N + 1 knot times, s, ṡ, s̈ and N (end) jerks")
        if not all(np.all(np.isfinite(x)) for x in (b, *arrays, self.jerk_m_s3, self.end_jerks)):
            raise ValueError("TimeLaw values must be finite")
        if b[0] != 0.0 or np.any(np.diff(b) <= 0):
            raise ValueError("TimeLaw breakpoints must start at 0 and increase strictly")

    @property
    def end_jerks(self) -> np.ndarray:
        """s⃛ at the end of each piece (N,), m/s³."""
        return self.jerk_m_s3 if self.end_jerk_m_s3 is None else self.end_jerk_m_s3

    @property
    def snaps(self) -> np.ndarray:
        """d⁴s/dt⁴ on each piece (N,), m/s⁴: (end jerk − start jerk) / duration."""
        return (self.end_jerks - self.jerk_m_s3) / self.durations

    @property
    def duration(self) -> float:
        return float(self.breakpoints[-1])

    @property
    def durations(self) -> np.ndarray:
        return np.diff(self.breakpoints)

    def slowed(self, factor: float) -> TimeLaw:
        """The same path motion at a ``factor`` times slower clock, s(t/factor): knot times
        × factor, ṡ / factor, s̈ / factor², jerks / factor³."""
        if isinstance(factor, (bool, np.bool_)) or not isinstance(factor, (int, float, np.number)):
            raise TypeError(f"factor must be a number, got {factor!r}")
        k = float(factor)
        if not (np.isfinite(k) and k > 0):
            raise ValueError(f"factor must be a finite number > 0, got {factor!r}")
        end = None if self.end_jerk_m_s3 is None else self.end_jerk_m_s3 / k**3
        return TimeLaw(self.breakpoints * k, self.s_m.copy(), self.v_m_s / k, self.a_m_s2 / k**2,
                       self.jerk_m_s3 / k**3, self.length_m, end)  # fmt: skip

    def time_at(self, s) -> np.ndarray:
        """t(s): the time at which the law reaches path parameters ``s`` (M,): a root of
        the polynomial of the piece that contains them, by Newton's method safeguarded by a
        bracket (a bisection step wherever Newton's would leave it), until s(t) equals s
        to its round-off; ``s`` past a piece's end (the law meets its knots to the
        solver's tolerance) gives the end."""
        s = np.atleast_1d(np.asarray(s, float))
        k = np.clip(np.searchsorted(self.s_m, s, side="right") - 1, 0, self.s_m.size - 2)
        h = self.durations[k]
        v, a, j, s0 = self.v_m_s[k], self.a_m_s2[k], self.jerk_m_s3[k], self.s_m[k]
        snap = self.snaps[k]

        def residual(tau):
            return s0 + piece_law(v, a, j, snap, tau)[0] - s

        tolerance = 4 * np.spacing(np.maximum(np.abs(s), np.abs(s0)))
        guess = h * np.clip((s - s0) / (self.s_m[k + 1] - s0), 0.0, 1.0)
        tau = np.where(residual(h) <= 0, h, np.where(residual(0 * h) >= 0, 0.0, guess))
        lo, hi = np.zeros_like(h), h
        for _ in range(200):  # Newton takes a few; the bracket halves at worst
            r = residual(tau)
            settled = (np.abs(r) <= tolerance) | (tau == h) & (r <= 0) | (tau == 0) & (r >= 0)
            if np.all(settled):
                break
            lo, hi = np.where(r < 0, tau, lo), np.where(r < 0, hi, tau)
            rate = piece_law(v, a, j, snap, tau)[1]
            with np.errstate(divide="ignore", invalid="ignore"):
                step = tau - r / rate
            newton = (rate > 0) & (step > lo) & (step < hi)
            tau = np.where(settled, tau, np.where(newton, step, 0.5 * (lo + hi)))
        return self.breakpoints[k] + tau

    def derivative(self, t, order: int = 0, side: str = "right") -> np.ndarray:
        """d^order s / dt^order at times ``t`` (M,), order 0…3; ``side`` at a knot."""
        return self.derivatives(t, (order,), side)[0]

    def derivatives(self, t, orders=(0, 1, 2, 3), side: str = "right") -> tuple[np.ndarray, ...]:
        """:meth:`derivative` of each order in ``orders`` (each 0…3) at times ``t`` (M,),
        the pieces looked up once (the same bits as one call per order)."""
        for order in orders:
            if isinstance(order, bool) or order not in (0, 1, 2, 3):
                raise ValueError(f"order must be 0, 1, 2 or 3, got {order!r}")
        t = np.clip(np.atleast_1d(np.asarray(t, float)), 0.0, self.duration)
        b = self.breakpoints
        k = np.clip(np.searchsorted(b, t, side=side) - 1, 0, b.size - 2)
        law = piece_law(self.v_m_s[k], self.a_m_s2[k], self.jerk_m_s3[k], self.snaps[k], t - b[k])
        return tuple(np.clip(self.s_m[k] + law[0], 0.0, self.length_m) if order == 0
                     else law[int(order)] for order in orders)  # fmt: skip


@dataclass(frozen=True, eq=False)
class TimedJointPath:
    """q(t) = q(s(t)): a joint trajectory with ``evaluate(t, derivative)``, ``breakpoints``
    and ``duration`` like :class:`planning.PiecewisePolynomial` (derivatives 0…3)."""

    joints: JointPath
    law: TimeLaw

    #: |q'_j| (rad/m) at most this on the whole grid: joint j does not move along the path
    HELD_RAD_M = 1e-12

    def __post_init__(self) -> None:
        # a joint that does not move (e.g. the wrist roll of a tool held pointing down)
        # has q' of round-off size, ±1e-17: its rates are set to exactly 0, else every
        # sample is a velocity reversal to the energy quadrature (800 000 samples, not 15 000)
        held = np.max(np.abs(self.joints.grid.dq_rad_m), axis=0) <= self.HELD_RAD_M
        object.__setattr__(self, "_held", held)

    @property
    def breakpoints(self) -> np.ndarray:
        return self.law.breakpoints

    @property
    def duration(self) -> float:
        return self.law.duration

    @property
    def durations(self) -> np.ndarray:
        return self.law.durations

    @property
    def dof(self) -> int:
        return int(self.joints.grid.q_rad.shape[1])

    def motion(self, t, side: str = "right") -> JointMotion:
        """q, q̇, q̈, q⃛ at times ``t`` (M,) by the chain rule; ``side`` at a knot."""
        t = np.clip(np.atleast_1d(np.asarray(t, float)), 0.0, self.duration)
        law = self.law.derivatives(t, (0, 1, 2, 3), side)
        m = joint_motion(self.joints, t, *law, side=side)
        self._zero_held(m.qd_rad_s, m.qdd_rad_s2, m.qddd_rad_s3)
        return m

    def _zero_held(self, *rates: np.ndarray) -> None:
        """The held joints' rates set to exactly 0, in place (see ``__post_init__``)."""
        if np.any(self._held):
            for r in rates:
                r[:, self._held] = 0.0

    def evaluate_many(self, t, derivatives=(0, 1, 2)) -> tuple[np.ndarray, ...]:
        """The joint derivatives ``derivatives`` (each 0…3) at ``t``, (M, n) each."""
        if 3 not in derivatives and hasattr(self.joints, "derivatives"):
            return self._interpolated(t, derivatives)
        m = self.motion(t)
        table = (m.q_rad, m.qd_rad_s, m.qdd_rad_s2, m.qddd_rad_s3)
        return tuple(table[d] for d in derivatives)

    def _interpolated(self, t, derivatives) -> tuple[np.ndarray, ...]:
        """:meth:`evaluate_many` (orders 0…2) along a :class:`planning.DenseJointPath`:
        the chain rule of :meth:`motion` on the s-derivatives it needs only, the same bits
        (the energy pass's q̇ alone in its root finding, q, q̇, q̈ elsewhere: no q‴, q⃛)."""
        t = np.clip(np.atleast_1d(np.asarray(t, float)), 0.0, self.duration)
        s, v, a = self.law.derivatives(t, (0, 1, 2))
        orders = sorted(set().union(*({0: {0}, 1: {1}, 2: {1, 2}}[d] for d in derivatives)))
        g = dict(zip(orders, self.joints.derivatives(s, orders), strict=True))
        v_, a_ = v[:, None], a[:, None]
        out = tuple(chain_rule_order(g, d, v_, a_) for d in derivatives)
        self._zero_held(*(r for d, r in zip(derivatives, out, strict=True) if d > 0))
        return out

    def evaluate(self, t, derivative: int = 0) -> np.ndarray:
        """d^derivative q / dt^derivative at ``t`` (M,), (M, n), rad/s^k (0…3)."""
        if derivative not in (0, 1, 2, 3):
            raise ValueError(f"derivative must be 0, 1, 2 or 3, got {derivative!r}")
        return self.evaluate_many(t, (derivative,))[0]
