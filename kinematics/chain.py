"""Serial revolute chains in joint-frame ("URDF") form: the model both DH tables and URDFs map to.

Conventions
-----------
Joint ``i`` (1-based) sits at a constant transform ``O_i`` from the previous joint
frame (frame 0 is the robot base frame) and turns by ``θ_i = q_i + θ⁰_i`` about a
constant unit axis ``a_i`` given in its own frame:

.. math:: {}^{0}T_n(q) = O_1 R(a_1, θ_1)\\, O_2 R(a_2, θ_2) \\cdots O_n R(a_n, θ_n)\\; F

with ``F`` the constant flange transform (fixed joints after the last moving
joint). This is exactly URDF's ``<origin>``/``<axis>`` semantics (REP 103/120).
A standard-DH table is the special case ``O_1 = I``, ``O_i = C_{i-1}``, ``a_i = z``,
``F = C_n`` with :math:`C_i = T_z(d_i) T_x(a_i) R_x(α_i)`
(:func:`chain_from_dh`), because
:math:`R_z(θ_1) C_1 R_z(θ_2) C_2 \\cdots = O_1 R_z(θ_1) O_2 R_z(θ_2) \\cdots F`.

For the algorithms every joint frame is re-expressed in an *aligned* frame whose
z axis is the joint axis (``A_i`` with ``A_i e_z = a_i``), so each joint is a
rotation about z preceded by a constant ``(K_i, p_i)``:
:math:`{}^{i-1'}T_{i'} = [K_i, p_i]\\, R_z(θ_i)`, ``K_i = A_{i-1}ᵀ R(O_i) A_i``,
``p_i = A_{i-1}ᵀ t(O_i)``. Entries of ``K_i`` within 1e-12 of 0 or ±1 are
snapped, so axis-aligned geometry keeps its structural zeros (a lean numpy path,
a small CasADi graph).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._validation import frozen_array
from .dh import DHParameters

__all__ = [
    "JointChain",
    "chain_fk",
    "chain_frames",
    "chain_from_dh",
    "chain_jacobian",
    "chain_link_frames",
]

_SNAP_TOL = 1e-12


def _snap(values: np.ndarray) -> np.ndarray:
    """Round entries within 1e-12 of 0, ±1 to exactly that value."""
    out = np.array(values, dtype=float)
    for target in (0.0, 1.0, -1.0):
        out[np.abs(out - target) < _SNAP_TOL] = target
    return out


def _rotation_to_axis(axis: np.ndarray) -> np.ndarray:
    """A rotation ``A`` with ``A e_z = axis`` (identity for +z, ``R_x(π)`` for −z)."""
    z = np.array([0.0, 0.0, 1.0])
    c = float(axis @ z)
    if c > 1.0 - 1e-15:
        return np.eye(3)
    if c < -1.0 + 1e-15:
        return np.diag([1.0, -1.0, -1.0])
    k = np.cross(z, axis)
    s = float(np.linalg.norm(k))
    k = k / s
    skew = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return _snap(np.eye(3) + s * skew + (1.0 - c) * skew @ skew)


def _rigid_inverse(T: np.ndarray) -> np.ndarray:
    inv = np.eye(4)
    inv[:3, :3] = T[:3, :3].T
    inv[:3, 3] = -T[:3, :3].T @ T[:3, 3]
    return inv


def _check_rigid(T: np.ndarray, what: str) -> None:
    R = T[:3, :3]
    if not np.allclose(R @ R.T, np.eye(3), atol=1e-9) or np.linalg.det(R) <= 0.0:
        raise ValueError(f"{what} is not a rigid transform (rotation {R.tolist()})")
    if not np.allclose(T[3], [0.0, 0.0, 0.0, 1.0]):
        raise ValueError(f"{what} has last row {T[3].tolist()}, expected [0, 0, 0, 1]")


@dataclass(frozen=True, eq=False)
class JointChain:
    """Constant geometry of a serial revolute chain in joint-frame form (SI units).

    Attributes
    ----------
    origins : ndarray, shape (n, 4, 4)
        ``O_i``: joint frame ``i-1`` ← joint frame ``i`` at θ_i = 0 (frame 0 = base), m.
    axes : ndarray, shape (n, 3)
        Unit joint axes ``a_i``, each in its own joint frame.
    offsets_rad : ndarray, shape (n,)
        θ⁰_i: the joint turns by ``q_i + θ⁰_i`` (0 for URDFs).
    flange : ndarray, shape (4, 4)
        Joint frame ``n`` ← flange frame (where the payload and the tool attach).
    body_frames : ndarray, shape (n, 4, 4)
        Joint frame ``i`` ← the frame link ``i``'s inertial data are given in
        (DH frame ``i`` for a DH table, the link frame itself for a URDF).
    """

    origins: np.ndarray
    axes: np.ndarray
    offsets_rad: np.ndarray
    flange: np.ndarray
    body_frames: np.ndarray

    def __post_init__(self) -> None:
        n = np.asarray(self.axes).shape[0]
        object.__setattr__(self, "origins", frozen_array(self.origins, (n, 4, 4)))
        axes = np.array(self.axes, dtype=float)
        norms = np.linalg.norm(axes, axis=-1) if axes.ndim == 2 else None
        if norms is None or np.any(norms < 1e-9):
            raise ValueError(f"joint axes must be non-zero 3-vectors, got {axes.tolist()}")
        object.__setattr__(self, "axes", frozen_array(axes / norms[:, None], (n, 3)))
        object.__setattr__(self, "offsets_rad", frozen_array(self.offsets_rad, (n,)))
        object.__setattr__(self, "flange", frozen_array(self.flange, (4, 4)))
        object.__setattr__(self, "body_frames", frozen_array(self.body_frames, (n, 4, 4)))
        for i in range(n):
            _check_rigid(self.origins[i], f"origin of joint {i + 1}")
            _check_rigid(self.body_frames[i], f"inertial frame of link {i + 1}")
        _check_rigid(self.flange, "flange transform")

    @property
    def n_joints(self) -> int:
        return int(self.axes.shape[0])

    def aligned(self) -> _Aligned:
        """The chain in z-aligned joint frames (module docstring), computed once."""
        cached = self.__dict__.get("_aligned_cache")
        if cached is None:
            cached = _align(self)
            object.__setattr__(self, "_aligned_cache", cached)
        return cached


@dataclass(frozen=True)
class _Aligned:
    """``K_i`` (n, 3, 3) snapped, ``p_i`` (n, 3), ``A_i`` (n, 3, 3), flange (4, 4)."""

    K: np.ndarray
    p: np.ndarray
    A: np.ndarray
    flange: np.ndarray

    def body_transform(self, chain: JointChain, i: int) -> np.ndarray:
        """Aligned frame ``i`` ← inertial frame of link ``i`` (4, 4)."""
        return _lift(self.A[i].T) @ chain.body_frames[i]


def _lift(R: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = R
    return T


def _align(chain: JointChain) -> _Aligned:
    n = chain.n_joints
    A = np.stack([_rotation_to_axis(a) for a in chain.axes])
    K, p = np.empty((n, 3, 3)), np.empty((n, 3))
    previous = np.eye(3)
    for i in range(n):
        R, t = chain.origins[i, :3, :3], chain.origins[i, :3, 3]
        K[i] = _snap(previous.T @ R @ A[i])
        p[i] = previous.T @ t
        previous = A[i]
    flange = _lift(A[-1].T) @ chain.flange
    return _Aligned(K, p, A, flange)


def _dh_link_transforms(dh: DHParameters) -> np.ndarray:
    """``C_i = T_z(d_i) T_x(a_i) R_x(α_i)`` for every row of a DH table, (n, 4, 4)."""
    n = dh.n_joints
    ca, sa = _snap(np.cos(dh.alpha_rad)), _snap(np.sin(dh.alpha_rad))
    C = np.zeros((n, 4, 4))
    C[:, 0, 0] = 1.0
    C[:, 1, 1], C[:, 1, 2] = ca, -sa
    C[:, 2, 1], C[:, 2, 2] = sa, ca
    C[:, 0, 3], C[:, 2, 3] = dh.a_m, dh.d_m
    C[:, 3, 3] = 1.0
    return C


def chain_from_dh(dh: DHParameters) -> JointChain:
    """The joint-frame chain of a standard-DH table (module docstring).

    Parameters
    ----------
    dh : DHParameters

    Returns
    -------
    JointChain
        Axes all +z, ``O_1 = I``, ``O_i = C_{i-1}``, flange ``C_n``, and the link
        inertial frames at ``C_i`` (the DH frame ``i``).
    """
    C = _dh_link_transforms(dh)
    origins = np.concatenate([np.eye(4)[None], C[:-1]], axis=0)
    axes = np.tile([0.0, 0.0, 1.0], (dh.n_joints, 1))
    return JointChain(origins, axes, dh.theta_offset_rad, C[-1], C)


# --- vectorised forward kinematics ------------------------------------------------


def _propagate(chain: JointChain, base: np.ndarray, q: np.ndarray, keep_frames: bool):
    """Aligned joint frames in the world frame, component-first.

    ``q`` has shape (..., n). Each frame is a tuple (x, y, z, p) of arrays of shape
    ``(3, *batch)``: the rotation columns and the origin. Returns a list of the
    base frame followed by the n aligned joint frames (``keep_frames``) or only the
    last one.
    """
    al = chain.aligned()
    theta = np.moveaxis(q + chain.offsets_rad, -1, 0)
    cos_t, sin_t = np.cos(theta), np.sin(theta)
    batch = q.shape[:-1]
    expand = (slice(None),) + (None,) * len(batch)
    cols = [np.broadcast_to(base[:3, j][expand], (3, *batch)) for j in range(4)]
    frames = [tuple(cols)]
    for i in range(chain.n_joints):
        K, t = al.K[i], al.p[i]
        p = cols[3] + _combine(cols[:3], t)
        rotated = [_combine(cols[:3], K[:, j]) for j in range(3)]
        x = cos_t[i] * rotated[0] + sin_t[i] * rotated[1]
        y = cos_t[i] * rotated[1] - sin_t[i] * rotated[0]
        cols = [x, y, rotated[2], p]
        if keep_frames:
            frames.append(tuple(cols))
    return frames if keep_frames else [tuple(cols)]


def _combine(columns, weights):
    """Σ_k columns[k] · weights[k], skipping zero weights."""
    out = None
    for column, w in zip(columns, weights, strict=True):
        if w == 0.0:
            continue
        term = column if w == 1.0 else (-column if w == -1.0 else w * column)
        out = term if out is None else out + term
    return np.zeros_like(columns[0]) if out is None else out


def _homogeneous(frame) -> np.ndarray:
    batch = frame[3].shape[1:]
    T = np.zeros((*batch, 4, 4))
    for j, column in enumerate(frame):
        T[..., :3, j] = np.moveaxis(column, 0, -1)
    T[..., 3, 3] = 1.0
    return T


def _times(frame, M: np.ndarray):
    """The frame (x, y, z, p) right-multiplied by the constant transform ``M`` (4, 4).

    Component-first like :func:`_propagate` (zero and unit entries of ``M`` cost
    nothing), so no batched 4×4 product is formed.
    """
    columns = frame[:3]
    rotated = tuple(_combine(columns, M[:3, j]) for j in range(3))
    if not np.any(M[:3, 3]):
        return (*rotated, frame[3])
    return (*rotated, frame[3] + _combine(columns, M[:3, 3]))


def chain_fk(chain: JointChain, base: np.ndarray, tool: np.ndarray, q: np.ndarray) -> np.ndarray:
    """World ← tool pose (..., 4, 4) of ``base · chain(q) · flange · tool``."""
    (frame,) = _propagate(chain, base, q, keep_frames=False)
    return _homogeneous(_times(frame, chain.aligned().flange @ tool))


def chain_frames(chain: JointChain, base: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Base frame and the n joint frames in the world frame, (..., n + 1, 4, 4)."""
    frames = _propagate(chain, base, q, keep_frames=True)
    A = chain.aligned().A
    out = [frames[0]] + [_times(f, _lift(A[i].T)) for i, f in enumerate(frames[1:])]
    return np.stack([_homogeneous(f) for f in out], axis=-3)


