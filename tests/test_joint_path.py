"""planning.joint_path: q(s) on one IK branch, its exact derivatives and its errors.

References: the robot's own FK (pose reproduced), its closed-form IK (``ik_nearest``,
same branch), five-point central differences of q(s) solved by IK at s ± kh (every
derivative), the RB08A3 exported to URDF and reloaded (same q(s)), a URDF arm with an
offset wrist (numerical IK), and the path geometry (where a symmetric path must be
singular, where the workspace ends).
"""

from __future__ import annotations

import dataclasses
import itertools
import re

import numpy as np
import pytest
from robot_variants import rb08a3_urdf
from scipy.spatial.transform import Rotation

import planning
from kinematics import JointLimits, UnreachablePoseError
from planning import (
    JointLimitPathError,
    JointPathError,
    PathUnreachableError,
    SingularPathError,
    dense_joint_check,
    joint_motion,
    joint_path,
    smooth_corners,
)
from studies.cartesian_blend import POINTS_MM

MM = 1e-3
# A seam in front of the RB08A3 with the tool tilting around "pointing down".
SEAM_M = np.array(
    [
        [0.80, -0.25, 1.00],
        [1.00, -0.25, 1.00],
        [1.00, -0.05, 1.05],
        [0.85, 0.05, 1.00],
        [0.95, 0.25, 0.95],
    ]
)
TILT_DEG = [[180, 0, 0], [175, 5, 20], [180, -6, 40], [172, 0, 60], [180, 4, 90]]
H = 2e-4  # m, finite-difference step along s


def _seam_path(tolerance=5 * MM):
    R = Rotation.from_euler("xyz", TILT_DEG, degrees=True).as_matrix()
    return smooth_corners(SEAM_M, tolerance, R)


def _tool_down(position) -> np.ndarray:
    """Pose with the tool pointing down (R = diag(-1, 1, -1), as in 'ready') at ``position``."""
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = np.diag([-1.0, 1.0, -1.0]), position
    return T


READY = np.radians([0.0, -90.0, 0.0, 0.0, -90.0, 0.0])  # the RB08A3 file's 'ready'


def _start(robot, path):
    return robot.ik_nearest(path.pose(0.0)[0], READY)


@pytest.fixture(scope="module")
def seam_path():
    return _seam_path()


@pytest.fixture(scope="module")
def seam_joints(rb08a3, seam_path):
    return joint_path(rb08a3, seam_path, _start(rb08a3, seam_path))


def _interior(path, count=400):
    s = np.linspace(0, path.length_m, count)[1:-1]
    knots = np.union1d(path.boundaries_m, path.stations_m)
    return s[np.min(np.abs(s[:, None] - knots[None]), axis=1) > 3 * H]


def _five_point(jp, s, order):
    """d/ds of the (order−1)-th derivative by a five-point stencil of jp.evaluate."""
    f = [jp.evaluate(s + k * H).derivative(order - 1) for k in (2, 1, -1, -2)]
    return (-f[0] + 8 * f[1] - 8 * f[2] + f[3]) / (12 * H)


# --- the joint path ----------------------------------------------------------------------


def test_fk_reproduces_the_path_pose(rb08a3, seam_path, seam_joints):
    g = seam_joints.grid
    np.testing.assert_allclose(rb08a3.fk(g.q_rad), seam_path.pose(g.s_m), rtol=0, atol=1e-9)
    s = np.random.default_rng(3).uniform(0, seam_path.length_m, 500)
    np.testing.assert_allclose(
        rb08a3.fk(seam_joints.evaluate(s).q_rad), seam_path.pose(s), rtol=0, atol=1e-9
    )
    assert seam_joints.max_pose_error_m < 1e-9
    assert np.all(np.diff(g.s_m) <= 5 * MM + 1e-15)
    assert set(seam_path.boundaries_m) <= set(g.s_m)


def test_stays_on_the_branch_of_q_start(rb08a3, seam_path, seam_joints):
    s = np.linspace(0, seam_path.length_m, 301)
    q = seam_joints.evaluate(s).q_rad
    nearest = rb08a3.ik_nearest(seam_path.pose(s), q)  # closed form, independent of Newton
    np.testing.assert_allclose(q, nearest, rtol=0, atol=1e-9)
    np.testing.assert_allclose(q[0], _start(rb08a3, seam_path), atol=1e-12)
    assert np.abs(np.diff(q, axis=0)).max() < 0.1  # continuous


@pytest.mark.parametrize("order", [1, 2, 3])
def test_derivatives_match_finite_differences_of_ik(seam_path, seam_joints, order):
    s = _interior(seam_path, 120)
    exact = seam_joints.evaluate(s).derivative(order)
    fd = _five_point(seam_joints, s, order)
    scale = np.abs(exact).max()
    assert scale > 0.5
    np.testing.assert_allclose(fd, exact, rtol=0, atol=2e-6 * scale)


