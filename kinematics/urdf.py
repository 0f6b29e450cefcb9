"""Robots from URDF files, and DH models written out as URDF.

Parser: `yourdfpy <https://github.com/clemense/yourdfpy>`_. It is pure Python
(lxml + numpy), maintained, parses ``<origin>``/``<axis>``/``<limit>``/
``<inertial>``/``<mimic>`` into numpy arrays, and loads without touching meshes
(``load_meshes=False``), so a ROS-Industrial ``*.urdf`` loads without its mesh
package. (urdfpy is unmaintained and pins old networkx; urdf_parser_py needs ROS.)

Before yourdfpy sees a byte, the file is parsed strictly by the standard library's
expat (:func:`_strict_xml`): lxml, under yourdfpy, would otherwise "recover" a
truncated file into a partial model. A malformed file is refused as ``not a
readable URDF: <file>: line L, column C: <parser message>``; so are an external
DTD, any ``<!ENTITY>`` declaration (external entities, entity-expansion bombs) and
undeclared entity references. The element tree is then checked
(:func:`_check_tree`) for what yourdfpy would silently drop or replace: duplicate
link or joint names, undeclared parent/child links, a link that is the child of two
joints, a number that is not finite or an ``xyz``/``rpy`` without exactly three
numbers, a negative ``<limit effort>`` or ``velocity``; the error names file, line,
element, attribute and value.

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
  naming it. ``<stem>`` is the file name without its last suffix, whatever its
  case (``ARM.URDF`` → ``ARM.limits.toml``); errors name that same file. Unknown
  keys and tables are refused with the closest allowed one ("did you mean"), as in
  the robot files. The sidecar::

      angle_unit = "deg"               # or "rad": unit of every angle below
      acceleration = [...]             # per moving joint, chain order, unit/s²
      jerk = [...]                     # unit/s³
      # optional overrides: velocity, position_min, position_max, torque (N·m)
      # optional [drive] motor_inertia_kg_m2, gear_ratio, viscous_Nm_s_rad,
      #   coulomb_positive_Nm, coulomb_negative_Nm; [dynamics] gravity_m_s2
      # optional [payload] mass_kg, com_m, inertia_kg_m2 (= [Ixx, Iyy, Izz, Ixy,
      #   Iyz, Ixz] about the COM), in the tip link's frame, as in robot files
      # optional [drives] torque_constant_Nm_per_A, resistance_ohm,
      #   amplifier_efficiency, bus_idle_power_W: the electrical drive data of
      #   robot files (needs [drive] gear_ratio), for the electrical energy models

* Dynamics: every moving body is the child link of a moving joint plus all links
  fixed to it (on or off the chain); their ``<inertial>`` blocks (origin xyz/rpy,
  mass, full inertia) are combined in that joint's frame. A body none of whose
  links has ``<inertial>`` leaves the robot kinematic: FK/IK work, dynamics raise
  an error naming the link. Drive terms, gravity and masses must lie in the sane
  physical ranges of :data:`kinematics.dynamics._DRIVE_RANGES`.
"""

from __future__ import annotations

import io
import math
import warnings
import xml.etree.ElementTree as ET
import xml.parsers.expat as expat
from pathlib import Path
from typing import Any

import numpy as np

from .chain import JointChain
from .drives import drives_from_reader
from .dynamics import (
    _DRIVE_KEYS,
    _MAX_MASS_KG,
    LinkInertia,
    RigidBodyDynamics,
    _body_from,
    _check_ranges_of_file,
    _moved,
)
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
    data = path.read_bytes()
    root, lines = _strict_xml(path, data)
    _check_tree(path, root, lines)
    try:
        import yourdfpy
    except ImportError:  # pragma: no cover - yourdfpy is a runtime dependency
        raise RobotModelError(
            f"{path}: reading URDF needs the 'yourdfpy' package (pip install yourdfpy)"
        ) from None
    try:  # the bytes checked above, never the file again (it could have changed)
        robot = yourdfpy.URDF.load(
            io.BytesIO(data),
            load_meshes=False,
            build_scene_graph=False,
            load_collision_meshes=False,
            build_collision_scene_graph=False,
        ).robot
    except Exception as exc:  # yourdfpy/lxml raise many kinds
        raise RobotModelError(f"not a readable URDF: {path}: {type(exc).__name__}: {exc}") from None
    # yourdfpy falls back to lxml's recovering parser when lxml refuses what expat took
    # (limits of its own); a partial model must not pass for the file
    counts = [
        (len(robot.links), len(robot.joints)),
        (len(root.findall("link")), len(root.findall("joint"))),
    ]
    if counts[0] != counts[1]:
        raise RobotModelError(
            f"not a readable URDF: {path}: yourdfpy read {counts[0][0]} links and "
            f"{counts[0][1]} joints of the {counts[1][0]} and {counts[1][1]} in the file"
        )
    return robot


