"""Curvature-continuous (G2) corner smoothing of a polyline within a tolerance.

By default every corner of the polyline is replaced by a *symmetric pair of clothoids*
(Euler spirals), the classical G2 blend of two lines (Walton & Meek, "G2 blends of linear
segments with cubics and Pythagorean-hodograph quintics", Int. J. Comput. Math.
86(9), 2009, section 2 and references there; Bianco & Bertolazzi / Bertolazzi & Frego,
"G1 fitting with clothoids", Math. Meth. Appl. Sci. 38, 2015, for the Fresnel form).
Along a clothoid the curvature is linear in arc length, so line → clothoid →
clothoid → line has continuous position, tangent and curvature, and the path
parameter ``s`` is the exact arc length everywhere.

Construction (one corner)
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
polyline). The blend length :math:`2\\ell` is the largest with that error
:math:`\\le` ``tolerance_m`` *and* :math:`d \\le` half of each adjacent segment, so
neighbouring blends never overlap; with ``fit="full"`` a corner whose tolerance-sized
blend does not fit raises :class:`CornerSmoothingError` naming the corner instead.

Quintic alternative (``shape="quintic"``)
-----------------------------------------
The symmetric quintic Hermite blend from :math:`A` to :math:`E` with
:math:`p'(0) = \\lambda u_i`, :math:`p'(1) = \\lambda u_o` and :math:`p''(0) = p''(1) = 0`,
:math:`\\lambda = 2.5\\,d` (:data:`QUINTIC_TANGENT`): as a Bézier curve its control
points are :math:`A`, :math:`A + \\tfrac d2 u_i`, :math:`P`, :math:`P`,
:math:`E - \\tfrac d2 u_o`, :math:`E`, a member of the family of G2
polynomial corner blends (PH quintics in Walton & Meek 2009; local corner rounding in
CNC, e.g. Beudaert, Lavernhe & Tournier, Int. J. Mach. Tools Manuf. 73, 2013); this
member (inner control points on the corner) is our choice, not taken from them. Its hodograph
is a positive combination of :math:`u_i` and :math:`u_o`, so the distance to the
incoming line grows monotonically up to the midpoint :math:`p(1/2) = P + (u_o - u_i)
(d/2 - 5\\lambda/32)`, and the corner error is :math:`y_M = d\\,(1/2 - 5c/32)\\sin\\theta
= \\tfrac{7}{64} d \\sin\\theta`. The parameter of a blend piece is :math:`s = \\lambda
u`: unit speed and zero :math:`d^2p/ds^2` at both ends (so the joins with the lines are
G2, even C²), speed :math:`\\tfrac58\\cos(\\theta/2)` at the midpoint; ``s`` is then not
the arc length inside the blends. For the same tolerance it needs about twice the
segment length of the clothoid pair and has a larger peak curvature; it is here as the
reference the issue's benchmark compares against.

Orientation
-----------
Each polyline point ``i`` carries a tool orientation, reached at the *station*
:math:`s_i` (0, the blend midpoint of each corner, L). Between stations the
orientation is the SLERP of the two unit quaternions (Shoemake 1985) with the
quintic smooth-step time law :math:`h(x) = 10x^3 - 15x^4 + 6x^5`,
:math:`x = (s - s_i)/(s_{i+1} - s_i)`: the rotation is about one fixed axis
:math:`a` (world frame) through the angle :math:`\\Theta h(x)`, so the angular
velocity with respect to :math:`s` is :math:`\\omega = a\\,\\Theta\\,h'(x)/\\Delta s`,
and :math:`\\omega' , \\omega''` follow from :math:`h'', h'''`. Because
:math:`h' = h'' = 0` at both ends, angular velocity and angular acceleration are
continuous (zero) at every station; the angular jerk jumps there (:math:`h'''(0) =
60`). (Chosen over a C² cumulative quaternion B-spline, Kim, Kim & Shin 1995, because it
interpolates the given orientations exactly and its derivatives are closed-form.)

Quaternions are scalar-first ``(w, x, y, z)``, as in :mod:`planning.geometry`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from scipy.special import fresnel

from .geometry import COLLINEAR_RTOL, matrix_from_quat, quat_from_matrix

__all__ = [
    "CornerSmoothingError",
    "SmoothPath",
    "smooth_corners",
]

#: Largest deviation of an orientation's norm from 1 (quaternions) or of RᵀR from I
#: (matrices) accepted as a unit rotation.
UNIT_ROTATION_TOL = 1e-6
#: ``s`` this far (relative to max(L, 1 m)) outside [0, L] is clipped onto the ends.
S_RANGE_RTOL = 1e-12


class CornerSmoothingError(ValueError):
    """The polyline, tolerance or orientations cannot be smoothed (names the value)."""


# --- pieces -------------------------------------------------------------------------


@dataclass(frozen=True)
class _Line:
    """p(u) = a + u·d, u ∈ [0, length]."""

    start: np.ndarray
    direction: np.ndarray
    length: float

    def derivative(self, u: np.ndarray, order: int) -> np.ndarray:
        if order == 0:
            return self.start + u[:, None] * self.direction
        if order == 1:
            return np.broadcast_to(self.direction, (u.size, 3)).copy()
        return np.zeros((u.size, 3))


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


#: Tangent length of the quintic blend, λ = QUINTIC_TANGENT · d: puts the inner two
#: Bézier control points on the corner point (module docstring).
QUINTIC_TANGENT = 2.5


@dataclass(frozen=True)
class _QuinticCorner:
    """Unit-size (d = 1) geometry of the symmetric G2 quintic blend for angle θ."""

    theta: float
    y_mid: float
    d: float = 1.0

    @classmethod
    def of(cls, theta: float) -> _QuinticCorner:
        return cls(theta, (0.5 - 5.0 * QUINTIC_TANGENT / 32.0) * np.sin(theta))

    def error(self, measure: str) -> float:
        return self.y_mid if measure == "polyline" else self.y_mid / np.cos(0.5 * self.theta)

    def blend_length(self, size: float) -> float:
        """Parameter length λ = c d (not the arc length)."""
        return QUINTIC_TANGENT * size

    def pieces(self, size: float, A, E, u_in, u_out) -> list:
        lam = QUINTIC_TANGENT * size
        return [_Quintic(_HERMITE5 @ np.array([A, lam * u_in, E, lam * u_out]), lam)]


# Power-basis coefficients (6, 4) of the quintic Hermite basis for p(0), p'(0), p(1),
# p'(1) with p''(0) = p''(1) = 0: p(u) = Σ_k u^k (H @ [A, λu_in, E, λu_out])_k.
_HERMITE5 = np.array(
    [
        [1, 0, 0, 0],
        [0, 1, 0, 0],
        [0, 0, 0, 0],
        [-10, -6, 10, -4],
        [15, 8, -15, 7],
        [-6, -3, 6, -3],
    ],
    dtype=float,
)


@dataclass(frozen=True)
class _Quintic:
    """p(u) = Σ c_k u^k, u = s_local / λ; d^k p/ds^k = p^{(k)}(u) / λ^k."""

    coefficients: np.ndarray  # (6, 3)
    length: float  # parameter length λ

    def derivative(self, u: np.ndarray, order: int) -> np.ndarray:
        c = self.coefficients
        for _ in range(order):
            c = c[1:] * np.arange(1, len(c))[:, None]
        x = (u / self.length)[:, None]
        out = np.zeros((u.size, 3)) + c[-1]
        for row in c[-2::-1]:
            out = out * x + row
        return out / self.length**order


def _smoothstep(x: np.ndarray, order: int) -> np.ndarray:
    """Quintic smooth-step h(x) = 10x³ − 15x⁴ + 6x⁵ and its derivatives (order ≤ 3)."""
    if order == 0:
        return x**3 * (10 - 15 * x + 6 * x**2)
    if order == 1:
        return 30 * x**2 * (1 - x) ** 2
    if order == 2:
        return 60 * x * (1 - x) * (1 - 2 * x)
    return 60 * (1 - 6 * x + 6 * x**2)


def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of scalar-first quaternions, broadcast over leading axes."""
    aw, av = a[..., :1], a[..., 1:]
    bw, bv = b[..., :1], b[..., 1:]
    w = aw * bw - np.sum(av * bv, axis=-1, keepdims=True)
    v = aw * bv + bw * av + np.cross(av, bv)
    return np.concatenate([w, v], axis=-1)