def test_grid_values_equal_the_evaluation_at_grid_points(seam_joints):
    g = seam_joints.grid
    again = seam_joints.evaluate(g.s_m)
    for order in range(4):
        np.testing.assert_allclose(again.derivative(order), g.derivative(order), atol=1e-9)


def test_third_derivative_jumps_only_at_piece_boundaries(seam_path, seam_joints):
    joins = seam_path.boundaries_m[1:-1]
    left, right = seam_joints.evaluate(joins, "left"), seam_joints.evaluate(joins, "right")
    for order in (0, 1, 2):  # G2 path, smooth-step orientation: q, q', q'' continuous
        np.testing.assert_allclose(left.derivative(order), right.derivative(order), atol=1e-9)
    assert np.abs(left.d3q_rad_m3 - right.d3q_rad_m3).max() > 1.0


def test_evaluation_is_vectorised(seam_joints, seam_path):
    s = np.linspace(0, seam_path.length_m, 9)
    rows = seam_joints.evaluate(s)
    assert rows.q_rad.shape == rows.d3q_rad_m3.shape == (9, 6)
    for k, x in enumerate(s):
        one = seam_joints.evaluate(x)
        np.testing.assert_allclose(one.d2q_rad_m2[0], rows.d2q_rad_m2[k], atol=1e-9)


def test_paper_contour_constant_orientation(rb08a3):
    points = POINTS_MM * MM
    path = smooth_corners(points, 5 * MM)
    R = rb08a3.fk(rb08a3.configurations["ready"])[:3, :3]
    np.testing.assert_allclose(R, _tool_down(points[0])[:3, :3], atol=1e-15)
    jp = joint_path(
        rb08a3, path, rb08a3.ik_nearest(_tool_down(points[0]), rb08a3.configurations["ready"])
    )
    np.testing.assert_allclose(jp.rotation, R, atol=1e-12)
    g = jp.grid
    np.testing.assert_allclose(rb08a3.fk(g.q_rad)[:, :3, 3], path.position(g.s_m), atol=1e-9)
    np.testing.assert_allclose(
        rb08a3.fk(g.q_rad)[:, :3, :3], np.broadcast_to(R, (g.s_m.size, 3, 3)), atol=1e-9
    )


# --- URDF robots --------------------------------------------------------------------------


def test_urdf_robot_gives_the_same_joint_path(rb08a3, seam_path, seam_joints, tmp_path):
    urdf = rb08a3_urdf(tmp_path)
    assert urdf.ik_method == "opw"
    other = joint_path(urdf, seam_path, _start(rb08a3, seam_path))
    np.testing.assert_allclose(other.grid.s_m, seam_joints.grid.s_m, atol=0)
    for order in range(4):
        scale = max(1.0, np.abs(seam_joints.grid.derivative(order)).max())
        np.testing.assert_allclose(
            other.grid.derivative(order), seam_joints.grid.derivative(order), atol=1e-9 * scale
        )


def test_numerical_ik_robot_follows_the_path(seam_path, tmp_path):
    robot = rb08a3_urdf(tmp_path, wrist_offset_m=0.02)
    assert robot.ik_method == "numerical"
    jp = joint_path(robot, seam_path, _start(robot, seam_path), step_m=10 * MM)
    g = jp.grid
    np.testing.assert_allclose(robot.fk(g.q_rad), seam_path.pose(g.s_m), atol=1e-9)
    s = _interior(seam_path, 30)
    exact = jp.evaluate(s).dq_rad_m
    np.testing.assert_allclose(_five_point(jp, s, 1), exact, atol=2e-6 * np.abs(exact).max())


# --- errors ----------------------------------------------------------------------------------


def test_unreachable_point_names_where_the_path_leaves_the_workspace(rb08a3, seam_path):
    path = smooth_corners([[0.95, -0.55, 1.0], [2.5, -0.55, 1.0]], 1 * MM)
    q0 = rb08a3.ik_nearest(_tool_down([0.95, -0.55, 1.0]), rb08a3.configurations["ready"])
    with pytest.raises(PathUnreachableError, match=r"leaves the workspace at s = ") as err:
        joint_path(rb08a3, path, q0)
    assert isinstance(err.value, UnreachablePoseError)
    s_out = err.value.s_m
    reach = rb08a3.ik(np.stack([_tool_down(p) for p in path.position([s_out - 5 * MM, s_out])]))
    assert not np.isnan(reach[0]).all() and np.isnan(reach[1]).all()


