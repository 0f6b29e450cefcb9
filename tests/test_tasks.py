"""Task files: shipped tasks are valid and mean what they say; bad files name the key."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import kinematics
from studies.tasks import TaskFileError, builtin_tasks, load_task, rpy_matrix

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

TASK_DIR = Path(__file__).resolve().parents[1] / "studies" / "tasks"

GOOD = """
name = "tiny"
robot = "rb08a3"
description = "a test task"
[joint_waypoints]
unit = "deg"
rows = [[0, -90, 0, 0, -90, 0], [10, -80, 5, 0, -90, 0], [20, -70, 10, 5, -80, 3],
        [30, -60, 15, 10, -70, 6]]
"""


def write(tmp_path: Path, text: str, name: str = "task.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def test_shipped_tasks_present():
    assert {"paper_joints123", "pick_and_place", "long_path", "pick_and_place_fast"} <= set(
        builtin_tasks()
    )


@pytest.mark.parametrize("name", ["paper_joints123", "pick_and_place", "long_path"])
def test_shipped_joint_tasks_are_valid(name):
    task = load_task(name)
    q = task.waypoints_rad
    assert q.shape[1] == 6
    lower, upper = task.robot.limits.position.T
    assert np.all((q >= lower) & (q <= upper))
    assert np.all(np.abs(np.diff(q, axis=0)).max(axis=1) > 0)
    assert task.description
    assert not q.flags.writeable


def test_paper_task_moves_joints_1_to_3_only():
    q = load_task("paper_joints123").waypoints_rad
    assert np.ptp(q[:, 3:], axis=0).max() == 0.0
    assert np.all(np.ptp(q[:, :3], axis=0) > np.radians(10))


def test_pick_and_place_and_long_path_sizes():
    assert load_task("pick_and_place").waypoints_rad.shape == (8, 6)
    assert load_task("long_path").waypoints_rad.shape[0] >= 25
    assert np.all(np.ptp(load_task("long_path").waypoints_rad, axis=0) > 0)


def test_pick_and_place_joints_reach_the_stated_poses():
    """FK of the joint-space cycle reproduces the Cartesian poses of the fast task file.

    Independent of the IK: poses read with tomllib, rotations from scipy. Tolerance from
    the 1e-4 deg rounding of the stored joint values (≤ 6 joints × 1.7e-6 rad × ~1.6 m).
    """
    task = load_task("pick_and_place")
    data = tomllib.loads((TASK_DIR / "pick_and_place_fast.toml").read_text())
    cart = data["cartesian_waypoints"]
    T = task.robot.fk(task.waypoints_rad)
    np.testing.assert_allclose(T[:, :3, 3], np.array(cart["positions"]), atol=2e-5)
    R = Rotation.from_euler("xyz", np.array(cart["rpy"]), degrees=True).as_matrix()
    np.testing.assert_allclose(T[:, :3, :3], R, atol=2e-5)
    # tool pointing down
    np.testing.assert_allclose(T[:, :3, 2], np.tile([0.0, 0.0, -1.0], (8, 1)), atol=1e-5)


def test_cartesian_task_equals_joint_task_with_scaled_limits():
    fast, nominal = load_task("pick_and_place_fast"), load_task("pick_and_place")
    np.testing.assert_allclose(fast.waypoints_rad, nominal.waypoints_rad, atol=1e-5)
    assert fast.limit_scale == 2.0
    np.testing.assert_allclose(fast.limits.velocity, 2 * nominal.limits.velocity, rtol=1e-15)
    np.testing.assert_allclose(fast.limits.jerk, 2 * nominal.limits.jerk, rtol=1e-15)
    np.testing.assert_array_equal(fast.limits.position, nominal.limits.position)


def test_cartesian_matrix_orientation_and_mm(tmp_path):
    robot = kinematics.load_robot("rb08a3")
    q = np.radians([[0, -80, 10, 10, -100, 20], [20, -70, 15, 5, -95, 10],
                    [30, -65, 20, 0, -90, 15], [40, -60, 25, -5, -85, 20]])  # fmt: skip
    T = robot.fk(q)
    rows = ",".join(str((1000 * t[:3, 3]).tolist()) for t in T)
    rots = ",".join(str(t[:3, :3].tolist()) for t in T)
    path = write(
        tmp_path,
        f"""robot = "rb08a3"
