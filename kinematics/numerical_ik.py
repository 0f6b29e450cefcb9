"""Numerical inverse kinematics for chains outside the OPW class: damped least squares.

Every pose is solved from several seeds at once (poses × seeds in one array, no
Python loop over either), with the damped-least-squares step (Wampler 1986;
Buss, "Introduction to inverse kinematics with Jacobian transpose, pseudoinverse
and damped least squares methods", 2004)

.. math:: \\Delta q = J^T (J J^T + \\lambda^2 I)^{-1} e,\\qquad
          e = \\begin{bmatrix} p_d - p \\\\ \\log(R_d R^T)^\\vee \\end{bmatrix}

with the geometric Jacobian ``J`` in the world frame, ``λ`` = :data:`DAMPING`
and each step clipped to :data:`MAX_STEP_RAD` per joint. A seed has converged
when ``|p_d − p| ≤`` :data:`POSITION_TOL_M` and the rotation angle of
``R_d Rᵀ`` is ``≤`` :data:`ROTATION_TOL_RAD`. Converged seeds are wrapped to
(−π, π] and merged when every joint agrees within :data:`DISTINCT_TOL_RAD`.
The seeds are fixed (a seeded uniform draw inside the position limits, clipped
to ±π), so results are reproducible; a solution no seed reaches is not found.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from ._validation import as_finite_array, readonly_array
from .chain import JointChain, chain_fk, chain_jacobian
from .errors import UnreachablePoseError
from .ik import _check_pose, _index, _nearest_within_limits, _wrap
from .limits import JointLimits

__all__ = [
    "DAMPING",
    "DISTINCT_TOL_RAD",
    "MAX_STEP_RAD",
    "POSITION_TOL_M",
    "ROTATION_TOL_RAD",
    "NumericalIK",
    "numerical_ik",
    "numerical_ik_nearest",
]

POSITION_TOL_M = 1e-12
ROTATION_TOL_RAD = 1e-12
DAMPING = 1e-4
MAX_STEP_RAD = 0.3
DISTINCT_TOL_RAD = 1e-6
SEEDS = 32
MAX_ITERATIONS = 200
MAX_SOLUTIONS = 8


@dataclass(frozen=True, eq=False)
class NumericalIK:
    """The damped-least-squares solver of one chain (module docstring).

    Attributes
    ----------
    chain : JointChain
    base, tool : ndarray, shape (4, 4)
        World ← chain base and flange ← tool centre point, m.
    limits : JointLimits
        Position limits (rad) bound the seeds and rank the solutions.
    name : str
        Named in error messages.
    """

    chain: JointChain
    base: np.ndarray
    tool: np.ndarray
    limits: JointLimits
    name: str = "arm"

    def __post_init__(self) -> None:
        object.__setattr__(self, "base", readonly_array(self.base, (4, 4)))
        object.__setattr__(self, "tool", readonly_array(self.tool, (4, 4)))

    def ik(self, T) -> np.ndarray:
        """Up to 8 distinct solutions (..., 8, n) rad; see :func:`numerical_ik`."""
        return numerical_ik(self, T)

    def ik_nearest(self, T, q_ref) -> np.ndarray:
        """The solution within limits nearest ``q_ref``; see :func:`numerical_ik_nearest`."""
        return numerical_ik_nearest(self, T, q_ref)


def _seeds(robot, count: int) -> np.ndarray:
    lower = np.maximum(robot.limits.position[:, 0], -np.pi)
    upper = np.minimum(robot.limits.position[:, 1], np.pi)
    return np.random.default_rng(12345).uniform(lower, upper, (count, robot.chain.n_joints))


def _pose_error(robot, q: np.ndarray, target: np.ndarray):
    """Error 6-vectors (M, 6) (position m, rotation vector rad) and the poses."""
    T = chain_fk(robot.chain, robot.base, robot.tool, q)
    e_p = target[:, :3, 3] - T[:, :3, 3]
    R_err = target[:, :3, :3] @ np.swapaxes(T[:, :3, :3], -1, -2)
    e_o = Rotation.from_matrix(R_err).as_rotvec()
    return np.concatenate([e_p, e_o], axis=1)


def _converge(robot, q: np.ndarray, target: np.ndarray):
    """DLS iterations on (M, n) seeds for (M, 4, 4) targets; returns q and a converged mask."""
    done = np.zeros(len(q), dtype=bool)
    active = np.arange(len(q))
    for _ in range(MAX_ITERATIONS):
        e = _pose_error(robot, q[active], target[active])
        ok = (np.linalg.norm(e[:, :3], axis=1) <= POSITION_TOL_M) & (
            np.linalg.norm(e[:, 3:], axis=1) <= ROTATION_TOL_RAD
        )
        done[active[ok]] = True
        active, e = active[~ok], e[~ok]
        if active.size == 0:
            break
        J = chain_jacobian(robot.chain, robot.base, robot.tool, q[active])  # (m, 6, n)
        JJt = J @ np.swapaxes(J, -1, -2) + DAMPING**2 * np.eye(6)
        step = np.einsum("mji,mj->mi", J, np.linalg.solve(JJt, e[..., None])[..., 0])
        scale = np.maximum(1.0, np.abs(step).max(axis=1) / MAX_STEP_RAD)
        q[active] += step / scale[:, None]
    return q, done


def _solve(robot, flat: np.ndarray, extra_seed: np.ndarray | None):
    """Distinct solutions (N, MAX_SOLUTIONS, n), NaN-padded, and the count per pose."""
    n, N = robot.chain.n_joints, flat.shape[0]
    seeds = _seeds(robot, SEEDS)
    S = SEEDS if extra_seed is None else SEEDS + 1
    q0 = np.broadcast_to(seeds, (N, SEEDS, n))
    if extra_seed is not None:
        q0 = np.concatenate([extra_seed[:, None, :], q0], axis=1)
    q0 = np.array(q0).reshape(N * S, n)
    target = np.repeat(flat, S, axis=0)
    q, done = _converge(robot, q0, target)
    q = _wrap(q).reshape(N, S, n)
    done = done.reshape(N, S)
    diff = np.abs(_wrap(q[:, :, None, :] - q[:, None, :, :])).max(axis=-1)  # (N, S, S)
    same = (diff < DISTINCT_TOL_RAD) & done[:, None, :] & np.tri(S, k=-1, dtype=bool)[None]
    keep = done & ~same.any(axis=-1)
    lower, upper = robot.limits.position.T
    shifts = 2 * np.pi * np.arange(-2, 3)
    cand = q[..., None] + shifts
    inside = ((cand >= lower[:, None]) & (cand <= upper[:, None])).any(axis=-1).all(axis=-1)
    rank = np.where(keep, np.where(inside, 0, 1), 2)
    order = np.argsort(rank, axis=1, kind="stable")[:, :MAX_SOLUTIONS]
    out = np.take_along_axis(q, order[..., None], axis=1)
    valid = np.take_along_axis(keep, order, axis=1)
    out[~valid] = np.nan
    if out.shape[1] < MAX_SOLUTIONS:
        pad = np.full((N, MAX_SOLUTIONS - out.shape[1], n), np.nan)
        out = np.concatenate([out, pad], axis=1)
    return out, keep.sum(axis=1)


def _unreachable(index) -> UnreachablePoseError:
    where = f" {index}" if index != () else ""
    return UnreachablePoseError(
        f"pose{where}: no damped-least-squares seed converged to {POSITION_TOL_M:g} m / "
        f"{ROTATION_TOL_RAD:g} rad (out of reach, or only reachable from other seeds)"
    )


def numerical_ik(robot: Any, T) -> np.ndarray:
    """Distinct IK solutions by damped least squares from fixed seeds (module docstring).

    Parameters
    ----------
    robot : NumericalIK or Robot
        Anything with ``chain``, ``base``, ``tool`` and ``limits``.
    T : array_like, shape (..., 4, 4)
        World ← tool poses, m.

    Returns
    -------
    ndarray, shape (..., 8, n)
        Up to 8 distinct solutions (rad, wrapped to (−π, π]); those within the
        position limits first, then seed order; NaN rows pad.

    Raises
    ------
    UnreachablePoseError
        Only for a single pose (4, 4) no seed solves; batched input gets NaN rows.
    ValueError
        ``T`` malformed (as :func:`kinematics.ik.ik`).
    """
    T = np.asarray(T, dtype=float)
    flat = _check_pose(T)
    q, count = _solve(robot, flat, None)
    if T.ndim == 2 and count[0] == 0:
        raise _unreachable(())
    return q.reshape(*T.shape[:-2], MAX_SOLUTIONS, robot.chain.n_joints)


def numerical_ik_nearest(robot: Any, T, q_ref) -> np.ndarray:
    """The solution within limits nearest ``q_ref`` (..., n); ``q_ref`` is also a seed.

    Raises as :func:`kinematics.ik.ik_nearest` (unreachable pose, or no solution
    within the limits).
    """
    T = np.asarray(T, dtype=float)
    flat = _check_pose(T)
    batch = T.shape[:-2]
    n = robot.chain.n_joints
    q_ref = as_finite_array(q_ref, "q_ref", last_dims=(n,))
    try:
        ref = np.broadcast_to(q_ref, (*batch, n)).reshape(-1, n)
    except ValueError:
        raise ValueError(
            f"q_ref of shape {q_ref.shape} does not broadcast to the poses' batch {batch}"
        ) from None
    q, count = _solve(robot, flat, ref)
    missing = np.flatnonzero(count == 0)
    if missing.size:
        raise _unreachable(_index(missing[0], batch))
    return _nearest_within_limits(robot, q, ref, batch)
