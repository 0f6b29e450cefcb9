"""One robot class for every loader, and a URDF robot through the optimiser (issues 20, 21).

The kinematic model of every :class:`kinematics.Robot` is its joint chain; a DH table is
converted into it exactly and kept for the closed-form IK. References here are
independent of the code under test: the naive DH product of tests/dh_reference.py, the
pose each IK solution must reproduce, and the same optimisation on the TOML model.
"""

from __future__ import annotations

import dataclasses
from importlib import resources

import numpy as np
import pytest
from dh_reference import dh_matrix

import kinematics
import optim
from kinematics import DHParameters, JointLimits, Robot, UnsupportedGeometryError
from studies.tasks import load_task

pytest.importorskip("yourdfpy")


def _naive_fk(dh: DHParameters, q) -> np.ndarray:
    T = np.eye(4)
    for i in range(dh.n_joints):
        T = T @ dh_matrix(q[i] + dh.theta_offset_rad[i], dh.d_m[i], dh.a_m[i], dh.alpha_rad[i])
    return T


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    """rb08a3 as TOML (built-in) and as the URDF + sidecar it exports."""
    toml = kinematics.load_robot("rb08a3")
    path = toml.to_urdf(tmp_path_factory.mktemp("urdf") / "rb08a3.urdf")
    return toml, kinematics.load_robot(path)


def test_every_loader_gives_the_one_robot_class(exported, tmp_path):
    toml, urdf = exported
    file = tmp_path / "mine.toml"
    file.write_text((resources.files("kinematics") / "robots" / "puma560.toml").read_text())
    limits = JointLimits(np.radians([[-170, 170]] * 6), np.ones(6), np.ones(6), np.ones(6))
    in_code = Robot.from_dh("in code", toml.dh, limits)
    by_keyword = Robot(name="by keyword", dh=toml.dh, limits=limits)
    from_chain = Robot("from chain", urdf.chain, urdf.limits)
    robots = [toml, kinematics.load_robot(file), urdf, in_code, by_keyword, from_chain]
    for robot in robots:
        assert type(robot) is kinematics.Robot
    assert kinematics.ChainRobot is kinematics.Robot  # the deprecated name, same class
    assert urdf.dh is None and toml.dh is not None and urdf.joint_chain is urdf.chain
    # a one-line repr (error messages print it), not kilobytes of arrays
    assert (
        repr(urdf)
        == f"Robot('GSK RB08A3', 6 joints, joint chain, with dynamics, source={urdf.source!r})"
    )


def test_dh_robot_kinematics_run_on_its_chain(rb08a3, rng):
    """FK of the chain made from the DH table against the naive DH product (1e-12 m)."""
    assert rb08a3.chain is rb08a3.joint_chain
    np.testing.assert_array_equal(rb08a3.chain.axes, np.tile([0.0, 0.0, 1.0], (6, 1)))
    for q in rng.uniform(*rb08a3.limits.position.T, size=(20, 6)):
        np.testing.assert_allclose(rb08a3.fk(q), _naive_fk(rb08a3.dh, q), atol=1e-12)
        # fk_frames: DH frame i of the table, frame 6 = the flange
        frames = rb08a3.fk_frames(q)
        partial = np.eye(4)
        for i in range(6):
            partial = partial @ dh_matrix(q[i], rb08a3.dh.d_m[i], rb08a3.dh.a_m[i],
                                          rb08a3.dh.alpha_rad[i])  # fmt: skip
            np.testing.assert_allclose(frames[i + 1], partial, atol=1e-12)


def test_old_positional_dh_call_and_inconsistent_fields_are_refused(rb08a3):
    with pytest.raises(TypeError, match=r"Robot\.from_dh\(name, dh, limits"):
        Robot("old style", rb08a3.dh, rb08a3.limits)
    other = dataclasses.replace(rb08a3.dh, d_m=rb08a3.dh.d_m + 0.01)
    with pytest.raises(ValueError, match="chain and dh disagree"):
        dataclasses.replace(rb08a3, dh=other)
    q = np.full(6, 0.3)  # replacing the table means building the robot anew
    moved = Robot.from_dh("moved", other, rb08a3.limits)
    np.testing.assert_allclose(moved.fk(q), _naive_fk(other, q), atol=1e-12)
    with pytest.raises(ValueError, match="limits are for 3 joints, the chain has 6"):
        Robot.from_dh("short", rb08a3.dh, JointLimits([[-1, 1]] * 3, [1] * 3, [1] * 3, [1] * 3))
    with pytest.raises(ValueError, match=r"base of 'b' must be a 4x4 transform"):
        Robot.from_dh("b", rb08a3.dh, rb08a3.limits, base=np.eye(3))


def test_ik_is_chosen_by_the_model(rb08a3, rng):
    """OPW table: closed form; its chain alone: OPW equivalent; a non-OPW chain: numerical."""
    assert rb08a3.ik_method == "opw"
    chain_only = Robot("chain only", rb08a3.chain, rb08a3.limits)
    assert chain_only.ik_method == "opw"
    q = rng.uniform(-1.0, 1.0, 6)
    T = rb08a3.fk(q)
    np.testing.assert_allclose(chain_only.ik_nearest(T, q), q, atol=1e-9)

    a4 = rb08a3.dh.a_m.copy()
    a4[3] = 0.02  # the wrist is no longer spherical
    table = dataclasses.replace(rb08a3.dh, a_m=a4)
    dh_robot = Robot.from_dh("no opw", table, rb08a3.limits)
    assert dh_robot.ik_method == "none"
    with pytest.raises(UnsupportedGeometryError, match=r"a4 = 0\.02 m must be 0"):
        dh_robot.ik(T)
    numerical = Robot("no opw chain", dh_robot.chain, dh_robot.limits)
    assert numerical.ik_method == "numerical"
    T = dh_robot.fk(q)
    q_found = numerical.ik_nearest(T, q + 0.05)
    np.testing.assert_allclose(numerical.fk(q_found), T, atol=1e-10)


def test_urdf_robot_is_optimised_to_the_toml_minimum_time(exported):
    """``TimeEnergyProblem(load_robot(<urdf>), W)`` solves; T_min as for the TOML model.

    The URDF's RNEA agrees with the TOML model's to 1e-12 (tests/test_urdf.py), so the
    two minimum-time problems are the same up to rounding: T_min agrees to 1e-9 relative
    (measured: 1.3e-16 on all of pick_and_place; IPOPT's tolerance is 1e-8).
    """
    toml, urdf = exported
    waypoints = load_task("pick_and_place").waypoints_rad[:4]
    times = []
    for robot in (toml, urdf):
        solution = optim.TimeEnergyProblem(robot, waypoints, compiled=False).solve_min_time()
        assert solution.success, solution
        times.append(solution.total_time_s)
    assert times[1] == pytest.approx(times[0], rel=1e-9)
