"""Bad input raises early with a message naming the file and key, or the argument.

One test per hardened input (issue 10, item 6): robot files, task files, sweep point
files, the optimiser's constructor and ``evaluate``, the joint baseline and ``rne``.
"""

from __future__ import annotations

import dataclasses
import json
import re
import warnings
from pathlib import Path

import numpy as np
import pytest

import kinematics
from kinematics import LinkInertia, RobotModelError
from kinematics.energy import energy_metrics
from optim import TimeEnergyProblem, knee_point
from optim.solution import Solution
from planning.joint_stop_and_go import joint_stop_and_go
from studies.sweep import SweepFileWarning, plan_points, point_path, row_problem, run_sweep
from studies.tasks import TaskFileError, load_task

ROBOTS = Path(kinematics.__file__).parent / "robots"
RB08A3 = (ROBOTS / "rb08a3.toml").read_text()
PUMA = (ROBOTS / "puma560.toml").read_text()
TASKS = Path(load_task("pick_and_place").source).parent
PICK = (TASKS / "pick_and_place.toml").read_text()


def _write(tmp_path: Path, text: str, name: str = "robot.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def _edited(text: str, old: str, new: str) -> str:
    assert text.count(old) == 1, old
    return text.replace(old, new)


# --- robot files --------------------------------------------------------------------


@pytest.mark.parametrize(
    "old, new, message",
    [
        (
            "torque       = [",
            "torqe        = [",
            r"robot.toml: key 'limits.torqe': unknown key; did you mean 'torque'\? "
            r"allowed keys: acceleration, angle_unit, jerk, position_max",
        ),
        ('manufacturer = "GSK', 'manufactuer = "GSK', r"key 'manufactuer'.*'manufacturer'"),
        ("[payload]", "[payloads]", r"key 'payloads': unknown key; did you mean 'payload'"),
        ("mass_kg = 35.0", "mass = 35.0", r"key 'dynamics.link\[1\].mass'.*'mass_kg'"),
        ('convention = "standard"', 'convension = "standard"', r"key 'dh.convension'"),
    ],
)
def test_robot_file_unknown_key_names_it_and_the_close_match(tmp_path, old, new, message):
    with pytest.raises(RobotModelError, match=message):
        kinematics.load_robot(_write(tmp_path, _edited(RB08A3, old, new)))


def test_robot_file_unknown_drive_and_dynamics_keys(tmp_path):
    text = _edited(PUMA, "gear_ratio          =", "gear_raito          =")
    with pytest.raises(RobotModelError, match=r"'dynamics.drive.gear_raito'.*'gear_ratio'"):
        kinematics.load_robot(_write(tmp_path, text))
    text = _edited(PUMA, "gravity_m_s2 =", "gravity =")
    with pytest.raises(RobotModelError, match=r"'dynamics.gravity'.*'gravity_m_s2'"):
        kinematics.load_robot(_write(tmp_path, text))


@pytest.mark.parametrize(
    "old, new, key",
    [
        ("velocity     = [ 170.0,", 'velocity     = [ "170.0",', "limits.velocity"),
        ("mass_kg = 70.0", 'mass_kg = "70.0"', r"dynamics.link\[0\].mass_kg"),
        ("com_m = [-0.37, 0.0, 0.0]", 'com_m = ["-0.37", 0.0, 0.0]', r"dynamics.link\[1\].com_m"),
        ("[0.35, 2.04, 2.04,", '["0.35", 2.04, 2.04,', r"dynamics.link\[1\].inertia_kg_m2"),
        (
            "gravity_m_s2 = [0.0, 0.0, -9.81]",
            'gravity_m_s2 = [0.0, 0.0, "-9.81"]',
            "dynamics.gravity_m_s2",
        ),
        ("mass_kg = 8.0", 'mass_kg = "8"', r"payload.mass_kg"),
    ],
)
def test_robot_file_numbers_given_as_strings_raise(tmp_path, old, new, key):
    with pytest.raises(RobotModelError, match=rf"key '{key}': must be numbers, got str"):
        kinematics.load_robot(_write(tmp_path, _edited(RB08A3, old, new)))


def test_rotation_given_as_strings_raises(tmp_path):
    text = RB08A3 + '\n[tool]\nrotation = [["1", 0, 0], [0, 1, 0], [0, 0, 1]]\n'
    with pytest.raises(RobotModelError, match=r"key 'tool.rotation': must be numbers, got str"):
        kinematics.load_robot(_write(tmp_path, text))


def test_missing_dynamics_section_raises_where_dynamics_are_needed(tmp_path):
    text = RB08A3[: RB08A3.index("[dynamics]")]
    robot = kinematics.load_robot(_write(tmp_path, text))  # kinematics alone is fine
    assert robot.dynamics is None
    robot.fk(np.zeros(6))
    q = np.zeros((3, 6))
    message = r"robot 'GSK RB08A3' \(.*robot.toml\) has no dynamics: its file has no \[dynamics\]"
    with pytest.raises(RobotModelError, match=message):
        robot.rne(q, q, q)
    with pytest.raises(RobotModelError, match=message):
        robot.rne_casadi()
    trajectory = joint_stop_and_go(load_task("pick_and_place").waypoints_rad, robot.limits)
    with pytest.raises(RobotModelError, match=message):
        energy_metrics(trajectory, robot)
    with pytest.raises(ValueError, match=r"robot 'GSK RB08A3' .* has no dynamics"):
        TimeEnergyProblem(robot, load_task("pick_and_place").waypoints_rad)


@pytest.mark.parametrize(
    "inertia, link, message",
    [
        ("[0.35, -2.04, 2.04,", 2, "not positive semi-definite"),
        ("[0.35, 0.5, 2.04,", 2, r"break the triangle inequality \(0.35 \+ 0.5 < 2.04\)"),
    ],
)
def test_non_physical_inertia_tensor_names_the_link(tmp_path, inertia, link, message):
    text = _edited(RB08A3, "[0.35, 2.04, 2.04,", inertia)
    full = rf"key 'dynamics.link\[{link - 1}\].inertia_kg_m2': link {link}: .*{message}"
    with pytest.raises(RobotModelError, match=full):
        kinematics.load_robot(_write(tmp_path, text))


def test_negative_mass_names_the_link(tmp_path):
    text = _edited(RB08A3, "mass_kg = 25.0", "mass_kg = -25.0")
    message = r"key 'dynamics.link\[2\].mass_kg': link 3: mass must be >= 0 kg, got -25.0"
    with pytest.raises(RobotModelError, match=message):
        kinematics.load_robot(_write(tmp_path, text))


def test_triangle_inequality_is_a_physical_law(rng):
    """Principal moments of random point clouds obey it; the check accepts all of them."""
    for _ in range(20):
        points, masses = rng.normal(size=(5, 3)) * rng.uniform(0.01, 1, 3), rng.uniform(0.1, 2, 5)
        com = masses @ points / masses.sum()
        d = points - com
        inertia = np.einsum("k,kij->ij", masses, np.einsum("ki,ki->k", d, d)[:, None, None]
                            * np.eye(3) - d[:, :, None] * d[:, None, :])  # fmt: skip
        LinkInertia(masses.sum(), com, inertia)  # must not raise
    rod = np.diag([1.0, 1.0, 0.0])  # a thin rod along z sits on the boundary
    assert LinkInertia(1.0, np.zeros(3), rod).physical
    with pytest.raises(ValueError, match="triangle inequality"):
        LinkInertia(1.0, np.zeros(3), np.diag([0.1, 0.1, 0.3]))


def test_published_nonphysical_tensors_only_when_listed(tmp_path, puma560):
    # The Puma's links 1 and 3 break the inequality as published and are listed in its file.
    assert [link.physical for link in puma560.dynamics.links] == [False, True, False] + [True] * 3
    unlisted = _edited(PUMA, "nonphysical_links = [1, 3]", "nonphysical_links = [1]")
    with pytest.raises(RobotModelError, match=r"link 3: .*triangle inequality.*nonphysical_links"):
        kinematics.load_robot(_write(tmp_path, unlisted))
    stale = _edited(PUMA, "nonphysical_links = [1, 3]", "nonphysical_links = [1, 2, 3]")
    with pytest.raises(RobotModelError, match="link 2 is listed but its tensor is physical"):
        kinematics.load_robot(_write(tmp_path, stale))
    wrong = _edited(PUMA, "nonphysical_links = [1, 3]", "nonphysical_links = [0, 7]")
    with pytest.raises(RobotModelError, match=r"nonphysical_links': must be link numbers 1..6"):
        kinematics.load_robot(_write(tmp_path, wrong))
    with pytest.raises(ValueError, match=r"invalid payload: .*triangle inequality"):
        puma560.with_payload(1.0, inertia_kg_m2=np.diag([0.1, 0.1, 0.3]))


def test_zero_total_mass_raises_before_the_energy_objective_is_built(rb08a3):
    dyn = rb08a3.dynamics
    massless = tuple(dataclasses.replace(link, mass_kg=0.0) for link in dyn.links)
    robot = dataclasses.replace(
        rb08a3,
        dynamics=dataclasses.replace(
            dyn, links=massless, payload=dataclasses.replace(dyn.payload, mass_kg=0.0)
        ),
    )
    message = r"robot 'GSK RB08A3' \(<builtin>/rb08a3.toml\): total moving mass is 0.0 kg"
    with pytest.raises(ValueError, match=message):
        TimeEnergyProblem(robot, load_task("pick_and_place").waypoints_rad)


# --- rne ------------------------------------------------------------------------------


def test_rne_overflow_names_the_sample(rb08a3):
    q = np.zeros((2, 3, 6))
    qd = np.zeros((2, 3, 6))
    qd[1, 2] = 1e200  # finite, but qd² overflows float64
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # and numpy does not warn on the way
        with pytest.raises(ValueError, match=r"rne: torque of joint \d at sample \(1, 2\) is"):
            rb08a3.rne(q, qd, q)
    assert np.all(np.isfinite(rb08a3.rne(q, np.full(6, 1e100), q)))  # huge but finite is fine


# --- joint baseline --------------------------------------------------------------------


def test_joint_stop_and_go_rejects_waypoints_outside_position_limits(rb08a3):
    q = np.array(load_task("pick_and_place").waypoints_rad)
    q[3, 1] = rb08a3.limits.position[1, 1] + 0.01
    with pytest.raises(ValueError, match=r"waypoint 3 joint 2 = 0.795\d* rad is outside its posi"):
        joint_stop_and_go(q, rb08a3.limits)


# --- task files ---------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["../../ESCAPED", "a/b", "..", "", ".hidden", "x..y", "a b"])
def test_task_name_must_be_a_safe_slug(tmp_path, name):
    text = _edited(PICK, 'name = "pick_and_place"', f"name = {json.dumps(name)}")
    path = _write(tmp_path, text, "task.toml")
    message = rf"task.toml: key 'name': {json.dumps(name)[1:-1]!r} is not a safe task name"
    with pytest.raises(TaskFileError, match=message.replace(".", r"\.")):
        load_task(path)


def test_task_name_from_an_unsafe_file_stem(tmp_path):
    text = _edited(PICK, 'name = "pick_and_place"\n', "")
    with pytest.raises(TaskFileError, match=r"'\.x' \(no 'name' key: taken from the file name\)"):
        load_task(_write(tmp_path, text, ".x.toml"))
    assert load_task(_write(tmp_path, text, "my_task.toml")).name == "my_task"


def test_task_waypoint_rows_of_the_wrong_length_are_named(tmp_path):
    rows = "rows = [\n" + "".join(f"  [{i}.0, -60.0, 10.0],\n" for i in range(4)) + "]\n"
    text = PICK[: PICK.index("rows = [")] + rows
    with pytest.raises(TaskFileError, match=r"'joint_waypoints.rows': row 0 has 3 values, exp"):
        load_task(_write(tmp_path, text, "task.toml"))
    text = _edited(PICK, "[ 52.5946, -64.2208,  14.4750, 0.0, -130.2542,  -7.4054],", "[1, 2],")
    with pytest.raises(TaskFileError, match=r"row 5 has 2 values, expected 6: \[1, 2\]"):
        load_task(_write(tmp_path, text, "task.toml"))


@pytest.mark.parametrize(
    "old, new, message",
    [
        ('robot = "rb08a3"', 'robot = "rb08a3"\ntorqe_limits = true', r"'torqe_limits'.*'torque"),
        ("end_velocity = 0.0", "end_velocty = 0.0", r"'boundary.end_velocty'.*'end_velocity'"),
        ('unit = "deg"', 'units = "deg"', r"'joint_waypoints.units'.*did you mean 'unit'"),
    ],
)
def test_task_unknown_keys_name_the_close_match(tmp_path, old, new, message):
    with pytest.raises(TaskFileError, match=rf"task.toml: key {message}"):
        load_task(_write(tmp_path, _edited(PICK, old, new), "task.toml"))


def test_task_boundary_number_as_string(tmp_path):
    text = _edited(PICK, "start_velocity = 0.0", 'start_velocity = "0.0"')
    with pytest.raises(TaskFileError, match=r"'boundary.start_velocity': must be numbers, got str"):
        load_task(_write(tmp_path, text, "task.toml"))


# --- sweep point files -----------------------------------------------------------------------


class _Stub:
    """Solves instantly: T = Σh, E = Σ1/h, h = 1.1 − w; counts its solves."""

    solves = 0

    def __init__(self, task):
        self.n = task.n_segments

    def _solution(self, h, weight=None, max_time_s=None):
        type(self).solves += 1
        h, z = np.full(self.n, h), np.zeros(6)
        return Solution(
            True, "Solve_Succeeded", "", weight, max_time_s, h, float(h.sum()),
            float(np.sum(1 / h)), 0.0, z, z, z, z, 1, 0.0,
        )  # fmt: skip

    def solve(self, weight, warm_start=True):
        return self._solution(1.1 - weight, weight=weight)

    def solve_min_time(self, warm_start=True):
        return self._solution(0.1, weight=1.0)

    def solve_min_energy(self, max_time_s=None, warm_start=True):
        return self._solution(1.0, max_time_s=max_time_s)

    def single_objective_optima(self, *, workers=1):
        return self.solve_min_time(), self.solve_min_energy()


def _stub_factory(task):
    return _Stub(task)


def _rewrite(path: Path, edit) -> None:
    row = json.loads(path.read_text())
    path.write_text(json.dumps(edit(row)))


def test_wrong_point_files_are_detected_and_recomputed(tmp_path):
    task = "paper_joints123"
    kwargs = dict(points=5, methods=("weighted",), out=tmp_path, factory=_stub_factory)
    first = run_sweep([task], progress=False, **kwargs)
    keys = plan_points([task], 5, ("weighted",), _stub_factory)
    paths = [point_path(tmp_path, key) for key in keys]
    paths[0].write_text("{}")
    paths[1].write_text("[1, 2, 3]")
    _rewrite(paths[2], lambda r: {**r, "total_time_s": str(r["total_time_s"])})
    _rewrite(paths[3], lambda r: {**r, "energy_N2m2s": float("nan")})
    _rewrite(paths[4], lambda r: {k: v for k, v in r.items() if k != "energy_N2m2s"})
    before = _Stub.solves
    with pytest.warns(SweepFileWarning) as caught:
        again = run_sweep([task], progress=False, **kwargs)
    messages = [str(w.message) for w in caught]
    for path, reason in zip(
        paths,
        [
            "'success' is None, not bool",
            "not a JSON object but list",
            "'total_time_s' is '",
            "successful row has non-finite energy_N2m2s = nan",
            "successful row lacks energy_N2m2s",
        ],
        strict=True,
    ):
        assert any(m.startswith(str(path)) and reason in m for m in messages), (reason, messages)
    # each wrong file recomputed once, nothing else; the two ends are the (cached) anchors
    assert _Stub.solves - before == 3
    columns = ["parameter", "total_time_s", "energy_N2m2s", "success"]
    assert again[columns].equals(first[columns])
    assert all(
        row_problem(json.loads(p.read_text()), k) is None for p, k in zip(paths, keys, strict=True)
    )


def test_row_problem_rejects_another_points_row(tmp_path):
    keys = plan_points(["paper_joints123"], 3, ("weighted",), _stub_factory)
    run_sweep(["paper_joints123"], points=3, methods=("weighted",), out=tmp_path,
              factory=_stub_factory, progress=False)  # fmt: skip
    row = json.loads(point_path(tmp_path, keys[0]).read_text())
    assert row_problem(row, keys[0]) is None
    assert "'parameter' is 1.0, expected 0.5" in row_problem(row, keys[1])
    assert "durations sum to" in row_problem({**row, "total_time_s": 99.0}, keys[0])
    assert "'method' is 'epsilon'" in row_problem({**row, "method": "epsilon"}, keys[0])


def test_the_same_task_given_twice_is_run_once(tmp_path):
    path = str(TASKS / "paper_joints123.toml")
    specs = ["paper_joints123", "paper_joints123", path]
    keys = plan_points(specs, 3, ("weighted", "epsilon"), _stub_factory)
    assert len(keys) == 6 and len(set(keys)) == 6
    frame = run_sweep(specs, points=3, methods=("weighted", "epsilon"), out=tmp_path,
                      factory=_stub_factory, progress=False)  # fmt: skip
    assert len(frame) == 6
    other = _write(tmp_path, PICK.replace('name = "pick_and_place"', 'name = "paper_joints123"'),
                   "other.toml")  # fmt: skip
    with pytest.raises(ValueError, match="two different task files define the task name"):
        plan_points(["paper_joints123", str(other)], 3, ("weighted",), _stub_factory)


# --- optimiser API ---------------------------------------------------------------------------


@pytest.fixture
def no_build(monkeypatch):
    """Any work past the argument checks fails the test: errors must come first."""

    def built(*args, **kwargs):
        raise AssertionError("the problem was being built before the bad input was found")

    monkeypatch.setattr(TimeEnergyProblem, "_initial_guess", built)
    monkeypatch.setattr(TimeEnergyProblem, "_build", built)


@pytest.mark.parametrize(
    "kwargs, error, message",
    [
        (
            {"start_velocity": 5.0},
            ValueError,
            r"start_velocity of joint 1 is 5 rad/s, beyond its velocity limit 2.96706 rad/s",
        ),
        ({"end_velocity": [0, 0, 0, 0, 0, -11.0]}, ValueError, r"end_velocity of joint 6 is -11"),
        ({"start_acceleration": 100.0}, ValueError, r"start_acceleration of joint 1 .*limit 8.7"),
        ({"end_acceleration": [0, 0, 0, 0, 0, 40.0]}, ValueError, r"end_acceleration of joint 6"),
        ({"start_velocity": 0.1j}, TypeError, r"start_velocity must be real numbers, got complex"),
        ({"end_velocity": True}, TypeError, r"end_velocity must be real numbers, got bool"),
        ({"start_acceleration": "0"}, TypeError, r"start_acceleration must be real numbers, got s"),
        ({"end_velocity": [0.0] * 5}, ValueError, r"end_velocity must be a number or 6 values"),
        ({"min_duration_s": "1"}, TypeError, r"min_duration_s must be real numbers, got string"),
        ({"max_duration_s": True}, TypeError, r"max_duration_s must be real numbers, got bool"),
        ({"quadrature_nodes": True}, TypeError, r"quadrature_nodes must be a positive integer, go"),
        ({"torque_nodes": "12"}, TypeError, r"torque_nodes must be a positive integer, got str"),
        ({"hull_subdivisions": 2.5}, ValueError, r"hull_subdivisions must be a positive integer"),
        ({"references": (1.0, "2")}, TypeError, r"references must be real numbers"),
        ({"references": (1.0, -2.0)}, ValueError, r"references\[1\] \(E_ref\) must be finite"),
        (
            {"ipopt_options": {"tool": 1e-8}},
            ValueError,
            r"ipopt_options: IPOPT rejects 'tool' = 1e-08 \(No such IPOPT option: tool\)",
        ),
        (
            {"ipopt_options": {"mu_strategy": "adaptve"}},
            ValueError,
            r"ipopt_options: IPOPT rejects 'mu_strategy' = 'adaptve'",
        ),
        ({"ipopt_options": {"tol": "small"}}, ValueError, r"IPOPT rejects 'tol' = 'small'"),
        ({"ipopt_options": [("tol", 1e-8)]}, TypeError, r"ipopt_options must be a dict"),
        ({"limits": "nominal"}, TypeError, r"limits must be a kinematics.JointLimits"),
    ],
)
def test_bad_arguments_raise_before_anything_is_built(rb08a3, no_build, kwargs, error, message):
    waypoints = load_task("pick_and_place").waypoints_rad
    with pytest.raises(error, match=message):
        TimeEnergyProblem(rb08a3, waypoints, **kwargs)


def test_none_robot_or_waypoints_of_strings(rb08a3, no_build):
    waypoints = load_task("pick_and_place").waypoints_rad
    with pytest.raises(TypeError, match=r"robot must be a kinematics\.Robot, got NoneType None"):
        TimeEnergyProblem(None, waypoints)
    with pytest.raises(TypeError, match=r"waypoints must be real numbers, got string"):
        TimeEnergyProblem(rb08a3, waypoints.astype(str))
    with pytest.raises(TypeError, match=r"limits must be a kinematics\.JointLimits"):
        TimeEnergyProblem(dataclasses.replace(rb08a3, limits=None), waypoints)


def test_boundary_at_the_limit_is_accepted(rb08a3, monkeypatch):
    """The check is |v| ≤ limit, not stricter: a boundary exactly at the limit builds."""
    seen = {}
    monkeypatch.setattr(TimeEnergyProblem, "_initial_guess", lambda self: seen.setdefault("ok", 1))
    monkeypatch.setattr(TimeEnergyProblem, "_duration_bounds", lambda self, a, b: (0, 1))
    monkeypatch.setattr(TimeEnergyProblem, "_build", lambda self, options: None)
    waypoints = load_task("pick_and_place").waypoints_rad
    TimeEnergyProblem(rb08a3, waypoints, start_velocity=rb08a3.limits.velocity,
                      end_acceleration=-rb08a3.limits.acceleration)  # fmt: skip
    assert seen == {"ok": 1}


def test_evaluate_rejects_an_empty_batch_and_bad_rows():
    problem = load_task("paper_joints123").problem()
    n = problem.n_var
    with pytest.raises(ValueError, match=rf"x is an empty batch \(shape \(0, {n}\)\)"):
        problem.evaluate(np.empty((0, n)))
    with pytest.raises(TypeError, match="x must be real numbers, got complex"):
        problem.evaluate(np.ones(n) * 1j)
    bad = np.ones((3, n))
    bad[2, 0] = -1.0
    with pytest.raises(ValueError, match=r"finite positive durations, row 2 is \[-1\."):
        problem.evaluate(bad)
    assert problem.evaluate(np.ones((2, n))).total_time_s.shape == (2,)


def test_a_warm_start_or_time_cap_of_the_wrong_kind_is_refused_before_any_solve(rb08a3):
    # "no" was truthy (the previous solve's point), "3" a cap of 3 s: refused, not read
    waypoints = load_task("pick_and_place").waypoints_rad[:4]
    problem = TimeEnergyProblem(rb08a3, waypoints, rb08a3.limits)
    for call in (lambda: problem.solve_min_time(warm_start="no"),
                 lambda: problem.solve(0.5, warm_start="yes"),
                 lambda: problem.solve_min_energy(4.0, warm_start=[1.0, 2.0])):  # fmt: skip
        with pytest.raises(TypeError, match="warm_start must be None, True, False, a Solution"):
            call()
    with pytest.raises(TypeError, match="max_time_s must be a number of seconds or None, got '3'"):
        problem.solve_min_energy("3")
    with pytest.raises(TypeError, match=r"weight must be a number in \[0, 1\], got '0\.5'"):
        problem.solve("0.5")  # not read as w = 0.5 (the same check as PathProblem's)
    assert "_solver" not in problem.__dict__  # nothing was solved (or built) for them


def test_a_torque_limit_below_gravity_at_a_rest_end_is_named_before_the_build(rb08a3):
    # joint 2's limit at half its gravity torque at waypoint 0: IPOPT said only
    # Infeasible_Problem_Detected, naming no joint, waypoint or value
    waypoints = load_task("pick_and_place").waypoints_rad[:4]
    for index, moving_start in ((0, {}), (3, {"start_velocity": 0.01})):  # the end alone
        g = rb08a3.gravity_torque(waypoints[index])[1]
        torque = rb08a3.limits.torque.copy()
        torque[1] = 0.5 * abs(g)
        limits = dataclasses.replace(rb08a3.limits, torque=torque)
        message = (
            f"joint 2 cannot hold waypoint {index} at rest: its gravity torque "
            f"{abs(g):.6g} N·m is above its torque limit {torque[1]:.6g} N·m (2×)"
        )
        with pytest.raises(ValueError, match=f"^{re.escape(message)}$"):
            TimeEnergyProblem(rb08a3, waypoints, limits, **moving_start)
        TimeEnergyProblem(rb08a3, waypoints, limits, torque_limits=False, **moving_start)
    # neither end at rest: the torque there is not g(q) alone, nothing to refuse early
    TimeEnergyProblem(rb08a3, waypoints, limits, start_velocity=0.01, end_velocity=0.01)


def test_an_array_weight_or_time_cap_is_refused_naming_argument_and_shape(rb08a3):
    # np.array([0.5]) gave numpy's "only 0-dimensional arrays can be converted", unnamed
    waypoints = load_task("pick_and_place").waypoints_rad[:4]
    problem = TimeEnergyProblem(rb08a3, waypoints, rb08a3.limits)
    shape = r"must be a single number, got an array of shape \({}\)$"
    with pytest.raises(ValueError, match="^weight " + shape.format("1,")):
        problem.solve(np.array([0.5]))
    with pytest.raises(ValueError, match="^max_time_s " + shape.format("2,")):
        problem.solve_min_energy(max_time_s=np.array([2.0, 3.0]))
    with pytest.raises(TypeError, match=r"^weight must be a number, got dict"):
        problem.solve({})
    assert "_solver" not in problem.__dict__  # refused before anything was built


def test_a_non_finite_warm_start_vector_is_refused_before_any_solve(rb08a3):
    # a NaN vector ran IPOPT ("NaN detected for output grad_f_x") and returned NaN T and E
    waypoints = load_task("pick_and_place").waypoints_rad[:4]
    problem = TimeEnergyProblem(rb08a3, waypoints, rb08a3.limits)
    nan, inf = np.full(problem.n_var, np.nan), np.ones(problem.n_var)
    inf[1] = np.inf
    for call in (lambda: problem.solve_min_time(warm_start=nan),
                 lambda: problem.solve_min_energy(4.0, warm_start=nan),
                 lambda: problem.solve(0.5, warm_start=inf)):  # fmt: skip
        with pytest.raises(ValueError, match=r"warm_start decision vector must be finite, entry"):
            call()
    with pytest.raises(ValueError, match=rf"warm_start decision vector must have {problem.n_var}"):
        problem.solve(0.5, warm_start=np.ones(problem.n_var + 1))  # before the references
    with pytest.raises(TypeError, match="warm_start must be real numbers, got bool"):
        problem.solve_min_time(warm_start=np.ones(problem.n_var, dtype=bool))
    assert "_solver" not in problem.__dict__  # nothing was solved (or built) for them


def test_load_robot_and_knee_point_name_the_wrong_kind_of_argument():
    with pytest.raises(TypeError, match=r"a robot name or a file path .* got NoneType None"):
        kinematics.load_robot(None)
    with pytest.raises(TypeError, match=r"front must be a pandas\.DataFrame .* got list"):
        knee_point([1, 2, 3])


def test_text_where_a_number_goes_is_refused_not_converted(rb08a3):
    # np.asarray(["0"] * 6, dtype=float) is six zeros and float("1") is 1: the home pose
    # and a 1 m move came back, silently
    import optim
    import planning

    with pytest.raises(TypeError, match=r"q must be numbers, got text: \['0', '0'"):
        rb08a3.fk(["0"] * 6)
    with pytest.raises(TypeError, match=r"q must be numbers, got text"):
        rb08a3.fk(np.array([0, 0, 0, 0, 0, "0"]))
    with pytest.raises(TypeError, match=r"distance must be a number or an array of numbers"):
        planning.SCurve("1", 1, 1, 1)
    with pytest.raises(TypeError, match=r"j_max must be a number or an array of numbers"):
        planning.SCurve(1, 1, 1, [1, "2"])
    with pytest.raises(TypeError, match=r"distance must be a number or an array of numbers"):
        optim.stop_to_stop_time("1", 1, 1, 1)
    with pytest.raises(TypeError, match=r"v_max must be a number or an array of numbers"):
        optim.stop_to_stop_time(1, True, 1, 1)
    np.testing.assert_allclose(rb08a3.fk([0] * 6), rb08a3.fk(np.zeros(6)))  # numbers still do
    assert planning.SCurve(1, 1, 1, 1).duration == pytest.approx(optim.stop_to_stop_time(
        1, 1, 1, 1, start_at_rest=True, end_at_rest=True).duration_s)  # fmt: skip
