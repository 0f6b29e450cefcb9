"""OPW detection for joint-frame chains: an equivalent DH table for the closed-form IK.

The joint axes of the chain at q = 0 are lines in the base frame. From them the
standard-DH frames are built by the common-normal construction (Spong,
Hutchinson & Vidyasagar, *Robot Modeling and Control*, §3.4): ``z_{i-1}`` along
axis ``i``, ``x_i`` along the common normal of axes ``i`` and ``i+1`` (for
parallel axes the normal through the previous origin, so ``d_i = 0``), frame 0
on axis 1 at the foot of the base origin with ``x_0 = x_1``, frame 6 on axis 6
at the foot of the flange origin with ``x_6 = x_5``. The DH table, a base
transform (world ← DH frame 0) and a tool transform (DH frame 6 ← tool) then
reproduce the chain exactly:

.. math:: T_{\\mathrm{chain}}(q) = B\\; T_{\\mathrm{DH}}(s \\odot q)\\; E

with sign corrections ``s_i = ±1``: every DH z axis points along its URDF axis,
except axis 3, which is flipped when it is antiparallel to axis 2 (the OPW class
needs α₂ = 0, not 180°). The table goes to :func:`kinematics.ik.ik`'s 8-branch
solver; joint values map back by ``q = s ⊙ q_DH``.

Tolerance: geometry within :data:`OPW_TOLERANCE` (1e-9 rad on twists, 1e-9 m
on the wrist offsets a₄, a₅, d₅) of the class is snapped onto it; the chain is
then checked against its DH equivalent at random configurations to 1e-9 m, so a
snapped chain never silently gives a wrong pose.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .chain import JointChain, chain_fk, chain_frames, chain_from_dh
from .dh import DHParameters
from .errors import UnsupportedGeometryError
from .ik import ClosedFormIK, _wrap
from .limits import JointLimits

__all__ = ["OPW_TOLERANCE", "OpwEquivalent", "opw_equivalent"]

#: rad (twists) and m (wrist offsets): geometry this close to the OPW class is snapped onto it.
OPW_TOLERANCE = 1e-9


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def _any_perpendicular(z: np.ndarray) -> np.ndarray:
    trial = np.eye(3)[int(np.argmin(np.abs(z)))]
    return _unit(trial - (trial @ z) * z)


def _signed_angle(a: np.ndarray, b: np.ndarray, axis: np.ndarray) -> float:
    return float(np.arctan2(np.cross(a, b) @ axis, a @ b))


def _dh_from_lines(points, dirs, flange_point):
    """DH rows and frames 0..n (4×4, in the chain base frame) from joint axis lines."""
    n = len(dirs)
    tol = OPW_TOLERANCE
    # frame 0 on axis 1, at the foot of the base origin
    z0 = dirs[0]
    o0 = points[0] - (points[0] @ z0) * z0
    cross = np.cross(dirs[0], dirs[1])
    x0 = _unit(cross) if np.linalg.norm(cross) > tol else _any_perpendicular(z0)
    frames_o, frames_x, frames_z = [o0], [x0], [z0]
    a, alpha, d, theta = (np.zeros(n) for _ in range(4))
    for i in range(n):
        o_prev, x_prev, z_prev = frames_o[-1], frames_x[-1], frames_z[-1]
        if i < n - 1:
            z, point = dirs[i + 1], points[i + 1]
        else:  # frame n: on axis n at the foot of the flange origin, z along axis n
            z, point = z_prev, flange_point
        cross = np.cross(z_prev, z)
        if np.linalg.norm(cross) > tol and i < n - 1:
            x = _unit(cross)
            # closest points of the lines o_prev + t z_prev and point + u z
            w = o_prev - point
            b = z_prev @ z
            denom = 1.0 - b * b
            t = (b * (z @ w) - (z_prev @ w)) / denom
            u = ((z @ w) - b * (z_prev @ w)) / denom
            o = point + u * z
            d[i] = t
            a[i] = (o - (o_prev + t * z_prev)) @ x
        else:
            if i < n - 1:
                o = point + ((o_prev - point) @ z) * z  # normal through o_prev: d = 0
                d[i] = 0.0
            else:
                d[i] = (point - o_prev) @ z_prev
                o = o_prev + d[i] * z_prev
            v = o - (o_prev + d[i] * z_prev)
            if np.linalg.norm(v) > tol:
                x = _unit(v)
                a[i] = np.linalg.norm(v)
            else:
                x = x_prev
                a[i] = 0.0
        alpha[i] = _signed_angle(z_prev, z, x)
        theta[i] = _signed_angle(x_prev, x, z_prev)
        frames_o.append(o)
        frames_x.append(x)
        frames_z.append(z)
    frames = []
    for o, x, z in zip(frames_o, frames_x, frames_z, strict=True):
        T = np.eye(4)
        T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, np.cross(z, x), z, o
        frames.append(T)
    return a, alpha, d, theta, frames


def _snap_class(a, alpha, d) -> None:
    """Snap twists to 0/±90° and a₄, a₅, d₅ to 0 within the tolerance (in place)."""
    for i in range(len(alpha)):
        for target in (0.0, np.pi / 2, -np.pi / 2):
            if abs(alpha[i] - target) < OPW_TOLERANCE:
                alpha[i] = target
    for array, i in ((a, 3), (a, 4), (d, 4)):
        if abs(array[i]) < OPW_TOLERANCE:
            array[i] = 0.0


@dataclass(frozen=True, eq=False)
class OpwEquivalent:
    """The closed-form solver of an equivalent DH arm for a chain, and the joint signs.

    Attributes
    ----------
    arm : ClosedFormIK
        DH table, base and tool with ``fk_chain(q) == fk_DH(sign * q)``; its
        limits are the chain's, mirrored where ``sign`` is −1.
    sign : ndarray, shape (6,)
        ±1 per joint: ``q_chain = sign * q_DH``.
    """

    arm: ClosedFormIK
    sign: np.ndarray

    @property
    def dh(self) -> DHParameters:
        """The equivalent DH table (``arm.dh``)."""
        return self.arm.dh

    def ik(self, T) -> np.ndarray:
        """8 branches (..., 8, 6) rad, as :func:`kinematics.ik.ik`, in chain joint values."""
        return _wrap(self.arm.ik(T) * self.sign)

    def ik_nearest(self, T, q_ref) -> np.ndarray:
        """As :func:`kinematics.ik.ik_nearest`, in chain joint values."""
        q_ref = np.asarray(q_ref, dtype=float)
        return self.arm.ik_nearest(T, q_ref * self.sign) * self.sign


def opw_equivalent(
    chain: JointChain,
    base: np.ndarray,
    tool: np.ndarray,
    limits: JointLimits,
    *,
    name: str = "chain",
    source: str = "<memory>",
) -> OpwEquivalent:
    """Detect an OPW-class chain and build its DH equivalent (module docstring).

    Parameters
    ----------
    chain : JointChain
    base, tool : ndarray, shape (4, 4)
        World ← chain base and flange ← tool centre point, m.
    limits : JointLimits
        The chain's limits (mirrored onto the DH joints where the sign is −1).
    name, source : str
        The robot's name and file, named in error messages.

    Raises
    ------
    UnsupportedGeometryError
        Not 6 joints, or some OPW condition fails beyond :data:`OPW_TOLERANCE`;
        the message lists each failing condition with its value.
    """
    n = chain.n_joints
    if n != 6:
        raise UnsupportedGeometryError(
            f"{name}: closed-form (OPW) IK needs 6 joints, the chain has {n}"
        )
    all_frames = chain_frames(chain, np.eye(4), np.zeros(n))
    frames = all_frames[1:]
    points = np.array([F[:3, 3] for F in frames])
    dirs = np.array([F[:3, :3] @ axis for F, axis in zip(frames, chain.axes, strict=True)])
    sign = np.ones(n)
    if abs(abs(dirs[1] @ dirs[2]) - 1.0) < OPW_TOLERANCE**2 and dirs[1] @ dirs[2] < 0.0:
        sign[2] = -1.0
    dirs = dirs * sign[:, None]
    flange = all_frames[-1] @ chain.flange
    a, alpha, d, theta, dh_frames = _dh_from_lines(points, dirs, flange[:3, 3])
    _snap_class(a, alpha, d)
    dh = DHParameters(a, alpha, d, theta)
    # tool: DH frame 6 at q = 0 ← flange, then the robot's tool
    dh_tool = np.linalg.inv(dh_frames[-1]) @ flange @ np.asarray(tool)
    dh_tool[3] = [0.0, 0.0, 0.0, 1.0]
    dh_base = np.asarray(base) @ dh_frames[0]
    position = np.where(sign[:, None] > 0, limits.position, -limits.position[:, ::-1])
    dh_limits = JointLimits(
        position, limits.velocity, limits.acceleration, limits.jerk, limits.torque
    )
    try:
        arm = ClosedFormIK(dh, dh_base, dh_tool, dh_limits, name)
    except UnsupportedGeometryError as exc:
        raise UnsupportedGeometryError(
            f"{name} ({source}): the chain's equivalent DH table "
            f"(tolerance {OPW_TOLERANCE:g} rad / m) is not OPW: {exc}"
        ) from None
    _verify(chain, base, tool, arm, sign, name)
    return OpwEquivalent(arm, sign)


def _verify(chain, base, tool, arm: ClosedFormIK, sign: np.ndarray, name: str) -> None:
    """The DH equivalent must give the chain's FK at random q to 1e-9 (else not used)."""
    q = np.random.default_rng(0).uniform(-np.pi, np.pi, (16, 6))
    fk_chain = chain_fk(chain, np.asarray(base), np.asarray(tool), q)
    fk_dh = chain_fk(chain_from_dh(arm.dh), arm.base, arm.tool, q * sign)
    error = float(np.abs(fk_chain - fk_dh).max())
    if error > 1e-9:
        raise UnsupportedGeometryError(
            f"{name}: its OPW equivalent differs from the chain by {error:.3g} "
            "in FK (more than 1e-9); the closed-form IK is not used"
        )
