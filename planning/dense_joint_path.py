"""q(s) between exact samples of a joint path: Hermite interpolants, error bounded.

A :class:`planning.JointPath` evaluates q(s), q', q'', q''' anywhere by Newton's method
on the pose (exact to :data:`planning.joint_path.POSE_TOL`), at about 50 µs per sample.
A timed motion's energy needs ~35 000 samples per evaluation (:mod:`kinematics.energy`),
so :class:`DenseJointPath` evaluates instead, between the nodes of a fine grid
:math:`s_0 < \\dots < s_M` where the exact values are known, each derivative
:math:`f = q^{(k)}` (k = 0…3) by its own two-point Hermite interpolant: the polynomial
of degree :math:`2m - 1`, :math:`m = 4 - k`, that matches :math:`f, f', …, f^{(m-1)}`
(that is :math:`q^{(k)}, …, q'''`, all exact) at both ends of the interval (at a piece
boundary of the pose path the left-hand values end the interval before it). One
polynomial of degree 7, differentiated, would lose q''' to round-off
(:math:`\\epsilon |q| / h^3`: 1e-5 relative on 0.1 mm intervals); each derivative's own
interpolant carries only its own round-off. With :math:`u = (s - s_i)/h_i`, Hermite's
remainder (e.g. Stoer & Bulirsch, *Introduction to Numerical Analysis*, §2.1.5) is

.. math::

    f(s) - H(s) = \\frac{f^{(2m)}(\\xi)}{(2m)!}\\, h_i^{2m}\\, u^m (1 - u)^m .

The error is *measured* at construction against the exact joint path at
:math:`u^* = 1/4` of every ``error_stride``-th interval (of every interval in a short
piece of the pose path, :data:`DENSE_PROBE_STRIDES`), scaled by
:math:`\\sup_u u^m(1-u)^m / (u^*(1-u^*))^m = (4/3)^m` and a safety factor 2 (the
estimate takes :math:`f^{(2m)}` as near constant on an interval), plus a floor of
1e-12 of the largest value (the nodes are exact to the IK's tolerance and round-off):
:attr:`DenseJointPath.error_bound`, per order and joint. The four interpolants are
not exactly each other's derivatives; they agree to that bound.
"""

from __future__ import annotations

from dataclasses import dataclass
from math import factorial

import numpy as np

from .joint_path import JointPath, JointPathSample

__all__ = ["DenseJointPath", "dense_joint_path", "intervals_per_piece"]

#: where the error is measured in each sampled interval, and the safety factor on it
_U_STAR = 0.25
_SAFETY = 2.0
#: the exact values are exact to the IK's tolerance and round-off: this much of each
#: derivative's largest value (over the joints) is added to the bound
_FLOOR = 1e-12
_FIELDS = ("q_rad", "dq_rad_m", "d2q_rad_m2", "d3q_rad_m3")


def _hermite_inverse(m: int) -> np.ndarray:
    """Inverse of A[i, j] = d^i/du^i u^(m+j) at u = 1 (i, j < m): the upper m coefficients."""
    a = [[factorial(m + j) / factorial(m + j - i) for j in range(m)] for i in range(m)]
    return np.linalg.inv(np.array(a, dtype=float))


_INVERSES = {m: _hermite_inverse(m) for m in range(1, 5)}


