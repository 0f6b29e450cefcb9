"""Symmetric G2 Bézier corner blends (quintic and septic) with tunable shape parameters.

Construction (one corner)
-------------------------
With the corner point :math:`P`, unit directions :math:`u_i, u_o`, turning angle
:math:`\\theta` and the blend ends :math:`A = P - d\\,u_i`, :math:`E = P + d\\,u_o`, the
blend is the Bézier curve of odd degree :math:`n` whose first half of control points
lies on the incoming segment and whose second half mirrors it on the outgoing one:

.. math:: P_k = A + t_k d\\,u_i,\\quad P_{n-k} = E - t_k d\\,u_o,
          \\qquad k = 0 \\dots (n-1)/2,

:math:`t_0 = 0`, :math:`t_2 = 2 t_1` (so :math:`p''(0) = n(n-1)(P_2 - 2P_1 + P_0) = 0`:
zero curvature *and* zero parameter acceleration where the blend meets the line, a C²
join) and :math:`t_1 \\le t_2 \\le \\dots \\le t_{(n-1)/2} \\le 1`. Then every
coefficient of the hodograph, :math:`n(P_{k+1} - P_k)`, is a non-negative combination
of :math:`u_i` and :math:`u_o`, so the distance to the incoming line grows monotonically
up to the midpoint, which by symmetry lies on the bisector at

.. math:: p(\\tfrac12) = P + (u_o - u_i)\\, d \\sum_{k \\le (n-1)/2}
          \\binom nk 2^{-n} (1 - t_k),

and the corner error (largest distance from the polyline) is that sum times
:math:`d \\sin\\theta` (the apex deviation: divided by :math:`\\cos(\\theta/2)`), exact; the
tests check it against the dense point-to-polyline distance.

* ``shape="quintic"`` (:math:`n = 5`): :math:`t = (0, \\tfrac c5, \\tfrac{2c}5)` with the
  tangent length :math:`\\lambda = c\\,d`, :math:`c \\le 2.5`; the default :math:`c = 2.5`
  (:data:`QUINTIC_TANGENT`) puts :math:`P_2 = P_3 = P` and gives the error
  :math:`\\tfrac{7}{64} d \\sin\\theta`. This is the quintic G2 Hermite blend
  :math:`p'(0) = \\lambda u_i`, :math:`p'(1) = \\lambda u_o`, :math:`p''(0) = p''(1) = 0`
  of the issue's reference.
* ``shape="septic"`` (:math:`n = 7`): :math:`t = (0, \\alpha, 2\\alpha, \\beta)`,
  parametrised as :math:`\\beta` (``reach``) and :math:`2\\alpha / \\beta` (``spread``),
  both in (0, 1]; error :math:`(64 - 49\\alpha - 35\\beta)/128 \\cdot d\\sin\\theta`.
  ``reach = spread = 1`` (:math:`P_2 = \\dots = P_5 = P`) is the most concentrated
  curvature of the family (error :math:`\\tfrac{9}{256} d \\sin\\theta`: a blend 3.1
  times as long as the quintic's at the same tolerance); the default ``reach = 1``,
  ``spread = 0.7`` (:data:`BLEND_SHAPES`) has the error :math:`0.0926\\, d\\sin\\theta`
  (the quintic: 0.1094), its curvature more concentrated at the corner. The quintic
  itself is the septic of ``reach`` 13/14 and ``spread`` 10/13 (its degree raised
  twice: :math:`t = (0, \\tfrac5{14}, \\tfrac57, \\tfrac{13}{14})`, the same curve and
  parameter), so a search over the septic's parameters
  (:func:`optim.choose_corner_blends`) contains the quintic reference.

The members are of the family of G2 polynomial corner blends (PH quintics in Walton &
Meek, Int. J. Comput. Math. 86(9), 2009; local corner rounding in CNC, e.g. Beudaert,
Lavernhe & Tournier, Int. J. Mach. Tools Manuf. 73, 2013); these control-point
placements are our choice, not taken from them.

Parameter
---------
The parameter of a blend is :math:`s = \\lambda u`, :math:`u \\in [0, 1]`,
:math:`\\lambda = n t_1 d` (``blend_length_m``): unit speed and zero :math:`d^2p/ds^2`
at both ends, so the joins with the lines are C² in ``s``; inside the blend the speed
:math:`|dp/ds|` is continuous and positive (its hodograph is a positive combination of
:math:`u_i, u_o`) but below 1, so ``s`` is not the arc length there.
"""