# --- the path ----------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class SmoothPath:
    """A G2 path of lines and clothoid pairs, parametrised by arc length ``s`` (m).

    Build one with :func:`smooth_corners`. Every method is vectorised over ``s``
    (array_like, shape (M,), in [0, ``length_m``]) and returns rows = samples. At a
    piece boundary ``side="right"`` (default) evaluates the following piece,
    ``side="left"`` the preceding one; position, tangent and curvature agree there,
    the third derivative (and the angular jerk at a station) does not.

    Attributes
    ----------
    points_m : ndarray (N, 3)
        The polyline.
    tolerance_m : float
    measure : str
        ``"polyline"`` or ``"corner"``: what ``tolerance_m`` bounds (module docstring).
    shape : str
        ``"clothoid"`` or ``"quintic"`` (the blend construction).
    is_arc_length : bool
        Whether ``s`` is the arc length everywhere (clothoid blends) or only on the
        lines (quintic blends: :math:`|p'(s)| = 1` at their ends, continuous, > 0).
    length_m : float
        Total arc length.
    boundaries_m : ndarray (P + 1,)
        Arc length at the start of each piece, and ``length_m``.
    piece_kinds : tuple of str
        ``"line"``, ``"clothoid"`` or ``"quintic"`` per piece.
    corner_angle_rad : ndarray (N,)
        Turning angle θ at each point (0 at the ends and at collinear points).
    blend_length_m : ndarray (N,)
        Parameter length of each corner's blend (0 where there is none): the arc length
        2ℓ of a clothoid pair, λ = 2.5 d of a quintic.
    corner_error_m : ndarray (N,)
        Largest distance of each blend from the polyline, :math:`y_M` (exact).
    apex_deviation_m : ndarray (N,)
        Distance from each corner point to its blend, :math:`|P - M|`.
    stations_m : ndarray (N,)
        Arc length at which point ``i``'s orientation is reached (blend midpoint).
    quaternions : ndarray (N, 4) or None
        Unit quaternions per point, consecutive ones in the same hemisphere.
    """

    points_m: np.ndarray
    tolerance_m: float
    measure: str
    shape: str
    boundaries_m: np.ndarray
    piece_kinds: tuple[str, ...]
    corner_angle_rad: np.ndarray
    blend_length_m: np.ndarray
    corner_error_m: np.ndarray
    apex_deviation_m: np.ndarray
    stations_m: np.ndarray
    quaternions: np.ndarray | None
    _pieces: tuple = field(repr=False)
    _axes: np.ndarray | None = field(repr=False)  # (N-1, 3) world rotation axis per interval
    _angles: np.ndarray | None = field(repr=False)  # (N-1,) rotation angle per interval
    _axes_body: np.ndarray | None = field(repr=False)  # (N-1, 3) the axis in the start frame

    @property
    def length_m(self) -> float:
        return float(self.boundaries_m[-1])

    @property
    def is_arc_length(self) -> bool:
        return self.shape == "clothoid"

    @property
    def has_orientation(self) -> bool:
        return self.quaternions is not None

    # --- parameter handling ------------------------------------------------------------

    def _s(self, s) -> np.ndarray:
        s = np.atleast_1d(np.asarray(s, dtype=float))
        if s.ndim != 1:
            raise ValueError(f"s must be a scalar or a 1-D array in m, got shape {s.shape}")
        if not np.all(np.isfinite(s)):
            raise ValueError(f"s contains a non-finite value {s[~np.isfinite(s)][0]}")
        slack = S_RANGE_RTOL * max(self.length_m, 1.0)
        bad = (s < -slack) | (s > self.length_m + slack)
        if np.any(bad):
            raise ValueError(
                f"s = {float(s[bad][0])!r} m is outside the path [0, {self.length_m!r}] m"
            )
        return np.clip(s, 0.0, self.length_m)

    @staticmethod
    def _index(knots: np.ndarray, s: np.ndarray, side: str) -> np.ndarray:
        if side not in ("left", "right"):
            raise ValueError(f"side must be 'left' or 'right', got {side!r}")
        k = np.searchsorted(knots, s, side=side) - 1
        return np.clip(k, 0, len(knots) - 2)

    # --- position ------------------------------------------------------------------------

    def derivative(self, s, order: int = 0, side: str = "right") -> np.ndarray:
        """d^k p / ds^k, shape (M, 3), in m^(1−k), for ``order`` k in 0…3 (exact)."""
        if order not in (0, 1, 2, 3):
            raise ValueError(f"order must be 0, 1, 2 or 3, got {order!r}")
        s = self._s(s)
        k = self._index(self.boundaries_m, s, side)
        out = np.empty((s.size, 3))
        for j in np.unique(k):
            mask = k == j
            u = s[mask] - self.boundaries_m[j]
            out[mask] = self._pieces[j].derivative(u, order)
        return out

    def __call__(self, s, order: int = 0) -> np.ndarray:
        """``derivative(s, order)`` (toppra's ``path(s, order)`` convention)."""
        return self.derivative(s, order)

    def position(self, s) -> np.ndarray:
        """Positions (M, 3), m."""
        return self.derivative(s, 0)

    def evaluate(self, s, n_derivatives: int = 3, side: str = "right") -> np.ndarray:
        """Position and derivatives, shape (n_derivatives + 1, M, 3)."""
        return np.stack([self.derivative(s, k, side) for k in range(n_derivatives + 1)])

    def curvature(self, s, side: str = "right") -> np.ndarray:
        """Curvature :math:`|p' \\times p''| / |p'|^3` (M,), 1/m."""
        d1, d2 = self.derivative(s, 1, side), self.derivative(s, 2, side)
        return np.linalg.norm(np.cross(d1, d2), axis=1) / np.linalg.norm(d1, axis=1) ** 3

    # --- orientation ------------------------------------------------------------------------

    def _require_orientation(self) -> None:
        if self.quaternions is None:
            raise ValueError("this path has no orientations (smooth_corners(orientations=None))")

    def orientation(self, s, side: str = "right") -> np.ndarray:
        """Unit quaternions (M, 4), scalar first: SLERP with the smooth-step time law."""
        self._require_orientation()
        s = self._s(s)
        k = self._index(self.stations_m, s, side)
        x = (s - self.stations_m[k]) / np.diff(self.stations_m)[k]
        half = 0.5 * self._angles[k] * _smoothstep(x, 0)
        rel = np.concatenate([np.cos(half)[:, None], np.sin(half)[:, None] * self._axes_body[k]], 1)
        return _quat_mul(self.quaternions[k], rel)

    def rotation(self, s, side: str = "right") -> np.ndarray:
        """Rotation matrices (M, 3, 3), world ← tool."""
        return matrix_from_quat(self.orientation(s, side))

    def pose(self, s, side: str = "right") -> np.ndarray:
        """Homogeneous transforms (M, 4, 4), world ← tool, translation in m."""
        p = self.position(s)
        T = np.zeros((p.shape[0], 4, 4))
        T[:, :3, :3] = self.rotation(s, side)
        T[:, :3, 3] = p
        T[:, 3, 3] = 1.0
        return T

    def angular(self, s, order: int = 1, side: str = "right") -> np.ndarray:
        """World-frame angular velocity (order 1, rad/m) and its s-derivatives (2, 3).

        :math:`\\omega^{(k-1)}(s) = a\\,\\Theta\\, h^{(k)}(x) / \\Delta s^k`, shape (M, 3):
        angular velocity, acceleration (rad/m²) and jerk (rad/m³) with respect to s.
        """
        self._require_orientation()
        if order not in (1, 2, 3):
            raise ValueError(f"order must be 1, 2 or 3, got {order!r}")
        s = self._s(s)
        k = self._index(self.stations_m, s, side)
        span = np.diff(self.stations_m)[k]
        x = (s - self.stations_m[k]) / span
        rate = self._angles[k] * _smoothstep(x, order) / span**order
        return rate[:, None] * self._axes[k]

    def angular_velocity(self, s, side: str = "right") -> np.ndarray:
        """ω(s) = dθ/ds about the world axes, (M, 3), rad/m."""
        return self.angular(s, 1, side)

    def angular_acceleration(self, s, side: str = "right") -> np.ndarray:
        """dω/ds, (M, 3), rad/m²."""
        return self.angular(s, 2, side)

    def angular_jerk(self, s, side: str = "right") -> np.ndarray:
        """d²ω/ds², (M, 3), rad/m³."""
        return self.angular(s, 3, side)


