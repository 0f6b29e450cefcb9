"""The one entry point for robot models: :func:`load_robot` (built-in name, TOML or URDF)."""

from __future__ import annotations

import os
from importlib import resources
from pathlib import Path

from .errors import RobotModelError
from .robot import Robot
from .robot_toml import read_robot_toml
from .urdf import load_urdf

__all__ = ["builtin_robots", "load_robot"]


def builtin_robots() -> list[str]:
    """Names accepted by :func:`load_robot` for the models shipped with the package."""
    folder = resources.files("kinematics") / "robots"
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml"))


def load_robot(
    name_or_path: str | Path, base_link: str | None = None, tip_link: str | None = None, **urdf
) -> Robot:
    """Load a robot model: always a :class:`kinematics.Robot`.

    Parameters
    ----------
    name_or_path : str or Path
        A built-in model name (``"rb08a3"``, ``"puma560"``; see
        :func:`builtin_robots`), the path of a TOML file in the same format
        (:mod:`kinematics.robot_toml`), or the path of a ``.urdf`` file (see
        :func:`kinematics.urdf.load_urdf` for ``base_link``, ``tip_link`` and the
        keyword options).

    Raises
    ------
    RobotModelError
        If the file is missing or malformed; the message names file and key.
    """
    if not isinstance(name_or_path, (str, os.PathLike)):
        raise TypeError(f"name_or_path must be a robot name or a file path (str or Path), "
                        f"got {type(name_or_path).__name__} {name_or_path!r}")  # fmt: skip
    text_path = str(name_or_path)
    if text_path.lower().endswith(".urdf"):
        return load_urdf(name_or_path, base_link, tip_link, **urdf)
    if base_link is not None or tip_link is not None or urdf:
        raise ValueError(
            f"base_link, tip_link and URDF options apply to .urdf files, not {text_path!r}"
        )
    if text_path in builtin_robots():
        resource = resources.files("kinematics") / "robots" / f"{text_path}.toml"
        return read_robot_toml(resource.read_text(encoding="utf-8"), f"<builtin>/{text_path}.toml")
    file = Path(name_or_path)
    if not file.is_file():
        raise RobotModelError(
            f"no robot file {text_path!r} and no built-in model of that name "
            f"(built-in: {', '.join(builtin_robots())})"
        )
    return read_robot_toml(file.read_text(encoding="utf-8"), str(file))