def test_unreachable_start_is_named(rb08a3):
    path = smooth_corners([[3.0, 0.0, 1.0], [3.1, 0.0, 1.0]], 1 * MM)
    with pytest.raises(PathUnreachableError, match=r"start pose \(s = 0 m\) is out of reach"):
        joint_path(rb08a3, path, READY)


def test_singularity_between_grid_points_is_found_and_named(rb08a3):
    # the wrist turns through q5 = 0 halfway along a symmetric path (q4 = q6 = 0)
    qa, qb = rb08a3.configurations["ready"].copy(), rb08a3.configurations["ready"].copy()
    qa[4], qb[4] = -0.3, 0.3
    Ta, Tb = rb08a3.fk(qa), rb08a3.fk(qb)
    path = smooth_corners([Ta[:3, 3], Tb[:3, 3]], 1 * MM, [Ta[:3, :3], Tb[:3, :3]])
    with pytest.raises(SingularPathError, match=r"crosses a singularity at s = ") as err:
        joint_path(rb08a3, path, qa)
    assert err.value.s_m == pytest.approx(0.5 * path.length_m, abs=1e-6)
    assert 0.5 * path.length_m not in joint_path_grid_points(path)


def joint_path_grid_points(path, step_m=5 * MM):
    n = int(np.ceil(path.length_m / step_m))
    return set(np.linspace(0, path.length_m, n + 1))


def test_singular_start_is_named(rb08a3):
    q = rb08a3.configurations["ready"].copy()
    q[4] = 0.0  # wrist singular
    T = rb08a3.fk(q)
    path = smooth_corners([T[:3, 3], T[:3, 3] + [0.1, 0, 0]], 1 * MM)
    with pytest.raises(SingularPathError, match=r"singular at s = 0 m: smallest singular"):
        joint_path(rb08a3, path, q)


def test_joint_limit_names_joint_s_and_value(rb08a3):
    # going straight down with the tool vertical needs |q5| > 135 deg below z ~ 0.5 m
    path = smooth_corners([[0.95, -0.55, 1.0], [0.95, -0.55, 0.4]], 1 * MM)
    q0 = rb08a3.ik_nearest(_tool_down([0.95, -0.55, 1.0]), rb08a3.configurations["ready"])
    with pytest.raises(JointLimitPathError, match=r"joint J5 leaves .* at s = 0\.31 m: q = -135\."):
        joint_path(rb08a3, path, q0)


def test_joint_limit_between_grid_points(rb08a3):
    # joints have extrema where the line passes closest to the base (s = 0.4 m), between
    # the grid points of a 0.3 m step; a limit just inside such an extremum must be found.
    path = smooth_corners([[0.8, -0.4, 1.0], [0.8, 0.4, 1.0]], 1 * MM)
    q0 = rb08a3.ik_nearest(_tool_down([0.8, -0.4, 1.0]), rb08a3.configurations["ready"])
    free = joint_path(rb08a3, path, q0, step_m=0.3)
    assert 0.4 not in set(free.grid.s_m)
    q_mid, q_grid = free.evaluate(0.4).q_rad[0], free.grid.q_rad
    above, below = q_mid - q_grid.max(axis=0), q_grid.min(axis=0) - q_mid
    j = int(np.argmax(np.maximum(above, below)))
    upper = above[j] > below[j]
    assert max(above[j], below[j]) > 1e-3  # a real interior extremum
    position = rb08a3.limits.position.copy()
    position[j, int(upper)] = q_mid[j] - 0.5 * above[j] if upper else q_mid[j] + 0.5 * below[j]
    tight = dataclasses.replace(
        rb08a3, limits=dataclasses.replace(rb08a3.limits, position=position)
    )
    assert isinstance(tight.limits, JointLimits)
    with pytest.raises(JointLimitPathError, match=rf"joint J{j + 1} leaves") as err:
        joint_path(tight, path, q0, step_m=0.3)
    assert err.value.s_m == pytest.approx(0.4, abs=0.02)


def test_q_start_on_another_branch_names_the_distance(rb08a3, seam_path):
    q0 = _start(rb08a3, seam_path)
    with pytest.raises(JointPathError, match=r"not on an IK branch .* is 0\.1 rad away"):
        joint_path(rb08a3, seam_path, q0 + np.array([0.1, 0, 0, 0, 0, 0]))
    flipped = q0 + np.array([0, 0, 0, np.pi, 0, np.pi])
    flipped[4] = -q0[4]  # the wrist-flip branch of the same pose: a valid start
    other = joint_path(rb08a3, seam_path, flipped)
    np.testing.assert_allclose(
        rb08a3.fk(other.grid.q_rad),
        rb08a3.fk(joint_path(rb08a3, seam_path, q0).grid.q_rad),
        atol=1e-9,
    )
    assert np.abs(other.grid.q_rad[:, 3] - q0[3]).min() > 1.0


