"""Rigid-body inverse dynamics (recursive Newton–Euler) on numbers and on CasADi symbols.

The model is data (:class:`RigidBodyDynamics`: per-link mass, centre of mass,
inertia tensor; motor/gear drive terms; payload; gravity); the algorithm is one
recursion, :func:`_rnea`, written on tuples of three *scalars*. A scalar is a
numpy array of shape ``(N,)`` (all samples at once, component-first) or a CasADi
``SX`` expression; the same Python code therefore produces the vectorised numeric
torques of :func:`rne` and the symbolic graph of :func:`rne_casadi`. Structural
zeros (Python ``0.0``) are propagated instead of multiplied, which keeps the numpy
path lean and the SX graph small.

Conventions
-----------
One recursion for every model: a DH table and a URDF are both a serial chain in
joint-frame form (:class:`kinematics.chain.JointChain`, ``robot.chain``), and
:func:`_rnea` runs on that (Luh–Walker–Paul recursion in Craig's ordering). Link
``i``'s inertial parameters are given in the frame the model states
(``JointChain.body_frames``: DH frame ``i``, the *distal* frame of link ``i``, for
DH tables; the link frame for URDFs): centre of mass :math:`r_i` in that frame and
the inertia tensor :math:`I_i` about the centre of mass with the axes of that frame;
the payload in the flange frame.
Drive parameters are referred to the **motor side**, as in the toolbox: motor
inertia :math:`J_m`, gear ratio :math:`G` (link rate × G = motor rate), viscous
coefficient :math:`B` and asymmetric Coulomb torques :math:`T_c^+ \\ge 0`,
:math:`T_c^- \\le 0`. Referred to the link side the joint torque is

.. math::

    \\tau_j = \\tau^{\\mathrm{RNE}}_j + J_{m,j} G_j^2 \\ddot q_j
             + B_j G_j^2 \\dot q_j + |G_j|\\, T_{c,j}(\\dot q_j),
    \\qquad T_c(\\dot q) = \\begin{cases} T_c^+ & \\dot q > 0 \\\\ 0 & \\dot q = 0 \\\\
                                        T_c^- & \\dot q < 0 \\end{cases}

(identical to ``roboticstoolbox`` ``Link.friction``). Writing
:math:`T_c(\\dot q) = T_s\\,\\sigma + T_a\\,\\sigma^2` with
:math:`\\sigma = \\mathrm{sign}(\\dot q)`,
:math:`T_s = (T_c^+ - T_c^-)/2`, :math:`T_a = (T_c^+ + T_c^-)/2` gives a smooth
version by replacing :math:`\\sigma` by :math:`\\tanh(\\dot q/\\varepsilon)`: it tends
to :math:`T_c^\\pm` for :math:`|\\dot q| \\gg \\varepsilon` and is 0 at rest. The
CasADi function always uses this smooth form (IPOPT needs derivatives); the numeric
path uses the exact sign unless ``coulomb_smoothing_rad_s`` is given, in which case
both paths compute the identical function.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import weakref
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ._tape import INPUT, straight_line
from ._validation import as_finite_array, frozen_array, optional_positive
from .errors import RobotModelError

if TYPE_CHECKING:  # pragma: no cover
    import casadi

#: A :class:`kinematics.Robot` (``chain``, ``base``, ``dynamics``, ``name``, ``source``).
#: Named, not imported: robot.py stands on this module, not the reverse.
RobotLike = Any

__all__ = [
    "DEFAULT_COULOMB_SMOOTHING_RAD_S",
    "LinkInertia",
    "RigidBodyDynamics",
    "friction_casadi",
    "gravity_torque",
    "inertia_matrix",
    "missing_dynamics_reason",
    "rne",
    "rne_casadi",
]

#: Default ε (rad/s) of the smooth Coulomb model tanh(q̇/ε) used in :func:`rne_casadi`.
DEFAULT_COULOMB_SMOOTHING_RAD_S = 1e-2


def _check_inertia(inertia: np.ndarray, *, triangle: bool) -> None:
    """Raise unless ``inertia`` (3×3, symmetric) is the inertia tensor of a real body.

    With ``triangle=False`` only positive semi-definiteness is required.

    A rigid body's principal moments :math:`I_1, I_2, I_3` are >= 0 and obey the
    triangle inequality :math:`I_a + I_b \\ge I_c` (each is a sum of two of the
    non-negative second moments :math:`\\int x^2\\,dm, \\int y^2\\,dm, \\int z^2\\,dm`);
    a thin rod or disc sits on the boundary. Relative tolerance 1e-9 of the largest.
    """
    eig = np.linalg.eigvalsh(inertia)
    tol = 1e-9 * max(float(np.max(np.abs(eig))), 1e-300)
    if eig[0] < -tol:
        raise ValueError(
            f"inertia tensor {inertia.tolist()} is not positive semi-definite "
            f"(principal moments {eig.tolist()} kg m^2)"
        )
    if triangle and eig[0] + eig[1] < eig[2] - tol:
        raise ValueError(
            f"inertia tensor {inertia.tolist()} is not physical: its principal moments "
            f"{eig.tolist()} kg m^2 break the triangle inequality "
            f"({eig[0]:.6g} + {eig[1]:.6g} < {eig[2]:.6g}); no real body has such a tensor"
        )


@dataclass(frozen=True)
class LinkInertia:
    """Inertial parameters of one rigid body in its (DH) frame.

    Attributes
    ----------
    mass_kg : float
    com_m : ndarray, shape (3,)
        Centre of mass in the body frame, m.
    inertia_kg_m2 : ndarray, shape (3, 3)
        Inertia tensor about the centre of mass, axes of the body frame, kg·m².
    physical : bool
        True (default): the tensor must be that of a real body (positive
        semi-definite *and* principal moments obeying the triangle inequality).
        False accepts any positive semi-definite tensor, for published models that
        break the inequality (a robot file lists them in ``dynamics.nonphysical_links``).
    """

    mass_kg: float
    com_m: np.ndarray
    inertia_kg_m2: np.ndarray
    physical: bool = True

    def __post_init__(self) -> None:
        mass = float(self.mass_kg)
        if not np.isfinite(mass) or mass < 0.0:
            raise ValueError(f"mass must be finite and >= 0 kg, got {self.mass_kg}")
        object.__setattr__(self, "mass_kg", mass)
        object.__setattr__(self, "com_m", frozen_array(self.com_m, (3,)))
        inertia = frozen_array(self.inertia_kg_m2, (3, 3))
        if not np.allclose(inertia, inertia.T, rtol=0.0, atol=1e-12):
            raise ValueError(f"inertia tensor must be symmetric, got {inertia.tolist()}")
        _check_inertia(inertia, triangle=bool(self.physical))
        object.__setattr__(self, "inertia_kg_m2", inertia)

    def combined(self, other: LinkInertia) -> LinkInertia:
        """Rigid union of two bodies given in the same frame (parallel-axis theorem)."""
        mass = self.mass_kg + other.mass_kg
        if mass == 0.0:
            return self
        com = (self.mass_kg * self.com_m + other.mass_kg * other.com_m) / mass
        inertia = np.zeros((3, 3))
        for body in (self, other):
            d = body.com_m - com
            shift = np.dot(d, d) * np.eye(3) - np.outer(d, d)
            inertia += body.inertia_kg_m2 + body.mass_kg * shift
        return LinkInertia(mass, com, inertia, self.physical and other.physical)


@dataclass(frozen=True)
class RigidBodyDynamics:
    """Dynamic model of an ``n``-joint arm (SI units, drive terms motor side).

    Attributes
    ----------
    links : tuple of LinkInertia, length n
        Link ``i`` in DH frame ``i`` (payload *not* included).
    payload : LinkInertia
        Load rigidly attached to the flange, in DH frame ``n`` (mass 0 = none).
    gravity_m_s2 : ndarray, shape (3,)
        Gravitational acceleration in the world frame, m/s².
    motor_inertia_kg_m2, gear_ratio, viscous_Nm_s_rad : ndarray, shape (n,)
        Motor-side armature inertia :math:`J_m`, gear ratio :math:`G`, viscous
        friction :math:`B` (N·m·s/rad at the motor).
    coulomb_positive_Nm, coulomb_negative_Nm : ndarray, shape (n,)
        Motor-side Coulomb torque for q̇ > 0 (>= 0) and q̇ < 0 (<= 0).
    """

    links: tuple[LinkInertia, ...]
    payload: LinkInertia
    gravity_m_s2: np.ndarray
    motor_inertia_kg_m2: np.ndarray
    gear_ratio: np.ndarray
    viscous_Nm_s_rad: np.ndarray
    coulomb_positive_Nm: np.ndarray
    coulomb_negative_Nm: np.ndarray

    def __post_init__(self) -> None:
        n = len(self.links)
        object.__setattr__(self, "links", tuple(self.links))
        object.__setattr__(self, "gravity_m_s2", frozen_array(self.gravity_m_s2, (3,)))
        for name in (
            "motor_inertia_kg_m2",
            "gear_ratio",
            "viscous_Nm_s_rad",
            "coulomb_positive_Nm",
            "coulomb_negative_Nm",
        ):
            object.__setattr__(self, name, frozen_array(getattr(self, name), (n,)))
        for name in ("motor_inertia_kg_m2", "viscous_Nm_s_rad", "coulomb_positive_Nm"):
            if np.any(getattr(self, name) < 0.0):
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")
        if np.any(self.coulomb_negative_Nm > 0.0):
            raise ValueError(f"coulomb_negative_Nm must be <= 0, got {self.coulomb_negative_Nm}")

    @property
    def n_joints(self) -> int:
        return len(self.links)

    @property
    def total_mass_kg(self) -> float:
        """Moving mass of the links (payload excluded), kg."""
        return float(sum(link.mass_kg for link in self.links))

    def with_payload(self, mass_kg: float, com_m=(0.0, 0.0, 0.0), inertia_kg_m2=None):
        """Copy with the flange payload replaced (``inertia_kg_m2`` about its COM; default 0)."""
        inertia = np.zeros((3, 3)) if inertia_kg_m2 is None else inertia_kg_m2
        try:
            payload = LinkInertia(mass_kg, com_m, inertia)
        except ValueError as exc:
            raise ValueError(f"invalid payload: {exc}") from None
        return dataclasses.replace(self, payload=payload)


# --- the recursion, generic over numpy arrays and CasADi SX -------------------------


def _is_const(x) -> bool:
    return isinstance(x, (int, float))


def _mul(a, b):
    if _is_const(a):
        if a == 0.0:
            return 0.0
        if a == 1.0:
            return b
        if a == -1.0:
            return 0.0 if _is_const(b) and b == 0.0 else -b
    if _is_const(b):
        if b == 0.0:
            return 0.0
        if b == 1.0:
            return a
        if b == -1.0:
            return -a
    return a * b


def _add(a, b):
    if _is_const(a) and a == 0.0:
        return b
    if _is_const(b) and b == 0.0:
        return a
    return a + b


def _sub(a, b):
    if _is_const(b) and b == 0.0:
        return a
    if _is_const(a) and a == 0.0:
        return -b
    return a - b


def _vadd(*vectors):
    out = vectors[0]
    for v in vectors[1:]:
        out = tuple(_add(a, b) for a, b in zip(out, v, strict=True))
    return out


def _cross(a, b):
    return (
        _sub(_mul(a[1], b[2]), _mul(a[2], b[1])),
        _sub(_mul(a[2], b[0]), _mul(a[0], b[2])),
        _sub(_mul(a[0], b[1]), _mul(a[1], b[0])),
    )


def _dot(a, b):
    return _add(_add(_mul(a[0], b[0]), _mul(a[1], b[1])), _mul(a[2], b[2]))


def _scale(k, v):
    return tuple(_mul(k, x) for x in v)


def _matvec(matrix, v):
    """Constant 3×3 matrix (nested floats) times a vector of scalars."""
    return tuple(_dot(row, v) for row in matrix)


def _floats(matrix) -> tuple:
    return tuple(tuple(float(x) for x in row) for row in matrix)


def _moved(body: LinkInertia, T: np.ndarray) -> LinkInertia:
    """``body`` re-expressed in the frame where ``T`` (4, 4) maps its frame's coordinates."""
    R = T[:3, :3]
    return LinkInertia(
        body.mass_kg, R @ body.com_m + T[:3, 3], R @ body.inertia_kg_m2 @ R.T, body.physical
    )


