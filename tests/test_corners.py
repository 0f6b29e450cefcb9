"""G2 corner smoothing (planning.smooth_corners) against independent references.

References: point-to-segment distance of dense samples (tolerance, corner error),
central finite differences (every exact derivative, position and orientation),
chord length of dense samples (arc length), scipy's Rotation (angular velocity),
and the given points / orientations themselves.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from planning import BLEND_SHAPES, CornerSmoothingError, SmoothPath, smooth_corners
from studies.cartesian_blend import POINTS_MM

MM = 1e-3
# A 3-D seam: sharp, obtuse and gentle corners, one collinear point (index 3).
SEAM_M = np.array(
    [
        [0.60, -0.30, 0.80],
        [0.90, -0.30, 0.80],
        [0.90, -0.05, 0.85],
        [0.90, 0.05, 0.87],  # collinear with its neighbours
        [0.90, 0.20, 0.90],
        [0.70, 0.25, 0.95],
        [0.75, 0.40, 0.85],
    ]
)
ORIENT_EULER_DEG = [
    [180, 0, 0],
    [175, 5, 20],
    [180, -5, 40],
    [178, 0, 45],
    [170, 8, 70],
    [180, 0, 90],
    [175, -10, 120],
]


def _distance_to_polyline(p: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Distance of each row of p to the polyline (union of its closed segments)."""
    best = np.full(len(p), np.inf)
    for a, b in itertools.pairwise(points):
        ab = b - a
        t = np.clip((p - a) @ ab / (ab @ ab), 0.0, 1.0)
        best = np.minimum(best, np.linalg.norm(p - (a + t[:, None] * ab), axis=1))
    return best


def _dense_s(path: SmoothPath, count: int = 200_001) -> np.ndarray:
    """Uniform samples plus every piece boundary and station (the blend midpoints)."""
    extra = np.concatenate([path.boundaries_m, path.stations_m])
    return np.unique(np.concatenate([np.linspace(0, path.length_m, count), extra]))


def _away_from(path: SmoothPath, s: np.ndarray, knots: np.ndarray, h: float) -> np.ndarray:
    """Samples at least 2h from every knot, so a central difference stays on one piece."""
    return s[np.min(np.abs(s[:, None] - knots[None]), axis=1) > 2 * h]


#: Every blend shape, the Bézier ones also with non-default shape parameters.
VARIANTS = {
    "clothoid": ("clothoid", None),
    "quintic": ("quintic", None),
    "quintic-short": ("quintic", {"tangent": 0.6}),
    "septic": ("septic", None),
    "septic-mixed": ("septic", {"reach": 0.6, "spread": 0.4}),
}
SHAPES = list(VARIANTS)


def _smooth(points, tolerance, orientations=None, *, variant: str, **kwargs) -> SmoothPath:
    shape, params = VARIANTS[variant]
    return smooth_corners(
        points, tolerance, orientations, shape=shape, shape_params=params, **kwargs
    )


@pytest.fixture(scope="module", params=SHAPES)
def any_seam(request) -> SmoothPath:
    """The seam with either blend shape (tests that hold for both)."""
    R = Rotation.from_euler("xyz", ORIENT_EULER_DEG, degrees=True).as_matrix()
    return _smooth(SEAM_M, 5 * MM, R, variant=request.param)


@pytest.fixture(scope="module")
def seam() -> SmoothPath:
    R = Rotation.from_euler("xyz", ORIENT_EULER_DEG, degrees=True).as_matrix()
    return smooth_corners(SEAM_M, 5 * MM, R)


# --- tolerance and corner error --------------------------------------------------------


@pytest.mark.parametrize("shape", SHAPES)
@pytest.mark.parametrize("tol_mm", [0.5, 5.0, 20.0])
def test_path_stays_within_tolerance_and_corner_error_is_exact(tol_mm, shape):
    path = _smooth(SEAM_M, tol_mm * MM, variant=shape)
    s = _dense_s(path)
    distance = _distance_to_polyline(path.position(s), SEAM_M)
    assert distance.max() <= tol_mm * MM * (1 + 1e-12)
    # per corner: the dense maximum over its blend equals the stated corner error
    for i in np.flatnonzero(path.blend_length_m):
        mid = path.stations_m[i]
        on_blend = np.abs(s - mid) <= 0.5 * path.blend_length_m[i]
        assert distance[on_blend].max() == pytest.approx(path.corner_error_m[i], abs=1e-12)
        nearest_to_corner = np.linalg.norm(path.position(s[on_blend]) - SEAM_M[i], axis=1).min()
        assert nearest_to_corner == pytest.approx(path.apex_deviation_m[i], rel=1e-9)
    assert np.all(path.corner_error_m <= tol_mm * MM * (1 + 1e-12))


