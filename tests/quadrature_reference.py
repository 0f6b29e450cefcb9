"""Independent energy integrals for the tests: Simpson's rule on given smooth pieces.

The pieces (``cuts``: breakpoints and velocity reversals, found by the test itself) are
where τ may jump; inside each, Simpson's rule on ``points`` samples shares nothing with
the Gauss–Legendre quadrature of :mod:`kinematics.energy`.
"""

from __future__ import annotations

import numpy as np
from scipy import integrate


def simpson_on_pieces(trajectory, robot, cuts, integrand, points: int = 2001) -> float:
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
    f = integrand(qd, robot.rne(q, qd, qdd))
    return float(integrate.simpson(f.reshape(-1, u.size), x=u, axis=1) @ np.diff(cuts))


def simpson_energy_and_work(trajectory, robot, cuts, points: int = 2001):
    """(∫Στ² dt, ∫Σ|τq̇| dt) with :func:`simpson_on_pieces`."""
    return (
        simpson_on_pieces(trajectory, robot, cuts, lambda qd, tau: np.sum(tau**2, axis=1), points),
        simpson_on_pieces(
            trajectory, robot, cuts, lambda qd, tau: np.sum(np.abs(tau * qd), axis=1), points
        ),
    )