@dataclass(frozen=True)
class _Link:
    """Per-link constants of the recursion, as plain Python floats (aligned frames)."""

    rot: tuple  # K_i, 3x3 nested tuples: frame i-1 <- frame i at theta_i = 0
    pos: tuple  # p_i: origin of frame i in frame i-1, m
    mass: float
    com: tuple
    inertia: tuple  # 3x3 nested tuples
    armature: float  # Jm G²
    viscous: float  # B G²
    coulomb_sym: float  # |G| (Tc+ - Tc-)/2
    coulomb_asym: float  # |G| (Tc+ + Tc-)/2


# Robots are immutable: their link constants are computed once per (robot, dynamics).
_LINK_CACHE: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _link_constants(robot: Any, dyn: RigidBodyDynamics) -> tuple[_Link, ...]:
    """Inertials moved into the aligned joint frames of ``robot.chain`` (chain.py).

    Cached per robot object (a few ms to build, paid once instead of at every call).
    """
    try:
        cached = _LINK_CACHE.get(robot)
    except TypeError:  # not weak-referenceable: no cache
        return _build_link_constants(robot, dyn)
    if cached is not None and cached[0] is dyn:
        return cached[1]
    links = _build_link_constants(robot, dyn)
    _LINK_CACHE[robot] = (dyn, links)
    return links