@pytest.mark.parametrize("shape", SHAPES)
def test_small_tolerance_uses_it_fully_at_every_corner(shape):
    path = _smooth(SEAM_M, 0.5 * MM, fit="full", variant=shape)
    corners = np.flatnonzero(path.corner_angle_rad)
    np.testing.assert_allclose(path.corner_error_m[corners], 0.5 * MM, rtol=1e-12)


@pytest.mark.parametrize("shape", SHAPES)
def test_corner_measure_bounds_the_distance_from_the_corner_point(shape):
    path = _smooth(SEAM_M, 2 * MM, measure="corner", fit="full", variant=shape)
    p = path.position(_dense_s(path))
    for i in np.flatnonzero(path.corner_angle_rad):
        assert np.linalg.norm(p - SEAM_M[i], axis=1).min() == pytest.approx(2 * MM, rel=1e-9)


@pytest.mark.parametrize("shape", SHAPES)
def test_large_tolerance_shrinks_blends_to_half_segments_without_overlap(shape):
    path = _smooth(SEAM_M, 0.2, variant=shape)  # far more than any segment allows
    seg = np.linalg.norm(np.diff(SEAM_M, axis=0), axis=1)
    for i in np.flatnonzero(path.corner_angle_rad):
        # the blend's ends A, E lie on the segments, at most half of each away
        a = path.position(path.stations_m[i] - 0.5 * path.blend_length_m[i])[0]
        e = path.position(path.stations_m[i] + 0.5 * path.blend_length_m[i])[0]
        assert np.linalg.norm(a - SEAM_M[i]) <= 0.5 * seg[i - 1] * (1 + 1e-12)
        assert np.linalg.norm(e - SEAM_M[i]) <= 0.5 * seg[i] * (1 + 1e-12)
        assert path.corner_error_m[i] < 0.2
    assert np.all(np.diff(path.boundaries_m) > 0)
    assert _distance_to_polyline(path.position(_dense_s(path)), SEAM_M).max() <= 0.2


@pytest.mark.parametrize(
    ("shape", "too_short"),
    [("clothoid", 10), ("septic", 7)],  # the 23 mm last segment; the septic: 56 mm > 48 mm
)
def test_paper_contour_at_5_mm(shape, too_short):
    points = POINTS_MM * MM
    path = smooth_corners(points, 5 * MM, shape=shape)
    s = _dense_s(path)
    p = path.position(s)
    assert _distance_to_polyline(p, points).max() <= 5 * MM * (1 + 1e-12)
    np.testing.assert_allclose(path.position([0.0, path.length_m]), points[[0, -1]], atol=1e-15)
    arc = np.linalg.norm(np.diff(p, axis=0), axis=1).sum()
    assert arc < np.linalg.norm(np.diff(points, axis=0), axis=1).sum()
    with pytest.raises(CornerSmoothingError, match=rf"corner at points_m\[{too_short}\]"):
        smooth_corners(points, 5 * MM, fit="full", shape=shape)


@pytest.mark.parametrize("shape", SHAPES)
def test_blend_fraction_scales_each_corner(shape):
    full = _smooth(SEAM_M, 5 * MM, variant=shape)
    fraction = np.linspace(0.2, 1.0, len(SEAM_M))
    part = _smooth(SEAM_M, 5 * MM, blend_fraction=fraction, variant=shape)
    corners = np.flatnonzero(full.corner_angle_rad)
    # the clothoid pair is self-similar: length and error scale with the fraction
    np.testing.assert_allclose(
        part.blend_length_m[corners], fraction[corners] * full.blend_length_m[corners], rtol=1e-14
    )
    np.testing.assert_allclose(
        part.corner_error_m[corners], fraction[corners] * full.corner_error_m[corners], rtol=1e-14
    )
    dense = _distance_to_polyline(part.position(_dense_s(part)), SEAM_M)
    assert dense.max() == pytest.approx(part.corner_error_m.max(), rel=1e-9)
    for bad, match in (
        (0.0, r"blend_fraction\[1\] = 0.0 is not in \(0, 1\]"),
        ([0.5, 1.0], "one per"),
    ):
        with pytest.raises(CornerSmoothingError, match=match):
            smooth_corners(SEAM_M, 5 * MM, blend_fraction=bad)


