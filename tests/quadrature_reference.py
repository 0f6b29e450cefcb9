"""Independent energy integrals for the tests: Simpson's rule on given smooth pieces.

The pieces (``cuts``: breakpoints and velocity reversals, found by the test itself) are
where τ may jump; inside each, Simpson's rule on ``points`` samples shares nothing with
the Gauss–Legendre quadrature of :mod:`kinematics.energy`.
"""

from __future__ import annotations

import numpy as np
from scipy import integrate


def simpson_on_pieces(
    trajectory, robot, cuts, integrand, points: int = 2001, *, friction: bool = True
) -> float:
    """∫ integrand(q̇, τ) dt with Simpson on ``points`` samples of every piece.

    ``integrand(qd, tau)`` maps (K, n) arrays to (K,). Each piece's end samples are
    nudged 1e-10 of its length inwards, so that a jump at a cut is seen from the piece's
    own side.
    """
    cuts = np.asarray(cuts, dtype=float)
    u = np.linspace(0.0, 1.0, points)
    inside = np.clip(u, 1e-10, 1 - 1e-10)
    t = (cuts[:-1, None] + np.diff(cuts)[:, None] * inside).ravel()
    q, qd, qdd = (trajectory.evaluate(t, d) for d in (0, 1, 2))
    f = integrand(qd, robot.rne(q, qd, qdd, friction=friction))
    return float(integrate.simpson(f.reshape(-1, u.size), x=u, axis=1) @ np.diff(cuts))


def simpson_energy_and_work(trajectory, robot, cuts, points: int = 2001, *, friction=True):
    """(∫Στ² dt, ∫Σ|τq̇| dt) with :func:`simpson_on_pieces`."""
    return (
        simpson_on_pieces(trajectory, robot, cuts, lambda qd, tau: np.sum(tau**2, axis=1),
                          points, friction=friction),
        simpson_on_pieces(trajectory, robot, cuts,
                          lambda qd, tau: np.sum(np.abs(tau * qd), axis=1), points,
                          friction=friction),
    )  # fmt: skip


def sign_changes(trajectory, robot, kinked, t, *, friction: bool = True) -> np.ndarray:
    """Sorted times where some column of ``kinked(q̇, τ)`` changes sign between
    consecutive samples ``t``, each bracket then halved 60 times (to the round-off of t):
    plain bisection on the trajectory and ``robot.rne``, nothing of
    :mod:`kinematics.energy`'s root finder. ``kinked`` maps (K, n) arrays to (K, m);
    a root shared by two columns appears twice."""

    def f(x: np.ndarray) -> np.ndarray:
        q, qd, qdd = (trajectory.evaluate(x, d) for d in (0, 1, 2))
        return kinked(qd, robot.rne(q, qd, qdd, friction=friction))

    v = f(t)
    k, j = np.nonzero(v[:-1] * v[1:] < 0.0)  # strict sign changes (a joint at rest has none)
    lo, hi, sign_lo = t[k], t[k + 1], np.sign(v[k, j])
    rows = np.arange(j.size)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        same = np.sign(f(mid)[rows, j]) == sign_lo
        lo, hi = np.where(same, mid, lo), np.where(same, hi, mid)
    return np.sort(0.5 * (lo + hi))


def power_sign_changes(trajectory, robot, *, friction: bool, samples: int = 20001) -> np.ndarray:
    """Times inside (0, T) where some joint power τ_j q̇_j changes sign: the kinks of
    |τ q̇|, where Simpson's rule would lose its order (:func:`sign_changes` on
    ``samples`` equally spaced times, the breakpoints added)."""
    b = np.asarray(trajectory.breakpoints, dtype=float)
    t = np.union1d(np.linspace(b[0], b[-1], samples), b)
    return np.unique(sign_changes(trajectory, robot, lambda qd, tau: tau * qd, t,
                                  friction=friction))  # fmt: skip