def _build_link_constants(robot: Any, dyn: RigidBodyDynamics) -> tuple[_Link, ...]:
    chain = robot.chain
    al = chain.aligned()
    out = []
    n = dyn.n_joints
    for i, body in enumerate(dyn.links):
        body = _moved(body, al.body_transform(chain, i))
        if i == n - 1:
            body = body.combined(_moved(dyn.payload, al.flange))
        g = abs(float(dyn.gear_ratio[i]))
        tp, tn = float(dyn.coulomb_positive_Nm[i]), float(dyn.coulomb_negative_Nm[i])
        out.append(
            _Link(
                rot=_floats(al.K[i]),
                pos=tuple(float(x) for x in al.p[i]),
                mass=body.mass_kg,
                com=tuple(float(x) for x in body.com_m),
                inertia=_floats(body.inertia_kg_m2),
                armature=float(dyn.motor_inertia_kg_m2[i]) * g * g,
                viscous=float(dyn.viscous_Nm_s_rad[i]) * g * g,
                coulomb_sym=g * (tp - tn) / 2.0,
                coulomb_asym=g * (tp + tn) / 2.0,
            )
        )
    return tuple(out)


def _rot_t(c, s, link: _Link, v):
    """R_iᵀ v with R_i = K_i R_z(θ_i): frame i-1 components → frame i."""
    K = link.rot
    u = tuple(
        _add(_add(_mul(K[0][j], v[0]), _mul(K[1][j], v[1])), _mul(K[2][j], v[2])) for j in range(3)
    )
    return (_add(_mul(c, u[0]), _mul(s, u[1])), _sub(_mul(c, u[1]), _mul(s, u[0])), u[2])