def test_quintic_is_the_septic_of_its_degree_elevation():
    # raising the quintic's degree twice (Farin, Curves and Surfaces for CAGD, 5th ed.,
    # section 5.1: Q_k = k/(n+1) P_(k-1) + (1 - k/(n+1)) P_k) puts its control points at
    # t = (0, 5/14, 5/7, 13/14): the septic of reach 13/14 and spread 10/13, the same curve
    # with the same parameter, so the septic family holds the quintic reference
    quintic = smooth_corners(SEAM_M, 2 * MM, shape="quintic")
    septic = smooth_corners(SEAM_M, 2 * MM, shape="septic",
                            shape_params={"reach": 13 / 14, "spread": 10 / 13})  # fmt: skip
    np.testing.assert_allclose(septic.boundaries_m, quintic.boundaries_m, rtol=0, atol=1e-14)
    s = np.linspace(0.0, quintic.length_m, 5001)
    for order in range(4):
        np.testing.assert_allclose(septic.derivative(s, order), quintic.derivative(s, order),
                                   rtol=1e-9, atol=1e-9)  # fmt: skip


def test_collinear_point_gets_no_blend_and_lies_on_the_path(seam):
    assert seam.corner_angle_rad[3] == 0.0 and seam.blend_length_m[3] == 0.0
    np.testing.assert_allclose(seam.position(seam.stations_m[3])[0], SEAM_M[3], atol=1e-15)
    straight = smooth_corners([[0, 0, 0], [1, 1, 1], [2, 2, 2]], 1 * MM)
    assert straight.piece_kinds == ("line", "line")
    assert straight.length_m == pytest.approx(np.sqrt(12), rel=1e-15)


# --- G2 continuity and exact derivatives ---------------------------------------------------


def test_g2_at_every_join(any_seam):
    seam = any_seam
    joins = seam.boundaries_m[1:-1]
    assert len(joins) == len(seam.piece_kinds) - 1 >= 8
    for k in (0, 1, 2):  # position, unit tangent, curvature vector
        left, right = seam.derivative(joins, k, "left"), seam.derivative(joins, k, "right")
        np.testing.assert_allclose(left, right, rtol=0, atol=1e-9)
    np.testing.assert_allclose(
        seam.curvature(joins, "left"), seam.curvature(joins, "right"), rtol=0, atol=1e-9
    )
    # curvature is really there (not all zero) and the 3rd derivative does jump
    assert seam.curvature(_dense_s(seam, 10_001)).max() > 10.0
    third = seam.derivative(joins, 3, "left") - seam.derivative(joins, 3, "right")
    assert np.abs(third).max() > 1.0


def test_quintic_parameter_has_unit_speed_on_lines_and_continuous_speed(any_seam):
    seam = any_seam
    s = _dense_s(seam, 100_001)
    speed = np.linalg.norm(seam.derivative(s, 1), axis=1)
    joins = seam.boundaries_m[1:-1]
    np.testing.assert_allclose(
        np.linalg.norm(seam.derivative(joins, 1, "left"), axis=1), 1, atol=1e-12
    )
    # continuous and bounded away from zero (midpoint speed: quintic 5/8 cos(θ/2), septic
    # (15 − 23α)/(32α) cos(θ/2) = 0.62 cos(θ/2), θ ≤ 115° here); at most the largest
    # hodograph control vector (the septic-mixed inner step (β − 2α)/α = 3 end steps),
    # and at most 1 where every inner control-point step is at most the end step λ/n,
    # as for both defaults
    assert speed.min() > 0.1 and speed.max() < 3.0 + 1e-12
    defaults = BLEND_SHAPES[seam.shape]
    if defaults and all(np.all(v == defaults[k]) for k, v in seam.shape_params.items()):
        assert speed.max() <= 1 + 1e-12
    assert seam.is_arc_length == (seam.shape == "clothoid")
    if seam.shape != "clothoid":
        assert np.abs(speed - 1).max() > 0.1  # truly not an arc-length parameter in blends


