"""Tasks as data: robot, waypoints, limits and boundary conditions read from TOML.

A task file (see the shipped ``studies/tasks/*.toml``) holds::

    name = "pick_and_place"          # optional; defaults to the file stem
    robot = "rb08a3"                 # built-in model name, or a path (relative to the file)
    description = "why the limits are what they are"
    limit_scale = 2.0                # optional: robot.limits.scaled(2.0) (v, a, j only;
                                     # 1e-3 to 1e3, kinematics.limits.LIMIT_SCALE_RANGE)
    torque_limits = false            # optional: default true when the robot has torque
                                     # limits; false turns |tau_j| <= tau_max_j off
    energy = "torque_squared"        # optional: the energy model the optimiser minimises
                                     # (kinematics.energy_models.ENERGY_MODELS; the
                                     # electrical ones need a robot with [drives])

    [boundary]                       # optional, rad/s and rad/s^2, scalar or 6 values
    start_velocity = 0.0
    start_acceleration = 0.0
    end_velocity = 0.0
    end_acceleration = 0.0

    [joint_waypoints]                # EITHER joint space ...
    unit = "deg"                     # "deg" or "rad"
    rows = [[...6 values...], ...]

    [cartesian_waypoints]            # ... OR tool poses, converted with the closed-form IK
    position_unit = "m"              # "m" or "mm"
    angle_unit = "deg"               # for rpy and q_ref
    orientation = "rpy"              # "rpy": R = Rz(yaw) Ry(pitch) Rx(roll); or "matrix"
    positions = [[x, y, z], ...]
    rpy = [roll, pitch, yaw]         # one triple for every pose, or one per pose
    # rotation = [[...], [...], [...]] (orientation = "matrix"; one 3x3 or one per pose)
    q_ref = [...6 values...]         # branch choice: the first pose takes the IK solution
                                     # within limits nearest q_ref (default: the robot's
                                     # "ready" configuration, else zeros), every later pose
                                     # the one nearest the previous pose (no branch flips)
    # branch = 0                     # alternatively: a fixed index into robot.ik's branches

:func:`load_task` validates everything before returning; a bad file raises
:class:`TaskFileError` (a ``ValueError``) naming the file and the key.
"""

from __future__ import annotations

import dataclasses
import hashlib
import re
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

import kinematics
from kinematics.dynamics import missing_dynamics_reason
from kinematics.tomlfile import TomlReader, parse_toml
from optim import TimeEnergyProblem
from optim._validation import check_boundary_value
from optim.objective import energy_objective
from planning import MIN_HYBRID_WAYPOINTS

__all__ = [
    "SAFE_NAME_RULE",
    "Task",
    "TaskFileError",
    "TaskRef",
    "builtin_tasks",
    "is_safe_name",
    "load_task",
]

_ANGLE_UNITS = {"rad": 1.0, "deg": np.pi / 180.0}
_LENGTH_UNITS = {"m": 1.0, "mm": 1e-3}
_TOP_KEYS = {
    "name",
    "robot",
    "description",
    "limit_scale",
    "torque_limits",
    "energy",
    "boundary",
    "joint_waypoints",
    "cartesian_waypoints",
}
_SECTION_KEYS = {
    "joint_waypoints": {"unit", "rows"},
    "cartesian_waypoints": {
        "position_unit",
        "angle_unit",
        "orientation",
        "positions",
        "rpy",
        "rotation",
        "q_ref",
        "branch",
    },
}
_BOUNDARY_KEYS = ("start_velocity", "start_acceleration", "end_velocity", "end_acceleration")


class TaskFileError(ValueError):
    """A task file is missing, malformed or describes an invalid task (names file and key)."""


