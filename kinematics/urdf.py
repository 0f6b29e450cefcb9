"""Robots from URDF files, and DH models written out as URDF.

Parser: `yourdfpy <https://github.com/clemense/yourdfpy>`_. It is pure Python
(lxml + numpy), maintained, parses ``<origin>``/``<axis>``/``<limit>``/
``<inertial>``/``<mimic>`` into numpy arrays, and loads without touching meshes
(``load_meshes=False``), so a ROS-Industrial ``*.urdf`` loads without its mesh
package. (urdfpy is unmaintained and pins old networkx; urdf_parser_py needs ROS.)

From the URDF to a :class:`kinematics.Robot`
--------------------------------------------
* Chain: ``base_link → tip_link``. Defaults: the root link, and among the leaf
  links the one whose path from the root has the most moving joints (it must be
  unique, else the error lists the candidates). ROS-Industrial files have a
  fixed ``base_link → base`` side leaf and a ``flange → tool0`` tip: the default
  picks ``tool0``.
* Joints: ``revolute`` and ``continuous`` move; ``fixed`` joints are folded into
  the next joint's origin (or into the flange transform after the last moving
  joint); ``prismatic``/``floating``/``planar`` joints and any joint with
  ``<mimic>`` in the chain are refused with an error naming the joint. Axes may
  have any direction and sign (normalised).
* Position limits from ``<limit lower upper>``; **continuous joints get
  [−2π, 2π]** (two turns, so the 2π shifts of ``ik_nearest`` stay finite; the
  sidecar can override). Velocity from ``<limit velocity>``, torque from
  ``<limit effort>`` (no torque limits when every joint has effort 0).
* Acceleration and jerk limits, which URDF lacks, come from the sidecar TOML
  ``<stem>.limits.toml`` next to the URDF (or ``limits_file=``) or from the
  arguments ``acceleration_rad_s2``/``jerk_rad_s3``; a missing one is an error
  naming it. The sidecar::

      angle_unit = "deg"               # or "rad": unit of every angle below
      acceleration = [...]             # per moving joint, chain order, unit/s²
      jerk = [...]                     # unit/s³
      # optional overrides: velocity, position_min, position_max, torque (N·m)
      # optional [drive] motor_inertia_kg_m2, gear_ratio, viscous_Nm_s_rad,
      #   coulomb_positive_Nm, coulomb_negative_Nm; [dynamics] gravity_m_s2

* Dynamics: every moving body is the child link of a moving joint plus all links
  fixed to it (on or off the chain); their ``<inertial>`` blocks (origin xyz/rpy,
  mass, full inertia) are combined in that joint's frame. A body none of whose
  links has ``<inertial>`` leaves the robot kinematic: FK/IK work, dynamics raise
  an error naming the link.
"""

from __future__ import annotations

import math
import warnings
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import numpy as np

from .chain import JointChain
from .dynamics import LinkInertia, RigidBodyDynamics, _moved
from .errors import RobotModelError
from .limits import JointLimits
from .robot import _WRITERS, Robot
from .tomlfile import TomlReader, parse_toml

__all__ = ["CONTINUOUS_LIMIT_RAD", "load_urdf", "to_urdf"]

#: Position limit (±, rad) given to ``continuous`` joints: two turns.
CONTINUOUS_LIMIT_RAD = 2.0 * math.pi

_MOVING = ("revolute", "continuous")
_ANGLE_UNITS = {"rad": 1.0, "deg": math.pi / 180.0}


def _parse(path: Path):
    try:
        import yourdfpy
    except ImportError:  # pragma: no cover - yourdfpy is a runtime dependency
        raise RobotModelError(
            f"{path}: reading URDF needs the 'yourdfpy' package (pip install yourdfpy)"
        ) from None
    try:
        return yourdfpy.URDF.load(
            str(path),
            load_meshes=False,
            build_scene_graph=False,
            load_collision_meshes=False,
            build_collision_scene_graph=False,
        ).robot
    except Exception as exc:  # yourdfpy/lxml raise many kinds
        raise RobotModelError(f"{path}: not a readable URDF: {exc}") from None