# --- input checks --------------------------------------------------------------------------


def _check_points(points_m) -> np.ndarray:
    try:
        P = np.array(points_m, dtype=float)
    except (TypeError, ValueError) as exc:
        raise CornerSmoothingError(
            f"points_m must be a numeric array of shape (N, 3) in m: {exc}"
        ) from None
    if P.ndim != 2 or P.shape[1] != 3:
        raise CornerSmoothingError(f"points_m must have shape (N, 3) in m, got {P.shape}")
    if P.shape[0] < 2:
        raise CornerSmoothingError(f"points_m needs at least 2 points, got {P.shape[0]}")
    bad = np.argwhere(~np.isfinite(P))
    if bad.size:
        i, j = bad[0]
        raise CornerSmoothingError(f"points_m[{i}, {j}] = {P[i, j]} is not finite")
    seg = np.linalg.norm(np.diff(P, axis=0), axis=1)
    scale = max(float(np.abs(P).max()), 1.0)
    repeated = np.flatnonzero(seg <= COLLINEAR_RTOL * scale)
    if repeated.size:
        i = int(repeated[0])
        raise CornerSmoothingError(
            f"points_m[{i}] and points_m[{i + 1}] coincide (distance {seg[i]:.3g} m): "
            f"{P[i].tolist()}"
        )
    return P


