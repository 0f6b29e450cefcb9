"""Reading robot TOML files (a standard-DH table, limits, dynamics, drives) into a Robot.

The format is the one of the shipped files in ``kinematics/robots/`` (see
``rb08a3.toml``): ``[dh]`` (``length_unit``, ``angle_unit``, ``a``, ``alpha``,
``d``, ``theta_offset``; standard convention only), ``[limits]``, optional
``[configurations]``, ``[base]``/``[tool]`` (``translation_m``, ``rotation``),
``[dynamics]`` (:func:`kinematics.dynamics.dynamics_from_reader`) and ``[drives]``
(:func:`kinematics.drives.drives_from_reader`). Unknown keys are errors. The robot
is built with :meth:`kinematics.Robot.from_dh`; use :func:`kinematics.load_robot`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ._validation import readonly_array
from .dh import DHParameters
from .drives import drives_from_reader
from .dynamics import dynamics_from_reader
from .errors import RobotModelError
from .limits import JointLimits
from .robot import Robot
from .tomlfile import TomlReader, parse_toml

__all__ = ["read_robot_toml", "robot_from_reader"]

_LENGTH_UNITS = {"m": 1.0, "mm": 1e-3}
_ANGLE_UNITS = {"rad": 1.0, "deg": np.pi / 180.0}


def read_robot_toml(text: str, source: str | Path) -> Robot:
    """The :class:`Robot` of robot-file TOML ``text``; ``source`` is named in errors.

    Raises
    ------
    RobotModelError
        Invalid TOML, or a missing, unknown or malformed key (names file and key).
    """
    data = parse_toml(text, source, RobotModelError)
    return robot_from_reader(TomlReader(data, str(source), RobotModelError))


#: Keys a robot file may hold, per table ("" is the top level); see the shipped files.
_ROBOT_KEYS = {
    "": (
        *("name", "manufacturer", "dh", "limits", "configurations"),
        *("base", "tool", "dynamics", "payload", "drives"),
    ),
    "dh": ("convention", "length_unit", "angle_unit", "a", "alpha", "d", "theta_offset"),
    "limits": (
        *("angle_unit", "position_min", "position_max"),
        *("velocity", "acceleration", "jerk", "torque"),
    ),
    "base": ("translation_m", "rotation"),
    "tool": ("translation_m", "rotation"),
}


def _check_robot_keys(r: TomlReader) -> None:
    """Unknown keys are errors: a typo (``torqe``) must not silently drop a limit."""
    for table, allowed in _ROBOT_KEYS.items():
        if not table:
            r.check_keys("", r.data, allowed)
        elif table in r.data:
            r.check_keys(table, r.data[table], allowed)


def robot_from_reader(r: TomlReader) -> Robot:
    """The :class:`Robot` of a parsed robot file (DH table, limits, [dynamics], [drives]).

    Raises
    ------
    RobotModelError
        A missing, unknown or malformed key; the message names file and key.
    """
    _check_robot_keys(r)
    name = r.get("name", kind=str)
    if r.get("dh.convention", "standard", kind=str) != "standard":
        raise r.error("dh.convention", "only 'standard' DH is supported")
    length = r.unit("dh.length_unit", _LENGTH_UNITS)
    angle = r.unit("dh.angle_unit", _ANGLE_UNITS)
    a = r.vector("dh.a", None, length)
    n = a.shape[0]
    dh = DHParameters(
        a_m=a,
        alpha_rad=r.vector("dh.alpha", n, angle),
        d_m=r.vector("dh.d", n, length),
        theta_offset_rad=r.vector("dh.theta_offset", n, angle, default=[0.0] * n),
    )
    limit_angle = r.unit("limits.angle_unit", _ANGLE_UNITS)
    lower = r.vector("limits.position_min", n, limit_angle)
    upper = r.vector("limits.position_max", n, limit_angle)
    if np.any(lower >= upper):
        raise r.error("limits.position_min", f"must be below position_max per joint: {lower}")
    rates = {}
    for key in ("velocity", "acceleration", "jerk"):
        rates[key] = r.vector(f"limits.{key}", n, limit_angle)
        if np.any(rates[key] <= 0.0):
            raise r.error(f"limits.{key}", f"must be positive, got {rates[key]}")
    torque = r.vector("limits.torque", n, 1.0, default=None)
    if torque is not None and np.any(torque <= 0.0):
        raise r.error("limits.torque", f"must be positive, got {torque}")
    limits = JointLimits(np.column_stack([lower, upper]), torque=torque, **rates)

    configurations = {}
    if "configurations" in r.data:
        config_angle = r.unit("configurations.angle_unit", _ANGLE_UNITS)
        for key in r.get("configurations", kind=dict):
            if key != "angle_unit":
                configurations[key] = readonly_array(
                    r.vector(f"configurations.{key}", n, config_angle)
                )
    base = _transform_from(r, "base")
    tool = _transform_from(r, "tool")
    dynamics = dynamics_from_reader(r, n)
    drives = drives_from_reader(r, n, dynamics)
    return Robot.from_dh(
        name,
        dh,
        limits,
        base=base,
        tool=tool,
        configurations=configurations,
        source=r.source,
        dynamics=dynamics,
        drives=drives,
    )


def _transform_from(r: TomlReader, key: str) -> np.ndarray:
    """Optional ``[base]``/``[tool]`` table: translation (m) and rotation matrix."""
    T = np.eye(4)
    if key in r.data:
        T[:3, 3] = r.vector(f"{key}.translation_m", 3, default=[0.0, 0.0, 0.0])
        R = r.array(f"{key}.rotation", (3, 3), default=None)
        if R is not None:
            if not np.allclose(R @ R.T, np.eye(3), atol=1e-9):
                raise r.error(f"{key}.rotation", "must be a 3x3 orthonormal matrix")
            T[:3, :3] = R
    return readonly_array(T)