def _rot(c, s, link: _Link, v):
    """R_i v: frame i components → frame i-1."""
    u = (_sub(_mul(c, v[0]), _mul(s, v[1])), _add(_mul(s, v[0]), _mul(c, v[1])), v[2])
    return _matvec(link.rot, u)


def _rnea(links, cos_q, sin_q, qd, qdd, base_acc, coulomb_sign):
    """Recursive Newton–Euler for revolute joints in joint-frame form (one source of truth).

    Serves DH tables and URDFs alike: both are a :class:`kinematics.chain.JointChain`,
    here in aligned frames where joint ``i`` turns about the z axis of frame ``i``
    and :math:`R_i = K_i R_z(θ_i)`, :math:`p_i` the origin of frame ``i`` in frame
    ``i-1`` (Craig's / Featherstone's ordering; Luh, Walker & Paul 1980).

    Parameters
    ----------
    links : sequence of _Link
    cos_q, sin_q, qd, qdd : sequences of n scalars
        cos/sin of θ_i = q_i + offset_i, joint rates (rad/s) and accelerations (rad/s²).
    base_acc : 3 scalars
        Linear acceleration of frame 0 in frame 0; −g (expressed in frame 0) for gravity.
    coulomb_sign : sequence of n scalars, or None
        σ_j (sign or its smooth surrogate) for Coulomb friction; None = no friction.

    Returns
    -------
    list of n scalars
        Joint torques, N·m.

    Forward recursion (frame i components, z = (0, 0, 1))

    .. math::

        \\omega_i = R_i^T\\omega_{i-1} + z\\dot q_i,\\quad
        \\dot\\omega_i = R_i^T\\dot\\omega_{i-1} + (R_i^T\\omega_{i-1})\\times z\\dot q_i
                         + z\\ddot q_i,\\\\
        \\dot v_i = R_i^T(\\dot v_{i-1} + \\dot\\omega_{i-1}\\times p_i
                         + \\omega_{i-1}\\times(\\omega_{i-1}\\times p_i)),\\quad
        F_i = m_i(\\dot\\omega_i\\times r_i + \\omega_i\\times(\\omega_i\\times r_i)
                  + \\dot v_i),\\\\
        N_i = I_i\\dot\\omega_i + \\omega_i\\times I_i\\omega_i

    backward recursion

    .. math::

        f_i = R_{i+1} f_{i+1} + F_i,\\quad
        n_i = N_i + R_{i+1} n_{i+1} + r_i\\times F_i + p_{i+1}\\times R_{i+1} f_{i+1},\\quad
        \\tau_i = n_i\\cdot z
    """
    n = len(links)
    zero = (0.0, 0.0, 0.0)
    w, wd, vd = zero, zero, tuple(base_acc)
    forces, moments = [], []
    for i, link in enumerate(links):
        c, s = cos_q[i], sin_q[i]
        p = link.pos
        vd = _rot_t(c, s, link, _vadd(vd, _cross(wd, p), _cross(w, _cross(w, p))))
        u = _rot_t(c, s, link, w)
        ud = _rot_t(c, s, link, wd)
        w = (u[0], u[1], _add(u[2], qd[i]))
        wd = (
            _add(ud[0], _mul(u[1], qd[i])),
            _sub(ud[1], _mul(u[0], qd[i])),
            _add(ud[2], qdd[i]),
        )
        r = link.com
        vc = _vadd(_cross(wd, r), _cross(w, _cross(w, r)), vd)
        forces.append(_scale(link.mass, vc))
        moments.append(_vadd(_matvec(link.inertia, wd), _cross(w, _matvec(link.inertia, w))))

    tau = [0.0] * n
    f_next, n_next = zero, zero
    for i in range(n - 1, -1, -1):
        link = links[i]
        if i < n - 1:
            child = links[i + 1]
            fr = _rot(cos_q[i + 1], sin_q[i + 1], child, f_next)
            nr = _vadd(_rot(cos_q[i + 1], sin_q[i + 1], child, n_next), _cross(child.pos, fr))
        else:
            fr, nr = zero, zero
        f_next = _vadd(fr, forces[i])
        n_next = _vadd(nr, _cross(link.com, forces[i]), moments[i])
        t = _add(n_next[2], _mul(link.armature, qdd[i]))
        if coulomb_sign is not None:
            t = _with_friction(t, link, qd[i], coulomb_sign[i])
        tau[i] = t
    return tau