def test_arc_length_parameter():
    R = Rotation.from_euler("xyz", ORIENT_EULER_DEG, degrees=True).as_matrix()
    seam = smooth_corners(SEAM_M, 5 * MM, R, shape="clothoid")
    s = _dense_s(seam, 400_001)
    np.testing.assert_allclose(np.linalg.norm(seam.derivative(s, 1), axis=1), 1.0, atol=1e-15)
    chords = np.linalg.norm(np.diff(seam.position(s), axis=0), axis=1).sum()
    assert chords == pytest.approx(seam.length_m, rel=1e-9)  # chord error ~ κ² h² L / 24


@pytest.mark.parametrize("order", [1, 2, 3])
def test_position_derivatives_match_finite_differences(any_seam, order):
    seam = any_seam
    h = 1e-6  # the tight septic blend has |p'''| ~ 1e5 /m²: truncation h² |p'''| / 6 < 1e-7
    s = _away_from(seam, np.linspace(0, seam.length_m, 3001)[1:-1], seam.boundaries_m, h)
    fd = (seam.derivative(s + h, order - 1) - seam.derivative(s - h, order - 1)) / (2 * h)
    exact = seam.derivative(s, order)
    scale = np.abs(exact).max()
    assert scale > 0
    np.testing.assert_allclose(fd, exact, rtol=0, atol=1e-6 * max(scale, 1.0))


def test_derivatives_are_vectorised_over_s(seam):
    s = np.linspace(0, seam.length_m, 57)
    for order in range(4):
        rows = seam.derivative(s, order)
        assert rows.shape == (57, 3)
        single = np.vstack([seam.derivative(x, order) for x in s])
        np.testing.assert_array_equal(rows, single)
    assert seam.evaluate(s).shape == (4, 57, 3)
    np.testing.assert_array_equal(seam(s, 2), seam.derivative(s, 2))
    assert seam.orientation(s).shape == (57, 4) and seam.angular_jerk(s).shape == (57, 3)


# --- orientation -------------------------------------------------------------------------------


def test_orientations_are_reached_at_the_stations(seam):
    R = Rotation.from_euler("xyz", ORIENT_EULER_DEG, degrees=True).as_matrix()
    np.testing.assert_allclose(seam.rotation(seam.stations_m), R, atol=1e-14)
    np.testing.assert_allclose(np.linalg.norm(seam.orientation(_dense_s(seam, 999)), axis=1), 1)
    q = Rotation.from_matrix(R).as_quat()[:, [3, 0, 1, 2]]  # scipy is scalar-last
    q[2] *= -1  # the same rotation: the path must not care about the sign
    other = smooth_corners(SEAM_M, 5 * MM, q)
    np.testing.assert_allclose(other.rotation(seam.stations_m), R, atol=1e-14)


def test_angular_velocity_and_its_derivatives_match_finite_differences(seam):
    h = 1e-5
    knots = np.union1d(seam.stations_m, seam.boundaries_m)
    s = _away_from(seam, np.linspace(0, seam.length_m, 1501)[1:-1], knots, h)
    Rp, Rm = seam.rotation(s + h), seam.rotation(s - h)
    omega_fd = Rotation.from_matrix(Rp @ np.swapaxes(Rm, 1, 2)).as_rotvec() / (2 * h)
    omega = seam.angular_velocity(s)
    assert np.abs(omega).max() > 0.1
    # central difference error <= h²/6 max|ω''| (+ rounding)
    bound = h**2 / 6 * np.abs(seam.angular_jerk(s)).max() + 1e-9
    np.testing.assert_allclose(omega_fd, omega, rtol=0, atol=bound)
    for order, lower in ((2, seam.angular_velocity), (3, seam.angular_acceleration)):
        fd = (lower(s + h) - lower(s - h)) / (2 * h)
        exact = seam.angular(s, order)
        np.testing.assert_allclose(fd, exact, rtol=0, atol=1e-7 * np.abs(exact).max())


def test_angular_velocity_and_acceleration_are_continuous_at_stations(seam):
    st = seam.stations_m[1:-1]
    for order in (1, 2):
        left, right = seam.angular(st, order, "left"), seam.angular(st, order, "right")
        np.testing.assert_allclose(left, right, atol=1e-12)
        # just inside each side the rate is small and tends to the join value (0)
        near = seam.angular(np.concatenate([st - 1e-7, st + 1e-7]), order)
        assert np.abs(near).max() < 1e-4 * np.abs(seam.angular(_dense_s(seam, 999), order)).max()