def _chain_joints(path, robot, base_link, tip_link):
    """Joints from ``base_link`` to ``tip_link`` in order (module docstring rules)."""
    by_child = {j.child: j for j in robot.joints}
    children: dict[str, list] = {}
    for j in robot.joints:
        children.setdefault(j.parent, []).append(j)
    names = [link.name for link in robot.links]
    roots = [n for n in names if n not in by_child]
    if len(roots) != 1:
        raise RobotModelError(f"{path}: a URDF needs exactly one root link, found {roots}")

    def path_to(link):
        out = []
        while link in by_child:
            out.append(by_child[link])
            link = by_child[link].parent
        return out[::-1], link

    for key, value in (("base_link", base_link), ("tip_link", tip_link)):
        if value is not None and value not in names:
            raise RobotModelError(f"{path}: {key} {value!r} is not a link of the URDF")
    base = roots[0] if base_link is None else base_link
    if tip_link is None:
        leaves = [n for n in names if n not in children]
        count = {
            leaf: sum(j.type != "fixed" for j in path_to(leaf)[0])
            for leaf in leaves
            if base in [path_to(leaf)[1]] + [j.parent for j in path_to(leaf)[0]]
        }
        best = max(count.values(), default=0)
        tips = [leaf for leaf, c in count.items() if c == best]
        if len(tips) != 1 or best == 0:
            raise RobotModelError(
                f"{path}: no unique tip link below {base!r} (leaves with {best} moving "
                f"joints: {tips}); pass tip_link="
            )
        tip_link = tips[0]
    joints, _ = path_to(tip_link)
    parents = [j.parent for j in joints]
    if base not in parents:
        raise RobotModelError(f"{path}: tip_link {tip_link!r} is not below base_link {base!r}")
    return base, tip_link, joints[parents.index(base) :], children


def _inertia_of(link, T: np.ndarray):
    """The link's ``<inertial>`` as a LinkInertia in the frame ``T`` maps from, or None."""
    inertial = link.inertial
    if inertial is None or inertial.mass is None:
        return None
    origin = np.eye(4) if inertial.origin is None else np.asarray(inertial.origin, float)
    tensor = np.zeros((3, 3)) if inertial.inertia is None else np.asarray(inertial.inertia)
    try:
        body = LinkInertia(float(inertial.mass), np.zeros(3), tensor)
    except ValueError as exc:
        if "triangle" not in str(exc):
            raise RobotModelError(f"<inertial> of link {link.name!r}: {exc}") from None
        # vendor and exported files carry placeholder or published-but-idealised tensors
        # (the Puma 560's); torques stay well defined, so say it and keep the tensor
        warnings.warn(f"<inertial> of link {link.name!r}: {exc}", RuntimeWarning, stacklevel=4)
        body = LinkInertia(float(inertial.mass), np.zeros(3), tensor, physical=False)
    return _moved(body, T @ origin)


def _body(links, children, chain_links, link_name, T, out):
    """Collect inertials of ``link_name`` and its fixed descendants (``T``: body ← link)."""
    out["links"].append(link_name)
    part = _inertia_of(links[link_name], T)
    if part is not None:
        out["inertia"] = part if out["inertia"] is None else out["inertia"].combined(part)
        out["has"] = True
    for j in children.get(link_name, []):
        if j.child in chain_links:
            continue
        if j.type == "fixed":
            _body(links, children, chain_links, j.child, T @ j.origin, out)
        else:
            out["loose"].append((j.name, j.child))