@dataclass(frozen=True, eq=False)
class DenseJointPath:
    """q(s) of a :class:`planning.JointPath` by Hermite interpolation between exact nodes
    (module docstring): the interface of the joint path (``evaluate``, ``grid``, ``path``,
    ``robot``, ``length_m``), values within :attr:`error_bound` of the exact ones.

    Attributes
    ----------
    exact : JointPath
        The joint path interpolated (exact IK anywhere).
    grid : JointPathSample
        The exact values at the nodes (right-hand derivatives at a piece boundary).
    coefficients : tuple of 4 ndarray (2m, M, n)
        Per order k (m = 4 − k), power p and interval i: q^(k) = Σ_p c_p u^p,
        u = (s − s_i)/h_i (power first: each Horner step gathers one contiguous row per
        sample).
    error_bound : ndarray (4, n)
        Bound of the error of q^(k), k = 0…3 (rad/m^k), measured and scaled.
    """

    exact: JointPath
    grid: JointPathSample
    coefficients: tuple
    error_bound: np.ndarray

    @property
    def robot(self):
        return self.exact.robot

    @property
    def path(self):
        return self.exact.path

    @property
    def rotation(self):
        return self.exact.rotation

    @property
    def length_m(self) -> float:
        return self.exact.length_m

    @property
    def s_m(self) -> np.ndarray:
        return self.grid.s_m

    def evaluate(self, s, side: str = "right") -> JointPathSample:
        """q, q', q'', q''' at ``s`` (M,) by the interpolants (``side`` at a node); the
        smallest singular value interpolated linearly between the nodes' exact ones."""
        s, k, u = self._locate(s, side)
        sigma = self.grid.min_singular_value
        return JointPathSample(s, *self._horner(k, u, range(4)),
                               (1 - u) * sigma[k] + u * sigma[k + 1])  # fmt: skip

    def derivatives(self, s, orders, side: str = "right") -> list[np.ndarray]:
        """q^(k) (M, n) for each k in ``orders`` (0…3) at ``s`` (M,): those of
        :meth:`evaluate`, bit for bit, without the orders not asked for (the energy
        pass needs q, q', q'' or q' alone, and q, degree 7, is most of the work)."""
        _, k, u = self._locate(s, side)
        return self._horner(k, u, orders)

    def _locate(self, s, side):
        s = np.clip(np.atleast_1d(np.asarray(s, dtype=float)), 0.0, self.length_m)
        nodes = self.grid.s_m
        k = np.clip(np.searchsorted(nodes, s, side=side) - 1, 0, nodes.size - 2)
        return s, k, (s - nodes[k]) / (nodes[k + 1] - nodes[k])

    def _horner(self, k, u, orders) -> list[np.ndarray]:
        out, column = [], u[:, None]
        for order in orders:  # q, q', q'', q''': degree 7, 5, 3, 1 in u
            c = self.coefficients[order]  # (2m, M, n)
            value = np.take(c[-1], k, axis=0)
            for p in range(c.shape[0] - 2, -1, -1):  # Horner, in place
                value *= column
                value += np.take(c[p], k, axis=0)
            out.append(value)
        return out


def _coefficients(right: JointPathSample, left: JointPathSample) -> tuple:
    """Hermite coefficients per interval and order k = 0…3 from the start values
    (``right`` rows 0…M−1) and the end values (``left`` rows 1…M, the left-hand limits)."""
    h = np.diff(right.s_m)[:, None]
    out = []
    for k in range(4):
        m = 4 - k  # f = q^(k); its u-derivatives are h^i q^(k+i), i < m
        low = [right.derivative(k + i)[:-1] * h**i / factorial(i) for i in range(m)]
        end = [left.derivative(k + i)[1:] * h**i for i in range(m)]
        # the end conditions less what the low terms give at u = 1, (M, m, n)
        rest = np.stack(
            [end[i] - sum(low[p] * factorial(p) / factorial(p - i) for p in range(i, m))
             for i in range(m)], axis=1,
        )  # fmt: skip
        high = np.einsum("ij,mjn->min", _INVERSES[m], rest)
        c = np.concatenate([np.stack(low, axis=1), high], axis=1)  # (M, 2m, n)
        c = np.ascontiguousarray(c.transpose(1, 0, 2))  # (2m, M, n): see DenseJointPath
        c.setflags(write=False)
        out.append(c)
    return tuple(out)


#: A pose-path piece with fewer intervals than this many strides has every interval
#: probed: its derivatives change at the scale of the piece (a blend of 0.3 mm crossed by
#: 3 nodes), so every stride-th interval may miss its worst one (a jerk of 1.22 times its
#: limit went unseen so, the bound of q‴ printing as 0.0)
DENSE_PROBE_STRIDES = 8


