"""URDF versions of the RB08A3 for the tests: the exported model, and a non-OPW variant.

``rb08a3_urdf(directory)`` writes ``robot.to_urdf`` and reloads it (a ``Robot`` on the
closed-form OPW path); ``wrist_offset_m`` moves joint 6 off the wrist centre along its
parent's x axis, so the wrist is no longer spherical and the robot uses numerical IK.
"""

from __future__ import annotations

from pathlib import Path

import kinematics

_JOINT6_ORIGIN = '<origin xyz="0.0 0.0 0.0" rpy="1.5707963267948966 -0.0 0.0" />'


def rb08a3_urdf(directory: Path, wrist_offset_m: float = 0.0):
    robot = kinematics.load_robot("rb08a3")
    path = robot.to_urdf(Path(directory) / "rb08a3.urdf")
    if wrist_offset_m:
        text = path.read_text()
        start = text.index('<joint name="joint_6"')
        head, tail = text[:start], text[start:]
        assert _JOINT6_ORIGIN in tail, "to_urdf changed its joint_6 origin format"
        tail = tail.replace(
            _JOINT6_ORIGIN, _JOINT6_ORIGIN.replace('xyz="0.0', f'xyz="{wrist_offset_m!r}'), 1
        )
        path.write_text(head + tail)
    return kinematics.load_robot(path)