def chain_link_frames(chain: JointChain, base: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Base frame and the n link frames in the world frame, (..., n + 1, 4, 4).

    Link ``i``'s frame is joint frame ``i`` times ``body_frames[i]``: the frame its
    inertial data are given in (DH frame ``i`` for a DH table, the link frame of a URDF).
    """
    frames = _propagate(chain, base, q, keep_frames=True)
    al = chain.aligned()
    out = [frames[0]]
    out += [_times(f, al.body_transform(chain, i)) for i, f in enumerate(frames[1:])]
    return np.stack([_homogeneous(f) for f in out], axis=-3)


def chain_jacobian(
    chain: JointChain, base: np.ndarray, tool: np.ndarray, q: np.ndarray
) -> np.ndarray:
    """Geometric Jacobian (..., 6, n) of the tool point, world frame.

    .. math:: J_i = \\begin{bmatrix} \\hat a_i \\times (p_e - o_i) \\\\ \\hat a_i \\end{bmatrix}

    with :math:`\\hat a_i` the world direction of joint axis ``i`` and :math:`o_i`
    its frame origin.
    """
    frames = _propagate(chain, base, q, keep_frames=True)[1:]
    x, y, z, p = frames[-1]
    offset = (chain.aligned().flange @ tool)[:3, 3]
    p_tool = p + offset[0] * x + offset[1] * y + offset[2] * z
    axes = np.stack([f[2] for f in frames], axis=-1)
    lever = p_tool[..., None] - np.stack([f[3] for f in frames], axis=-1)
    J = np.concatenate([np.cross(axes, lever, axis=0), axes], axis=0)
    return np.moveaxis(J, 0, -2)
