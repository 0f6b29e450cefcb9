"""Curvature-continuous (G2) corner smoothing of a polyline within a tolerance.

:func:`smooth_corners` replaces every corner of the polyline by a symmetric G2 blend
and returns a :class:`~planning.smooth_path.SmoothPath`. The blend shapes:

* ``"septic"`` (default) and ``"quintic"``: symmetric Bézier blends with their inner
  control points on the segments (:mod:`planning._polynomial_blend`), shape parameters
  in ``shape_params``. At the same tolerance they are long (arc length at 90°: 2.5×
  and 2.1× the clothoid pair's) and concentrate the curvature at the corner, so the
  jerk-limited motion is slow only briefly: the minimum time (RB08A3, jerk limits on,
  5 mm) along the septic default / the quintic / the clothoid pairs on the 5-corner
  seam is 2.611 / 2.657 / 3.483 s with PathProblem's default grid (120 knots along
  the septic; the quintic on the same 120) (2.591 / 2.618 s
  with 200, 2.582 / 2.597 s with 400), on the paper's 12-point contour, whose short
  segments shrink some blends, 4.036 / 4.047 / 5.414 s (the septic's default 202 knots)
  (4.005 / 3.997 s with 400: there the quintic is ahead), and on the ``weld_seam`` task
  (3 mm, 250 mm/s, 100 knots) 5.139 / 5.143 s (``benchmarks/bench_cartesian.py``).
  Compare shapes on the same grid: a finer grid is itself faster (less row tightening
  between the knots, more pieces to follow the limits), by as much as the shapes differ.
* ``"clothoid"``: a pair of clothoids (:mod:`planning._clothoid_blend`); ``s`` is the
  exact arc length everywhere; short blends of low peak curvature rate.

Corner error
------------
For every shape the largest distance of the blend from the polyline is reached at the
blend's midpoint on the bisector, :math:`y_M` (``corner_error_m``, closed form); the
distance from the corner point to the blend is :math:`y_M / \\cos(\\theta/2)`
(``apex_deviation_m``). ``measure`` chooses which of the two the tolerance bounds
(default: the distance from the polyline). Every quantity of a blend scales with its
size :math:`d` (the distance from the corner point to the blend's ends) at fixed
turning angle and shape, so :math:`d` is the largest with that error :math:`\\le`
``tolerance_m`` *and* :math:`d \\le` half of each adjacent segment, so neighbouring
blends never overlap (times ``blend_fraction``); with ``fit="full"`` a corner whose
tolerance-sized blend does not fit raises :class:`CornerSmoothingError` naming the
corner instead. Orientation along the path: :mod:`planning.smooth_path`.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from ._clothoid_blend import _ClothoidCorner
from ._polynomial_blend import BLEND_SHAPES, _BezierCorner, control_offsets
from .geometry import COLLINEAR_RTOL, quat_from_matrix
from .smooth_path import SmoothPath, _Line, _orientation_intervals

__all__ = [
    "BLEND_SHAPES",
    "CornerSmoothingError",
    "SmoothPath",
    "smooth_corners",
]

#: Largest deviation of an orientation's norm from 1 (quaternions) or of RᵀR from I
#: (matrices) accepted as a unit rotation.
UNIT_ROTATION_TOL = 1e-6
#: The smallest corner tolerance, m: 1 µm, far below any industrial arm's repeatability
#: (±0.02 mm and more). A blend far smaller has to be passed at nearly zero speed, and
#: timing it is ill-conditioned: on a one-corner test path (optim.PathProblem, RB08A3)
#: 1 µm took 4 s, 0.1 µm 31 s, and 1 nm did not return within a minute.
MIN_TOLERANCE_M = 1e-6


class CornerSmoothingError(ValueError):
    """The polyline, tolerance or orientations cannot be smoothed (names the value)."""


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


def _per_point(value, n: int, name: str) -> np.ndarray:
    """``value`` (a number or N numbers) as N numbers in (0, 1]; the ends' are ignored."""
    try:
        f = np.broadcast_to(np.asarray(value, dtype=float), (n,)).copy()
    except (TypeError, ValueError):
        raise CornerSmoothingError(
            f"{name} must be a number or {n} numbers (one per point), got {value!r}"
        ) from None
    f[[0, -1]] = 1.0
    bad = np.flatnonzero(~((f > 0.0) & (f <= 1.0)))
    if bad.size:
        i = int(bad[0])
        raise CornerSmoothingError(f"{name}[{i}] = {float(f[i])!r} is not in (0, 1]")
    return f


def _check_shape_params(shape: str, shape_params, n: int) -> dict[str, np.ndarray]:
    """Each of the shape's parameters per point (defaults filled in), in (0, 1]."""
    known = BLEND_SHAPES[shape]
    given = {} if shape_params is None else dict(shape_params)
    unknown = sorted(set(given) - set(known))
    if unknown:
        raise CornerSmoothingError(
            f"shape_params {unknown} are not parameters of shape {shape!r} "
            f"(it has {sorted(known) or 'none'})"
        )
    return {
        key: _per_point(given.get(key, default), n, f"shape_params[{key!r}]")
        for key, default in known.items()
    }