def load_urdf(
    path: str | Path,
    base_link: str | None = None,
    tip_link: str | None = None,
    *,
    limits_file: str | Path | None = None,
    acceleration_rad_s2=None,
    jerk_rad_s3=None,
) -> Robot:
    """Load the serial chain ``base_link → tip_link`` of a URDF (module docstring).

    Parameters
    ----------
    path : str or Path
        The ``.urdf`` file (plain URDF, not xacro). Meshes are never read.
    base_link, tip_link : str, optional
        Chain ends; defaults as in the module docstring.
    limits_file : str or Path, optional
        Sidecar TOML; default ``<stem>.limits.toml`` next to ``path`` when present.
    acceleration_rad_s2, jerk_rad_s3 : array_like, shape (n,), optional
        Override the sidecar's acceleration (rad/s²) and jerk (rad/s³) limits.

    Returns
    -------
    Robot

    Raises
    ------
    RobotModelError
        Unreadable file, no unique chain, unsupported or mimic joint, bad limits,
        missing acceleration/jerk limits; the message names file and joint/key.
    """
    path = Path(path)
    if not path.is_file():
        raise RobotModelError(f"no URDF file {str(path)!r}")
    robot = _parse(path)
    base, tip, joints, children = _chain_joints(path, robot, base_link, tip_link)
    links = {link.name: link for link in robot.links}

    origins, axes, moving = [], [], []
    fold = np.eye(4)
    for j in joints:
        if j.mimic is not None:
            raise RobotModelError(
                f"{path}: joint {j.name!r} mimics {j.mimic.joint!r}; mimic joints are not "
                "supported in the chain (coupled joints are not independent coordinates)"
            )
        origin = np.eye(4) if j.origin is None else np.asarray(j.origin, float)
        if j.type == "fixed":
            fold = fold @ origin
            continue
        if j.type not in _MOVING:
            raise RobotModelError(
                f"{path}: joint {j.name!r} is {j.type!r}; only revolute, continuous and "
                "fixed joints are supported"
            )
        axis = np.array([1.0, 0.0, 0.0]) if j.axis is None else np.asarray(j.axis, float)
        if not np.all(np.isfinite(axis)) or np.linalg.norm(axis) < 1e-9:
            raise RobotModelError(f"{path}: joint {j.name!r} has a zero axis {axis.tolist()}")
        origins.append(fold @ origin)
        axes.append(axis / np.linalg.norm(axis))
        moving.append(j)
        fold = np.eye(4)
    n = len(moving)
    if n == 0:
        raise RobotModelError(f"{path}: no revolute joint between {base!r} and {tip!r}")
    try:
        chain = JointChain(origins, axes, np.zeros(n), fold, np.tile(np.eye(4), (n, 1, 1)))
    except ValueError as exc:
        raise RobotModelError(f"{path}: {exc}") from None

    # bodies: moving link i and everything rigidly attached to it
    chain_links = {j.child for j in joints} | {base}
    bodies, missing, loose = [], [], []
    for j in moving:
        out = {"links": [], "inertia": None, "has": False, "loose": []}
        body_joints = joints[joints.index(j) + 1 :]
        T = np.eye(4)
        _body(links, children, chain_links, j.child, T, out)
        for nxt in body_joints:  # fixed joints of the chain up to the next moving one
            if nxt.type != "fixed":
                break
            T = T @ nxt.origin
            _body(links, children, chain_links, nxt.child, T, out)
        if not out["has"]:
            missing.append(j.child)
        loose += out["loose"]
        bodies.append(out["inertia"] or LinkInertia(0.0, np.zeros(3), np.zeros((3, 3))))

    sidecar = _sidecar(path, limits_file)
    limits = _limits(path, moving, sidecar, acceleration_rad_s2, jerk_rad_s3)
    dynamics, reason = None, ""
    if missing:
        reason = (
            f"{path}: link {missing[0]!r} has no <inertial> block"
            + (f" (nor do {missing[1:]})" if len(missing) > 1 else "")
            + "; the model supports kinematics only"
        )
    elif loose:
        reason = (
            f"{path}: link {loose[0][1]!r} moves on joint {loose[0][0]!r} outside the chain "
            f"{base!r} → {tip!r}; its motion is not modelled, so no dynamics"
        )
    else:
        gravity = [0.0, 0.0, -9.81]
        drive = {}
        if sidecar is not None:
            gravity = sidecar.vector("dynamics.gravity_m_s2", 3, default=gravity)
            for key, default in (
                ("motor_inertia_kg_m2", 0.0),
                ("gear_ratio", 1.0),
                ("viscous_Nm_s_rad", 0.0),
                ("coulomb_positive_Nm", 0.0),
                ("coulomb_negative_Nm", 0.0),
            ):
                drive[key] = sidecar.vector(f"drive.{key}", n, default=[default] * n)
        else:
            drive = {k: np.zeros(n) for k in ("motor_inertia_kg_m2", "viscous_Nm_s_rad")}
            drive |= {"gear_ratio": np.ones(n), "coulomb_positive_Nm": np.zeros(n)}
            drive["coulomb_negative_Nm"] = np.zeros(n)
        payload = LinkInertia(0.0, np.zeros(3), np.zeros((3, 3)))
        try:
            dynamics = RigidBodyDynamics(tuple(bodies), payload, gravity, **drive)
        except ValueError as exc:
            raise RobotModelError(f"{path}: drive parameters: {exc}") from None
    return Robot(
        name=robot.name or path.stem,
        chain=chain,
        limits=limits,
        source=str(path),
        dynamics=dynamics,
        joint_names=tuple(j.name for j in moving),
        link_names=(base, *(j.child for j in moving), tip),
        no_dynamics_reason=reason,
    )