def _with_friction(t, link: _Link, qd, sig):
    """t plus the joint's friction B G² q̇ + T_s σ + T_a σ² (σ the sign or its surrogate)."""
    t = _add(t, _mul(link.viscous, qd))
    t = _add(t, _mul(link.coulomb_sym, sig))
    return _add(t, _mul(link.coulomb_asym, _mul(sig, sig)))


# --- numeric and symbolic front ends ------------------------------------------------


def missing_dynamics_reason(robot: RobotLike) -> str:
    """Why ``robot`` has no dynamics, in the terms of its file: the reader's reason
    (a URDF: "link 'link_1' has no <inertial> block …"), else that its TOML file has no
    ``[dynamics]`` section."""
    return getattr(robot, "no_dynamics_reason", "") or "its file has no [dynamics] section"


def _require(robot: RobotLike) -> RigidBodyDynamics:
    dyn = robot.dynamics
    if dyn is None:
        reason = missing_dynamics_reason(robot)
        raise RobotModelError(f"robot {robot.name!r} ({robot.source}) has no dynamics: {reason}")
    return dyn


def _gravity_in_base(robot: RobotLike, gravity) -> np.ndarray:
    dyn = _require(robot)
    g = dyn.gravity_m_s2 if gravity is None else as_finite_array(gravity, "gravity")
    if g.shape != (3,):
        raise ValueError(f"gravity must be a 3-vector in m/s², got shape {g.shape}")
    return robot.base[:3, :3].T @ g


_BLOCK = 8192  # samples per block of the numeric recursion


def rne(
    robot: RobotLike,
    q,
    qd,
    qdd,
    *,
    friction: bool = True,
    gravity=None,
    coulomb_smoothing_rad_s: float | None = None,
) -> np.ndarray:
    """Inverse dynamics τ(q, q̇, q̈) by recursive Newton–Euler, vectorised over samples.

    Parameters
    ----------
    robot : Robot
        Model with dynamics (``robot.dynamics`` not None).
    q, qd, qdd : array_like, shape (..., n)
        Joint positions (rad), velocities (rad/s), accelerations (rad/s²); leading
        shapes are broadcast.
    friction : bool
        Include viscous and Coulomb friction (armature inertia is always included).
    gravity : array_like, shape (3,), optional
        World-frame gravity, m/s²; default the model's (``[0, 0, -9.81]``).
        Pass ``[0, 0, 0]`` for no gravity.
    coulomb_smoothing_rad_s : float, optional
        If given, Coulomb friction uses tanh(q̇/ε) instead of sign(q̇) (the form of
        :func:`rne_casadi`).

    Returns
    -------
    ndarray, shape (..., n)
        Joint torques (link side), N·m, including payload, armature and friction.

    Notes
    -----
    .. math:: \\tau = M(q)\\ddot q + C(q,\\dot q)\\dot q + g(q) + \\tau_f(\\dot q)

    with :math:`M` including :math:`J_m G^2` on the diagonal.
    """
    dyn = _require(robot)
    n = robot.n_joints
    q = as_finite_array(q, "q", last_dims=(n,))
    qd = as_finite_array(qd, "qd", last_dims=(n,))
    qdd = as_finite_array(qdd, "qdd", last_dims=(n,))
    eps = optional_positive(coulomb_smoothing_rad_s, "coulomb_smoothing_rad_s")
    batch = np.broadcast_shapes(q.shape, qd.shape, qdd.shape)[:-1]

    def columns(x):  # component-first, contiguous rows of shape (N,)
        return np.ascontiguousarray(np.broadcast_to(x, (*batch, n)).reshape(-1, n).T)

    theta = columns(q) + robot.chain.offsets_rad[:, None]
    qd_c, qdd_c = columns(qd), columns(qdd)
    cos_q, sin_q = np.cos(theta), np.sin(theta)
    base_acc = tuple(float(x) for x in -_gravity_in_base(robot, gravity))
    sign = None
    if friction:
        sign = np.sign(qd_c) if eps is None else np.tanh(qd_c / eps)
    links = _link_constants(robot, dyn)
    size = theta.shape[1]
    out = np.empty((size, n))
    # Blocks of samples keep the ~100 temporaries of the recursion in cache. Overflow
    # (huge finite inputs) is not warned about here: it raises below, naming the sample.
    with np.errstate(over="ignore", invalid="ignore"):
        _rne_blocks(links, cos_q, sin_q, qd_c, qdd_c, base_acc, sign, out)
    _check_finite_torque(out, batch)
    return out.reshape(*batch, n)


def _rne_blocks(links, cos_q, sin_q, qd_c, qdd_c, base_acc, sign, out) -> None:
    """:func:`_rnea` over blocks of ``_BLOCK`` samples, written into ``out`` (N, n).

    The recursion runs as its straight-line tape (:func:`_numeric_rnea`): the same
    array operations in the same order, bit-identical, without the folding overhead.
    """
    size = out.shape[0]
    recursion = _numeric_rnea(links, base_acc, sign is not None)
    for start in range(0, size, _BLOCK):
        cols = slice(start, start + _BLOCK)
        arrays = [x[:, cols] for x in (cos_q, sin_q, qd_c, qdd_c)]
        tau = recursion(*arrays, *([] if sign is None else [sign[:, cols]]))
        for j, t in enumerate(tau):
            out[cols, j] = t


