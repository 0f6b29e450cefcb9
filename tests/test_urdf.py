"""URDF robots: loading rules, FK/Jacobian/RNEA/IK against independent implementations.

References (none of them shares code with kinematics.chain / kinematics.dynamics):
* yourdfpy's own scene-graph forward kinematics (``URDF.get_transform``);
* Pinocchio's ``rnea`` on the same URDF file (skipped when ``pin`` is absent);
* the DH models (FK by a textbook product of DH matrices is tested elsewhere),
  exported with ``to_urdf`` and reloaded;
* finite differences of FK for the Jacobian.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import kinematics
from kinematics import RobotModelError, UnsupportedGeometryError
from optim import TimeEnergyProblem

yourdfpy = pytest.importorskip("yourdfpy")

# A 6-axis arm with flipped and non-z axes, fixed joints inside the chain, rotated
# joint origins and inertials with rotated origins and products of inertia.
# Geometry of an OPW arm (offsets a1, a2, a3, d4) written the URDF way.
_JOINTS = [
    # name, parent, child, xyz, rpy, axis
    ("j1", "base_link", "l1", "0 0 0.4", "0 0 0", "0 0 1"),
    ("j2", "l1", "l2", "0.15 0 0.2", "0 0 0", "0 -1 0"),
    ("fix_a", "l2", "l2b", "0 0 0.3", "0 0 0.4", None),
    ("j3", "l2b", "l3", "0 0 0.3", "0 0 -0.4", "0 1 0"),
    ("j4", "l3", "l4", "0.3 0 0.1", "0 0 0", "-1 0 0"),
    ("j5", "l4", "l5", "0.35 0 0", "0 0 1.5707963267948966", "1 0 0"),
    ("j6", "l5", "l6", "0 -0.05 0", "0 0 -1.5707963267948966", "-1 0 0"),
    ("flange", "l6", "tool0", "0.08 0 0", "0 1.5707963267948966 0", None),
]


def _inertial(k: int) -> str:
    return (
        f'<inertial><origin xyz="{0.01 * k} {-0.02 * k} {0.05}" rpy="0.1 {0.2 * k} -0.3"/>'
        f'<mass value="{10.0 - k}"/>'
        f'<inertia ixx="{0.3 / k}" ixy="{0.01 / k}" ixz="{-0.02 / k}" iyy="{0.25 / k}" '
        f'iyz="{0.015 / k}" '
        f'izz="{0.2 / k}"/></inertial>'
    )


def _urdf(
    joints=_JOINTS, inertials=True, extra="", limit='lower="-3" upper="3" velocity="3" effort="200"'
):
    links = {"base_link"} | {j[2] for j in joints}
    out = ['<robot name="testarm">']
    for k, name in enumerate(sorted(links), start=1):
        body = _inertial(k) if inertials and name.startswith("l") and name != "l2b" else ""
        out.append(f'<link name="{name}">{body}</link>')
    for name, parent, child, xyz, rpy, axis in joints:
        kind = "fixed" if axis is None else "revolute"
        text = f'<joint name="{name}" type="{kind}"><parent link="{parent}"/>'
        text += f'<child link="{child}"/><origin xyz="{xyz}" rpy="{rpy}"/>'
        if axis is not None:
            text += f'<axis xyz="{axis}"/><limit {limit}/>'
        out.append(text + "</joint>")
    out.append(extra + "</robot>")
    return "\n".join(out)


_SIDECAR = 'angle_unit = "deg"\nacceleration = [300, 300, 300, 400, 400, 500]\n'
_SIDECAR += "jerk = [3000, 3000, 3000, 4000, 4000, 5000]\n"


def _write(tmp_path, text, name="arm", sidecar=_SIDECAR):
    path = tmp_path / f"{name}.urdf"
    path.write_text(text)
    if sidecar is not None:
        (tmp_path / f"{name}.limits.toml").write_text(sidecar)
    return path


@pytest.fixture
def arm_path(tmp_path):
    return _write(tmp_path, _urdf())


@pytest.fixture
def arm(arm_path):
    return kinematics.load_robot(arm_path)


def _random_q(robot, rng, count):
    lower, upper = robot.limits.position.T
    return rng.uniform(lower, upper, (count, robot.n_joints))


def _peer_fk(path, joint_names, q, tip="tool0"):
    peer = yourdfpy.URDF.load(str(path), load_meshes=False, load_collision_meshes=False)
    out = []
    for row in q:
        peer.update_cfg(dict(zip(joint_names, row, strict=True)))
        out.append(peer.get_transform(tip, "base_link"))
    return np.array(out)


# --- loading --------------------------------------------------------------------------


def test_chain_is_folded_and_limits_read(arm):
    assert arm.n_joints == 6
    assert arm.joint_names == ("j1", "j2", "j3", "j4", "j5", "j6")
    assert arm.link_names[0] == "base_link" and arm.link_names[-1] == "tool0"
    np.testing.assert_array_equal(arm.limits.position, [[-3.0, 3.0]] * 6)
    np.testing.assert_array_equal(arm.limits.velocity, 3.0)
    np.testing.assert_array_equal(arm.limits.torque, 200.0)
    np.testing.assert_allclose(arm.limits.jerk[5], np.radians(5000.0))


def test_fk_matches_yourdfpy(arm, arm_path, rng):
    q = _random_q(arm, rng, 20)
    np.testing.assert_allclose(arm.fk(q), _peer_fk(arm_path, arm.joint_names, q), atol=1e-12)


def test_fk_frames_are_the_urdf_link_frames(arm, arm_path, rng):
    q = _random_q(arm, rng, 3)
    frames = arm.fk_frames(q)
    for k, link in enumerate(("l1", "l2", "l3", "l4", "l5", "l6"), start=1):
        peer = _peer_fk(arm_path, arm.joint_names, q, tip=link)
        np.testing.assert_allclose(frames[:, k], peer, atol=1e-12)


def test_jacobian_matches_finite_differences(arm, rng):
    q = _random_q(arm, rng, 1)[0]
    J = arm.jacobian(q)
    h = 1e-6
    for j in range(6):
        dq = np.zeros(6)
        dq[j] = h
        Tp, Tm = arm.fk(q + dq), arm.fk(q - dq)
        np.testing.assert_allclose(J[:3, j], (Tp[:3, 3] - Tm[:3, 3]) / (2 * h), atol=1e-8)
        W = (Tp[:3, :3] - Tm[:3, :3]) / (2 * h) @ arm.fk(q)[:3, :3].T
        np.testing.assert_allclose(J[3:, j], [W[2, 1], W[0, 2], W[1, 0]], atol=1e-8)


def test_missing_acceleration_limits_name_what_is_missing(tmp_path):
    path = _write(tmp_path, _urdf(), sidecar='angle_unit = "rad"\njerk = [1, 1, 1, 1, 1, 1]\n')
    with pytest.raises(RobotModelError, match=r"no acceleration limits.*j1, j2"):
        kinematics.load_robot(path)
    robot = kinematics.load_robot(path, acceleration_rad_s2=np.ones(6))
    np.testing.assert_array_equal(robot.limits.acceleration, 1.0)


def test_no_inertials_loads_for_kinematics_but_dynamics_name_the_link(tmp_path, rng):
    robot = kinematics.load_robot(_write(tmp_path, _urdf(inertials=False)))
    robot.fk(np.zeros(6))
    with pytest.raises(RobotModelError, match=r"link 'l1' has no <inertial>"):
        robot.rne(np.zeros(6), np.zeros(6), np.zeros(6))
    with pytest.raises(RobotModelError, match=r"link 'l1' has no <inertial>"):
        robot.rne_casadi()
    # the optimiser says what the URDF lacks, not that it has no (TOML) [dynamics] section
    waypoints = np.linspace(0.0, 0.3, 4)[:, None] * np.ones(6)
    with pytest.raises(ValueError, match=r"has no dynamics: .*link 'l1' has no <inertial>") as info:
        TimeEnergyProblem(robot, waypoints)
    assert "[dynamics]" not in str(info.value)


def test_mimic_prismatic_and_bad_links_are_refused(tmp_path):
    mimic = [list(j) for j in _JOINTS]
    text = _urdf([tuple(j) for j in mimic]).replace(
        '<joint name="j6" type="revolute">',
        '<joint name="j6" type="revolute"><mimic joint="j5" multiplier="1"/>',
    )
    with pytest.raises(RobotModelError, match=r"joint 'j6' mimics 'j5'"):
        kinematics.load_robot(_write(tmp_path, text, "mimic"))
    text = _urdf().replace(
        '<joint name="j4" type="revolute">', '<joint name="j4" type="prismatic">'
    )
    with pytest.raises(RobotModelError, match=r"joint 'j4' is 'prismatic'"):
        kinematics.load_robot(_write(tmp_path, text, "prismatic"))
    with pytest.raises(RobotModelError, match=r"tip_link 'nope' is not a link"):
        kinematics.load_robot(_write(tmp_path, _urdf(), "tip"), tip_link="nope")
    with pytest.raises(ValueError, match=r"apply to \.urdf files"):
        kinematics.load_robot("rb08a3", tip_link="tool0")


def test_continuous_joint_gets_two_turns(tmp_path):
    text = _urdf().replace(
        '<joint name="j6" type="revolute">', '<joint name="j6" type="continuous">'
    )
    robot = kinematics.load_robot(_write(tmp_path, text, "cont"))
    np.testing.assert_array_equal(robot.limits.position[5], [-2 * np.pi, 2 * np.pi])


def test_explicit_sub_chain(arm_path):
    robot = kinematics.load_robot(
        arm_path, base_link="l1", tip_link="l5", acceleration_rad_s2=[1] * 4, jerk_rad_s3=[1] * 4
    )
    assert robot.joint_names == ("j2", "j3", "j4", "j5")


# --- dynamics against Pinocchio -------------------------------------------------------


def test_rne_matches_pinocchio(arm, arm_path, rng):
    pin = pytest.importorskip("pinocchio")
    model = pin.buildModelFromUrdf(str(arm_path))
    data = model.createData()
    names = [model.names[i] for i in range(1, model.njoints)]
    assert names == list(arm.joint_names)
    q, qd, qdd = _random_q(arm, rng, 10), rng.normal(size=(10, 6)), rng.normal(size=(10, 6))
    peer = np.array([pin.rnea(model, data, *row) for row in zip(q, qd, qdd, strict=True)])
    np.testing.assert_allclose(arm.rne(q, qd, qdd), peer, atol=1e-10)
    f = arm.rne_casadi(friction=False)
    symbolic = np.array(f.map(10)(q.T, qd.T, qdd.T)).T
    np.testing.assert_allclose(symbolic, peer, atol=1e-10)


def test_exported_dh_models_reload_identically(robot, tmp_path, rng):
    path = robot.to_urdf(tmp_path / "exported.urdf")
    if "Puma" in robot.name:  # its published links 1 and 3 break the triangle inequality
        with pytest.warns(RuntimeWarning, match="triangle inequality"):
            back = kinematics.load_robot(path)
    else:
        back = kinematics.load_robot(path)
    q = rng.uniform(-3, 3, (50, 6))
    qd, qdd = rng.normal(size=(50, 6)), rng.normal(size=(50, 6))
    np.testing.assert_allclose(back.fk(q), robot.fk(q), rtol=0, atol=1e-12)
    np.testing.assert_allclose(back.jacobian(q), robot.jacobian(q), rtol=0, atol=1e-12)
    np.testing.assert_allclose(back.rne(q, qd, qdd), robot.rne(q, qd, qdd), rtol=0, atol=1e-12)
    np.testing.assert_array_equal(back.limits.position, robot.limits.position)
    np.testing.assert_array_equal(back.limits.jerk, robot.limits.jerk)
    # the electrical drive data travel in the sidecar's [drives] (electrical energy models)
    assert (back.drives is None) == (robot.drives is None)
    for field in dataclasses.fields(robot.drives) if robot.drives is not None else ():
        np.testing.assert_array_equal(
            getattr(back.drives, field.name), getattr(robot.drives, field.name), field.name
        )
    # an independent reading of the exported file: yourdfpy FK, Pinocchio RNEA
    np.testing.assert_allclose(
        _peer_fk(path, back.joint_names, q[:5]), robot.fk(q[:5]), rtol=0, atol=1e-12
    )
    pin = pytest.importorskip("pinocchio")
    model = pin.buildModelFromUrdf(str(path))
    dyn = robot.dynamics
    model.armature[:] = dyn.motor_inertia_kg_m2 * dyn.gear_ratio**2
    data = model.createData()
    peer = np.array([pin.rnea(model, data, *r) for r in zip(q[:5], qd[:5], qdd[:5], strict=True)])
    np.testing.assert_allclose(robot.rne(q[:5], qd[:5], qdd[:5], friction=False), peer, atol=1e-10)


# --- inverse kinematics ---------------------------------------------------------------


def _round_trip(robot, q):
    T = robot.fk(q)
    Q = robot.ik(T)
    found = ~np.isnan(Q[..., 0])
    assert found.any(axis=1).all()
    back = robot.fk(Q[found])
    target = np.broadcast_to(T[:, None], (*Q.shape[:2], 4, 4))[found]
    return np.abs(back - target).max(), robot.ik_nearest(T, q)


def test_hand_written_arm_is_opw_and_round_trips(arm, rng):
    assert arm.ik_method == "opw"
    assert arm.opw().sign.tolist() == [1, 1, -1, 1, 1, 1]  # axis 3 antiparallel to axis 2
    q = _random_q(arm, rng, 200)
    error, nearest = _round_trip(arm, q)
    assert error < 1e-9
    np.testing.assert_allclose(nearest, q, atol=1e-9)


def test_non_opw_arm_says_why_and_uses_numerical_ik(tmp_path, rng):
    joints = list(_JOINTS)
    joints[6] = ("j6", "l5", "l6", "0.03 -0.05 0", "0 0 -1.5707963267948966", "-1 0 0")
    robot = kinematics.load_robot(_write(tmp_path, _urdf(joints), "offset_wrist"))
    with pytest.raises(UnsupportedGeometryError, match=r"spherical wrist"):
        robot.opw()
    assert robot.ik_method == "numerical"
    q = _random_q(robot, rng, 6)
    error, nearest = _round_trip(robot, q)
    assert error < 1e-9
    np.testing.assert_allclose(robot.fk(nearest), robot.fk(q), atol=1e-9)
    Q = robot.ik(robot.fk(q[0]))
    rows = Q[~np.isnan(Q[:, 0])]
    distinct = np.abs(np.angle(np.exp(1j * (rows[:, None] - rows[None])))).max(axis=-1)
    assert np.all(distinct[~np.eye(len(rows), dtype=bool)] > 1e-6)


def test_task_runs_on_another_arm(rb08a3, tmp_path):
    from studies.tasks import TaskFileError, load_task

    exported = rb08a3.to_urdf(tmp_path / "rb08a3.urdf")
    task = load_task("pick_and_place_fast", robot=exported)  # Cartesian poses through IK
    reference = load_task("pick_and_place_fast")
    assert task.robot.ik_method == "opw"
    np.testing.assert_allclose(task.waypoints_rad, reference.waypoints_rad, atol=1e-9)
    with pytest.raises(TaskFileError, match=r"outside the joint limits .* of testarm"):
        narrow = _urdf(limit='lower="-0.5" upper="0.5" velocity="3" effort="200"')
        load_task("pick_and_place", robot=_write(tmp_path, narrow, "narrow"))