def _sidecar(path: Path, limits_file) -> TomlReader | None:
    file = path.with_name(path.name.removesuffix(".urdf") + ".limits.toml")
    if limits_file is not None:
        file = Path(limits_file)
        if not file.is_file():
            raise RobotModelError(f"no limits file {str(file)!r}")
    elif not file.is_file():
        return None
    return TomlReader(
        parse_toml(file.read_text(encoding="utf-8"), file, RobotModelError), file, RobotModelError
    )


def _or(value, default):
    return default if value is None else value


def _limits(path, moving, sidecar, acceleration, jerk) -> JointLimits:
    n = len(moving)
    lower, upper, velocity, effort = (np.empty(n) for _ in range(4))
    for i, j in enumerate(moving):
        lim = j.limit
        if j.type == "continuous":
            lower[i], upper[i] = -CONTINUOUS_LIMIT_RAD, CONTINUOUS_LIMIT_RAD
        elif lim is None or lim.lower is None or lim.upper is None:
            raise RobotModelError(f"{path}: revolute joint {j.name!r} needs <limit lower upper>")
        else:
            lower[i], upper[i] = lim.lower, lim.upper
        velocity[i] = np.nan if lim is None or lim.velocity is None else lim.velocity
        effort[i] = 0.0 if lim is None or lim.effort is None else lim.effort
    given: dict[str, Any] = {"acceleration": acceleration, "jerk": jerk}
    if sidecar is not None:
        scale = sidecar.unit("angle_unit", _ANGLE_UNITS)
        for key in ("acceleration", "jerk"):
            if given[key] is None:
                given[key] = sidecar.vector(key, n, scale, default=None)
        # overrides (a TomlReader default would be scaled by the unit too, hence `or`)
        velocity = _or(sidecar.vector("velocity", n, scale, default=None), velocity)
        lower = _or(sidecar.vector("position_min", n, scale, default=None), lower)
        upper = _or(sidecar.vector("position_max", n, scale, default=None), upper)
        effort = _or(sidecar.vector("torque", n, default=None), effort)
    lacking = [k for k, v in given.items() if v is None]
    if lacking:
        where = sidecar.source if sidecar is not None else path.with_suffix(".limits.toml")
        raise RobotModelError(
            f"{path}: URDF has no {' and '.join(lacking)} limits; give them per joint "
            f"({', '.join(j.name for j in moving)}) as key(s) {lacking} in {where} "
            "(with angle_unit) or as arguments acceleration_rad_s2= / jerk_rad_s3="
        )
    bad = [moving[i].name for i in range(n) if not velocity[i] > 0.0]
    if bad:
        raise RobotModelError(
            f"{path}: joint(s) {bad} have no positive <limit velocity>; set 'velocity' in "
            "the limits file"
        )
    if np.all(effort == 0.0):
        torque = None
    elif np.any(effort <= 0.0):
        zero = [moving[i].name for i in range(n) if effort[i] <= 0.0]
        raise RobotModelError(f"{path}: joint(s) {zero} have <limit effort> 0 but others do not")
    else:
        torque = effort
    try:
        return JointLimits(
            np.column_stack([lower, upper]),
            velocity,
            np.asarray(given["acceleration"], dtype=float),
            np.asarray(given["jerk"], dtype=float),
            torque,
        )
    except ValueError as exc:
        raise RobotModelError(f"{path}: limits: {exc}") from None