@dataclass(frozen=True, eq=False)
class Task:
    """A planning task: robot, joint waypoints, limits and boundary conditions (SI units).

    Attributes
    ----------
    name : str
    robot : kinematics.Robot
    waypoints_rad : ndarray, shape (n + 1, 6)
        Joint waypoints, rad; inside the joint limits, no two consecutive rows equal.
    limits : kinematics.JointLimits
        The robot's limits, scaled by ``limit_scale``.
    start_velocity_rad_s, end_velocity_rad_s : ndarray, shape (6,)
    start_acceleration_rad_s2, end_acceleration_rad_s2 : ndarray, shape (6,)
    description : str
        Why the task and its limits are what they are.
    limit_scale : float
        Factor applied to the velocity, acceleration and jerk limits.
    torque_limits : bool
        Whether the optimiser bounds the joint torques (default: whenever the robot
        model has torque limits).
    energy : str
        The energy model the optimiser minimises (default ``"torque_squared"``).
    source : str
        The file the task was read from.
    written_for : str
        The robot the task file names, when the task runs on another arm
        (``load_task(..., robot=...)``), else ``""``; :attr:`limits_note` then says that
        the task's limit scale was applied to this other arm's limits.
    """

    name: str
    robot: kinematics.Robot
    waypoints_rad: np.ndarray
    limits: kinematics.JointLimits
    start_velocity_rad_s: np.ndarray
    start_acceleration_rad_s2: np.ndarray
    end_velocity_rad_s: np.ndarray
    end_acceleration_rad_s2: np.ndarray
    description: str
    limit_scale: float = 1.0
    torque_limits: bool = True
    source: str = "<memory>"
    energy: str = "torque_squared"
    written_for: str = ""

    @property
    def limits_note(self) -> str:
        """What the limits are, for every title and summary: ``"limits ×2"``, or on
        another arm ``"irb2400's limits ×2 (the limit_scale of a task written for rb08a3)"``.
        """
        if not self.written_for:
            return f"limits ×{self.limit_scale:g}"
        return (f"{self.robot.name}'s limits ×{self.limit_scale:g} (the limit_scale of a task "
                f"written for {self.written_for})")  # fmt: skip

    @property
    def n_segments(self) -> int:
        return int(self.waypoints_rad.shape[0] - 1)

    @property
    def fingerprint(self) -> str:
        """Short hash of the task file and of the robot model the task runs on.

        The robot is hashed as loaded (every number of its chain, limits, dynamics and
        drives), not as a file: a URDF's sidecar, a ``--robot`` override and a model
        made in code count alike. Changes whenever any input changes, so stored results
        can be matched to the exact inputs that produced them (:mod:`studies.sweep`).
        """
        digest = hashlib.sha256(Path(self.source).read_bytes())
        _hash_model(digest, self.robot)
        return digest.hexdigest()[:12]

    def problem(self, **options):
        """The task's :class:`optim.TimeEnergyProblem` (its limits, boundary, torque flag).

        ``options`` are passed on (e.g. ``hull_subdivisions=8``).
        """
        return TimeEnergyProblem(
            self.robot,
            self.waypoints_rad,
            self.limits,
            torque_limits=options.pop("torque_limits", self.torque_limits),
            energy=options.pop("energy", self.energy),
            **self.boundary_kwargs(),
            **options,
        )

    def boundary_kwargs(self) -> dict[str, np.ndarray]:
        """Boundary conditions as keyword arguments of ``optim.TimeEnergyProblem``."""
        return {
            "start_velocity": self.start_velocity_rad_s,
            "start_acceleration": self.start_acceleration_rad_s2,
            "end_velocity": self.end_velocity_rad_s,
            "end_acceleration": self.end_acceleration_rad_s2,
        }


def check_energy_model(robot, model: str) -> str:
    """``model`` if it names an energy model that ``robot`` can evaluate, else ValueError."""
    energy_objective(robot, model)  # the optimiser's own check: name, drives
    return model


def builtin_tasks() -> list[str]:
    """Names of the task files shipped in ``studies/tasks/``."""
    folder = resources.files("studies.tasks")
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml"))


def _hash_model(digest, value) -> None:
    """Feed every number and name of a (nested dataclass) model into ``digest``."""
    if dataclasses.is_dataclass(value):
        digest.update(type(value).__name__.encode())
        for f in dataclasses.fields(value):
            if f.name != "source":  # where it was read from is not part of the model
                digest.update(f.name.encode())
                _hash_model(digest, getattr(value, f.name))
    elif isinstance(value, dict):
        for key in sorted(value):
            digest.update(str(key).encode())
            _hash_model(digest, value[key])
    elif isinstance(value, (tuple, list)):
        digest.update(f"[{len(value)}]".encode())
        for item in value:
            _hash_model(digest, item)
    elif isinstance(value, np.ndarray):
        digest.update(
            f"{value.dtype}{value.shape}".encode() + np.ascontiguousarray(value).tobytes()
        )
    else:
        digest.update(repr(value).encode())