@functools.lru_cache(maxsize=64)
def _numeric_rnea(links: tuple, base_acc: tuple, friction: bool):
    """:func:`_rnea` on numpy rows, compiled once per (links, gravity, friction) into
    straight-line code (:func:`kinematics._tape.straight_line`)."""
    n = len(links)
    groups = (n, n, n, n, n) if friction else (n, n, n, n)
    return straight_line(_rnea, groups, links, INPUT, INPUT, INPUT, INPUT, base_acc,
                         INPUT if friction else None)  # fmt: skip


def _check_finite_torque(tau: np.ndarray, batch: tuple[int, ...]) -> None:
    """Raise naming the first sample whose torque overflowed (finite but huge inputs)."""
    finite = np.isfinite(tau)
    if finite.all():
        return
    flat, joint = np.argwhere(~finite)[0]
    sample = np.unravel_index(flat, batch) if batch else ()
    raise ValueError(
        f"rne: torque of joint {joint + 1} at sample {tuple(int(i) for i in sample)} is "
        f"{tau[flat, joint]} (overflow: q, qd or qdd too large for float64 there)"
    )


def gravity_torque(robot: RobotLike, q, *, gravity=None) -> np.ndarray:
    """Static joint torque g(q) holding the arm and payload against gravity.

    Parameters
    ----------
    q : array_like, shape (..., n)
        Joint positions, rad.

    Returns
    -------
    ndarray, shape (..., n)
        N·m; equals ``rne(q, 0, 0, friction=False)``.
    """
    q = as_finite_array(q, "q", last_dims=(robot.n_joints,))
    zero = np.zeros_like(q)
    return rne(robot, q, zero, zero, friction=False, gravity=gravity)


def inertia_matrix(robot: RobotLike, q) -> np.ndarray:
    """Joint-space mass matrix M(q), armature inertia J_m G² included.

    Column ``j`` is ``rne(q, 0, e_j)`` with gravity and friction off; all columns
    and samples are evaluated in one vectorised call.

    Parameters
    ----------
    q : array_like, shape (..., n)
        Joint positions, rad.

    Returns
    -------
    ndarray, shape (..., n, n)
        kg·m² (symmetric positive definite).
    """
    n = robot.n_joints
    q = as_finite_array(q, "q", last_dims=(n,))
    eye = np.broadcast_to(np.eye(n), (*q.shape[:-1], n, n))
    qq = np.broadcast_to(q[..., None, :], eye.shape)
    cols = rne(robot, qq, np.zeros_like(eye), eye, friction=False, gravity=np.zeros(3))
    return np.swapaxes(cols, -1, -2)  # cols[..., j, :] is column j


def rne_casadi(
    robot: RobotLike,
    *,
    friction: bool = True,
    gravity=None,
    coulomb_smoothing_rad_s: float = DEFAULT_COULOMB_SMOOTHING_RAD_S,
) -> casadi.Function:
    """The same Newton–Euler recursion as a CasADi ``Function`` built from ``SX``.

    Parameters
    ----------
    friction : bool
        Include viscous and *smoothed* Coulomb friction,
        :math:`|G|(T_s\\tanh(\\dot q/\\varepsilon) + T_a\\tanh^2(\\dot q/\\varepsilon))`
        (see the module docstring); it differs from the exact model only for
        :math:`|\\dot q| \\lesssim 5\\varepsilon`.
    gravity : array_like, shape (3,), optional
        World-frame gravity, m/s² (default the model's).
    coulomb_smoothing_rad_s : float
        ε of the smooth Coulomb model, rad/s (default 0.01).

    Returns
    -------
    casadi.Function
        ``rne(q[n×1], qd[n×1], qdd[n×1]) -> tau[n×1]`` (rad, rad/s, rad/s² → N·m),
        named ``"rne"``. Use ``.map(N)`` to evaluate ``(n, N)`` columns at once.
    """
    import casadi

    dyn = _require(robot)
    eps = optional_positive(coulomb_smoothing_rad_s, "coulomb_smoothing_rad_s")
    n = robot.n_joints
    q, qd, qdd = (casadi.SX.sym(name, n) for name in ("q", "qd", "qdd"))
    offsets = robot.chain.offsets_rad
    theta = [q[i] + float(offsets[i]) for i in range(n)]
    qd_l = [qd[i] for i in range(n)]
    sign = [casadi.tanh(v / eps) for v in qd_l] if friction else None
    base_acc = tuple(float(x) for x in -_gravity_in_base(robot, gravity))
    tau = _rnea(
        _link_constants(robot, dyn),
        [casadi.cos(t) for t in theta],
        [casadi.sin(t) for t in theta],
        qd_l,
        [qdd[i] for i in range(n)],
        base_acc,
        sign,
    )
    tau = casadi.vertcat(*[casadi.SX(t) if _is_const(t) else t for t in tau])
    return casadi.Function("rne", [q, qd, qdd], [tau], ["q", "qd", "qdd"], ["tau"])


