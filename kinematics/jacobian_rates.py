"""Time derivatives of the geometric Jacobian along a joint motion, from the Jacobian alone.

For a serial chain of revolute joints the geometric Jacobian of a point :math:`p_e`
rigidly attached to the last link (world frame, columns in chain order) has columns

.. math:: J_i = \\begin{bmatrix} v_i \\\\ a_i \\end{bmatrix}
          = \\begin{bmatrix} a_i \\times (p_e - o_i) \\\\ a_i \\end{bmatrix},

:math:`a_i` the unit axis of joint ``i`` and :math:`o_i` a point on it. Along a motion
with joint velocity :math:`\\dot q`, axis ``i`` turns with the links before it,
:math:`\\omega_{<i} = \\sum_{j<i} a_j \\dot q_j`, and :math:`p_e - o_i` changes by
:math:`\\omega_{<i} \\times (p_e - o_i) + V_{\\ge i}`, :math:`V_{\\ge i} = \\sum_{j\\ge i}
v_j \\dot q_j`. With the Jacobi identity this gives (Bruyninckx & De Schutter,
"Symbolic differentiation of the velocity mapping for a serial kinematic chain",
Mech. Mach. Theory 31(2), 1996)

.. math::

    \\dot a_i = \\omega_{<i} \\times a_i, \\qquad
    \\dot v_i = \\omega_{<i} \\times v_i + a_i \\times V_{\\ge i},

and differentiating once more (with :math:`\\dot\\omega_{<i} = \\sum_{j<i} (\\dot a_j
\\dot q_j + a_j \\ddot q_j)`, :math:`\\dot V_{\\ge i} = \\sum_{j\\ge i} (\\dot v_j \\dot q_j
+ v_j \\ddot q_j)`)

.. math::

    \\ddot a_i = \\dot\\omega_{<i} \\times a_i + \\omega_{<i} \\times \\dot a_i, \\qquad
    \\ddot v_i = \\dot\\omega_{<i} \\times v_i + \\omega_{<i} \\times \\dot v_i
               + \\dot a_i \\times V_{\\ge i} + a_i \\times \\dot V_{\\ge i}.

Both are exact (no differencing) and need only ``robot.jacobian(q)``, so they hold for
every robot class with revolute joints and a world-frame geometric Jacobian
(every ``Robot``, from a DH table or a URDF alike). :math:`\\dot J` is the
derivative of :math:`J(q(t))` in time; the same functions give derivatives with respect
to any path parameter ``s`` when ``qd = dq/ds`` and ``qdd = d²q/ds²``.
"""

from __future__ import annotations

import numpy as np

from ._validation import as_finite_array

__all__ = ["jacobian_derivative", "jacobian_rates", "jacobian_second_derivative"]


def _exclusive_cumsum(x: np.ndarray) -> np.ndarray:
    """Σ_{j<i} x[..., :, j] along the last axis."""
    out = np.cumsum(x, axis=-1)
    return np.concatenate([np.zeros_like(x[..., :1]), out[..., :-1]], axis=-1)


def _reverse_cumsum(x: np.ndarray) -> np.ndarray:
    """Σ_{j≥i} x[..., :, j] along the last axis."""
    return np.flip(np.cumsum(np.flip(x, axis=-1), axis=-1), axis=-1)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product over axis −2 (the 3 rows of a Jacobian block)."""
    return np.cross(a, b, axis=-2)


def _first(J: np.ndarray, qd: np.ndarray):
    """J̇ and the intermediate sums (ω_<i, V_≥i) for the second derivative."""
    v, a = J[..., :3, :], J[..., 3:, :]
    qd = qd[..., None, :]
    omega = _exclusive_cumsum(a * qd)
    V = _reverse_cumsum(v * qd)
    a_dot = _cross(omega, a)
    v_dot = _cross(omega, v) + _cross(a, V)
    return np.concatenate([v_dot, a_dot], axis=-2), omega, V


def _second(J: np.ndarray, J_dot: np.ndarray, omega, V, qd: np.ndarray, qdd: np.ndarray):
    v, a = J[..., :3, :], J[..., 3:, :]
    v_dot, a_dot = J_dot[..., :3, :], J_dot[..., 3:, :]
    qd, qdd = qd[..., None, :], qdd[..., None, :]
    omega_dot = _exclusive_cumsum(a_dot * qd + a * qdd)
    V_dot = _reverse_cumsum(v_dot * qd + v * qdd)
    a_ddot = _cross(omega_dot, a) + _cross(omega, a_dot)
    v_ddot = _cross(omega_dot, v) + _cross(omega, v_dot) + _cross(a_dot, V) + _cross(a, V_dot)
    return np.concatenate([v_ddot, a_ddot], axis=-2)


def _inputs(robot, q, qd, qdd):
    n = robot.n_joints
    q = as_finite_array(q, "q", last_dims=(n,))
    qd = as_finite_array(qd, "qd", last_dims=(n,))
    arrays = [q, qd]
    if qdd is not None:
        arrays.append(as_finite_array(qdd, "qdd", last_dims=(n,)))
    try:
        return np.broadcast_arrays(*arrays)
    except ValueError:
        shapes = ", ".join(str(x.shape) for x in arrays)
        raise ValueError(f"q, qd (and qdd) do not broadcast together: shapes {shapes}") from None


def jacobian_rates(robot, q, qd, qdd=None) -> tuple[np.ndarray, ...]:
    """``J``, ``J̇`` and (when ``qdd`` is given) ``J̈`` at ``q`` in one Jacobian evaluation.

    Parameters
    ----------
    robot
        Any robot with ``n_joints`` and ``jacobian(q)`` → (..., 6, n) (geometric,
        world frame, revolute joints).
    q, qd, qdd : array_like, shape (..., n)
        Joint angles (rad), velocities (rad/s) and accelerations (rad/s²), broadcast.

    Returns
    -------
    tuple of ndarray, each (..., 6, n)
        ``(J, J̇)`` or ``(J, J̇, J̈)``; rows 0–2 in m/s per rad/s (and its rates),
        rows 3–5 in rad/s per rad/s.
    """
    arrays = _inputs(robot, q, qd, qdd)
    J = np.asarray(robot.jacobian(arrays[0]), dtype=float)
    J_dot, omega, V = _first(J, arrays[1])
    if qdd is None:
        return J, J_dot
    return J, J_dot, _second(J, J_dot, omega, V, arrays[1], arrays[2])


def jacobian_derivative(robot, q, qd) -> np.ndarray:
    """:math:`\\dot J = \\sum_k \\partial J/\\partial q_k\\, \\dot q_k`, (..., 6, n).

    See the module docstring for the formula; arguments as :func:`jacobian_rates`.
    """
    return jacobian_rates(robot, q, qd)[1]


def jacobian_second_derivative(robot, q, qd, qdd) -> np.ndarray:
    """:math:`\\ddot J = \\frac{d^2}{dt^2} J(q(t))` for velocity ``qd`` and acceleration ``qdd``.

    Equals :math:`\\partial^2 J[\\dot q, \\dot q] + \\partial J[\\ddot q]`, (..., 6, n).
    """
    return jacobian_rates(robot, q, qd, qdd)[2]