@dataclass(frozen=True)
class TaskRef:
    """How to load a task: its name or file, and the arm to run it on (default: its own).

    Picklable and hashable, so sweeps hand it to workers; ``str`` names both.
    """

    task: str
    robot: str | None = None

    def __str__(self) -> str:
        return self.task if self.robot is None else f"{self.task} on {self.robot}"

    def load(self) -> Task:
        return load_task(self.task, robot=self.robot)


def load_task(name_or_path: str | Path, robot=None) -> Task:
    """Load and validate a task.

    Parameters
    ----------
    name_or_path : str or Path
        A shipped task name (see :func:`builtin_tasks`) or the path of a TOML task file.
    robot : str, Path or robot model, optional
        Run the task on this arm instead of the file's ``robot`` (a built-in name, a
        TOML or URDF path, or a loaded model): its joint waypoints as they are, its
        Cartesian poses through this arm's IK, its limit scale on this arm's limits
        (``Task.written_for`` then names the file's robot and ``Task.limits_note``, which
        every study prints in its titles and summaries, says that the scale was applied
        to another arm).

    Raises
    ------
    TaskFileError
        Missing file, invalid TOML, a missing/ill-typed/unknown key, waypoints outside the
        joint limits, two identical consecutive waypoints, or an unreachable pose. The
        message names the file and the key.
    """
    text = str(name_or_path)
    if text in builtin_tasks():
        file = Path(str(resources.files("studies.tasks") / f"{text}.toml"))
    else:
        file = Path(name_or_path)
        if not file.is_file():
            raise TaskFileError(
                f"no task file {text!r} and no shipped task of that name "
                f"(shipped: {', '.join(builtin_tasks())})"
            )
    try:
        text = file.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:  # a binary file: its name, not only the codec's words
        byte = exc.object[exc.start]
        raise TaskFileError(
            f"{file}: not a text (UTF-8) TOML file: byte {exc.start} is {byte:#04x}"
        ) from None
    data = parse_toml(text, file, TaskFileError)
    return _task_from_dict(TomlReader(data, file, TaskFileError), robot)


_SAFE_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,99}")
SAFE_NAME_RULE = (
    "use 1-100 letters, digits, '_', '-' or '.', starting with a letter or digit, without '..'"
)


def is_safe_name(name) -> bool:
    """Whether ``name`` may become a file or folder name: the rule of task names.

    1-100 characters of ``[A-Za-z0-9_.-]``, starting with a letter or digit, without
    ``..``: no ``/``, no absolute path, no parent folder, no hidden file, no space.
    Every name the studies turn into a path (task, trajectory) follows it.
    """
    return isinstance(name, str) and _SAFE_NAME.fullmatch(name) is not None and ".." not in name


def _task_name(r: TomlReader) -> str:
    """The task's name: a safe slug, because it names the output folder of the studies.

    ``/``, ``..``, a leading dot, spaces or an empty name could write outside ``--out``
    (``name = "../../x"``) or into hidden folders, so they are refused.
    """
    name = r.get("name", Path(r.source).stem, kind=str)
    if not is_safe_name(name):
        where = "" if "name" in r.data else " (no 'name' key: taken from the file name)"
        raise r.error(
            "name",
            f"{name!r}{where} is not a safe task name: {SAFE_NAME_RULE} (it names the output "
            "folder)",
        )
    return name