from __future__ import annotations

from dataclasses import dataclass
from math import comb

import numpy as np

#: Tangent length of the default quintic blend, λ = QUINTIC_TANGENT · d: puts the inner
#: two Bézier control points on the corner point (module docstring).
QUINTIC_TANGENT = 2.5
#: Each shape's parameters (all in (0, 1]) and their defaults. The septic's ``spread``
#: 0.7 (t = 0, 0.35, 0.7, 1): on the 5-corner seam at 5 mm the jerk-limited T_min
#: (PathProblem, 60 knots) was 2.652 s with it, 2.721 s with 0.8, 2.909 s with 1 and
#: 2.833 s along the quintic (a shared-spread search of optim.choose_corner_blends).
BLEND_SHAPES = {
    "clothoid": {},
    "quintic": {"tangent": 1.0},
    "septic": {"reach": 1.0, "spread": 0.7},
}


def control_offsets(shape: str, params: dict) -> np.ndarray:
    """t_0 … t_(n−1)/2 of the first half's control points (module docstring), per unit d.

    ``quintic``: ``tangent`` = c / 2.5 ∈ (0, 1]; ``septic``: ``reach`` = β and
    ``spread`` = 2α/β, both in (0, 1].
    """
    if shape == "quintic":
        c = QUINTIC_TANGENT * params["tangent"]
        return np.array([0.0, c / 5.0, 2.0 * c / 5.0])
    beta = params["reach"]
    alpha = 0.5 * params["spread"] * beta
    return np.array([0.0, alpha, 2.0 * alpha, beta])


def _bernstein_to_power(n: int) -> np.ndarray:
    """M (n+1, n+1): power coefficients c_j = Σ_k M[j, k] P_k of Σ_k B_k^n(u) P_k."""
    M = np.zeros((n + 1, n + 1))
    for k in range(n + 1):
        for j in range(k, n + 1):
            M[j, k] = comb(n, k) * comb(n - k, j - k) * (-1) ** (j - k)
    return M


@dataclass(frozen=True)
class _Polynomial:
    """p(u) = origin + Σ c_k u^k, u = s_local / λ; d^k p/ds^k = p^{(k)}(u) / λ^k.

    The coefficients are relative to the blend's start (``origin``), so that the
    derivatives do not cancel digits of the absolute position.
    """

    origin: np.ndarray  # (3,)
    coefficients: np.ndarray  # (n + 1, 3)
    length: float  # parameter length λ

    def derivative(self, u: np.ndarray, order: int) -> np.ndarray:
        c = self.coefficients
        for _ in range(order):
            c = c[1:] * np.arange(1, len(c))[:, None]
        x = (u / self.length)[:, None]
        out = np.zeros((u.size, 3)) + c[-1]
        for row in c[-2::-1]:
            out = out * x + row
        out /= self.length**order
        return out + self.origin if order == 0 else out


@dataclass(frozen=True)
class _BezierCorner:
    """Unit-size (d = 1) geometry of a symmetric G2 Bézier blend for angle θ."""

    theta: float
    offsets: np.ndarray  # t_k, k = 0 … (n−1)/2
    y_mid: float
    d: float = 1.0

    @classmethod
    def of(cls, theta: float, offsets: np.ndarray) -> _BezierCorner:
        n = 2 * len(offsets) - 1
        weight = np.array([comb(n, k) for k in range(len(offsets))]) / 2.0**n
        return cls(theta, offsets, float(weight @ (1.0 - offsets)) * np.sin(theta))

    @property
    def degree(self) -> int:
        return 2 * len(self.offsets) - 1

    def error(self, measure: str) -> float:
        return self.y_mid if measure == "polyline" else self.y_mid / np.cos(0.5 * self.theta)

    def blend_length(self, size: float) -> float:
        """Parameter length λ = n t_1 d (not the arc length)."""
        return self.degree * self.offsets[1] * size

    def pieces(self, size: float, A, E, u_in, u_out) -> list:
        first = np.outer(self.offsets * size, u_in)  # relative to A
        last = (E - A) - np.outer(self.offsets * size, u_out)
        control = np.concatenate([first, last[::-1]])
        coefficients = _bernstein_to_power(self.degree) @ control
        return [_Polynomial(np.asarray(A, float), coefficients, self.blend_length(size))]
