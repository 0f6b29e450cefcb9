"""Robot files, limits and forward kinematics against independent references."""

from __future__ import annotations

from importlib import resources

import numpy as np
import pytest
from dh_reference import dh_matrix

import kinematics
from kinematics import JointLimits, RobotModelError

DEG = np.pi / 180.0


def naive_fk(q, a, alpha, d):
    T = np.eye(4)
    for i in range(6):
        T = T @ dh_matrix(q[i], d[i], a[i], alpha[i])
    return T


# Table 1 of the seed paper, typed in here independently of the TOML file.
PAPER_TABLE_1 = {
    "a": np.array([100, 705, 135, 0, 0, 0]) * 1e-3,
    "alpha": np.array([-90, 0, -90, 90, 90, 0]) * DEG,
    "d": np.array([615, 0, 0, 755, 0, 85]) * 1e-3,
}
# Corke's Robotics Toolbox Puma560 (standard DH).
PUMA_RTB = {
    "a": np.array([0, 0.4318, 0.0203, 0, 0, 0]),
    "alpha": np.array([90, 0, -90, 90, -90, 0]) * DEG,
    "d": np.array([0.672, 0, 0.15005, 0.4318, 0, 0]),
}


def test_rb08a3_file_is_table_1(rb08a3):
    np.testing.assert_allclose(rb08a3.dh.a_m, PAPER_TABLE_1["a"], atol=1e-15)
    np.testing.assert_allclose(rb08a3.dh.alpha_rad, PAPER_TABLE_1["alpha"], atol=1e-15)
    np.testing.assert_allclose(rb08a3.dh.d_m, PAPER_TABLE_1["d"], atol=1e-15)
    np.testing.assert_array_equal(rb08a3.dh.theta_offset_rad, 0.0)


@pytest.mark.parametrize("name, table", [("rb08a3", PAPER_TABLE_1), ("puma560", PUMA_RTB)])
def test_fk_matches_naive_dh_product(name, table, rng):
    robot = kinematics.load_robot(name)
    lower, upper = robot.limits.position.T
    q = rng.uniform(lower, upper, size=(200, 6))
    expected = np.stack([naive_fk(qi, **table) for qi in q])
    np.testing.assert_allclose(robot.fk(q), expected, atol=1e-12)


def test_fk_known_poses(rb08a3, puma560):
    # RB08A3 at q = 0: x = a1 + a2 + a3, z = d1 - d4 + d6 (forearm down, flange folded up).
    np.testing.assert_allclose(rb08a3.fk(np.zeros(6))[:3, 3], [0.94, 0.0, -0.055], atol=1e-12)
    # Puma 560 'qz' position as printed by the Robotics Toolbox (+ base height 0.672 m).
    np.testing.assert_allclose(
        puma560.fk(np.zeros(6))[:3, 3], [0.4521, -0.15005, 0.672 + 0.4318], atol=1e-12
    )


def test_fk_batch_shapes(rb08a3, rng):
    q = rng.uniform(-1, 1, size=(3, 5, 6))
    T = rb08a3.fk(q)
    assert T.shape == (3, 5, 4, 4)
    np.testing.assert_allclose(T[2, 4], rb08a3.fk(q[2, 4]), atol=1e-15)
    frames = rb08a3.fk_frames(q)
    assert frames.shape == (3, 5, 7, 4, 4)
    np.testing.assert_allclose(frames[..., -1, :, :], T, atol=1e-15)
    np.testing.assert_allclose(frames[..., 0, :, :], np.broadcast_to(np.eye(4), (3, 5, 4, 4)))


def test_fk_rotation_is_orthonormal(robot, rng):
    R = robot.fk(rng.uniform(-np.pi, np.pi, size=(500, 6)))[..., :3, :3]
    np.testing.assert_allclose(
        R @ np.swapaxes(R, -1, -2), np.broadcast_to(np.eye(3), R.shape), atol=1e-13
    )
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-13)


def _rotation_log(R):
    """Axis-angle vector of a rotation matrix (small-angle safe enough for FD steps)."""
    angle = np.arccos(np.clip((np.trace(R) - 1) / 2, -1, 1))
    w = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]]) / 2
    return w if angle < 1e-12 else w * angle / np.sin(angle)


def test_jacobian_matches_finite_differences(robot, rng):
    for q in rng.uniform(-2, 2, size=(20, 6)):
        J = robot.jacobian(q)
        T0 = robot.fk(q)
        h = 1e-6
        numeric = np.empty((6, 6))
        for i in range(6):
            dq = np.zeros(6)
            dq[i] = h
            Tp, Tm = robot.fk(q + dq), robot.fk(q - dq)
            numeric[:3, i] = (Tp[:3, 3] - Tm[:3, 3]) / (2 * h)
            numeric[3:, i] = (
                _rotation_log(Tp[:3, :3] @ T0[:3, :3].T) - _rotation_log(Tm[:3, :3] @ T0[:3, :3].T)
            ) / (2 * h)
        np.testing.assert_allclose(J, numeric, atol=1e-7)
    assert robot.jacobian(rng.uniform(-1, 1, (4, 2, 6))).shape == (4, 2, 6, 6)