def test_no_orientation_says_so():
    path = smooth_corners(SEAM_M, 1 * MM)
    assert not path.has_orientation
    with pytest.raises(ValueError, match="no orientations"):
        path.orientation(0.0)


# --- bad input -------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("points", "match"),
    [
        ([[0, 0, 0]], r"at least 2 points, got 1"),
        ([[0, 0, 0], [1, 0]], r"shape \(N, 3\)"),
        ([[0, 0, 0], [1, np.nan, 0], [2, 0, 0]], r"points_m\[1, 1\] = nan is not finite"),
        ([[0, 0, 0], [1, 0, 0], [1, 0, 0], [1, 1, 0]], r"points_m\[1\] and points_m\[2\] coincide"),
        ([[0, 0, 0], [1, 0, 0], [0.5, 0, 0]], r"reverses \(180° turn\) at points_m\[1\]"),
        ("abc", r"points_m must be a numeric array"),
    ],
)
def test_bad_points_raise_naming_the_value(points, match):
    with pytest.raises(CornerSmoothingError, match=match):
        smooth_corners(points, 1 * MM)


@pytest.mark.parametrize("tol", [0.0, -1e-3, np.nan, np.inf, [1e-3, 2e-3], "0.01", True, np.True_,
                                 1e-9, 0.99e-6, 0.01 + 0j, None])  # fmt: skip
def test_bad_tolerance_raises(tol):
    # below 1 µm: a 1 nm tolerance's path did not finish timing within a minute
    message = r"tolerance_m must be finite and at least 1e-06 m"
    with pytest.raises(CornerSmoothingError, match=message):
        smooth_corners(SEAM_M, tol)


def test_tolerance_too_large_for_half_a_segment_raises_naming_the_corner():
    with pytest.raises(CornerSmoothingError, match=r"corner at points_m\[1\].*half of the shorter"):
        smooth_corners([[0, 0, 0], [0.1, 0, 0], [0.1, 0.1, 0]], 0.06, fit="full")


@pytest.mark.parametrize("gap_m", [1e-8, 1.9e-6])
def test_a_segment_too_short_for_a_1_um_blend_raises_naming_the_corner(gap_m):
    # CAD noise: a short segment at a 90° corner; shrunk into half of it, the blends
    # would reach 5 nm and 0.95 µm along the segments (curvature ~1e8 and 2e6 1/m)
    points = np.array([[0.0, 0.0, 0.0], [0.2, 0.0, 0.0], [0.2, gap_m, 0.0], [0.2, 0.2, 0.0]])
    match = (
        rf"corner at points_m\[1\] \(turn 90 deg\): half of the shorter adjacent "
        rf"segment, {gap_m / 2:.3g} m, leaves room for a blend of .* m along each segment only"
    )
    with pytest.raises(CornerSmoothingError, match=match):
        smooth_corners(points, 5 * MM)
    wider = points.copy()
    wider[2, 1] = 2.1e-6  # room for a blend of 1.05 µm along each segment: smoothed
    assert smooth_corners(wider, 5 * MM).corner_error_m[1] > 0


def test_bad_orientations_and_options_raise():
    R = Rotation.from_euler("xyz", ORIENT_EULER_DEG, degrees=True).as_matrix()
    with pytest.raises(CornerSmoothingError, match=r"one per point, got shape \(6, 3, 3\)"):
        smooth_corners(SEAM_M, 1 * MM, R[:-1])
    bad = R.copy()
    bad[4] *= 1.01
    with pytest.raises(CornerSmoothingError, match=r"orientations\[4\] is not a unit rotation"):
        smooth_corners(SEAM_M, 1 * MM, bad)
    bad[4] = np.diag([1.0, 1.0, -1.0])  # a reflection
    with pytest.raises(CornerSmoothingError, match=r"orientations\[4\]"):
        smooth_corners(SEAM_M, 1 * MM, bad)
    quats = np.tile([1.0, 0, 0, 0], (len(SEAM_M), 1))
    quats[2, 1] = np.nan
    with pytest.raises(CornerSmoothingError, match=r"orientations\[2\] is not finite"):
        smooth_corners(SEAM_M, 1 * MM, quats)
    with pytest.raises(CornerSmoothingError, match=r"measure must be"):
        smooth_corners(SEAM_M, 1 * MM, measure="apex")
    with pytest.raises(CornerSmoothingError, match=r"fit must be"):
        smooth_corners(SEAM_M, 1 * MM, fit="exact")


