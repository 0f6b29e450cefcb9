"""The symmetric clothoid pair: a G2 corner blend along which ``s`` is the arc length.

Walton & Meek, "G2 blends of linear segments with cubics and Pythagorean-hodograph
quintics", Int. J. Comput. Math. 86(9), 2009, section 2 and references there;
Bertolazzi & Frego, "G1 fitting with clothoids", Math. Meth. Appl. Sci. 38, 2015, for
the Fresnel form. Along a clothoid the curvature is linear in arc length, so line →
clothoid → clothoid → line has continuous position, tangent and curvature.

-------------------------
At the corner point :math:`P` with unit incoming and outgoing directions :math:`u_i,
u_o` the turning angle is :math:`\\theta = \\operatorname{atan2}(|u_i \\times u_o|,
u_i\\cdot u_o) \\in (0, \\pi)`. With :math:`e_1 = u_i` and :math:`e_2` the unit
component of :math:`u_o` normal to :math:`u_i`, the first clothoid of length
:math:`\\ell` starts at :math:`A = P - d\\,u_i` with zero curvature and tangent angle

.. math:: \\varphi(r) = \\frac{\\theta r^2}{2\\ell^2} = \\frac{\\pi}{2}\\Big(\\frac{r}{B}\\Big)^2,
          \\quad B = \\ell\\sqrt{\\pi/\\theta},\\qquad
          p(r) = A + B\\,[C(r/B)\\, e_1 + S(r/B)\\, e_2],

(:math:`C, S` the Fresnel integrals of :func:`scipy.special.fresnel`), so the curvature
:math:`\\kappa = \\theta r/\\ell^2` grows to :math:`\\theta/\\ell` at the midpoint
:math:`M = p(\\ell)`, where the tangent has turned :math:`\\theta/2`. The second
clothoid is the mirror image, run from :math:`M` back to zero curvature at
:math:`E = P + d\\,u_o`. By symmetry :math:`M` lies on the bisector, which fixes

.. math:: d = x_M + y_M \\tan(\\theta/2), \\quad
          x_M = B\\,C(\\sqrt{\\theta/\\pi}),\\; y_M = B\\,S(\\sqrt{\\theta/\\pi}).

Everything scales with :math:`\\ell` at fixed :math:`\\theta`.

Corner error
------------
Along the first clothoid the distance to the incoming line, :math:`y(r)`, grows
monotonically (the tangent never turns more than :math:`\\theta/2 < \\pi/2`) and its
foot stays on the segment; by symmetry the same holds for the outgoing line, so the
largest distance of the blend from the polyline is :math:`y_M`, reached at
:math:`M` (``corner_error_m``). The distance from the corner point to the blend is
:math:`|P - M| = y_M / \\cos(\\theta/2)` (``apex_deviation_m``). ``measure``
chooses which of the two the tolerance bounds (default: the distance from the
polyline).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.special import fresnel


@dataclass(frozen=True)
class _Clothoid:
    """Half of a corner blend: p = anchor + B [C(r/B) g1 + S(r/B) g2], r = r0 + σ u.

    ``anchor`` is the zero-curvature end; the piece runs away from it (σ = +1,
    r0 = 0) or towards it (σ = −1, r0 = ℓ). With ψ(r) = π r²/(2B²):

    .. math:: \\frac{d^k p}{du^k} = \\sigma^k \\frac{d^k p}{dr^k},\\quad
              p_r = t(\\psi),\\; p_{rr} = \\psi_r\\, n(\\psi),\\;
              p_{rrr} = \\psi_{rr}\\, n(\\psi) - \\psi_r^2\\, t(\\psi)

    with :math:`t = \\cos\\psi\\, g_1 + \\sin\\psi\\, g_2`,
    :math:`n = -\\sin\\psi\\, g_1 + \\cos\\psi\\, g_2`, :math:`\\psi_r = \\pi r/B^2`,
    :math:`\\psi_{rr} = \\pi/B^2`.
    """

    anchor: np.ndarray
    g1: np.ndarray
    g2: np.ndarray
    scale_B: float
    r0: float
    sigma: float
    length: float

    def derivative(self, u: np.ndarray, order: int) -> np.ndarray:
        r = self.r0 + self.sigma * u
        B = self.scale_B
        if order == 0:
            S, C = fresnel(r / B)
            return self.anchor + B * (C[:, None] * self.g1 + S[:, None] * self.g2)
        psi = 0.5 * np.pi * (r / B) ** 2
        c, s = np.cos(psi)[:, None], np.sin(psi)[:, None]
        t = c * self.g1 + s * self.g2
        n = -s * self.g1 + c * self.g2
        psi_r = (np.pi * r / B**2)[:, None]
        if order == 1:
            out = t
        elif order == 2:
            out = psi_r * n
        else:
            out = (np.pi / B**2) * n - psi_r**2 * t
        return self.sigma**order * out


@dataclass(frozen=True)
class _ClothoidCorner:
    """Unit-size (ℓ = 1) geometry of the symmetric clothoid pair for angle θ."""

    theta: float
    B: float
    x_mid: float
    y_mid: float
    d: float

    @classmethod
    def of(cls, theta: float) -> _ClothoidCorner:
        B = float(np.sqrt(np.pi / theta))
        S, C = fresnel(1.0 / B)
        x_mid, y_mid = B * float(C), B * float(S)
        return cls(theta, B, x_mid, y_mid, x_mid + y_mid * np.tan(0.5 * theta))

    def error(self, measure: str) -> float:
        """Error per unit size: distance from the polyline, or from the corner point."""
        return self.y_mid if measure == "polyline" else self.y_mid / np.cos(0.5 * self.theta)

    def blend_length(self, size: float) -> float:
        """Parameter (here: arc) length of the blend of half-length ``size`` = ℓ."""
        return 2.0 * size

    def pieces(self, size: float, A, E, u_in, u_out) -> list:
        e2 = u_out - (u_out @ u_in) * u_in
        e2 /= np.linalg.norm(e2)
        n_out = -np.sin(self.theta) * u_in + np.cos(self.theta) * e2
        B = size * self.B
        return [
            _Clothoid(A, u_in, e2, B, 0.0, 1.0, size),
            _Clothoid(E, -u_out, n_out, B, size, -1.0, size),
        ]