def _check_orientations(orientations, n: int) -> np.ndarray:
    try:
        O = np.array(orientations, dtype=float)
    except (TypeError, ValueError) as exc:
        raise CornerSmoothingError(f"orientations must be numeric: {exc}") from None
    if O.shape not in ((n, 4), (n, 3, 3)):
        raise CornerSmoothingError(
            f"orientations must be {n} unit quaternions (N, 4) (w, x, y, z) or rotation "
            f"matrices (N, 3, 3), one per point, got shape {O.shape}"
        )
    finite = np.isfinite(O).reshape(n, -1).all(axis=1)
    if not finite.all():
        raise CornerSmoothingError(f"orientations[{int(np.argmin(finite))}] is not finite")
    if O.ndim == 2:
        error = np.abs(np.linalg.norm(O, axis=1) - 1.0)
        what = "|q| - 1"
    else:
        error = np.abs(O @ np.swapaxes(O, 1, 2) - np.eye(3)).max(axis=(1, 2))
        error = np.where(np.linalg.det(O) > 0, error, np.inf)
        what = "max |R Rᵀ − I| (or det R < 0)"
    bad = np.flatnonzero(error > UNIT_ROTATION_TOL)
    if bad.size:
        i = int(bad[0])
        raise CornerSmoothingError(
            f"orientations[{i}] is not a unit rotation: {what} = {error[i]:.3g} > "
            f"{UNIT_ROTATION_TOL:g}"
        )
    q = quat_from_matrix(O) if O.ndim == 3 else O / np.linalg.norm(O, axis=1, keepdims=True)
    for i in range(1, n):  # consecutive quaternions in the same hemisphere (shorter way)
        if q[i] @ q[i - 1] < 0:
            q[i] = -q[i]
    return q