def test_bad_s_raises(seam):
    with pytest.raises(ValueError, match=r"s = -0.1 m is outside the path"):
        seam.position([0.0, -0.1])
    with pytest.raises(ValueError, match=r"non-finite"):
        seam.position([np.nan])
    with pytest.raises(ValueError, match=r"order must be 0, 1, 2 or 3"):
        seam.derivative(0.0, 4)
    with pytest.raises(ValueError, match=r"side must be"):
        seam.derivative(0.0, 1, side="middle")


# --- random polylines, extreme angles ------------------------------------------------------------


def _random_polyline(rng, count):
    steps = rng.normal(size=(count - 1, 3)) * rng.uniform(0.01, 0.5, (count - 1, 1))
    return np.cumsum(np.vstack([rng.uniform(-1, 1, 3), steps]), axis=0)


@pytest.mark.parametrize("seed", range(12))
def test_random_polylines_hold_tolerance_and_g2(seed):
    shape = SHAPES[seed % len(SHAPES)]
    rng = np.random.default_rng(seed)
    points = _random_polyline(rng, int(rng.integers(2, 9)))
    tol = float(rng.uniform(1e-4, 2e-2))
    path = _smooth(points, tol, variant=shape)
    s = _dense_s(path, 50_001)
    assert _distance_to_polyline(path.position(s), points).max() <= tol * (1 + 1e-12)
    np.testing.assert_allclose(path.position([0, path.length_m]), points[[0, -1]], atol=1e-14)
    joins = path.boundaries_m[1:-1]
    for k in (0, 1, 2):
        np.testing.assert_allclose(
            path.derivative(joins, k, "left"), path.derivative(joins, k, "right"), atol=1e-9
        )
    assert np.all(np.diff(path.boundaries_m) > 0)


@pytest.mark.parametrize("shape", SHAPES)
@pytest.mark.parametrize("turn_deg", [1e-5, 0.01, 90.0, 179.0, 179.999])
def test_extreme_turning_angles(turn_deg, shape):
    a = np.radians(turn_deg)
    points = np.array([[0.0, 0, 0], [1, 0, 0], [1 + np.cos(a), np.sin(a), 0]])
    path = _smooth(points, 1e-3, variant=shape)
    assert path.corner_angle_rad[1] == pytest.approx(a, rel=1e-9)
    s = _dense_s(path, 100_001)
    distance = _distance_to_polyline(path.position(s), points)
    assert distance.max() <= 1e-3 * (1 + 1e-12)
    assert distance.max() == pytest.approx(path.corner_error_m[1], rel=1e-6, abs=1e-15)
    # G2 to 1e-9 relative to the largest curvature: s is a double, and near 180° the blend
    # is ~1e-8 m long, so a rounding of s by 1e-16 m moves κ by θ δs / ℓ² ~ 3e-8 1/m
    joins = path.boundaries_m[1:-1]
    kappa = path.curvature(joins, "left")
    np.testing.assert_allclose(
        kappa, path.curvature(joins, "right"), rtol=0, atol=1e-9 * max(1.0, kappa.max())
    )
    # the tangent turns by exactly the corner angle
    t0, t1 = path.derivative([0.0, path.length_m], 1)
    assert np.arctan2(np.linalg.norm(np.cross(t0, t1)), t0 @ t1) == pytest.approx(a, rel=1e-9)


# --- optimiser-chosen blends (optim.choose_corner_blends) ----------------------------------

ONE_CORNER_M = np.array([[0.85, -0.20, 1.0], [1.0, -0.20, 1.0], [1.0, 0.0, 1.02]])
DOWN = np.diag([-1.0, 1.0, -1.0])


@pytest.fixture(scope="module")
def rb08a3():
    import kinematics

    return kinematics.load_robot("rb08a3")


def _q_start(robot, point):
    T0 = np.eye(4)
    T0[:3, :3], T0[:3, 3] = DOWN, point
    return robot.ik_nearest(T0, np.radians([0.0, -90.0, 0.0, 0.0, -90.0, 0.0]))