def test_bad_arguments(rb08a3, seam_path):
    q0 = _start(rb08a3, seam_path)
    with pytest.raises(ValueError, match=r"q_start must be 6 finite joint angles"):
        joint_path(rb08a3, seam_path, q0[:5])
    with pytest.raises(ValueError, match=r"step_m must be finite and > 0, got 0"):
        joint_path(rb08a3, seam_path, q0, step_m=0)
    for value in ("a", None, 1j, True):  # numpy's own errors before
        with pytest.raises(
            TypeError, match=re.escape(f"step_m must be a real number, got {value!r}")
        ):
            joint_path(rb08a3, seam_path, q0, step_m=value)
    with pytest.raises(ValueError, match=r"rotation is only for paths without orientations"):
        joint_path(rb08a3, seam_path, q0, rotation=np.eye(3))
    timed = planning.line_path([0.8, 0, 1], [0.9, 0, 1], 0.1, 1.0, 5.0)
    with pytest.raises(ValueError, match=r"path must be a path of s .* lacks derivative"):
        joint_path(rb08a3, timed, q0)


# --- timing by the chain rule -----------------------------------------------------------------


def _smooth_profile(length_m: float, duration_s: float):
    """s(t) = L h(t/T), h the quintic smooth-step: rest to rest, derivatives exact."""
    h = np.polynomial.Polynomial([0, 0, 0, 10, -15, 6])

    def profile(t, order):
        return length_m * h.deriv(order)(np.asarray(t) / duration_s) / duration_s**order

    return profile


def test_chain_rule_matches_time_differences(rb08a3, seam_path, seam_joints):
    T = 3.0
    profile = _smooth_profile(seam_path.length_m, T)
    motion = dense_joint_check(seam_joints, profile, T)
    assert motion.time_s.size == 1501 and motion.time_s[-1] == T
    np.testing.assert_allclose(motion.qd_rad_s[[0, -1]], 0, atol=1e-15)
    np.testing.assert_allclose(motion.qdd_rad_s2[[0, -1]], 0, atol=1e-15)
    # five-point time differences at times whose s is away from every piece boundary
    dt = 1e-4
    t = np.linspace(0.05, T - 0.05, 200)
    knots = np.union1d(seam_path.boundaries_m, seam_path.stations_m)
    near = np.abs(profile(t, 0)[:, None] - knots[None]).min(axis=1)
    t = t[near > 3 * dt * np.abs(profile(t, 1)).max()]

    def at(times):
        return joint_motion(seam_joints, times, *(profile(times, k) for k in range(4)))

    exact = at(t)
    fields = ("q_rad", "qd_rad_s", "qdd_rad_s2", "qddd_rad_s3")
    for lower, higher in itertools.pairwise(fields):
        f = [getattr(at(t + k * dt), lower) for k in (2, 1, -1, -2)]
        fd = (-f[0] + 8 * f[1] - 8 * f[2] + f[3]) / (12 * dt)
        value = getattr(exact, higher)
        np.testing.assert_allclose(fd, value, rtol=0, atol=1e-6 * np.abs(value).max())
    ratios = motion.limit_ratios(rb08a3.limits)
    np.testing.assert_allclose(
        ratios["jerk"], np.abs(motion.qddd_rad_s3).max(axis=0) / rb08a3.limits.jerk, rtol=1e-15
    )
    assert set(ratios) == {"velocity", "acceleration", "jerk"}


def test_chain_rule_bad_input(seam_joints):
    with pytest.raises(ValueError, match=r"s_dot must be a finite 1-D array shaped like s"):
        joint_motion(seam_joints, [0.0, 1.0], [0.0, 0.1], [0.0], [0, 0], [0, 0])
    with pytest.raises(ValueError, match=r"period_s must be finite and > 0"):
        dense_joint_check(seam_joints, _smooth_profile(1.0, 1.0), 1.0, period_s=0.0)


def test_quintic_blends_give_the_same_guarantees(rb08a3):
    R = Rotation.from_euler("xyz", TILT_DEG, degrees=True).as_matrix()
    path = smooth_corners(SEAM_M, 5 * MM, R, shape="quintic")
    jp = joint_path(rb08a3, path, _start(rb08a3, path))
    np.testing.assert_allclose(rb08a3.fk(jp.grid.q_rad), path.pose(jp.grid.s_m), atol=1e-9)
    s = _interior(path, 60)
    for order in (1, 2, 3):
        exact = jp.evaluate(s).derivative(order)
        fd = _five_point(jp, s, order)
        np.testing.assert_allclose(fd, exact, rtol=0, atol=2e-6 * np.abs(exact).max())