description = "x"
[cartesian_waypoints]
position_unit = "mm"
angle_unit = "deg"
orientation = "matrix"
q_ref = [0, -80, 10, 10, -100, 20]
positions = [{rows}]
rotation = [{rots}]
""",
    )
    np.testing.assert_allclose(load_task(path).waypoints_rad, q, atol=1e-9)


def test_rpy_matrix_matches_scipy(rng):
    rpy = rng.uniform(-np.pi, np.pi, (50, 3))
    expected = Rotation.from_euler("xyz", rpy).as_matrix()
    np.testing.assert_allclose(rpy_matrix(rpy), expected, atol=1e-14)


def test_deg_and_rad_files_agree_and_name_defaults_to_stem(tmp_path):
    deg = load_task(write(tmp_path, GOOD.replace('name = "tiny"\n', ""), "mine.toml"))
    rows = np.radians(
        [
            [0, -90, 0, 0, -90, 0],
            [10, -80, 5, 0, -90, 0],
            [20, -70, 10, 5, -80, 3],
            [30, -60, 15, 10, -70, 6],
        ]
    )
    rad_text = GOOD.replace('unit = "deg"', 'unit = "rad"').split("rows")[0]
    rad = load_task(write(tmp_path, rad_text + f"rows = {rows.tolist()}\n"))
    np.testing.assert_allclose(deg.waypoints_rad, rad.waypoints_rad, rtol=1e-15)
    assert deg.name == "mine" and rad.name == "tiny"


def test_boundary_scalar_and_vector_and_limit_scale(tmp_path):
    text = GOOD + "[boundary]\nstart_velocity = 0.1\nend_acceleration = [1, 2, 3, 4, 5, 6]\n"
    task = load_task(write(tmp_path, "limit_scale = 1.5\ntorque_limits = false\n" + text))
    np.testing.assert_array_equal(task.start_velocity_rad_s, np.full(6, 0.1))
    np.testing.assert_array_equal(task.end_acceleration_rad_s2, [1, 2, 3, 4, 5, 6])
    np.testing.assert_array_equal(task.start_acceleration_rad_s2, np.zeros(6))
    nominal = kinematics.load_robot("rb08a3").limits
    np.testing.assert_allclose(task.limits.acceleration, 1.5 * nominal.acceleration)
    assert task.boundary_kwargs()["end_acceleration"] is task.end_acceleration_rad_s2


def test_robot_given_as_path_relative_to_task_file(tmp_path):
    robot_file = Path(kinematics.load_robot("rb08a3").source)
    if not robot_file.is_file():  # built-in models are read as package resources
        import kinematics.robots as robots_pkg

        robot_file = Path(robots_pkg.__file__).parent / "rb08a3.toml"
    (tmp_path / "my_robot.toml").write_text(robot_file.read_text())
    task = load_task(write(tmp_path, GOOD.replace('"rb08a3"', '"my_robot.toml"')))
    assert task.robot.source.endswith("my_robot.toml")


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        (lambda t: t.replace('robot = "rb08a3"\n', ""), r"key 'robot': is missing"),
        (lambda t: t.replace('robot = "rb08a3"', 'robot = "nope"'), r"key 'robot'.*nope"),
        (lambda t: t.replace('description = "a test task"\n', ""), r"'description': is missing"),
        (lambda t: "speed = 3\n" + t, r"key 'speed': unknown key"),
        (lambda t: t + "step = 3\n", r"key 'joint_waypoints.step': unknown key"),
        (lambda t: t.replace('"deg"', '"grad"'), r"'joint_waypoints.unit': unknown unit 'grad'"),
        (lambda t: t.replace("0, -90, 0, 0, -90, 0]", "0, -90, 0, 0, -90]"), r"rows'"),
        (lambda t: t.replace("[0, -90,", "[0, -179,"), r"waypoint 0 joint 2 = -179"),
        (
            lambda t: t.replace("[10, -80, 5, 0, -90, 0]", "[0, -90, 0, 0, -90, 0]"),
            r"waypoints 0 and 1 are identical",
        ),
        (lambda t: "limit_scale = -2\n" + t, r"'limit_scale': must be finite and > 0"),
        (lambda t: "limit_scale = true\n" + t, r"'limit_scale': must be a number"),
        # beyond kinematics.limits.LIMIT_SCALE_RANGE the timing overflows (deep in the
        # spline, or a traceback naming neither file nor key)
        (lambda t: "limit_scale = 1e300\n" + t, r"'limit_scale': .* must be in \[0.001, 1000\]"),
        (lambda t: "limit_scale = 1e-300\n" + t, r"'limit_scale': .* must be in \[0.001, 1000\]"),
        (
            lambda t: t + "[boundary]\nstart_velocity = 1e9\n",
            r"'boundary.start_velocity': start_velocity of joint 1 is 1e\+09 rad/s, beyond its",
        ),
        (
            lambda t: (
                "limit_scale = 0.5\n" + t + "[boundary]\nend_acceleration = [0, 0, 9, 0, 0, 0]\n"
            ),
            r"'boundary.end_acceleration': .* joint 3 .*limits ×0.5, limit_scale",
        ),
        (lambda t: "torque_limits = 1\n" + t, r"'torque_limits': must be bool"),
        (lambda t: t + "[boundary]\nstart_velocity = [1, 2]\n", r"'boundary.start_velocity'"),
        (lambda t: t + "[boundary]\nstart_jerk = 0.0\n", r"'boundary.start_jerk': unknown"),
        (
            lambda t: t + "[cartesian_waypoints]\npositions = [[1, 0, 1]]\n",
            r"exactly one of \[joint_waypoints\] and \[cartesian_waypoints\]",
        ),
        (lambda t: t.replace("rows = [[", "rows = [[true, "), r"rows': must be numbers"),
        (lambda t: t.replace("-80, 3]", "-80, nan]"), r"rows': contains a non-finite"),
    ],
)
def test_bad_files_name_file_and_key(tmp_path, edit, match):
    path = write(tmp_path, edit(GOOD))
    with pytest.raises(TaskFileError, match=match) as info:
        load_task(path)
    assert str(path) in str(info.value)
    assert isinstance(info.value, ValueError)


def test_missing_file_and_invalid_toml(tmp_path):
    with pytest.raises(TaskFileError, match=r"no task file 'nothing_here'.*pick_and_place"):
        load_task("nothing_here")
    with pytest.raises(TaskFileError, match="not valid TOML"):
        load_task(write(tmp_path, "robot = \n"))


def test_single_waypoint_rejected(tmp_path):
    text = GOOD.split("rows")[0] + "rows = [[0, -90, 0, 0, -90, 0]]\n"
    with pytest.raises(TaskFileError, match="needs at least 4 waypoints"):
        load_task(write(tmp_path, text))


def test_bad_cartesian_orientation(tmp_path):
    text = GOOD.split("[joint_waypoints]")[0] + (
        '[cartesian_waypoints]\nposition_unit = "m"\norientation = "euler"\n'
        "positions = [[1, 0, 1], [1, 0.1, 1]]\n"
    )
    with pytest.raises(TaskFileError, match=r"'cartesian_waypoints.orientation'"):
        load_task(write(tmp_path, text))
    text = text.replace('"euler"', '"matrix"') + "rotation = [[1, 0, 0], [0, 1, 0], [0, 0, 2]]\n"
    with pytest.raises(TaskFileError, match=r"'cartesian_waypoints.rotation'.*not a rotation"):
        load_task(write(tmp_path, text))