@pytest.mark.slow
def test_chosen_blend_stays_in_tolerance_and_is_no_slower_than_its_start(rb08a3):
    from optim import PathProblem, choose_corner_blends
    from planning import joint_path

    q0 = _q_start(rb08a3, ONE_CORNER_M[0])
    settings = {"check_period_s": 2e-3}  # the fine solves' dense check (cost: IK per sample)
    choice = choose_corner_blends(rb08a3, ONE_CORNER_M, 5 * MM, q0, rotation=DOWN,
                                  vary=("spread", "fraction"), max_evaluations=3, step=0.3,
                                  coarse_grid=12, coarse_check_s=2e-3, fine_grid=16,
                                  **settings)  # fmt: skip
    assert 1 <= choice.evaluations == len(choice.history_s) <= 3
    assert choice.solution.success and choice.start_solution.success
    # the tolerance, densely, against the polyline itself
    path = choice.path
    distance = _distance_to_polyline(path.position(_dense_s(path, 50_001)), ONE_CORNER_M)
    assert distance.max() <= 5 * MM * (1 + 1e-12)
    assert set(choice.values) == {"spread", "fraction"}
    for value in choice.values.values():
        assert np.all((value >= 0.2) & (value <= 1.0))
    corner = path.blend_length_m > 0  # the ends' values are not used
    np.testing.assert_array_equal(
        path.shape_params["spread"][corner], choice.values["spread"][corner]
    )
    # no slower than the default blend it started from, re-solved here independently
    start = smooth_corners(ONE_CORNER_M, 5 * MM)
    reference = PathProblem(rb08a3, joint_path(rb08a3, start, q0, rotation=DOWN),
                            grid_points=16, **settings).solve_min_time()  # fmt: skip
    assert reference.success
    assert choice.solution.total_time_s <= reference.total_time_s * (1 + 1e-9)
    assert choice.gain_s >= 0.0 and choice.improved == (choice.gain_s > 0)


def test_chosen_blend_is_no_slower_than_any_candidate_start_on_the_judged_grid(rb08a3):
    # the guarantee of choose_corner_blends: every candidate start (the default septic,
    # then the quintic Hermite blend as the septic of reach 13/14, spread 10/13) is solved
    # on the fine grid, and the choice is the fastest there of them and the search winner
    from optim import QUINTIC_AS_SEPTIC, PathProblem, choose_corner_blends
    from planning import joint_path

    q0 = _q_start(rb08a3, ONE_CORNER_M[0])
    settings = {"check_period_s": 2e-3}  # the dense check: IK per sample (2 ms: the longest)
    choice = choose_corner_blends(rb08a3, ONE_CORNER_M, 5 * MM, q0, rotation=DOWN,
                                  max_evaluations=2, step=0.3, coarse_grid=10,
                                  coarse_check_s=2e-3, fine_grid=12, **settings)  # fmt: skip
    assert choice.fine_grid == 12 and len(choice.candidate_solutions) == 2
    assert choice.candidate_solutions[0] is choice.start_solution
    corner = choice.path.blend_length_m > 0
    quintic_values = choice.candidates[1]
    for key, value in QUINTIC_AS_SEPTIC.items():
        np.testing.assert_array_equal(quintic_values[key][corner], value)
    np.testing.assert_array_equal(quintic_values["fraction"][corner], 1.0)
    times = [sol.total_time_s for sol in choice.candidate_solutions]
    assert all(sol.success for sol in choice.candidate_solutions)
    for t in times:
        assert choice.solution.total_time_s <= t
    np.testing.assert_array_equal(choice.candidate_gains_s,
                                  np.array(times) - choice.solution.total_time_s)  # fmt: skip
    assert np.all(choice.candidate_gains_s >= 0.0)
    assert choice.search_start == int(np.argmin(times))
    # the quintic candidate is the quintic Hermite blend itself, re-solved here
    # independently on the same (judged) grid (the septic start: the test above)
    quintic = smooth_corners(ONE_CORNER_M, 5 * MM, shape="quintic")
    reference = PathProblem(rb08a3, joint_path(rb08a3, quintic, q0, rotation=DOWN),
                            grid_points=12, **settings).solve_min_time()  # fmt: skip
    assert reference.success
    assert times[1] == pytest.approx(reference.total_time_s, rel=1e-6)
    assert choice.solution.total_time_s <= reference.total_time_s * (1 + 1e-6)
    assert choice.improved == (choice.gain_s > 0)


