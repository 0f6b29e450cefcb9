"""Closed-form inverse kinematics of ortho-parallel arms with a spherical wrist.

The class (cf. the OPW parameterisation of Brandstötter, Angerer & Hofbaur,
"An analytical solution of the inverse kinematics problem of industrial
serial manipulators with an ortho-parallel basis and a spherical wrist", 2014)
is written here directly in standard-DH terms. A 6-joint table belongs to it when

* ``alpha1 = ±90°`` (axis 2 ⟂ axis 1), ``alpha2 = 0`` (axes 2 ∥ 3),
  ``alpha3 = ±90°`` (axis 4 ⟂ axis 3), ``alpha4 = ±90°``, ``alpha5 = ±90°``;
* ``a4 = a5 = d5 = 0`` (axes 4, 5, 6 meet in the wrist centre);
* ``a2 ≠ 0`` and ``(a3, d4) ≠ (0, 0)`` (a real elbow).

Everything else is free: base height ``d1``, shoulder offset ``a1``, lateral
offset ``b = d2 + d3``, elbow offset ``a3``, forearm ``d4``, flange ``d6``,
``a6``/``alpha6`` and every joint-angle offset. Both built-in models
(RB08A3, Puma 560) are in the class.

Derivation (σ_i = sign of alpha_i, θ_i = q_i + θ⁰_i the DH angle)
------------------------------------------------------------------
The wrist centre ``c`` (origin of frames 4 and 5) follows from the flange pose,
``c = p₆ − d₆ z₅`` after removing the constant ``Tx(a6) Rx(alpha6)``, tool and
base. In frame 1 the arm is a planar 2R chain plus the lateral offset ``b``
along ``z₁``:

.. math::

    c = \\begin{bmatrix} r\\cos θ_1 + σ_1 b \\sin θ_1 \\\\
                        r\\sin θ_1 − σ_1 b \\cos θ_1 \\\\
                        d_1 + σ_1 y \\end{bmatrix},\\qquad
    \\begin{bmatrix} r − a_1 \\\\ y \\end{bmatrix}
    = a_2 u(θ_2) + L\\, u(θ_2 + θ_3 − φ)

with ``u(t) = (cos t, sin t)``, ``L = hypot(a3, d4)``, ``φ = atan2(σ3 d4, a3)``.
Hence ``r = ±sqrt(cx² + cy² − b²)`` (shoulder), ``θ1 = atan2(r cy + σ1 b cx,
r cx − σ1 b cy)``, and the law of cosines gives ``θ3 − φ = ±acos D`` (elbow),
``D = (|(r − a1, y)|² − a2² − L²) / (2 a2 L)``, then θ2 by one ``atan2``.
With ``R03 = Rz(θ1) Rx(α1) Rz(θ2+θ3) Rx(α3)`` the wrist matrix is

.. math::

    M = R_{03}^T R_{05}R_z(θ_6) = R_z(θ_4) R_x(α_4) R_z(θ_5) R_x(α_5) R_z(θ_6),

whose third column is ``(σ5 s5 c4, σ5 s5 s4, −σ4 σ5 c5)``: θ4 = atan2(σ5 M12,
σ5 M02) (wrist flip: θ4 + π), then, *given θ4*, ``θ5 = atan2(σ5 (c4 M02 + s4 M12),
−σ4 σ5 M22)`` and ``θ6 = atan2(σ4 σ5 (s4 M00 − c4 M10), c4 c5 M00 + s4 c5 M10 +
σ4 s5 M20)``. Computing θ5, θ6 from the chosen θ4 (instead of from M alone)
keeps every branch exact near the wrist singularity.

Branch order (fixed)
--------------------
``index = 4 * shoulder + 2 * elbow + wrist`` (see :data:`IK_BRANCHES`):

* shoulder 0: ``r ≥ 0`` — the wrist centre lies on the ``+x₁`` side of joint 1
  (in front of the shoulder); 1: ``r ≤ 0`` (reached backwards, θ1 + π for b = 0);
* elbow 0: ``θ3 + θ3⁰ − φ ∈ [0, π]``; 1: ``∈ [−π, 0]``. For the built-in models
  in front of the shoulder, elbow 0 is "elbow up" on the RB08A3 and "elbow
  down" on the Puma 560 (their α signs differ);
* wrist 0: ``sin(θ5 + θ5⁰) ≥ 0``; 1: ``≤ 0`` (flip: θ4 + π, −θ5, θ6 + π).

Singularities and conventions
-----------------------------
* Angles are joint values ``q`` (DH angle minus offset) wrapped to (−π, π].
* Wrist singularity (axes 4 and 6 aligned, ``sin(θ5 + θ5⁰) = 0`` up to 1e-12):
  only θ4 ± θ6 is defined; θ4 is set to ``q4 = 0`` (``ik_nearest``: to
  ``q_ref[3]``) in *both* wrist branches, θ6 takes the rest.
* Shoulder singularity (wrist centre on the joint-1 axis within 1e-12 m, only
  possible when b = 0): θ1 is free; shoulder branch 0 uses ``q1 = 0``
  (``ik_nearest``: ``q_ref[0]``), branch 1 that plus π.
* A pose within 1e-10 m of the workspace boundary is solved on the boundary
  (elbow stretched / folded); further out the branch is NaN.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from ._validation import as_finite_array, readonly_array
from .dh import DHParameters
from .errors import UnreachablePoseError, UnsupportedGeometryError
from .limits import JointLimits

__all__ = ["IK_BRANCHES", "ClosedFormIK", "check_ik_geometry", "ik", "ik_nearest"]

#: ``(shoulder, elbow, wrist)`` bits of each of the 8 branches, in output order.
IK_BRANCHES: tuple[tuple[int, int, int], ...] = tuple(
    (s, e, w) for s in (0, 1) for e in (0, 1) for w in (0, 1)
)

_TWIST_TOL = 1e-9  # rad, tolerance on the ±90°/0° twists of the class
_ZERO_LENGTH_TOL = 1e-12  # m, "zero" for a4, a5, d5
_REACH_TOL = 1e-10  # m, poses this close outside the workspace are put on its boundary
_SHOULDER_SINGULAR_TOL = 1e-12  # m, wrist centre this close to axis 1 = on it
_WRIST_SINGULAR_TOL = 1e-12  # |sin θ5| below this = wrist singular
_RIGID_TOL = 1e-6  # orthonormality tolerance on the rotation of T
_LIMIT_TOL = 1e-10  # rad, joint values this close outside a limit are clipped onto it


@dataclasses.dataclass(frozen=True)
class _Geometry:
    """Constants of an OPW-class DH table (private; see module docstring)."""

    s1: float
    s3: float
    s4: float
    s5: float
    d1: float
    a1: float
    a2: float
    b: float  # lateral offset d2 + d3
    L: float  # hypot(a3, d4)
    phi: float  # atan2(σ3 d4, a3)
    offsets: np.ndarray  # (6,) theta offsets


def _wrap(angle):
    """Wrap to (-π, π] (``np.mod`` may round up to 2π, hence the fix-up)."""
    wrapped = np.pi - np.mod(np.pi - angle, 2.0 * np.pi)
    return np.where(wrapped <= -np.pi, wrapped + 2.0 * np.pi, wrapped)


def _wrap_near_inplace(angle: np.ndarray) -> np.ndarray:
    """Wrap in place to (-π, π], for inputs in (-3π, 3π] (atan2 results ± offsets)."""
    np.subtract(angle, 2.0 * np.pi, out=angle, where=angle > np.pi)
    np.add(angle, 2.0 * np.pi, out=angle, where=angle <= -np.pi)
    return angle


def _twist_sign(alpha: float) -> int:
    """+1 / -1 for alpha = ±90° (within tolerance), 0 otherwise."""
    a = float(_wrap(alpha))
    if abs(a - np.pi / 2) < _TWIST_TOL:
        return 1
    if abs(a + np.pi / 2) < _TWIST_TOL:
        return -1
    return 0


def _geometry(dh: DHParameters) -> _Geometry:
    if not isinstance(dh, DHParameters):
        raise UnsupportedGeometryError(
            f"closed-form IK needs a DH table, got {type(dh).__name__} (for a robot without "
            "one, robot.ik chooses the OPW equivalent or the numerical solver)"
        )
    if dh.n_joints != 6:
        raise UnsupportedGeometryError(
            f"closed-form IK needs 6 joints, the DH table has {dh.n_joints}"
        )
    a, alpha, d = dh.a_m, dh.alpha_rad, dh.d_m
    reasons = []
    signs = {}
    for i in (1, 3, 4, 5):
        signs[i] = _twist_sign(alpha[i - 1])
        if signs[i] == 0:
            reasons.append(
                f"alpha{i} = {np.degrees(alpha[i - 1]):.6g} deg must be +90 or -90 deg"
                + (" (axis 2 perpendicular to axis 1)" if i == 1 else "")
                + (" (axis 4 perpendicular to axis 3)" if i == 3 else "")
                + (" (orthogonal spherical wrist)" if i in (4, 5) else "")
            )
    if abs(float(_wrap(alpha[1]))) >= _TWIST_TOL:
        reasons.append(f"alpha2 = {np.degrees(alpha[1]):.6g} deg must be 0 (axes 2 and 3 parallel)")
    for name, value in (("a4", a[3]), ("a5", a[4]), ("d5", d[4])):
        if abs(value) > _ZERO_LENGTH_TOL:
            reasons.append(
                f"{name} = {value:.6g} m must be 0 (axes 4, 5, 6 must meet in one point: "
                "spherical wrist)"
            )
    if abs(a[1]) <= _ZERO_LENGTH_TOL:
        reasons.append("a2 must be non-zero (upper arm length)")
    if np.hypot(a[2], d[3]) <= _ZERO_LENGTH_TOL:
        reasons.append("a3 and d4 must not both be 0 (forearm length)")
    if reasons:
        raise UnsupportedGeometryError(
            "DH table is not an ortho-parallel arm with a spherical wrist (OPW class), so "
            "the closed-form IK does not apply: " + "; ".join(reasons)
        )
    s3 = signs[3]
    return _Geometry(
        s1=float(signs[1]),
        s3=float(s3),
        s4=float(signs[4]),
        s5=float(signs[5]),
        d1=float(d[0]),
        a1=float(a[0]),
        a2=float(a[1]),
        b=float(d[1] + d[2]),
        L=float(np.hypot(a[2], d[3])),
        phi=float(np.arctan2(s3 * d[3], a[2])),
        offsets=np.asarray(dh.theta_offset_rad, dtype=float),
    )


def check_ik_geometry(dh: DHParameters) -> None:
    """Raise :class:`UnsupportedGeometryError` unless ``dh`` is in the OPW class.

    The message lists every condition of the class (module docstring) that the
    table breaks.
    """
    _geometry(dh)


@dataclasses.dataclass(frozen=True, eq=False)
class ClosedFormIK:
    """The closed-form solver of one OPW-class arm: its DH table, base, tool and limits.

    What :func:`ik` and :func:`ik_nearest` need, without a :class:`kinematics.Robot`
    (which holds one of these when it was made from a DH table, and the OPW
    equivalent of :mod:`kinematics.opw` holds one for a chain).

    Attributes
    ----------
    dh : DHParameters
        Must be in the OPW class (module docstring); checked on construction.
    base, tool : ndarray, shape (4, 4)
        World ← DH frame 0 and DH frame 6 ← tool centre point, m.
    limits : JointLimits
        Only ``limits.position`` (rad) is used, by :meth:`ik_nearest`.
    name : str
        Named in error messages.

    Raises
    ------
    UnsupportedGeometryError
        ``dh`` is outside the OPW class (lists every broken condition).
    """

    dh: DHParameters
    base: np.ndarray
    tool: np.ndarray
    limits: JointLimits
    name: str = "arm"

    def __post_init__(self) -> None:
        _geometry(self.dh)
        object.__setattr__(self, "base", readonly_array(self.base, (4, 4)))
        object.__setattr__(self, "tool", readonly_array(self.tool, (4, 4)))

    def ik(self, T) -> np.ndarray:
        """All 8 branches (..., 8, 6) rad, NaN where absent; see :func:`ik`."""
        return ik(self, T)

    def ik_nearest(self, T, q_ref) -> np.ndarray:
        """The branch within limits nearest ``q_ref`` (..., 6) rad; see :func:`ik_nearest`."""
        return ik_nearest(self, T, q_ref)


def _wrist_transforms(robot: Any) -> tuple[np.ndarray, np.ndarray]:
    """Constant transforms B, E with ``B · T · E`` = frame 5 rotated by θ6 (origin c).

    ``B = base⁻¹``; ``E = tool⁻¹ · (Tz(d6) Tx(a6) Rx(alpha6))⁻¹``.
    """
    dh = robot.dh
    ca, sa = np.cos(dh.alpha_rad[5]), np.sin(dh.alpha_rad[5])
    G = np.array(
        [
            [1.0, 0.0, 0.0, dh.a_m[5]],
            [0.0, ca, -sa, 0.0],
            [0.0, sa, ca, dh.d_m[5]],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )
    return _rigid_inverse(np.asarray(robot.base)), _rigid_inverse(G @ np.asarray(robot.tool))


def _rigid_inverse(T: np.ndarray) -> np.ndarray:
    inv = np.eye(4)
    inv[:3, :3] = T[:3, :3].T
    inv[:3, 3] = -T[:3, :3].T @ T[:3, 3]
    return inv


def _index(k: int, batch: tuple[int, ...]) -> tuple[int, ...]:
    """Batch index of flat pose ``k`` as a tuple of ints (``()`` for a single pose)."""
    return tuple(int(i) for i in np.unravel_index(k, batch)) if batch else ()


def _check_pose(T) -> np.ndarray:
    """Validate T (..., 4, 4) and return it flattened to (N, 4, 4)."""
    T = as_finite_array(T, "T", last_dims=(4, 4))
    flat = T.reshape(-1, 4, 4)
    bottom = np.abs(flat[:, 3, :] - np.array([0.0, 0.0, 0.0, 1.0])).max(axis=-1)
    bad = np.flatnonzero(bottom > 1e-12)
    if bad.size:
        index = _index(bad[0], T.shape[:-2])
        raise ValueError(
            f"T is not a homogeneous transform: last row of pose {index} is "
            f"{flat[bad[0], 3].tolist()}, expected [0, 0, 0, 1]"
        )
    # Gram matrix and determinant from the columns, component-first (fast for big N)
    r = np.ascontiguousarray(flat[:, :3, :3].transpose(2, 1, 0))  # r[j] = column j, (3, N)
    gram_error = np.zeros(flat.shape[0])
    for i in range(3):
        for j in range(i, 3):
            dot = r[i, 0] * r[j, 0] + r[i, 1] * r[j, 1] + r[i, 2] * r[j, 2]
            np.maximum(gram_error, np.abs(dot - (i == j)), out=gram_error)
    cross = np.cross(r[0], r[1], axis=0)
    det = cross[0] * r[2, 0] + cross[1] * r[2, 1] + cross[2] * r[2, 2]
    bad = np.flatnonzero((gram_error > _RIGID_TOL) | (det <= 0.0))
    if bad.size:
        k = bad[0]
        index = _index(k, T.shape[:-2])
        raise ValueError(
            f"T is not rigid: rotation of pose {index} has |RᵀR − I| = {gram_error[k]:.3g} "
            f"(tolerance {_RIGID_TOL:g}) and det R = {det[k]:.6g} (must be +1)"
        )
    return flat


_CHUNK = 8192  # poses per block: keeps the (8, block) temporaries in cache


def _solve(robot: Any, flat: np.ndarray, q_ref: np.ndarray | None):
    """:func:`_solve_block` over blocks of :data:`_CHUNK` poses (a loop over blocks,
    each block vectorised)."""
    n = flat.shape[0]
    if n <= _CHUNK:
        return _solve_block(robot, flat, q_ref)
    q, excess = np.empty((n, 8, 6)), np.empty(n)
    for start in range(0, n, _CHUNK):
        block = slice(start, start + _CHUNK)
        ref = None if q_ref is None else q_ref[block]
        q[block], excess[block] = _solve_block(robot, flat[block], ref)
    return q, excess


def _solve_block(robot: Any, flat: np.ndarray, q_ref: np.ndarray | None):
    """All 8 branches for poses ``flat`` (N, 4, 4).

    Returns ``q`` (N, 8, 6) and ``excess`` (N,), the distance (m) by which the
    wrist centre is out of reach (≤ 0 when some branch exists).
    ``q_ref`` (N, 6) or None sets θ1 / θ4 at the shoulder / wrist singularity.
    """
    g = _geometry(robot.dh)
    B, E = _wrist_transforms(robot)
    n = flat.shape[0]
    off = _wrap(g.offsets)  # so that every angle below lies in (-3π, 3π]
    # Columns x5, z5 and the wrist centre of frame "5 rotated by θ6", component-first.
    cols = np.stack([E[:, 0], E[:, 2], E[:, 3]], axis=1)  # (4, 3)
    Y = (flat.reshape(4 * n, 4) @ cols).reshape(n, 4, 3)[:, :3, :]  # (N, 3 rows, 3 cols)
    Z = np.tensordot(B[:3, :3], np.ascontiguousarray(Y.transpose(1, 2, 0)), axes=(1, 0))
    w0, w2, c = Z[:, 0], Z[:, 1], Z[:, 2] + B[:3, 3, None]  # (3, N) each
    cx, cy, cz = c

    with np.errstate(invalid="ignore", divide="ignore"):
        # --- joint 1 (shoulder), axis 0 of the branch grid --------------------
        dist2 = cx * cx + cy * cy
        dist = np.sqrt(dist2)
        lateral_gap = abs(g.b) - dist  # > 0: wrist centre inside the offset cylinder
        rho = np.sqrt(np.maximum(dist2 - g.b * g.b, 0.0))
        rho = np.where(lateral_gap > _REACH_TOL, np.nan, rho)
        shoulder = np.array([1.0, -1.0])[:, None]
        r = shoulder * rho  # (2, N)
        sb = g.s1 * g.b
        theta1 = np.arctan2(r * cy + sb * cx, r * cx - sb * cy)
        on_axis = dist < _SHOULDER_SINGULAR_TOL
        if np.any(on_axis):
            ref1 = 0.0 if q_ref is None else _wrap(q_ref[:, 0])
            theta1 = np.where(on_axis, ref1 + off[0] + np.array([0.0, np.pi])[:, None], theta1)

        # --- joints 2, 3 (planar 2R), axis 1 = elbow ----------------------------
        x = r - g.a1  # (2, N)
        y = g.s1 * (cz - g.d1)  # (N,)
        n2 = x * x + y * y
        norm = np.sqrt(n2)
        a2abs = abs(g.a2)
        planar_gap = np.maximum(norm - (a2abs + g.L), abs(a2abs - g.L) - norm)  # > 0: out
        D = (n2 - g.a2 * g.a2 - g.L * g.L) / (2.0 * g.a2 * g.L)
        D = np.where(planar_gap > _REACH_TOL, np.nan, np.clip(D, -1.0, 1.0))
        elbow = np.array([1.0, -1.0])[:, None, None]
        s_psi = elbow * np.sqrt(1.0 - D * D)[None]  # (2 elbow, 2 shoulder, N)
        vx = g.a2 + g.L * D
        vy = g.L * s_psi
        theta2 = np.arctan2(vx * y - vy * x, vx * x + vy * y)
        theta3 = g.phi + np.arctan2(s_psi, D)
        # to (shoulder, elbow, N)
        theta2, theta3 = theta2.swapaxes(0, 1), theta3.swapaxes(0, 1)
        theta23 = theta2 + theta3
        c23, s23 = np.cos(theta23), np.sin(theta23)
        c1, s1 = np.cos(theta1)[:, None], np.sin(theta1)[:, None]

        # --- wrist: M = R03ᵀ W, only columns 0 and 2 are needed ------------------
        # R03 columns: u0 = (c1 c23, s1 c23, σ1 s23), u1 = σ1σ3 (s1, −c1, 0),
        #              u2 = σ3 (c1 s23, s1 s23, −σ1 c23)
        s13 = g.s1 * g.s3

        def wrist_column(w):
            m0 = c23 * (c1 * w[0] + s1 * w[1]) + g.s1 * s23 * w[2]
            m1 = s13 * (s1 * w[0] - c1 * w[1])
            m2 = g.s3 * (s23 * (c1 * w[0] + s1 * w[1]) - g.s1 * c23 * w[2])
            return m0, m1, m2

        M00, M10, M20 = wrist_column(w0)
        M02, M12, M22 = wrist_column(w2)
        # wrist branch 0 on the (shoulder, elbow, N) grid; the flip follows exactly
        theta4 = np.arctan2(g.s5 * M12, g.s5 * M02)
        rho4 = np.hypot(M02, M12)
        singular = rho4 < _WRIST_SINGULAR_TOL
        any_singular = bool(np.any(singular))
        if any_singular:
            rho4 = np.where(singular, 1.0, rho4)
        c4, s4 = (g.s5 / rho4) * M02, (g.s5 / rho4) * M12  # cos, sin of the atan2 above
        if any_singular:
            ref4 = 0.0 if q_ref is None else _wrap(q_ref[:, 3])
            theta4 = np.where(singular, ref4 + off[3], theta4)
            c4 = np.where(singular, np.cos(theta4), c4)
            s4 = np.where(singular, np.sin(theta4), s4)
        s5 = g.s5 * (c4 * M02 + s4 * M12)
        c5 = (-g.s4 * g.s5) * M22
        theta5 = np.arctan2(s5, c5)
        scale = 1.0 / np.sqrt(s5 * s5 + c5 * c5)
        s6 = (g.s4 * g.s5) * (s4 * M00 - c4 * M10)
        c6 = scale * (c5 * (c4 * M00 + s4 * M10) + g.s4 * s5 * M20)
        theta6 = np.arctan2(s6, c6)
        # theta1 is the only angle not NaN when just the elbow fails: mask it too
        theta1 = np.where(np.isnan(theta3), np.nan, theta1[:, None])

    # joint values on the (shoulder, elbow, N) grid, then the wrist flip
    # (θ4 + π, −θ5, θ6 + π: c4, s4, s5, s6, c6 change sign) except at the singularity.
    # Written component-first into (shoulder, elbow, wrist, joint, N), transposed once.
    out = np.empty((2, 2, 2, 6, n))
    for j, theta in enumerate((theta1, theta2, theta3, theta4, theta5, theta6)):
        target = out[:, :, 0, j]
        np.subtract(theta, off[j], out=target)
        _wrap_near_inplace(target)
        if j < 3:
            out[:, :, 1, j] = target
    flipped = out[:, :, 1, 3:]
    np.add(theta4, np.pi - off[3], out=flipped[:, :, 0])
    np.subtract(-off[4], theta5, out=flipped[:, :, 1])
    np.add(theta6, np.pi - off[5], out=flipped[:, :, 2])
    for k in range(3):
        _wrap_near_inplace(flipped[:, :, k])
    if any_singular:
        mask = np.broadcast_to(singular[:, :, None, :], flipped.shape)
        flipped[mask] = out[:, :, 0, 3:][mask]
    q = out.reshape(48, n).T.reshape(n, 8, 6)
    planar_best = np.min(np.where(np.isnan(planar_gap), np.inf, planar_gap), axis=0)
    excess = np.where(lateral_gap > _REACH_TOL, lateral_gap, planar_best)
    return q, excess


def ik(robot: Any, T) -> np.ndarray:
    """All closed-form inverse-kinematics branches of an OPW-class arm.

    Parameters
    ----------
    robot : ClosedFormIK or Robot
        Anything with ``dh`` (in the OPW class, module docstring), ``base``,
        ``tool``, ``limits`` and ``name``; ``base`` and ``tool`` are honoured.
    T : array_like, shape (..., 4, 4)
        World ← tool poses, translation in m.

    Returns
    -------
    ndarray, shape (..., 8, 6)
        Joint angles (rad, wrapped to (−π, π]) of the 8 branches in the order
        of :data:`IK_BRANCHES` (``index = 4 shoulder + 2 elbow + wrist``); rows
        of branches that do not exist for a pose are NaN. Exact (no iteration).

    Raises
    ------
    ValueError
        ``T`` non-finite, of wrong shape, or not rigid (last row not
        [0, 0, 0, 1]; rotation not orthonormal within 1e-6, or a reflection).
    UnreachablePoseError
        Only for a *single* pose (``T`` of shape (4, 4)) that no branch reaches;
        the message says how far (m) the wrist centre is out of reach. Batched
        input never raises for reach: unreachable poses get all-NaN rows.
    UnsupportedGeometryError
        The DH table is outside the OPW class.
    """
    T = np.asarray(T, dtype=float) if not isinstance(T, np.ndarray) else T
    flat = _check_pose(T)
    q, excess = _solve(robot, flat, None)
    if T.ndim == 2 and np.isnan(q[0, :, 0]).all():
        raise _unreachable(excess[0], ())
    return q.reshape(*T.shape[:-2], 8, 6)


def _unreachable(excess: float, index) -> UnreachablePoseError:
    where = f" {index}" if index != () else ""
    return UnreachablePoseError(
        f"pose{where} is out of reach: its wrist centre is {excess:.6g} m outside the "
        "workspace of every shoulder/elbow branch"
    )


def ik_nearest(robot: Any, T, q_ref) -> np.ndarray:
    """The IK branch within joint limits closest to a reference configuration.

    Candidates are the 8 branches of :func:`ik`, each joint also shifted by
    multiples of 2π where that lands inside its limits (joints whose range
    exceeds ±180°). At a wrist / shoulder singularity q4 / q1 is taken from
    ``q_ref``. The distance is the Euclidean norm of ``q − q_ref`` (rad).
    Values within 1e-10 rad outside a limit are clipped onto it.

    Parameters
    ----------
    T : array_like, shape (..., 4, 4)
        World ← tool poses, m.
    q_ref : array_like, shape (..., 6)
        Reference joint angles, rad, broadcast against the batch of ``T``.

    Returns
    -------
    ndarray, shape (..., 6)

    Raises
    ------
    UnreachablePoseError
        Some pose (batched or not) is reached by no branch; says which and by
        how many metres.
    ValueError
        Branches exist but none lies within the joint limits (names the joints
        and limits each branch violates); bad ``T`` as in :func:`ik`.
    """
    T = np.asarray(T, dtype=float)
    flat = _check_pose(T)
    batch = T.shape[:-2]
    q_ref = as_finite_array(q_ref, "q_ref", last_dims=(6,))
    try:
        ref = np.broadcast_to(q_ref, (*batch, 6)).reshape(-1, 6)
    except ValueError:
        raise ValueError(
            f"q_ref of shape {q_ref.shape} does not broadcast to the poses' batch {batch}"
        ) from None
    q, excess = _solve(robot, flat, ref)
    exists = ~np.isnan(q[:, :, 0])
    missing = np.flatnonzero(~exists.any(axis=1))
    if missing.size:
        k = missing[0]
        raise _unreachable(excess[k], _index(k, batch))

    return _nearest_within_limits(robot, q, ref, batch)


def _nearest_within_limits(robot, q: np.ndarray, ref: np.ndarray, batch) -> np.ndarray:
    """Candidate (N, K, n) nearest ``ref`` (N, n) within limits, 2π shifts considered.

    Rows of ``q`` that are NaN are no candidates; raises :func:`_outside_limits`
    for the first pose none of whose candidates fits. Returns (*batch, n).
    """
    n_joints = q.shape[-1]
    lower, upper = robot.limits.position[:, 0], robot.limits.position[:, 1]
    k_min = int(np.floor((lower.min() - np.pi) / (2 * np.pi)))
    k_max = int(np.ceil((upper.max() + np.pi) / (2 * np.pi)))
    shifts = 2 * np.pi * np.arange(k_min, k_max + 1)
    cand = q[..., None] + shifts  # (N, branches, n, K)
    inside = (cand >= (lower - _LIMIT_TOL)[:, None]) & (cand <= (upper + _LIMIT_TOL)[:, None])
    with np.errstate(invalid="ignore"):
        cost = np.where(inside, (cand - ref[:, None, :, None]) ** 2, np.inf)
    best_k = np.argmin(cost, axis=-1)  # (N, 8, 6)
    joint_cost = np.take_along_axis(cost, best_k[..., None], axis=-1)[..., 0]
    branch_cost = joint_cost.sum(axis=-1)  # inf if a joint fits nowhere or NaN branch
    best = np.argmin(branch_cost, axis=-1)  # (N,)
    failed = np.flatnonzero(~np.isfinite(branch_cost[np.arange(len(best)), best]))
    if failed.size:
        k = failed[0]
        raise _outside_limits(robot, q[k], _index(k, batch))
    chosen = np.take_along_axis(cand, best_k[..., None], axis=-1)[..., 0]
    result = chosen[np.arange(len(best)), best]
    return np.clip(result, lower, upper).reshape(*batch, n_joints)


def _outside_limits(robot: Any, q: np.ndarray, index) -> ValueError:
    lower, upper = np.degrees(robot.limits.position.T)
    parts = []
    for branch, row in enumerate(q):
        if np.isnan(row[0]):
            continue
        bad = []
        for j, value in enumerate(np.degrees(row)):
            shifted = value + 360.0 * np.arange(-3, 4)
            if not np.any((shifted >= lower[j] - 1e-8) & (shifted <= upper[j] + 1e-8)):
                bad.append(f"J{j + 1} = {value:.4g} deg not in [{lower[j]:.4g}, {upper[j]:.4g}]")
        label = f" {IK_BRANCHES[branch]}" if q.shape[0] == 8 and q.shape[1] == 6 else ""
        parts.append(f"branch {branch}{label}: " + ", ".join(bad))
    where = f" {index}" if index != () else ""
    return ValueError(
        f"pose{where} is reachable but no IK branch is within the joint position limits of "
        f"{robot.name}: " + "; ".join(parts)
    )