class _Refused(Exception):
    """Raised from the expat handlers for a construct a URDF must not contain."""


def _strict_xml(path: Path, data: bytes) -> tuple[ET.Element, dict]:
    """Parse ``data`` with the stdlib's expat, strictly: no recovery, no DTD, no entities.

    Any malformed file (a truncation mid-attribute, an unclosed tag, bad encoding) is
    refused as ``not a readable URDF: <file>: line L, column C: <expat's message>``
    (column 1-based), before yourdfpy/lxml see it: lxml would otherwise "recover" a
    partial tree. Refused as well, at their line: an external DTD (``<!DOCTYPE robot
    SYSTEM ...>``), any ``<!ENTITY>`` declaration (external entities read other files,
    nested internal ones expand exponentially) and references to undeclared entities.

    Returns the root element and ``{element: line}`` (elements in document order).
    """
    parser = expat.ParserCreate()
    starts: list[int] = []

    def start(name, attributes):
        starts.append(parser.CurrentLineNumber)

    def doctype(name, system_id, public_id, has_internal_subset):
        if system_id is not None or public_id is not None:
            raise _Refused(f"external DTD {system_id or public_id!r} refused (a URDF needs none)")

    def entity(name, *rest):
        raise _Refused(
            f"entity declaration {name!r} refused (a URDF needs no entities; external ones "
            "read other files, nested ones expand exponentially)"
        )

    def external(context, base, system_id, public_id):
        raise _Refused(f"external entity {system_id!r} refused")

    parser.StartElementHandler = start
    parser.StartDoctypeDeclHandler = doctype
    parser.EntityDeclHandler = entity
    parser.ExternalEntityRefHandler = external
    parser.SetParamEntityParsing(expat.XML_PARAM_ENTITY_PARSING_NEVER)
    try:
        parser.Parse(data, True)
    except expat.ExpatError as exc:
        where, message = (exc.lineno, exc.offset + 1), expat.ErrorString(exc.code)
    except _Refused as exc:
        where, message = (parser.CurrentLineNumber, parser.CurrentColumnNumber + 1), str(exc)
    else:
        root = ET.fromstring(data)  # the same expat accepted it: cannot fail
        return root, dict(zip(root.iter(), starts, strict=True))
    raise RobotModelError(
        f"not a readable URDF: {path}: line {where[0]}, column {where[1]}: {message}"
    )