def _check_fraction(blend_fraction, n: int) -> np.ndarray:
    try:
        f = np.broadcast_to(np.asarray(blend_fraction, dtype=float), (n,)).copy()
    except (TypeError, ValueError):
        raise CornerSmoothingError(
            f"blend_fraction must be a number or {n} numbers (one per point), "
            f"got {blend_fraction!r}"
        ) from None
    f[[0, -1]] = 1.0
    bad = np.flatnonzero(~((f > 0.0) & (f <= 1.0)))
    if bad.size:
        i = int(bad[0])
        raise CornerSmoothingError(f"blend_fraction[{i}] = {float(f[i])!r} is not in (0, 1]")
    return f


def _orientation_intervals(q: np.ndarray):
    """World axis, angle and start-frame axis of the rotation q_i → q_{i+1}."""
    rel = _quat_mul(q[:-1] * np.array([1, -1, -1, -1]), q[1:])  # q_i* ⊗ q_{i+1}
    vec_norm = np.linalg.norm(rel[:, 1:], axis=1)
    angle = 2.0 * np.arctan2(vec_norm, rel[:, 0])
    safe = np.where(vec_norm > 0, vec_norm, 1.0)[:, None]
    body = np.where(vec_norm[:, None] > 0, rel[:, 1:] / safe, np.array([1.0, 0.0, 0.0]))
    world = np.einsum("kij,kj->ki", matrix_from_quat(q[:-1]), body)
    return world, angle, body