def _task_from_dict(r: TomlReader, robot_override=None) -> Task:
    r.check_keys("", r.data, _TOP_KEYS)
    name = _task_name(r)
    description = r.get("description", kind=str).strip()
    if not description:
        raise r.error("description", "must say what the task is and why its limits are so")

    robot_spec = r.get("robot", kind=str)
    robot_path = Path(r.source).parent / robot_spec
    try:
        if robot_override is not None and not isinstance(robot_override, (str, Path)):
            robot = robot_override
        elif robot_override is not None:
            robot = kinematics.load_robot(robot_override)
        elif robot_spec in kinematics.builtin_robots() or not robot_path.is_file():
            robot = kinematics.load_robot(robot_spec)
        else:
            robot = kinematics.load_robot(robot_path)
    except ValueError as exc:
        where = "robot" if robot_override is None else f"robot (overridden by {robot_override})"
        raise r.error(where, str(exc)) from None
    if getattr(robot, "dynamics", None) is None:  # every task is optimised: E needs torques
        reason = missing_dynamics_reason(robot)
        where = "robot" if robot_override is None else f"robot (overridden by {robot_override})"
        raise r.error(
            where,
            f"robot {robot.name!r} ({robot.source}) has no dynamics: {reason}; a task is "
            "optimised for time and energy, which needs the joint torques",
        )
    n = robot.n_joints

    scale = float(r.get("limit_scale", 1.0, kind=(int, float)))
    if not np.isfinite(scale) or scale <= 0.0:
        raise r.error("limit_scale", f"must be finite and > 0, got {scale}")
    try:  # beyond kinematics.limits.LIMIT_SCALE_RANGE the timing overflows
        limits = robot.limits.scaled(scale) if scale != 1.0 else robot.limits
    except ValueError as exc:
        raise r.error("limit_scale", str(exc)) from None
    torque_limits = r.get("torque_limits", limits.torque is not None, kind=bool)
    if torque_limits and limits.torque is None:
        raise r.error("torque_limits", f"robot {robot.name!r} has no torque limits")
    energy = r.get("energy", "torque_squared", kind=str)
    try:
        check_energy_model(robot, energy)
    except ValueError as exc:
        raise r.error("energy", str(exc)) from None

    boundary = {}
    if "boundary" in r.data:
        r.check_keys("boundary", r.data["boundary"], _BOUNDARY_KEYS)
    for key in _BOUNDARY_KEYS:
        value = r.get(f"boundary.{key}", 0.0)
        shape = () if isinstance(value, (int, float)) else (n,)
        boundary[key] = np.broadcast_to(r.array(f"boundary.{key}", shape, default=0.0), (n,))
        try:  # the optimiser's own check, here so that the error names the file and key
            check_boundary_value(key, boundary[key], limits)
        except ValueError as exc:
            scaled = "" if scale == 1.0 else f" (the robot's limits ×{scale:g}, limit_scale)"
            raise r.error(f"boundary.{key}", f"{exc}{scaled}") from None

    for section, keys in _SECTION_KEYS.items():
        if section in r.data:
            r.check_keys(section, r.data[section], keys)
    has_joint = "joint_waypoints" in r.data
    has_cart = "cartesian_waypoints" in r.data
    if has_joint == has_cart:
        raise r.error(
            "joint_waypoints",
            "give exactly one of [joint_waypoints] and [cartesian_waypoints]",
        )
    if has_joint:
        unit = r.unit("joint_waypoints.unit", _ANGLE_UNITS)
        waypoints = r.array("joint_waypoints.rows", (None, n), unit)
        key = "joint_waypoints.rows"
    else:
        waypoints = _cartesian_waypoints(r, robot)
        key = "cartesian_waypoints.positions"
    if waypoints.shape[0] < MIN_HYBRID_WAYPOINTS:  # the optimiser's family needs them all
        raise r.error(
            key,
            f"needs at least {MIN_HYBRID_WAYPOINTS} waypoints (the 5-3-5 spline: quintic, "
            f"cubic, quintic), got {waypoints.shape[0]}",
        )
    lower, upper = robot.limits.position[:, 0], robot.limits.position[:, 1]
    outside = np.argwhere((waypoints < lower) | (waypoints > upper))
    if outside.size:
        i, j = outside[0]
        raise r.error(
            key,
            f"waypoint {i} joint {j + 1} = {np.degrees(waypoints[i, j]):.4f} deg is outside "
            f"the joint limits [{np.degrees(lower[j]):.1f}, {np.degrees(upper[j]):.1f}] deg "
            f"of {robot.name}",
        )
    same = np.flatnonzero(np.all(np.diff(waypoints, axis=0) == 0.0, axis=1))
    if same.size:
        raise r.error(key, f"waypoints {same[0]} and {same[0] + 1} are identical")

    waypoints = _frozen(waypoints)
    return Task(
        name=name,
        robot=robot,
        waypoints_rad=waypoints,
        limits=limits,
        start_velocity_rad_s=_frozen(boundary["start_velocity"]),
        start_acceleration_rad_s2=_frozen(boundary["start_acceleration"]),
        end_velocity_rad_s=_frozen(boundary["end_velocity"]),
        end_acceleration_rad_s2=_frozen(boundary["end_acceleration"]),
        description=description,
        limit_scale=scale,
        torque_limits=torque_limits,
        source=str(r.source),
        energy=energy,
        written_for="" if robot_override is None else robot_spec,
    )


def _frozen(array) -> np.ndarray:
    out = np.array(array, dtype=float)
    out.setflags(write=False)
    return out