def intervals_per_piece(s, boundaries) -> tuple[np.ndarray, np.ndarray]:
    """(piece, counts) of the intervals [s_i, s_{i+1}) of increasing path parameters ``s``
    among the pose path's pieces, m: ``piece[i]`` = k + 1 for the interval starting in
    piece k, [b_k, b_{k+1}) of ``boundaries`` b (0 before b_0), and ``counts`` (b.size + 1,)
    the intervals in each, so that ``counts[1:-1]`` are those of the pieces in order."""
    piece = np.searchsorted(boundaries, np.asarray(s)[:-1], side="right")
    return piece, np.bincount(piece, minlength=np.size(boundaries) + 1)


def _probed_intervals(s: np.ndarray, boundaries: np.ndarray, stride: int) -> np.ndarray:
    """Every ``stride``-th interval of the nodes ``s``, and every interval of the pose
    path's pieces (between ``boundaries``) that have fewer than
    :data:`DENSE_PROBE_STRIDES` · ``stride`` of them."""
    piece, counts = intervals_per_piece(s, boundaries)
    return np.flatnonzero((np.arange(piece.size) % stride == 0)
                          | (counts[piece] < DENSE_PROBE_STRIDES * stride))  # fmt: skip


def dense_joint_path(
    joints: JointPath, nodes: JointPathSample, *, error_stride: int = 1
) -> DenseJointPath:
    """The interpolants of ``joints`` on its exact samples ``nodes`` (``joints.evaluate``
    at increasing s from 0 to the length, right-hand side), the error measured at
    u* = 1/4 of every ``error_stride``-th interval (module docstring).

    The left-hand values at the pose path's piece boundaries among the nodes are solved
    here (the derivatives jump there); elsewhere q is smooth and left = right.
    """
    s = np.asarray(nodes.s_m, float)
    length = joints.length_m
    if s.size < 2 or np.any(np.diff(s) <= 0) or s[0] != 0.0 or abs(s[-1] - length) > 1e-12:
        raise ValueError(
            f"nodes must be increasing path parameters from 0 to the length {length:.9g} m"
        )
    if isinstance(error_stride, bool) or not isinstance(error_stride, (int, np.integer)) \
            or error_stride < 1:  # fmt: skip
        raise ValueError(f"error_stride must be an int ≥ 1, got {error_stride!r}")
    boundaries = np.asarray(getattr(joints.path, "boundaries_m", []), float)
    at = np.flatnonzero(np.isin(s, boundaries) & (s > 0))
    left = {f: getattr(nodes, f).copy() for f in _FIELDS}
    if at.size:
        sample = joints.evaluate(s[at], "left")
        for f in _FIELDS:
            left[f][at] = getattr(sample, f)
    left = JointPathSample(s, **left, min_singular_value=nodes.min_singular_value)
    coefficients = _coefficients(nodes, left)
    probe = _probed_intervals(s, boundaries, int(error_stride))
    s_probe = s[probe] + _U_STAR * np.diff(s)[probe]
    bare = DenseJointPath(joints, nodes, coefficients, np.zeros((4, nodes.q_rad.shape[1])))
    exact, approx = joints.evaluate(s_probe), bare.evaluate(s_probe)
    error = np.stack(
        [np.max(np.abs(exact.derivative(k) - approx.derivative(k)), axis=0) for k in range(4)]
    )
    ratio = (4.0 / 3.0) ** (4 - np.arange(4))  # sup u^m(1-u)^m over its value at u* = 1/4
    floor = _FLOOR * np.array([np.max(np.abs(nodes.derivative(k))) for k in range(4)])
    bound = _SAFETY * ratio[:, None] * error + floor[:, None]
    bound.setflags(write=False)
    return DenseJointPath(joints, nodes, coefficients, bound)