def friction_casadi(
    robot: RobotLike, *, coulomb_smoothing_rad_s: float = DEFAULT_COULOMB_SMOOTHING_RAD_S
):
    """The friction torque of :func:`rne_casadi`, alone: ``friction(qd[n×1]) -> tau[n×1]``.

    :math:`\\tau_{f,j} = B_j G_j^2 \\dot q_j + T_{s,j}\\tanh(\\dot q_j/\\varepsilon)
    + T_{a,j}\\tanh^2(\\dot q_j/\\varepsilon)` (N·m; the module docstring), so that
    ``rne_casadi(friction=True) = rne_casadi(friction=False) + friction_casadi`` term by
    term: for a path s ↦ q(s) at fixed q the rest of τ is affine in (ṡ², s̈).
    """
    import casadi

    dyn = _require(robot)
    eps = optional_positive(coulomb_smoothing_rad_s, "coulomb_smoothing_rad_s")
    qd = casadi.SX.sym("qd", robot.n_joints)
    links = _link_constants(robot, dyn)
    tau = [_with_friction(0.0, link, qd[i], casadi.tanh(qd[i] / eps))
           for i, link in enumerate(links)]  # fmt: skip
    return casadi.Function("friction", [qd], [casadi.vertcat(*tau)], ["qd"], ["tau"])


# --- loading from the robot file ----------------------------------------------------


def _inertia_from_six(values) -> np.ndarray:
    """[Ixx, Iyy, Izz, Ixy, Iyz, Ixz] → symmetric 3×3 (the Robotics Toolbox order)."""
    xx, yy, zz, xy, yz, xz = values
    return np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])


_BODY_KEYS = ("mass_kg", "com_m", "inertia_kg_m2")

#: Sane physical range ``(low, high, unit)`` of each drive term of :class:`RigidBodyDynamics`
#: (motor side, SI; ``gear_ratio`` by magnitude). The sign rules are the dataclass's; these
#: bounds catch what they let through and what fails much later with an unrelated error:
#: placeholders such as 1e-300 or 1e300 and unit slips (g·cm² written as kg·m²). They are
#: generous: the largest servo rotors are ~0.1 kg·m², reducers 1 (direct drive) to a few
#: hundred, motor-side friction a few N·m.
_DRIVE_RANGES = {
    "gear_ratio": (0.1, 1e4, ""),
    "motor_inertia_kg_m2": (0.0, 10.0, "kg m^2"),
    "viscous_Nm_s_rad": (0.0, 1e4, "N m s/rad"),
    "coulomb_positive_Nm": (0.0, 1e4, "N m"),
    "coulomb_negative_Nm": (-1e4, 0.0, "N m"),
}
#: Largest accepted gravity magnitude, m/s² (10 g; 0 is allowed: a robot in orbit).
_MAX_GRAVITY_M_S2 = 100.0
#: Largest accepted mass of one link or payload, kg (the heaviest arms weigh a few tonnes).
_MAX_MASS_KG = 1e5


def _range_error(name: str, values, low: float, high: float, unit: str) -> str | None:
    """Message for the first entry of ``values`` outside ``[low, high]`` (None if all inside).

    ``gear_ratio`` is compared by magnitude (its sign is the motor direction). Entries of a
    vector are named "of joint j" (1-based).
    """
    array = np.asarray(values, dtype=float)
    size = np.abs(array) if name == "gear_ratio" else array
    bad = np.flatnonzero(~((size >= low) & (size <= high)))
    if bad.size == 0:
        return None
    j = int(bad[0])
    which = f" of joint {j + 1}" if array.ndim else ""
    rule = "in magnitude " if name == "gear_ratio" else ""
    unit = f" {unit}" if unit else ""
    return (
        f"{name}{which} must be {rule}within [{low:g}, {high:g}]{unit} (a sane physical "
        f"range), got {float(array.reshape(-1)[j])!r}"
    )


def _check_drive_ranges(dyn: RigidBodyDynamics) -> None:
    """Raise ValueError naming the first drive term or gravity outside its sane range."""
    for name, (low, high, unit) in _DRIVE_RANGES.items():
        message = _range_error(name, getattr(dyn, name), low, high, unit)
        if message is not None:
            raise ValueError(message)
    g = math.hypot(*dyn.gravity_m_s2)  # no overflow for huge entries
    if g > _MAX_GRAVITY_M_S2:
        raise ValueError(
            f"gravity_m_s2 has magnitude {g!r} m/s^2, above the sane maximum "
            f"{_MAX_GRAVITY_M_S2:g} m/s^2 (10 g): {dyn.gravity_m_s2.tolist()}"
        )


_DYNAMICS_KEYS = ("gravity_m_s2", "link", "drive", "nonphysical_links")
_DRIVE_KEYS = (
    "motor_inertia_kg_m2",
    "gear_ratio",
    "viscous_Nm_s_rad",
    "coulomb_positive_Nm",
    "coulomb_negative_Nm",
)


