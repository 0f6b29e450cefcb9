"""The smoothed path as a value object: position and orientation of one parameter ``s``.

:class:`SmoothPath` strings together the pieces a corner blend is made of (lines here;
clothoids in :mod:`planning._clothoid_blend`, polynomials in
:mod:`planning._polynomial_blend`) and the tool orientation; it is built by
:func:`planning.smooth_corners` (:mod:`planning.corners`).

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

import numpy as np

from .geometry import matrix_from_quat

__all__ = ["SmoothPath"]

#: ``s`` this far (relative to max(L, 1 m)) outside [0, L] is clipped onto the ends.
S_RANGE_RTOL = 1e-12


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


@dataclass(frozen=True, eq=False)
class SmoothPath:
    """A G2 path of lines and corner blends, parametrised by ``s`` (m).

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
        ``"clothoid"``, ``"quintic"`` or ``"septic"`` (the blend construction).
    shape_params : dict of str to ndarray (N,)
        The shape's parameters per point (:func:`planning.smooth_corners`).
    is_arc_length : bool
        Whether ``s`` is the arc length everywhere (clothoid blends) or only on the
        lines (Bézier blends: :math:`|p'(s)| = 1` at their ends, continuous, > 0).
    length_m : float
        Total arc length.
    boundaries_m : ndarray (P + 1,)
        Arc length at the start of each piece, and ``length_m``.
    piece_kinds : tuple of str
        ``"line"`` or the blend's ``shape`` per piece.
    corner_angle_rad : ndarray (N,)
        Turning angle θ at each point (0 at the ends and at collinear points).
    blend_length_m : ndarray (N,)
        Parameter length of each corner's blend (0 where there is none): the arc length
        2ℓ of a clothoid pair, λ = n t₁ d of a Bézier blend of degree n.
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
    shape_params: dict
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


def _orientation_intervals(q: np.ndarray):
    """World axis, angle and start-frame axis of the rotation q_i → q_{i+1}."""
    rel = _quat_mul(q[:-1] * np.array([1, -1, -1, -1]), q[1:])  # q_i* ⊗ q_{i+1}
    vec_norm = np.linalg.norm(rel[:, 1:], axis=1)
    angle = 2.0 * np.arctan2(vec_norm, rel[:, 0])
    safe = np.where(vec_norm > 0, vec_norm, 1.0)[:, None]
    body = np.where(vec_norm[:, None] > 0, rel[:, 1:] / safe, np.array([1.0, 0.0, 0.0]))
    world = np.einsum("kij,kj->ki", matrix_from_quat(q[:-1]), body)
    return world, angle, body