def test_with_fine_refinements_the_choice_is_judged_on_each_path_s_refined_grid(rb08a3):
    from optim import PathProblem, choose_corner_blends
    from planning import joint_path

    q0 = _q_start(rb08a3, ONE_CORNER_M[0])
    settings = {"check_period_s": 2e-3}
    choice = choose_corner_blends(rb08a3, ONE_CORNER_M, 5 * MM, q0, rotation=DOWN,
                                  max_evaluations=2, step=0.3, coarse_grid=10,
                                  coarse_check_s=2e-3, fine_grid=12, fine_refinements=1,
                                  **settings)  # fmt: skip
    quintic = smooth_corners(ONE_CORNER_M, 5 * MM, shape="quintic")
    unrefined = PathProblem(rb08a3, joint_path(rb08a3, quintic, q0, rotation=DOWN),
                            grid_points=12, **settings)  # fmt: skip
    plain = unrefined.solve_min_time()
    judged = choice.candidate_solutions[1]  # the quintic, on its grid refined once
    assert judged.success and plain.success
    assert judged.trajectory.law.s_m.size > unrefined.knots_m.size  # more knots
    assert judged.total_time_s <= plain.total_time_s * (1 + 1e-9)  # so no slower
    for sol in choice.candidate_solutions:
        assert choice.solution.total_time_s <= sol.total_time_s
    with pytest.raises(ValueError, match="fine_refinements must be an int >= 0"):
        choose_corner_blends(rb08a3, ONE_CORNER_M, 5 * MM, q0, rotation=DOWN,
                             fine_refinements=-1)  # fmt: skip


def test_search_on_the_judged_grid_takes_its_first_trial_from_the_start_s_fine_solve(
    rb08a3, monkeypatch
):
    # coarse_grid = fine_grid, the same check period: the first trial is the same NLP as
    # the search start's fine solve's first stage, so its T is taken from it, not re-solved
    import optim.corner_blends as blends
    from optim import PathProblem, choose_corner_blends
    from planning import joint_path

    built = []

    class Counting(PathProblem):
        def __init__(self, *args, **kwargs):
            built.append(kwargs.get("grid_points"))
            super().__init__(*args, **kwargs)

    monkeypatch.setattr(blends, "PathProblem", Counting)
    q0 = _q_start(rb08a3, ONE_CORNER_M[0])
    choice = choose_corner_blends(rb08a3, ONE_CORNER_M, 5 * MM, q0, rotation=DOWN,
                                  max_evaluations=2, step=0.3, coarse_grid=12,
                                  coarse_check_s=2e-3, fine_grid=12,
                                  check_period_s=2e-3)  # fmt: skip
    start = choice.candidate_solutions[choice.search_start]
    # the first trial's T is the stage-1 time of the start's fine solve, as an independent
    # stage-1 solve of that path on the same grid gives it
    assert choice.history_s[0] == start.first_stage_time_s
    path = choice.start_path if choice.search_start == 0 else None
    if path is not None:
        joints = joint_path(rb08a3, path, q0, rotation=DOWN)
        alone = PathProblem(rb08a3, joints, grid_points=12, check_period_s=2e-3)
        alone = alone.solve_min_time(lexicographic=False, exact=False)
        assert alone.total_time_s == choice.history_s[0]
    # problems built: a fine one per candidate start (and the winner, if it is none of
    # them), a coarse one per trial but the first
    assert choice.fine_evaluations in (len(choice.candidates), len(choice.candidates) + 1)
    assert len(built) == choice.fine_evaluations + choice.evaluations - 1


def test_blend_search_rejects_bad_options(rb08a3):
    from optim import choose_corner_blends

    q0 = _q_start(rb08a3, ONE_CORNER_M[0])
    for kwargs, match in (
        ({"vary": ("tangent",)}, r"vary must be distinct names among"),
        ({"vary": ()}, r"vary must be"),
        ({"start": {"bend": 0.5}}, r"start has \['bend'\]"),
        ({"lower": 1.0}, r"lower must be a number in \(0, 1\)"),
        ({"max_evaluations": 0}, r"max_evaluations must be an int >= 1"),
        ({"shape": "spline"}, r"shape must be one of"),
        ({"start": {"spread": 0.1}}, r"start values must be in \[lower, 1\]"),
        ({"candidates": [{"reach": 0.5}], "vary": ("spread",)}, r"sets \['reach'\], not varied"),
    ):
        with pytest.raises(ValueError, match=match):
            choose_corner_blends(rb08a3, ONE_CORNER_M, 5 * MM, q0, rotation=DOWN, **kwargs)