def _body_from(r: Any, key: str, table: Any, what: str, physical: bool = True) -> LinkInertia:
    """One ``[[dynamics.link]]`` or the ``[payload]`` table; errors name ``what`` ("link 2")."""
    r.check_keys(key, table, _BODY_KEYS)
    if "mass_kg" not in table:
        raise r.error(f"{key}.mass_kg", f"is missing ({what})")
    mass = r.as_array(f"{key}.mass_kg", table["mass_kg"], ())
    if mass < 0.0:
        raise r.error(f"{key}.mass_kg", f"{what}: mass must be >= 0 kg, got {float(mass)}")
    if mass > _MAX_MASS_KG:
        raise r.error(
            f"{key}.mass_kg",
            f"{what}: mass {float(mass)!r} kg is above the sane maximum {_MAX_MASS_KG:g} kg",
        )
    com = r.as_array(f"{key}.com_m", table.get("com_m", [0.0] * 3), (3,))
    inertia = r.as_array(f"{key}.inertia_kg_m2", table.get("inertia_kg_m2", [0.0] * 6), (6,))
    try:
        return LinkInertia(float(mass), com, _inertia_from_six(inertia), physical)
    except ValueError as exc:
        hint = ""
        if physical and "triangle" in str(exc) and key.startswith("dynamics.link"):
            hint = " (list the link in dynamics.nonphysical_links to keep a published tensor)"
        raise r.error(f"{key}.inertia_kg_m2", f"{what}: {exc}{hint}") from None


def _nonphysical_links(r: Any, n: int) -> set[int]:
    """0-based indices of the links listed (1-based) in ``dynamics.nonphysical_links``."""
    key = "dynamics.nonphysical_links"
    listed = r.get(key, [], kind=list)
    if not all(isinstance(i, int) and not isinstance(i, bool) and 1 <= i <= n for i in listed):
        raise r.error(key, f"must be link numbers 1..{n}, got {listed!r}")
    return {i - 1 for i in listed}


def dynamics_from_reader(r: Any, n: int) -> RigidBodyDynamics | None:
    """Build the model from the ``[dynamics]`` and ``[payload]`` tables (private use).

    ``r`` is the loader's :class:`kinematics.tomlfile.TomlReader`; errors name the file and key.
    """
    if "dynamics" not in r.data:
        if "payload" in r.data:
            raise r.error("payload", "a [payload] needs a [dynamics] section")
        return None
    r.check_keys("dynamics", r.data["dynamics"], _DYNAMICS_KEYS)
    if "drive" in r.data["dynamics"]:
        r.check_keys("dynamics.drive", r.data["dynamics"]["drive"], _DRIVE_KEYS)
    tables = r.get("dynamics.link", kind=list)
    if len(tables) != n or not all(isinstance(t, dict) for t in tables):
        raise r.error("dynamics.link", f"needs exactly {n} [[dynamics.link]] tables")
    nonphysical = _nonphysical_links(r, n)
    links = tuple(
        _body_from(r, f"dynamics.link[{i}]", t, f"link {i + 1}", i not in nonphysical)
        for i, t in enumerate(tables)
    )
    for i in sorted(nonphysical):
        try:
            _check_inertia(links[i].inertia_kg_m2, triangle=True)
        except ValueError:
            continue
        raise r.error(
            "dynamics.nonphysical_links", f"link {i + 1} is listed but its tensor is physical"
        )
    gravity = r.vector("dynamics.gravity_m_s2", 3)
    zeros = [0.0] * n
    drive = {
        "motor_inertia_kg_m2": r.vector("dynamics.drive.motor_inertia_kg_m2", n, default=zeros),
        "gear_ratio": r.vector("dynamics.drive.gear_ratio", n, default=[1.0] * n),
        "viscous_Nm_s_rad": r.vector("dynamics.drive.viscous_Nm_s_rad", n, default=zeros),
        "coulomb_positive_Nm": r.vector("dynamics.drive.coulomb_positive_Nm", n, default=zeros),
        "coulomb_negative_Nm": r.vector("dynamics.drive.coulomb_negative_Nm", n, default=zeros),
    }
    if "payload" in r.data:
        payload = _body_from(r, "payload", r.get("payload", kind=dict), "payload")
    else:
        payload = LinkInertia(0.0, np.zeros(3), np.zeros((3, 3)))
    try:
        dynamics = RigidBodyDynamics(links, payload, gravity, **drive)
    except ValueError as exc:
        raise r.error("dynamics.drive", str(exc)) from None
    _check_ranges_of_file(r, dynamics, "dynamics.drive", "dynamics.gravity_m_s2")
    return dynamics


def _check_ranges_of_file(r: Any, dyn: RigidBodyDynamics, drive_key: str, gravity_key: str) -> None:
    """:func:`_check_drive_ranges` with the error naming the file and the key (private use)."""
    try:
        _check_drive_ranges(dyn)
    except ValueError as exc:
        name = str(exc).split(" ", 1)[0]
        key = gravity_key if name == "gravity_m_s2" else f"{drive_key}.{name}"
        raise r.error(key, str(exc)) from None