# --- the factory -------------------------------------------------------------------------


def smooth_corners(
    points_m,
    tolerance_m: float,
    orientations=None,
    *,
    measure: Literal["polyline", "corner"] = "polyline",
    fit: Literal["shrink", "full"] = "shrink",
    blend_fraction=1.0,
    shape: Literal["clothoid", "quintic"] = "clothoid",
) -> SmoothPath:
    """G2 path through the first and last point within ``tolerance_m`` of the polyline.

    Each corner gets a symmetric clothoid pair (module docstring: Walton & Meek 2009),
    as long as the tolerance allows, but never longer than half of either adjacent
    segment. Collinear points (turn below :data:`~planning.geometry.COLLINEAR_RTOL`
    rad) get no blend.

    Parameters
    ----------
    points_m : array_like, shape (N, 3)
        Polyline vertices, m; N ≥ 2, consecutive points distinct.
    tolerance_m : float
        Largest corner error, m (> 0).
    orientations : array_like, shape (N, 4) or (N, 3, 3), optional
        Tool orientation per point: unit quaternions (w, x, y, z) or rotation matrices
        (world ← tool). Interpolated by smooth-step SLERP between stations.
    measure : {"polyline", "corner"}
        What the tolerance bounds: the largest distance of the path from the polyline
        (``corner_error_m``), or the distance from each corner point to the path
        (``apex_deviation_m``, the larger of the two).
    fit : {"shrink", "full"}
        ``"shrink"``: a blend that does not fit in half of its segments is shortened
        (its error is then below the tolerance, reported per corner). ``"full"``: every
        blend must use the whole tolerance, else :class:`CornerSmoothingError`.
    blend_fraction : float or array_like, shape (N,)
        Each corner's half-length ℓ as a fraction in (0, 1] of the largest admissible
        one (the tolerance- or segment-limited ℓ above); one value for all corners or
        one per point (the end points' values are ignored). Lets a caller (e.g. an
        optimiser) choose each blend's size inside the tolerance.
    shape : {"clothoid", "quintic"}
        The blend: a clothoid pair (``s`` is the arc length everywhere), or the quintic
        G2 Hermite blend of the module docstring (``s`` is the arc length on the lines,
        a parameter of unit speed at both ends of each blend inside it).

    Returns
    -------
    SmoothPath

    Raises
    ------
    CornerSmoothingError
        Fewer than 2 points, a non-finite value, repeated consecutive points, a 180°
        reversal (names the point), a non-positive or non-finite tolerance, a bad
        orientation (names its index), a ``blend_fraction`` outside (0, 1] (names the
        point), or with ``fit="full"`` a corner whose blend needs more than half a
        segment (names the corner, both lengths).
    """
    P = _check_points(points_m)
    tol = float(tolerance_m) if np.ndim(tolerance_m) == 0 else np.nan
    if not np.isfinite(tol) or tol <= 0.0:
        raise CornerSmoothingError(f"tolerance_m must be finite and > 0 m, got {tolerance_m!r}")
    if measure not in ("polyline", "corner"):
        raise CornerSmoothingError(f"measure must be 'polyline' or 'corner', got {measure!r}")
    if shape not in ("clothoid", "quintic"):
        raise CornerSmoothingError(f"shape must be 'clothoid' or 'quintic', got {shape!r}")
    if fit not in ("shrink", "full"):
        raise CornerSmoothingError(f"fit must be 'shrink' or 'full', got {fit!r}")
    n = P.shape[0]
    quats = None if orientations is None else _check_orientations(orientations, n)
    fraction = _check_fraction(blend_fraction, n)

    seg_vec = np.diff(P, axis=0)
    seg_len = np.linalg.norm(seg_vec, axis=1)
    u = seg_vec / seg_len[:, None]
    theta = np.zeros(n)
    ell = np.zeros(n)  # half-blend length ℓ per point
    corner_class = _ClothoidCorner if shape == "clothoid" else _QuinticCorner
    corners: dict = {}
    for i in range(1, n - 1):
        sin_t = float(np.linalg.norm(np.cross(u[i - 1], u[i])))
        cos_t = float(u[i - 1] @ u[i])
        if sin_t <= COLLINEAR_RTOL:
            if cos_t < 0:
                raise CornerSmoothingError(
                    f"the polyline reverses (180° turn) at points_m[{i}] = {P[i].tolist()}: "
                    "no tangent-continuous path passes there"
                )
            continue
        theta[i] = np.arctan2(sin_t, cos_t)
        geo = corner_class.of(theta[i])
        corners[i] = geo
        wanted = tol / geo.error(measure)
        room = 0.5 * min(seg_len[i - 1], seg_len[i])
        if wanted * geo.d > room:
            if fit == "full":
                raise CornerSmoothingError(
                    f"corner at points_m[{i}] (turn {np.degrees(theta[i]):.4g} deg): a blend "
                    f"with error {tol:g} m needs {wanted * geo.d:.6g} m along each segment, "
                    f"but half of the shorter adjacent segment is {room:.6g} m"
                )
            ell[i] = fraction[i] * room / geo.d
        else:
            ell[i] = fraction[i] * wanted

    pieces: list = []
    kinds: list[str] = []
    starts: list[float] = []
    stations = np.zeros(n)
    s = 0.0

    def add(piece, kind):
        nonlocal s
        pieces.append(piece)
        kinds.append(kind)
        starts.append(s)
        s += piece.length

    cursor = P[0]  # where the next line starts
    for i in range(1, n):
        geo = corners.get(i)
        d = 0.0 if geo is None else ell[i] * geo.d
        line_end = P[i] - d * u[i - 1]
        line_len = float(np.linalg.norm(line_end - cursor))
        if line_len > COLLINEAR_RTOL * 1e-3 * max(float(np.abs(P).max()), 1.0):
            add(_Line(cursor, u[i - 1], line_len), "line")
        if geo is None:
            stations[i] = s
            cursor = line_end
            continue
        end = P[i] + d * u[i]
        stations[i] = s + 0.5 * geo.blend_length(ell[i])
        for piece in geo.pieces(ell[i], line_end, end, u[i - 1], u[i]):
            add(piece, shape)
        cursor = end
    stations[-1] = s

    error = np.array([ell[i] * corners[i].y_mid if i in corners else 0.0 for i in range(n)])
    axes = angles = body = None
    if quats is not None:
        axes, angles, body = _orientation_intervals(quats)
    fields = {
        "points_m": P,
        "boundaries_m": np.array([*starts, s]),
        "corner_angle_rad": theta,
        "blend_length_m": np.array(
            [corners[i].blend_length(ell[i]) if i in corners else 0.0 for i in range(n)]
        ),
        "corner_error_m": error,
        "apex_deviation_m": error / np.cos(0.5 * theta),
        "stations_m": stations,
        "quaternions": quats,
        "_axes": axes,
        "_angles": angles,
        "_axes_body": body,
    }
    for value in fields.values():
        if value is not None:
            value.setflags(write=False)
    return SmoothPath(
        tolerance_m=tol,
        measure=measure,
        shape=shape,
        piece_kinds=tuple(kinds),
        _pieces=tuple(pieces),
        **fields,
    )