# --- the factory -------------------------------------------------------------------------


def smooth_corners(
    points_m,
    tolerance_m: float,
    orientations=None,
    *,
    measure: Literal["polyline", "corner"] = "polyline",
    fit: Literal["shrink", "full"] = "shrink",
    blend_fraction=1.0,
    shape: Literal["clothoid", "quintic", "septic"] = "septic",
    shape_params=None,
) -> SmoothPath:
    """G2 path through the first and last point within ``tolerance_m`` of the polyline.

    Each corner gets a symmetric G2 blend of ``shape`` (module docstring), as long as
    the tolerance allows, but never longer than half of either adjacent segment.
    Collinear points (turn below :data:`~planning.geometry.COLLINEAR_RTOL`
    rad) get no blend.

    Parameters
    ----------
    points_m : array_like, shape (N, 3)
        Polyline vertices, m; N ≥ 2, consecutive points distinct.
    tolerance_m : float
        Largest corner error, m (at least :data:`MIN_TOLERANCE_M`, 1 µm).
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
    shape : {"septic", "quintic", "clothoid"}
        The blend: a septic or quintic G2 Bézier blend (:mod:`planning._polynomial_blend`;
        ``s`` is the arc length on the lines, a parameter of unit speed at both ends of
        each blend inside it), or a clothoid pair (``s`` is the arc length everywhere).
    shape_params : mapping, optional
        The shape's parameters, each a number or N numbers (one per point) in (0, 1]:
        ``septic``: ``reach`` and ``spread`` (default 1, 0.7); ``quintic``: ``tangent``
        (λ = 2.5·tangent·d; default 1); the clothoid pair has none (:data:`BLEND_SHAPES`).

    Returns
    -------
    SmoothPath

    Raises
    ------
    CornerSmoothingError
        Fewer than 2 points, a non-finite value, repeated consecutive points, a 180°
        reversal (names the point), a tolerance below 1 µm or non-finite, a bad
        orientation (names its index), a ``blend_fraction`` or shape parameter outside
        (0, 1] or unknown (names the point or the key), or with ``fit="full"`` a corner
        whose blend needs more than half a segment (names the corner, both lengths).
    """
    P = _check_points(points_m)
    number = np.ndim(tolerance_m) == 0 and np.asarray(tolerance_m).dtype.kind in "iuf"
    tol = float(tolerance_m) if number else np.nan  # text, None, bool, complex: refused
    if not np.isfinite(tol) or tol < MIN_TOLERANCE_M:
        raise CornerSmoothingError(f"tolerance_m must be finite and at least {MIN_TOLERANCE_M:g} "
                                   f"m (1 µm), got {tolerance_m!r}")  # fmt: skip
    if measure not in ("polyline", "corner"):
        raise CornerSmoothingError(f"measure must be 'polyline' or 'corner', got {measure!r}")
    if shape not in BLEND_SHAPES:
        raise CornerSmoothingError(f"shape must be one of {sorted(BLEND_SHAPES)}, got {shape!r}")
    if fit not in ("shrink", "full"):
        raise CornerSmoothingError(f"fit must be 'shrink' or 'full', got {fit!r}")
    n = P.shape[0]
    quats = None if orientations is None else _check_orientations(orientations, n)
    fraction = _per_point(blend_fraction, n, "blend_fraction")
    params = _check_shape_params(shape, shape_params, n)

    seg_vec = np.diff(P, axis=0)
    seg_len = np.linalg.norm(seg_vec, axis=1)
    u = seg_vec / seg_len[:, None]
    theta = np.zeros(n)
    ell = np.zeros(n)  # half-blend length ℓ per point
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
        if shape == "clothoid":
            geo = _ClothoidCorner.of(theta[i])
        else:
            offsets = control_offsets(shape, {key: v[i] for key, v in params.items()})
            geo = _BezierCorner.of(theta[i], offsets)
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
            if ell[i] * geo.d < MIN_TOLERANCE_M:  # its curvature ~ the turn / this length
                raise CornerSmoothingError(
                    f"corner at points_m[{i}] (turn {np.degrees(theta[i]):.4g} deg): half of "
                    f"the shorter adjacent segment, {room:.3g} m, leaves room for a blend of "
                    f"{ell[i] * geo.d:.3g} m along each segment only, shorter than "
                    f"{MIN_TOLERANCE_M:g} m (1 µm): too sharp to time (a segment this short "
                    "is likely noise in the points: merge them)"
                )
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
    for value in [*fields.values(), *params.values()]:
        if value is not None:
            value.setflags(write=False)
    return SmoothPath(
        tolerance_m=tol,
        measure=measure,
        shape=shape,
        shape_params=params,
        piece_kinds=tuple(kinds),
        _pieces=tuple(pieces),
        **fields,
    )