# --- writing ------------------------------------------------------------------------


def _rpy(R: np.ndarray) -> tuple[float, float, float]:
    """URDF roll-pitch-yaw (R = Rz(y) Ry(p) Rx(r)) of a rotation matrix."""
    pitch = math.atan2(-R[2, 0], math.hypot(R[0, 0], R[1, 0]))
    if abs(math.cos(pitch)) < 1e-12:  # gimbal lock: put everything in yaw
        return 0.0, pitch, math.atan2(-R[0, 1], R[1, 1])
    return math.atan2(R[2, 1], R[2, 2]), pitch, math.atan2(R[1, 0], R[0, 0])


def _origin(parent: ET.Element, T: np.ndarray) -> None:
    ET.SubElement(
        parent,
        "origin",
        xyz=" ".join(repr(float(x)) for x in T[:3, 3]),
        rpy=" ".join(repr(float(x)) for x in _rpy(T[:3, :3])),
    )


def _inertial(parent: ET.Element, body, T: np.ndarray) -> None:
    """``<inertial>`` of ``body`` given in the frame ``T`` maps (COM frame axes = that frame)."""
    el = ET.SubElement(parent, "inertial")
    frame = T.copy()
    frame[:3, 3] = T[:3, :3] @ body.com_m + T[:3, 3]
    _origin(el, frame)
    ET.SubElement(el, "mass", value=repr(body.mass_kg))
    I = body.inertia_kg_m2
    ET.SubElement(
        el,
        "inertia",
        **{
            f"i{a}{b}": repr(float(I[p, q]))
            for a, b, p, q in (
                ("x", "x", 0, 0),
                ("x", "y", 0, 1),
                ("x", "z", 0, 2),
                ("y", "y", 1, 1),
                ("y", "z", 1, 2),
                ("z", "z", 2, 2),
            )
        },
    )


def _rotz(angle: float) -> np.ndarray:
    T = np.eye(4)
    c, s = math.cos(angle), math.sin(angle)
    T[:2, :2] = [[c, -s], [s, c]]
    return T


