"""Cartesian pose path → joint samples on the RB08A3: FK round trip, Jacobian, error paths."""

from __future__ import annotations

import numpy as np
import pytest

import planning
from planning.cartesian import (
    BranchDiscontinuityError,
    JointLimitError,
    JointSpeedError,
    UnreachableSampleError,
    pose_path_to_joints,
)

WORK_FRAME = np.array([0.50, -0.30, 0.50])  # same stated frame as studies.cartesian_*


def _tool_down(rb08a3):
    return rb08a3.fk(rb08a3.configurations["ready"])[:3, :3]


def test_line_round_trip_and_jacobian(rb08a3):
    p0 = np.array([0.370, 0.127, 0.402]) + WORK_FRAME
    p1 = np.array([0.354, 0.140, 0.410]) + WORK_FRAME
    path = planning.line_path(p0, p1, 0.03, 0.5, 2.0)
    jt = pose_path_to_joints(
        planning.PosePath(path, _tool_down(rb08a3)), rb08a3, rb08a3.configurations["ready"]
    )
    assert jt.time_s[1] - jt.time_s[0] == pytest.approx(0.002)
    assert jt.time_s[-1] == pytest.approx(path.duration)
    T = rb08a3.fk(jt.q_rad)  # independent forward kinematics
    np.testing.assert_allclose(T[:, :3, 3], path.position(jt.time_s), atol=1e-9)
    np.testing.assert_allclose(
        T[:, :3, :3], np.broadcast_to(_tool_down(rb08a3), T[:, :3, :3].shape), atol=1e-9
    )
    # one branch throughout: every sample equals that branch of a per-sample IK
    per_sample = rb08a3.ik(jt.poses)[:, jt.branch, :]
    np.testing.assert_allclose(np.angle(np.exp(1j * (per_sample - jt.q_rad))), 0.0, atol=1e-9)
    # finite-difference joint speed agrees with the Jacobian: J q̇ = [v; ω = 0]
    k = slice(5, -5)
    twist = np.einsum("mij,mj->mi", rb08a3.jacobian(jt.q_rad[k]), jt.qd_rad_s[k])
    np.testing.assert_allclose(twist[:, :3], path.evaluate(jt.time_s[k], 1), atol=1e-6)
    np.testing.assert_allclose(twist[:, 3:], 0.0, atol=1e-6)
    assert jt.max_speed_ratio < 1 and jt.max_position_error_m < 1e-9


def test_unreachable_sample_names_time(rb08a3):
    start = rb08a3.fk(rb08a3.configurations["ready"])[:3, 3]
    path = planning.line_path(start, start + np.array([1.5, 0.0, 0.0]), 0.5, 1.0, 5.0)
    with pytest.raises(UnreachableSampleError, match=r"t = [0-9.]+ s: pose at position") as err:
        pose_path_to_joints(
            planning.PosePath(path, _tool_down(rb08a3)), rb08a3, rb08a3.configurations["ready"]
        )
    assert 0 < err.value.time_s < path.duration


def test_joint_limit_crossed(rb08a3):
    arc = np.array([[0.325, 0.410, 0.650], [0.250, 0.320, 0.400], [0.415, 0.320, 0.550]])
    path = planning.arc_path(*(arc + np.array([0.6, -0.35, 0.3])), 0.03, 0.5, 2.0)
    with pytest.raises(JointLimitError, match=r"t = [0-9.]+ s: joint 5 at .* leaves its range"):
        pose_path_to_joints(
            planning.PosePath(path, _tool_down(rb08a3)), rb08a3, rb08a3.configurations["ready"]
        )


def _near_wrist_singularity(rb08a3, dz):
    q_sing = np.deg2rad([0, -90, 0, 0, 0, 0.0])  # q5 = 0: axes 4 and 6 aligned
    Ts = rb08a3.fk(q_sing)
    p = Ts[:3, 3]
    path = planning.line_path(
        p + np.array([0, -0.1, dz]), p + np.array([0, 0.1, dz]), 0.1, 0.5, 2.0
    )
    return planning.PosePath(path, Ts[:3, :3]), np.deg2rad([0, -90, 0, 0, -10, 0.0])


def test_near_singularity_speed_error(rb08a3):
    pose, q_ref = _near_wrist_singularity(rb08a3, 0.001)
    with pytest.raises(JointSpeedError, match=r"t = [0-9.]+ s: joint 4 speed .* exceeds"):
        pose_path_to_joints(pose, rb08a3, q_ref)
    pose, q_ref = _near_wrist_singularity(rb08a3, 0.0)  # exactly through: q4 flips by pi
    with pytest.raises(BranchDiscontinuityError, match="joint 4 jumps"):
        pose_path_to_joints(pose, rb08a3, q_ref)
    pose, q_ref = _near_wrist_singularity(rb08a3, 0.05)  # far enough: fine
    assert pose_path_to_joints(pose, rb08a3, q_ref).max_speed_ratio < 1


def test_bad_period(rb08a3):
    path = planning.line_path([0.9, 0, 1.0], [0.9, 0.01, 1.0], 0.03, 0.5, 2.0)
    with pytest.raises(ValueError, match="period_s"):
        pose_path_to_joints(
            planning.PosePath(path, _tool_down(rb08a3)), rb08a3, np.zeros(6), period_s=0
        )


@pytest.mark.parametrize("name", ["cartesian_line", "cartesian_arc", "cartesian_blend"])
def test_studies_run(name, tmp_path, capsys):
    import importlib

    importlib.import_module(f"studies.{name}").main(["--out", str(tmp_path)])
    assert list(tmp_path.glob("*.png")) and (tmp_path / "samples.csv").exists()
    assert (tmp_path / "robot.png").stat().st_size > 10_000
    out = capsys.readouterr().out
    assert " s" in out and "mm" in out