#: Numeric attributes read from the URDF, per element, and how many numbers each holds.
_NUMBERS = {
    "origin": {"xyz": 3, "rpy": 3},
    "axis": {"xyz": 3},
    "limit": {"lower": 1, "upper": 1, "velocity": 1, "effort": 1},
    "mimic": {"multiplier": 1, "offset": 1},
    "mass": {"value": 1},
    "inertia": {k: 1 for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")},
}


def _check_tree(path: Path, root: ET.Element, lines: dict) -> None:
    """Refuse what yourdfpy would silently drop, replace or misread (module docstring).

    Checked, each with an error ``<file>: line L: <what>`` naming the element, attribute
    and value: the root is ``<robot>``; every link and joint has a name, no name twice;
    every joint has a type and a ``<parent link>`` and ``<child link>`` that are declared
    links, and no link is the child of two joints; each number the loader reads (joint
    ``<origin>``, ``<axis>``, ``<limit>``, ``<mimic>``; link ``<inertial>`` ``<origin>``,
    ``<mass>``, ``<inertia>``) is finite and has the right count (3 for xyz/rpy), each of
    those elements given at most once; ``<limit>`` effort and velocity are >= 0; masses are
    within [0, 1e5] kg.
    """

    def fail(element, what):
        raise RobotModelError(f"{path}: line {lines[element]}: {what}")

    if root.tag != "robot":
        fail(root, f"the root element is <{root.tag}>; a URDF's is <robot>")
    declared: dict[str, dict[str, ET.Element]] = {"link": {}, "joint": {}}
    for kind, named in declared.items():
        for element in root.findall(kind):
            name = element.get("name")
            if not name:
                fail(element, f"a <{kind}> without a name")
            if name in named:
                fail(
                    element,
                    f"duplicate {kind} name {name!r} (first declared on line "
                    f"{lines[named[name]]}); names must be unique",
                )
            named[name] = element
    child_of: dict[str, str] = {}
    for name, joint in declared["joint"].items():
        owner = f"joint {name!r}"
        if not joint.get("type"):
            fail(joint, f"{owner} has no type")
        for end in ("parent", "child"):
            found = joint.findall(end)
            link = found[0].get("link") if len(found) == 1 else None
            if not link:
                fail(joint, f"{owner} needs exactly one <{end} link=...>")
            if link not in declared["link"]:
                fail(found[0], f"{owner}: {end} link {link!r} is not declared (no <link name>)")
        child = joint.find("child").get("link")
        if child in child_of:
            fail(
                joint,
                f"link {child!r} is the child of two joints, {child_of[child]!r} and {name!r}",
            )
        child_of[child] = name
        _check_numbers(joint, owner, ("origin", "axis", "limit", "mimic"), fail)
        limit = joint.find("limit")
        for attribute in ("effort", "velocity"):
            text = None if limit is None else limit.get(attribute)
            if text is not None and float(text) < 0.0:
                fail(
                    limit,
                    f"{owner} <limit {attribute}={text!r}>: must be >= 0 (a limit on the "
                    "magnitude; effort 0 on every joint: no torque limits)",
                )
    for name, link in declared["link"].items():
        inertials = link.findall("inertial")
        if len(inertials) > 1:
            fail(
                inertials[1],
                f"link {name!r} has {len(inertials)} <inertial> elements; one is allowed",
            )
        for inertial in inertials:
            owner = f"link {name!r} <inertial>"
            _check_numbers(inertial, owner, ("origin", "mass", "inertia"), fail)
            mass = inertial.find("mass")
            value = None if mass is None else mass.get("value")
            if value is not None and not 0.0 <= float(value) <= _MAX_MASS_KG:
                fail(
                    mass, f"{owner} <mass value={value!r}>: must be within [0, {_MAX_MASS_KG:g}] kg"
                )


def _check_numbers(parent: ET.Element, owner: str, tags, fail) -> None:
    """Each numeric attribute of the ``tags`` children of ``parent`` (see :data:`_NUMBERS`)."""
    for tag in tags:
        found = parent.findall(tag)
        if len(found) > 1:
            fail(found[1], f"{owner} has {len(found)} <{tag}> elements; one is allowed")
        for element in found:
            for attribute, count in _NUMBERS[tag].items():
                text = element.get(attribute)
                if text is None:
                    continue
                what = f"{owner} <{tag} {attribute}={text!r}>"
                try:
                    values = [float(v) for v in text.split()]
                except ValueError:
                    fail(element, f"{what}: not a number")
                if len(values) != count:
                    fail(element, f"{what}: needs {count} number(s), got {len(values)}")
                if not all(math.isfinite(v) for v in values):
                    fail(element, f"{what}: must be finite")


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
        try:
            _body(links, children, chain_links, j.child, T, out)
            for nxt in body_joints:  # fixed joints of the chain up to the next moving one
                if nxt.type != "fixed":
                    break
                T = T @ nxt.origin
                _body(links, children, chain_links, nxt.child, T, out)
        except RobotModelError as exc:
            raise RobotModelError(f"{path}: {exc}") from None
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
        payload = _sidecar_payload(sidecar)
        try:
            dynamics = RigidBodyDynamics(tuple(bodies), payload, gravity, **drive)
        except ValueError as exc:
            raise RobotModelError(f"{path}: drive parameters: {exc}") from None
        if sidecar is not None:
            _check_ranges_of_file(sidecar, dynamics, "drive", "dynamics.gravity_m_s2")
    drives = None
    if sidecar is not None:
        drives = drives_from_reader(sidecar, n, dynamics, drive_table="drive")
    return Robot(
        name=robot.name or path.stem,
        chain=chain,
        limits=limits,
        source=str(path),
        dynamics=dynamics,
        drives=drives,
        joint_names=tuple(j.name for j in moving),
        link_names=(base, *(j.child for j in moving), tip),
        no_dynamics_reason=reason,
    )


def _sidecar_file(path: Path) -> Path:
    """The default sidecar of ``path``: its last suffix, of any case, replaced.

    ``arm.urdf`` and ``ARM.URDF`` → ``arm.limits.toml`` and ``ARM.limits.toml`` next to it
    (``Path.stem`` + ``.limits.toml``): the file searched and the one error messages name.
    """
    return path.with_name(path.stem + ".limits.toml")


#: Keys of the sidecar, per table ("" = top level); [payload] takes the robot files' keys.
_SIDECAR_KEYS = {
    "": (
        "angle_unit",
        "acceleration",
        "jerk",
        "velocity",
        "position_min",
        "position_max",
        "torque",
        "drive",
        "dynamics",
        "payload",
        "drives",
    ),
    "dynamics": ("gravity_m_s2",),
}


def _sidecar(path: Path, limits_file) -> TomlReader | None:

    file = _sidecar_file(path)
    if limits_file is not None:
        file = Path(limits_file)
        if not file.is_file():
            raise RobotModelError(f"no limits file {str(file)!r}")
    elif not file.is_file():
        return None
    reader = TomlReader(
        parse_toml(file.read_text(encoding="utf-8"), file, RobotModelError), file, RobotModelError
    )
    for table, allowed in (_SIDECAR_KEYS | {"drive": _DRIVE_KEYS}).items():
        if table == "" or table in reader.data:
            reader.check_keys(table, reader.get(table) if table else reader.data, allowed)
    return reader


def _sidecar_payload(sidecar: TomlReader | None):
    """The sidecar's ``[payload]`` (in the tip link frame, as robot files' keys), or none."""

    if sidecar is None or "payload" not in sidecar.data:
        return LinkInertia(0.0, np.zeros(3), np.zeros((3, 3)))
    return _body_from(sidecar, "payload", sidecar.get("payload", kind=dict), "payload")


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
        where = sidecar.source if sidecar is not None else _sidecar_file(path)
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
    negative = [i for i in range(n) if effort[i] < 0.0]
    if negative:
        overridden = sidecar is not None and "torque" in sidecar.data
        source = f"'torque' in {sidecar.source}" if overridden else "<limit effort>"
        raise RobotModelError(
            f"{path}: joint(s) {[moving[i].name for i in negative]} have a negative torque "
            f"limit ({source}: {float(effort[negative[0]])!r} N m); a torque limit is a "
            "magnitude, >= 0 (0 on every joint: no torque limits)"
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
        Output ``.urdf`` file, suffix of any case (as :func:`load_urdf` accepts):
        ``ARM.URDF`` writes ``ARM.limits.toml`` next to it, the sidecar the loader reads.

    Returns
    -------
    Path
        The URDF written.
    """
    path = Path(path)
    if path.suffix.lower() != ".urdf":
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
    _write_sidecar(robot, _sidecar_file(path))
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
    drives = robot.drives
    if drives is not None:
        lines += ["", "[drives]  # electrical drive data, as kinematics.DriveTrain"]
        lines.append(f"torque_constant_Nm_per_A = {_toml_list(drives.torque_constant_Nm_per_A)}")
        lines.append(f"resistance_ohm = {_toml_list(drives.resistance_ohm)}")
        lines.append(f"amplifier_efficiency = {_toml_list(drives.amplifier_efficiency)}")
        lines.append(f"bus_idle_power_W = {float(drives.bus_idle_power_W)!r}")
    file.write_text("\n".join(lines) + "\n", encoding="utf-8")


_WRITERS["urdf"] = to_urdf  # for Robot.to_urdf: robot.py stands below this module