def to_urdf(robot, path: str | Path) -> Path:
    """Write a :class:`~kinematics.Robot` as URDF + sidecar TOML.

    Links ``base_link``, ``link_1`` … ``link_n``, ``flange`` and ``tool0`` (and
    ``world`` when the robot has a base transform); a payload is merged into
    ``link_n``'s inertial; joint ``i`` turns about +z of ``link_i`` with the joint-angle offset
    folded into its origin. Link inertials are written in the frame the model
    states them (DH frame ``i``). Acceleration and jerk limits, drive
    parameters and gravity, which URDF cannot hold, go to ``<stem>.limits.toml``
    next to it, which :func:`load_urdf` reads back. Reloading gives the same FK
    and RNEA to rounding (1e-12).

    Parameters
    ----------
    robot : Robot
    path : str or Path
        Output ``.urdf`` file.

    Returns
    -------
    Path
        The URDF written.
    """
    path = Path(path)
    if path.suffix != ".urdf":
        raise ValueError(f"to_urdf path must end in .urdf, got {str(path)!r}")
    chain, limits, dyn = robot.joint_chain, robot.limits, robot.dynamics
    n = chain.n_joints
    root = ET.Element("robot", name=robot.name)
    base = np.asarray(robot.base)
    names = ["base_link", *(f"link_{i + 1}" for i in range(n))]
    if not np.array_equal(base, np.eye(4)):
        names.insert(0, "world")
    elements = {name: ET.SubElement(root, "link", name=name) for name in names}
    for extra in ("flange", "tool0"):
        elements[extra] = ET.SubElement(root, "link", name=extra)

    def joint(name, kind, parent, child, T):
        el = ET.SubElement(root, "joint", name=name, type=kind)
        _origin(el, T)
        ET.SubElement(el, "parent", link=parent)
        ET.SubElement(el, "child", link=child)
        return el

    if "world" in elements:
        joint("world_joint", "fixed", "world", "base_link", base)
    torque = limits.torque if limits.torque is not None else np.zeros(n)
    for i in range(n):
        el = joint(
            f"joint_{i + 1}",
            "revolute",
            names[-n - 1 + i],
            f"link_{i + 1}",
            chain.origins[i] @ _rotz(float(chain.offsets_rad[i])),
        )
        ET.SubElement(el, "axis", xyz=" ".join(repr(float(x)) for x in chain.axes[i]))
        ET.SubElement(
            el,
            "limit",
            lower=repr(float(limits.position[i, 0])),
            upper=repr(float(limits.position[i, 1])),
            velocity=repr(float(limits.velocity[i])),
            effort=repr(float(torque[i])),
        )
        if dyn is not None:
            body = dyn.links[i]
            if i == n - 1:  # the payload, moved from the flange into link n's frame
                to_body = np.linalg.inv(chain.body_frames[i]) @ chain.flange
                body = body.combined(_moved(dyn.payload, to_body))
            _inertial(elements[f"link_{i + 1}"], body, chain.body_frames[i])
    joint("flange_joint", "fixed", f"link_{n}", "flange", chain.flange)
    joint("tool0_joint", "fixed", "flange", "tool0", np.asarray(robot.tool))
    ET.indent(root)
    path.write_text(
        f"<?xml version='1.0'?>\n<!-- written by kinematics.to_urdf from {robot.source} -->\n"
        + ET.tostring(root, encoding="unicode")
        + "\n",
        encoding="utf-8",
    )
    _write_sidecar(robot, path.with_name(path.name.removesuffix(".urdf") + ".limits.toml"))
    return path


def _toml_list(values) -> str:
    return "[" + ", ".join(repr(float(v)) for v in values) + "]"


def _write_sidecar(robot, file: Path) -> None:
    lines = [
        f"# Limits and drive terms URDF cannot hold, for {robot.name} ({robot.source}).",
        'angle_unit = "rad"',
        f"acceleration = {_toml_list(robot.limits.acceleration)}  # rad/s^2",
        f"jerk = {_toml_list(robot.limits.jerk)}  # rad/s^3",
    ]
    dyn = robot.dynamics
    if dyn is not None:
        lines += ["", "[dynamics]", f"gravity_m_s2 = {_toml_list(dyn.gravity_m_s2)}"]
        lines += ["", "[drive]  # motor side, as kinematics.RigidBodyDynamics"]
        for key in (
            "motor_inertia_kg_m2",
            "gear_ratio",
            "viscous_Nm_s_rad",
            "coulomb_positive_Nm",
            "coulomb_negative_Nm",
        ):
            lines.append(f"{key} = {_toml_list(getattr(dyn, key))}")
    file.write_text("\n".join(lines) + "\n", encoding="utf-8")


_WRITERS["urdf"] = to_urdf  # for Robot.to_urdf: robot.py stands below this module