def test_limits_dataclass(rb08a3):
    limits = rb08a3.limits
    assert limits.position.shape == (6, 2) and limits.velocity.shape == (6,)
    doubled = limits.scaled(2.0)
    np.testing.assert_allclose(doubled.velocity, 2 * limits.velocity)
    np.testing.assert_allclose(doubled.acceleration, 2 * limits.acceleration)
    np.testing.assert_allclose(doubled.jerk, 2 * limits.jerk)
    np.testing.assert_array_equal(doubled.position, limits.position)
    assert limits.velocity[0] == pytest.approx(170 * DEG)  # file says deg/s
    with pytest.raises(ValueError, match="scale factor"):
        limits.scaled(0.0)
    for factor in (1e300, 1e-300, 1.001e3, 0.999e-3):  # the timing would overflow
        with pytest.raises(ValueError, match=r"scale factor must be in \[0.001, 1000\]"):
            limits.scaled(factor)
    np.testing.assert_allclose(limits.scaled(1e3).jerk, 1e3 * limits.jerk)
    # one factor for every limit: a list is named with its shape, not a float() message
    with pytest.raises(ValueError, match=r"scale factor must be a single number \(shape \(\)\), "
                       r"got shape \(2,\): \[1, 2\]"):  # fmt: skip
        limits.scaled([1, 2])
    with pytest.raises(TypeError, match=r"scale factor must be a number, got NoneType None"):
        limits.scaled(None)
    for factor in ("2", True):  # numbers of the wrong kind, not read as 2 and 1
        with pytest.raises(TypeError, match=f"scale factor must be a number, got {factor!r}"):
            limits.scaled(factor)
    with pytest.raises(ValueError):
        limits.velocity[0] = 1.0  # read-only
    with pytest.raises(ValueError, match="velocity limits must be finite and positive"):
        JointLimits(limits.position, -limits.velocity, limits.acceleration, limits.jerk)
    position = limits.position.copy()
    position[0, 0] = np.nan  # min >= max is False for NaN: caught by its own check
    with pytest.raises(ValueError, match="position limits must be finite"):
        JointLimits(position, limits.velocity, limits.acceleration, limits.jerk)
    with pytest.raises(ValueError, match=r"velocity limits need one value per joint"):
        JointLimits(limits.position, 2.0, limits.acceleration, limits.jerk)
    with pytest.raises(ValueError, match=r"position limits: expected shape \(5, 2\)"):
        JointLimits(limits.position, limits.velocity[:5], limits.acceleration[:5],
                    limits.jerk[:5])  # fmt: skip


def test_within_limits(rb08a3):
    lower, upper = rb08a3.limits.position.T
    assert rb08a3.within_limits((lower + upper) / 2)
    q = (lower + upper) / 2
    q[1] = upper[1] + 1e-3
    assert not rb08a3.within_limits(q)
    assert rb08a3.within_limits(q, tolerance=2e-3)
    np.testing.assert_array_equal(
        rb08a3.within_limits(np.stack([q, (lower + upper) / 2])), [False, True]
    )


def test_bad_q_is_rejected(rb08a3):
    with pytest.raises(ValueError, match="non-finite"):
        rb08a3.fk([0, 0, np.nan, 0, 0, 0])
    with pytest.raises(ValueError, match=r"shape \(\.\.\., 6\)"):
        rb08a3.fk(np.zeros(5))


def _write(tmp_path, text):
    path = tmp_path / "robot.toml"
    path.write_text(text)
    return path


GOOD = (resources.files("kinematics") / "robots" / "rb08a3.toml").read_text()


def test_user_file_loads(tmp_path):
    robot = kinematics.load_robot(_write(tmp_path, GOOD))
    assert robot.name == "GSK RB08A3"
    assert robot.source.endswith("robot.toml")


@pytest.mark.parametrize(
    "old, new, key",
    [
        ("velocity     = [ 170.0,", 'velocity     = [ "fast",', "limits.velocity"),
        (
            "d            = [615.0,   0.0,   0.0, 755.0,   0.0,  85.0]",
            "d            = [615.0,   0.0,   0.0, 755.0,   0.0]",
            "dh.d",
        ),
        ('length_unit = "mm"', 'length_unit = "inch"', "dh.length_unit"),
        ("jerk         = [2500.0,", "jerk         = [-2500.0,", "limits.jerk"),
        ('name = "GSK RB08A3"\n', "", "name"),
    ],
)
def test_malformed_file_names_key_and_file(tmp_path, old, new, key):
    assert old in GOOD
    path = _write(tmp_path, GOOD.replace(old, new, 1))
    with pytest.raises(RobotModelError, match=f"robot.toml: key '{key}'"):
        kinematics.load_robot(path)


def test_unknown_robot_and_invalid_toml(tmp_path):
    with pytest.raises(RobotModelError, match="no robot file 'nonexistent'"):
        kinematics.load_robot("nonexistent")
    with pytest.raises(RobotModelError, match="not valid TOML"):
        kinematics.load_robot(_write(tmp_path, "name = [unclosed"))
    assert {"rb08a3", "puma560"} <= set(kinematics.builtin_robots())