def rpy_matrix(rpy_rad) -> np.ndarray:
    """Rotation matrices from roll, pitch, yaw: ``R = Rz(yaw) Ry(pitch) Rx(roll)``.

    Parameters
    ----------
    rpy_rad : array_like, shape (..., 3)
        Roll (about x), pitch (about y), yaw (about z) of the fixed world axes, rad.

    Returns
    -------
    ndarray, shape (..., 3, 3)
    """
    rpy = np.asarray(rpy_rad, dtype=float)
    cr, sr = np.cos(rpy[..., 0]), np.sin(rpy[..., 0])
    cp, sp = np.cos(rpy[..., 1]), np.sin(rpy[..., 1])
    cy, sy = np.cos(rpy[..., 2]), np.sin(rpy[..., 2])
    R = np.empty((*rpy.shape[:-1], 3, 3))
    R[..., 0, 0] = cy * cp
    R[..., 0, 1] = cy * sp * sr - sy * cr
    R[..., 0, 2] = cy * sp * cr + sy * sr
    R[..., 1, 0] = sy * cp
    R[..., 1, 1] = sy * sp * sr + cy * cr
    R[..., 1, 2] = sy * sp * cr - cy * sr
    R[..., 2, 0] = -sp
    R[..., 2, 1] = cp * sr
    R[..., 2, 2] = cp * cr
    return R


def _cartesian_waypoints(r: TomlReader, robot: kinematics.Robot) -> np.ndarray:
    sec = "cartesian_waypoints"
    n = robot.n_joints
    length = r.unit(f"{sec}.position_unit", _LENGTH_UNITS)
    positions = r.array(f"{sec}.positions", (None, 3), length)
    m = positions.shape[0]
    orientation = r.get(f"{sec}.orientation", kind=str)
    if orientation == "rpy":
        angle = r.unit(f"{sec}.angle_unit", _ANGLE_UNITS)
        raw = np.asarray(r.get(f"{sec}.rpy"), dtype=object)
        shape = (3,) if raw.ndim == 1 else (m, 3)
        R = np.broadcast_to(rpy_matrix(r.array(f"{sec}.rpy", shape, angle)), (m, 3, 3))
    elif orientation == "matrix":
        raw = np.asarray(r.get(f"{sec}.rotation"), dtype=object)
        shape = (3, 3) if raw.ndim == 2 else (m, 3, 3)
        R = np.broadcast_to(r.array(f"{sec}.rotation", shape), (m, 3, 3))
        err = np.abs(R @ np.swapaxes(R, -1, -2) - np.eye(3)).max(axis=(-1, -2))
        if np.any(err > 1e-6) or np.any(np.linalg.det(R) < 0.0):
            bad = int(np.argmax((err > 1e-6) | (np.linalg.det(R) < 0.0)))
            raise r.error(f"{sec}.rotation", f"pose {bad} is not a rotation matrix")
    else:
        raise r.error(f"{sec}.orientation", f"must be 'rpy' or 'matrix', got {orientation!r}")
    T = np.tile(np.eye(4), (m, 1, 1))
    T[:, :3, :3] = R
    T[:, :3, 3] = positions

    if f"{sec}" in r.data and "branch" in r.data[sec]:
        branch = r.get(f"{sec}.branch", kind=int)
        try:
            q_all = robot.ik(T)  # (m, branches, n)
        except ValueError as exc:
            raise r.error(f"{sec}.positions", str(exc)) from None
        if not 0 <= branch < q_all.shape[1]:
            raise r.error(f"{sec}.branch", f"must be in 0..{q_all.shape[1] - 1}, got {branch}")
        q = q_all[:, branch, :]
        if np.any(np.isnan(q)):
            bad = int(np.flatnonzero(np.isnan(q).any(axis=1))[0])
            raise r.error(f"{sec}.branch", f"branch {branch} does not reach pose {bad}")
        return q

    if "q_ref" in r.data.get(sec, {}):
        angle = r.unit(f"{sec}.angle_unit", _ANGLE_UNITS)
        q_ref = r.array(f"{sec}.q_ref", (n,), angle)
    else:
        q_ref = robot.configurations.get("ready", np.zeros(n))
    q = np.empty((m, n))
    for i in range(m):  # m is a handful of taught poses, each nearest the previous
        try:
            q[i] = robot.ik_nearest(T[i], q_ref)
        except ValueError as exc:
            raise r.error(f"{sec}.positions", f"pose {i}: {exc}") from None
        q_ref = q[i]
    return q
