"""A Cartesian pose path as a joint path on one IK branch, with exact derivatives in s.

Given a path of tool poses :math:`T(s)` (position :math:`p(s)`, orientation with
world-frame angular rate :math:`\\omega(s) = d\\theta/ds`), the joint path
:math:`q(s)` solves :math:`\\mathrm{fk}(q(s)) = T(s)` on the branch through the start
configuration. With the geometric Jacobian :math:`J(q)` and the tool twist per unit
path parameter :math:`\\xi = (p', \\omega)`, :math:`J q' = \\xi`; differentiating twice
in ``s`` (:math:`J' = dJ/ds`, :math:`J'' = d^2J/ds^2` along :math:`q(s)`,
:mod:`kinematics.jacobian_rates`):

.. math::

    q' = J^{-1} \\xi, \\qquad
    q'' = J^{-1} (\\xi' - J' q'), \\qquad
    q''' = J^{-1} (\\xi'' - 2 J' q'' - J'' q'),

with :math:`\\xi' = (p'', \\omega')`, :math:`\\xi'' = (p''', \\omega'')`,
:math:`J' = \\partial J[q']` and :math:`J'' = \\partial^2 J[q', q'] + \\partial J[q'']`.
All exact: no differencing anywhere.

Branch tracking
---------------
``q_start`` must be an inverse-kinematics solution of the start pose: the nearest of
``robot.ik`` 's solutions (each joint shifted by multiples of 2π towards ``q_start``)
and of a Newton solve from ``q_start`` itself, within ``start_tolerance_rad``. Then
the path is followed on a grid of ``s`` (every piece boundary, and no step longer than
``step_m``): at each grid point the third-order Taylor predictor from the previous
point is corrected by Newton's method on the pose error (:math:`\\Delta q = J^{-1}
e`, :math:`e = (p_d - p, \\log(R_d R^T)^\\vee)`) to :data:`POSE_TOL`. The correction
of a smooth branch is :math:`O(h^4)`; one larger than :data:`MAX_CORRECTION_RAD` means
the branch was lost (a singularity passed between grid points). At an arbitrary ``s``
the same Newton solve starts from the Taylor expansion at the grid point before it.

Every grid point is checked, and the first failure raises an error naming ``s``:
the pose out of reach (:class:`PathUnreachableError`, also a
:class:`kinematics.UnreachablePoseError`), the smallest singular value of ``J`` below
``singular_tol`` (:class:`SingularPathError`), a joint outside its position limits
(:class:`JointLimitPathError`, naming the joint and its value), or a lost branch.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from kinematics import UnreachablePoseError
from kinematics.jacobian_rates import jacobian_rates

__all__ = [
    "MAX_CORRECTION_RAD",
    "POSE_TOL",
    "JointLimitPathError",
    "JointMotion",
    "JointPath",
    "JointPathError",
    "JointPathSample",
    "PathUnreachableError",
    "SingularPathError",
    "chain_rule",
    "dense_joint_check",
    "joint_motion",
    "joint_path",
]

#: Newton's method stops when the position error (m) and rotation error (rad) are below this.
POSE_TOL = 1e-13
#: Largest Newton correction (rad, any joint) of the Taylor predictor accepted as the same branch.
MAX_CORRECTION_RAD = 0.05
_NEWTON_ITERATIONS = 12
_BLOCK = 32  # grid points predicted and corrected at once
_LOOKAHEAD = 20  # grid points checked for reach when the branch is lost or singular
_LIMIT_TOL = 1e-10  # rad, as kinematics.ik: values this close outside a limit count as on it


class JointPathError(ValueError):
    """The pose path cannot be followed on one IK branch; ``s_m`` says where."""

    def __init__(self, message: str, s_m: float):
        super().__init__(message)
        self.s_m = float(s_m)


class PathUnreachableError(JointPathError, UnreachablePoseError):
    """A pose of the path is outside the workspace."""


class SingularPathError(JointPathError):
    """The path reaches (or passes between grid points through) a singularity."""


class JointLimitPathError(JointPathError):
    """A joint leaves its position range along the path."""


@dataclass(frozen=True)
class JointPathSample:
    """Joint path and its s-derivatives at parameters ``s_m`` (M,).

    Attributes
    ----------
    s_m : ndarray (M,)
    q_rad : ndarray (M, n)
    dq_rad_m, d2q_rad_m2, d3q_rad_m3 : ndarray (M, n)
        dq/ds (rad/m), d²q/ds² (rad/m²), d³q/ds³ (rad/m³).
    min_singular_value : ndarray (M,)
        Smallest singular value of J(q) (mixed units: m/rad and 1).
    """

    s_m: np.ndarray
    q_rad: np.ndarray
    dq_rad_m: np.ndarray
    d2q_rad_m2: np.ndarray
    d3q_rad_m3: np.ndarray
    min_singular_value: np.ndarray

    def derivative(self, order: int) -> np.ndarray:
        """q (order 0) or its s-derivative of ``order`` 1…3, (M, n)."""
        return (self.q_rad, self.dq_rad_m, self.d2q_rad_m2, self.d3q_rad_m3)[order]


@dataclass(frozen=True, eq=False)
class JointPath:
    """q(s) of a pose path on one IK branch: a grid of exact values plus evaluation anywhere.

    Build one with :func:`joint_path`. ``grid`` holds the values at the grid points
    (at a piece boundary of the path: the derivatives of the following piece).

    Attributes
    ----------
    robot
    path
        The pose path (e.g. :class:`planning.SmoothPath`).
    grid : JointPathSample
    rotation : ndarray (3, 3) or None
        The constant tool orientation used when the path has none.
    singular_tol : float
    max_pose_error_m : float
        max over the grid of |fk(q) − T| (position m, rotation rad).
    """

    robot: object
    path: object
    grid: JointPathSample
    rotation: np.ndarray | None
    singular_tol: float
    max_pose_error_m: float

    @property
    def length_m(self) -> float:
        return float(self.path.length_m)

    @property
    def s_m(self) -> np.ndarray:
        return self.grid.s_m

    def evaluate(self, s, side: str = "right") -> JointPathSample:
        """q, q', q'', q''' at any ``s`` (M,), vectorised: Newton from the grid's Taylor step.

        Raises :class:`SingularPathError` / :class:`JointPathError` naming ``s`` if a
        sample is singular or the Newton solve leaves the branch.
        """
        s = np.atleast_1d(np.asarray(s, dtype=float))
        T = _poses(self.path, s, self.rotation, side)
        g = self.grid
        k = np.clip(np.searchsorted(g.s_m, s, side=side) - 1, 0, len(g.s_m) - 1)
        guess = _taylor(g, k, s - g.s_m[k])
        q, error = _newton(self.robot, guess, T)
        bad = (error > 1e3 * POSE_TOL) | (np.abs(q - guess).max(axis=1) > MAX_CORRECTION_RAD)
        if np.any(bad):
            i = int(np.argmax(bad))
            raise JointPathError(
                f"at s = {s[i]:.6g} m the IK solve left the branch of the grid (pose error "
                f"{error[i]:.3g}, correction {np.abs(q[i] - guess[i]).max():.3g} rad)",
                s[i],
            )
        sample = _derivatives(self.robot, self.path, s, q, self.rotation, side)
        _check_singular(sample, self.singular_tol)
        return sample


# --- poses and twists of the path ----------------------------------------------------------


def _has_orientation(path) -> bool:
    return bool(getattr(path, "has_orientation", False))


def _poses(path, s: np.ndarray, rotation, side: str) -> np.ndarray:
    T = np.zeros((s.size, 4, 4))
    T[:, :3, 3] = path.derivative(s, 0, side)
    T[:, :3, :3] = path.rotation(s, side) if rotation is None else rotation
    T[:, 3, 3] = 1.0
    return T


def _twists(path, s: np.ndarray, rotation, side: str) -> list[np.ndarray]:
    """ξ, ξ', ξ'' (each (M, 6)): (p', ω), (p'', ω'), (p''', ω'')."""
    out = []
    for k in (1, 2, 3):
        linear = path.derivative(s, k, side)
        angular = np.zeros_like(linear) if rotation is not None else path.angular(s, k, side)
        out.append(np.concatenate([linear, angular], axis=1))
    return out


# --- inverse kinematics on the branch -----------------------------------------------------


def _pose_error(robot, q: np.ndarray, T: np.ndarray) -> np.ndarray:
    F = robot.fk(q)
    e_p = T[:, :3, 3] - F[:, :3, 3]
    e_o = Rotation.from_matrix(T[:, :3, :3] @ np.swapaxes(F[:, :3, :3], 1, 2)).as_rotvec()
    return np.concatenate([e_p, e_o], axis=1)


def _newton(robot, q: np.ndarray, T: np.ndarray):
    """Newton's method on the pose error from ``q`` (M, n); returns q and |e|∞ (M,)."""
    q = np.array(q, dtype=float)
    for _ in range(_NEWTON_ITERATIONS):
        e = _pose_error(robot, q, T)
        error = np.abs(e).max(axis=1)
        active = error > POSE_TOL
        if not active.any():
            break
        J = robot.jacobian(q[active])
        try:
            step = np.linalg.solve(J, e[active][..., None])[..., 0]
        except np.linalg.LinAlgError:
            step = np.einsum("mij,mj->mi", np.linalg.pinv(J), e[active])
        q[active] += np.clip(step, -0.5, 0.5)
    return q, np.abs(_pose_error(robot, q, T)).max(axis=1)


def _shift_towards(candidates: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """Each joint of each candidate moved by a multiple of 2π as close to ``ref`` as possible."""
    return candidates + 2 * np.pi * np.round((ref - candidates) / (2 * np.pi))


def _start_configuration(robot, T0: np.ndarray, q_start: np.ndarray, tol: float) -> np.ndarray:
    candidates = []
    unreachable = None
    try:
        solutions = np.asarray(robot.ik(T0), dtype=float).reshape(-1, robot.n_joints)
        candidates.append(solutions[~np.isnan(solutions).any(axis=1)])
    except UnreachablePoseError as exc:
        unreachable = exc
    q_newton, error = _newton(robot, q_start[None], T0[None])
    if error[0] <= 1e3 * POSE_TOL:
        candidates.append(q_newton)
    if not candidates or sum(len(c) for c in candidates) == 0:
        reason = f" ({unreachable})" if unreachable is not None else ""
        raise PathUnreachableError(f"the start pose (s = 0 m) is out of reach{reason}", 0.0)
    cand = _shift_towards(np.concatenate(candidates), q_start)
    distance = np.linalg.norm(cand - q_start, axis=1)
    best = int(np.argmin(distance))
    if distance[best] > tol:
        raise JointPathError(
            f"q_start is not on an IK branch of the start pose (s = 0 m): the nearest "
            f"solution {np.round(cand[best], 6).tolist()} rad is {distance[best]:.6g} rad "
            f"away (start_tolerance_rad = {tol:g}); to start on the branch nearest a "
            "configuration q_ref, pass q_start = robot.ik_nearest(start pose, q_ref)",
            0.0,
        )
    return _newton(robot, cand[best][None], T0[None])[0][0]


# --- derivatives and checks -----------------------------------------------------------------


def _solve(J: np.ndarray, b: np.ndarray) -> np.ndarray:
    """J⁻¹ b row by row; the pseudo-inverse where J is singular (flagged by σ_min)."""
    try:
        return np.linalg.solve(J, b[..., None])[..., 0]
    except np.linalg.LinAlgError:
        return np.einsum("mij,mj->mi", np.linalg.pinv(J), b)


def _matvec(A: np.ndarray, x: np.ndarray) -> np.ndarray:
    return np.einsum("mij,mj->mi", A, x)


def _derivatives(robot, path, s, q, rotation, side) -> JointPathSample:
    """q', q'', q''' at (s, q) from the twist derivatives (module docstring), vectorised."""
    xi1, xi2, xi3 = _twists(path, s, rotation, side)
    J = np.asarray(robot.jacobian(q), dtype=float)
    sigma = np.linalg.svd(J, compute_uv=False)[:, -1]
    with np.errstate(all="ignore"):  # a singular J is reported by _check_singular
        q1 = _solve(J, xi1)
        _, J1 = jacobian_rates(robot, q, q1)
        q2 = _solve(J, xi2 - _matvec(J1, q1))
        _, _, J2 = jacobian_rates(robot, q, q1, q2)
        q3 = _solve(J, xi3 - 2 * _matvec(J1, q2) - _matvec(J2, q1))
    return JointPathSample(s, q, q1, q2, q3, sigma)


_FIELDS = ("s_m", "q_rad", "dq_rad_m", "d2q_rad_m2", "d3q_rad_m3", "min_singular_value")


def _rows(sample: JointPathSample, rows) -> JointPathSample:
    return JointPathSample(*(getattr(sample, f)[rows] for f in _FIELDS))


def _concat(samples) -> JointPathSample:
    return JointPathSample(*(np.concatenate([getattr(x, f) for x in samples]) for f in _FIELDS))


def _taylor(sample: JointPathSample, i, h: np.ndarray) -> np.ndarray:
    """Third-order Taylor step of rows ``i`` of ``sample`` by ``h`` (M,)."""
    h = h[:, None]
    return sample.q_rad[i] + h * (
        sample.dq_rad_m[i] + h / 2 * (sample.d2q_rad_m2[i] + h / 3 * sample.d3q_rad_m3[i])
    )


def _check_singular(sample: JointPathSample, tol: float) -> None:
    bad = ~(sample.min_singular_value >= tol)
    if np.any(bad):
        i = int(np.argmax(bad))
        raise SingularPathError(
            f"the path is singular at s = {sample.s_m[i]:.6g} m: smallest singular value of "
            f"the Jacobian {sample.min_singular_value[i]:.3g} < singular_tol = {tol:g} "
            f"(q = {np.round(sample.q_rad[i], 4).tolist()} rad)",
            sample.s_m[i],
        )


def _check_limits(robot, sample: JointPathSample) -> None:
    lower, upper = robot.limits.position[:, 0], robot.limits.position[:, 1]
    q = sample.q_rad
    outside = (q < lower - _LIMIT_TOL) | (q > upper + _LIMIT_TOL)
    if np.any(outside):
        i, j = np.argwhere(outside)[0]
        raise JointLimitPathError(
            f"joint J{j + 1} leaves its position limits at s = {sample.s_m[i]:.6g} m: "
            f"q = {np.degrees(q[i, j]):.6g} deg not in [{np.degrees(lower[j]):.6g}, "
            f"{np.degrees(upper[j]):.6g}] deg",
            sample.s_m[i],
        )


def _unreachable_or_singular(robot, path, s_rest, rotation, s_fail, detail):
    """PathUnreachableError at the first pose of ``s_rest`` out of reach, else singular."""
    T = _poses(path, s_rest, rotation, "right")
    reach = np.asarray(robot.ik(T), dtype=float)
    missing = np.flatnonzero(np.isnan(reach).all(axis=(1, 2)))
    if missing.size:
        s_out = s_rest[missing[0]]
        raise PathUnreachableError(
            f"the path leaves the workspace at s = {s_out:.6g} m (no IK solution of its pose "
            f"{np.round(T[missing[0], :3, 3], 6).tolist()} m); {detail}",
            s_out,
        )
    raise SingularPathError(f"the IK branch is lost at s = {s_fail:.6g} m: {detail}", s_fail)


def _grid(path, step_m: float) -> np.ndarray:
    b = np.asarray(path.boundaries_m if hasattr(path, "boundaries_m") else [0, path.length_m])
    parts = [
        np.linspace(b0, b1, max(int(np.ceil((b1 - b0) / step_m)), 1) + 1)[:-1]
        for b0, b1 in itertools.pairwise(b)
    ]
    return np.concatenate([*parts, b[-1:]])


# --- the factory ---------------------------------------------------------------------------


def joint_path(
    robot,
    path,
    q_start,
    *,
    step_m: float = 5e-3,
    singular_tol: float = 1e-3,
    start_tolerance_rad: float = 1e-6,
    rotation=None,
) -> JointPath:
    """Follow a pose path in joint space on the IK branch of ``q_start`` (module docstring).

    Parameters
    ----------
    robot
        A 6-joint robot with ``fk``, ``jacobian``, ``ik``, ``limits``, ``n_joints``
        (any ``kinematics.Robot``: closed-form or numerical IK).
    path
        A path of one parameter ``s`` in [0, ``length_m``] with ``derivative(s, k,
        side)`` (k = 0…3, (M, 3), m) and, when ``path.has_orientation``, ``rotation(s,
        side)`` and ``angular(s, k, side)`` (world frame, rad/m^k), e.g.
        :func:`planning.smooth_corners`; ``boundaries_m`` (piece boundaries) if present
        are grid points.
    q_start : array_like, shape (n,)
        An IK solution of the start pose, rad: selects the branch.
    step_m : float
        Largest grid step, m.
    singular_tol : float
        Smallest accepted singular value of the 6×6 geometric Jacobian.
    start_tolerance_rad : float
        Largest distance (rad, Euclidean) of ``q_start`` from an IK solution of the start pose.
    rotation : array_like (3, 3), optional
        Constant tool orientation for a path without orientations; default the
        orientation of ``fk(q_start)``.

    Returns
    -------
    JointPath

    Raises
    ------
    PathUnreachableError, SingularPathError, JointLimitPathError, JointPathError
        Naming ``s`` (and the joint and value for a limit; the distance for ``q_start``).
    ValueError
        Bad arguments (names the value).
    """
    n = int(robot.n_joints)
    if n != 6:
        raise ValueError(f"joint_path needs a 6-joint robot (J square), {robot.name} has {n}")
    q_start = np.asarray(q_start, dtype=float)
    if q_start.shape != (n,) or not np.all(np.isfinite(q_start)):
        raise ValueError(f"q_start must be {n} finite joint angles (rad), got {q_start!r}")
    for name, value in (
        ("step_m", step_m),
        ("singular_tol", singular_tol),
        ("start_tolerance_rad", start_tolerance_rad),
    ):
        real = isinstance(value, (int, float, np.integer, np.floating))
        if not real or isinstance(value, (bool, np.bool_)):  # text, None, complex
            raise TypeError(f"{name} must be a real number, got {value!r}")
        if not (np.isfinite(value) and value > 0):
            raise ValueError(f"{name} must be finite and > 0, got {value!r}")
    missing = [a for a in ("length_m", "derivative") if not hasattr(path, a)]
    if missing:
        raise ValueError(
            f"path must be a path of s (e.g. planning.smooth_corners) with length_m and "
            f"derivative(s, order, side); {type(path).__name__} lacks {', '.join(missing)}"
        )
    if _has_orientation(path):
        if rotation is not None:
            raise ValueError("rotation is only for paths without orientations; this path has them")
        fixed = None
    else:
        fixed = np.asarray(robot.fk(q_start)[:3, :3] if rotation is None else rotation, float)
        if fixed.shape != (3, 3) or not np.allclose(fixed @ fixed.T, np.eye(3), atol=1e-9):
            raise ValueError(f"rotation must be a rotation matrix (3, 3), got {rotation!r}")
        fixed.setflags(write=False)

    s = _grid(path, float(step_m))
    T = _poses(path, s, fixed, "right")
    q0 = _start_configuration(robot, T[0], q_start, float(start_tolerance_rad))
    grid, error = _march(robot, path, s, T, fixed, q0, float(singular_tol))
    _check_between(robot, path, grid, fixed, float(singular_tol))
    _check_limits_between(robot, path, grid, fixed)
    for name in _FIELDS:
        getattr(grid, name).setflags(write=False)
    return JointPath(robot, path, grid, fixed, float(singular_tol), error)


def _march(robot, path, s, T, fixed, q0, singular_tol):
    """Predictor-corrector along the grid, in blocks of up to ``_BLOCK`` points.

    A block is predicted from the last accepted point (Taylor), corrected by one
    vectorised Newton solve, and accepted up to its first point that did not converge or
    is not the Taylor continuation of its predecessor (within
    :data:`MAX_CORRECTION_RAD`); the rest is retried from there, one point at a time
    until blocks succeed again. A single step that fails is diagnosed (out of reach or
    singular). Returns the grid sample and the largest pose error.
    """
    last = _derivatives(robot, path, s[:1], q0[None], fixed, "right")
    _check_singular(last, singular_tol)
    _check_limits(robot, last)
    accepted, worst, k, block = [last], 0.0, 1, _BLOCK
    while k < s.size:
        idx = np.arange(k, min(k + block, s.size))
        guess = _taylor(last, np.zeros(idx.size, dtype=int), s[idx] - s[k - 1])
        q, error = _newton(robot, guess, T[idx])
        point = _derivatives(robot, path, s[idx], q, fixed, "right")
        pred = _taylor(_concat([last, point]), np.arange(idx.size), s[idx] - s[idx - 1])
        jump = np.abs(q - pred).max(axis=1)
        ok = (error <= 1e3 * POSE_TOL) & (jump <= MAX_CORRECTION_RAD)
        n_ok = idx.size if ok.all() else int(np.argmin(ok))
        if n_ok == 0:
            if block > 1:
                block = 1
                continue
            detail = (
                f"Newton from the Taylor predictor ended {error[0]:.3g} from the pose, "
                f"{jump[0]:.3g} rad off the branch's continuation (step {s[k] - s[k - 1]:.3g} m)"
            )
            _unreachable_or_singular(robot, path, s[k : k + _LOOKAHEAD], fixed, s[k], detail)
        good = _rows(point, slice(0, n_ok))
        singular = ~(good.min_singular_value >= singular_tol)
        if singular.any():
            j = int(np.argmax(singular))
            try:
                _check_singular(good, singular_tol)
            except SingularPathError as exc:
                _unreachable_or_singular(
                    robot, path, s[k + j : k + j + _LOOKAHEAD], fixed, s[k + j], str(exc)
                )
        _check_limits(robot, good)
        accepted.append(good)
        worst = max(worst, float(error[:n_ok].max()))
        last = _rows(good, slice(n_ok - 1, n_ok))
        k += n_ok
        block = min(2 * block, _BLOCK) if n_ok == idx.size else max(n_ok, 1)
    return _concat(accepted), worst


def _check_between(robot, path, grid: JointPathSample, fixed, singular_tol: float) -> None:
    """Raise SingularPathError if σ_min(J(q(s))) dips below ``singular_tol`` between grid points.

    Singular values are 1-Lipschitz in the spectral norm (Weyl), so on
    :math:`[s_i, s_{i+1}]`, :math:`\\sigma(s) \\ge (\\sigma_i + \\sigma_{i+1} - L h)/2`
    with :math:`L` a bound of :math:`\\|J'\\|_2`, estimated as twice its larger grid value.
    Only intervals where this bound is below the tolerance are searched (bounded Brent
    minimisation of σ_min, the IK solved by Newton from the grid's Taylor step).
    """
    from scipy.optimize import minimize_scalar

    _, J1 = jacobian_rates(robot, grid.q_rad, grid.dq_rad_m)
    rate = np.linalg.norm(J1, 2, axis=(1, 2))
    sigma, h = grid.min_singular_value, np.diff(grid.s_m)
    bound = 0.5 * (sigma[:-1] + sigma[1:] - 2.0 * np.maximum(rate[:-1], rate[1:]) * h)
    for i in np.flatnonzero(bound < singular_tol):

        def smallest(x, i=i):
            s = np.array([x])
            T = _poses(path, s, fixed, "right")
            q, _ = _newton(robot, _taylor(grid, [i], s - grid.s_m[i]), T)
            return float(np.linalg.svd(robot.jacobian(q), compute_uv=False)[0, -1])

        best = minimize_scalar(
            smallest,
            bounds=(grid.s_m[i], grid.s_m[i + 1]),
            method="bounded",
            options={"xatol": 1e-9},
        )
        if best.fun < singular_tol:
            raise SingularPathError(
                f"the path crosses a singularity at s = {best.x:.9g} m between grid points "
                f"{grid.s_m[i]:.6g} and {grid.s_m[i + 1]:.6g} m: smallest singular value of "
                f"the Jacobian {best.fun:.3g} < singular_tol = {singular_tol:g}",
                best.x,
            )


def _check_limits_between(robot, path, grid: JointPathSample, fixed) -> None:
    """Check each joint's extremum between grid points (where q'_j changes sign).

    The extremum is located by a Newton step on q'_j from the nearer grid point,
    :math:`s^* = s_i - q'_j / q''_j` (error O(h²) in s, so O(h⁴) in the value), and
    q there is solved exactly (Newton IK from the grid's Taylor step), then checked
    against the position limits like a grid point.
    """
    d1, d2 = grid.dq_rad_m, grid.d2q_rad_m2
    i, j = np.nonzero(np.sign(d1[:-1]) * np.sign(d1[1:]) < 0)
    if i.size == 0:
        return
    with np.errstate(divide="ignore", invalid="ignore"):
        near = np.where(np.abs(d1[i, j]) <= np.abs(d1[i + 1, j]), i, i + 1)
        s_star = grid.s_m[near] - d1[near, j] / d2[near, j]
    s_star = np.clip(np.nan_to_num(s_star, nan=0.0), grid.s_m[i], grid.s_m[i + 1])
    T = _poses(path, s_star, fixed, "right")
    q, _ = _newton(robot, _taylor(grid, i, s_star - grid.s_m[i]), T)
    _check_limits(robot, JointPathSample(s_star, q, q, q, q, np.ones(s_star.size)))


# --- timing along the path: the chain rule -------------------------------------------------


@dataclass(frozen=True)
class JointMotion:
    """Joint motion of a joint path timed by a speed profile s(t), at times ``time_s`` (M,).

    Attributes
    ----------
    time_s, s_m : ndarray (M,)
    q_rad, qd_rad_s, qdd_rad_s2, qddd_rad_s3 : ndarray (M, n)
    """

    time_s: np.ndarray
    s_m: np.ndarray
    q_rad: np.ndarray
    qd_rad_s: np.ndarray
    qdd_rad_s2: np.ndarray
    qddd_rad_s3: np.ndarray

    def limit_ratios(self, limits) -> dict[str, np.ndarray]:
        """max over the samples of |q̇_j|/v_j, |q̈_j|/a_j, |q⃛_j|/j_j per joint, (n,) each.

        ``limits`` has ``velocity``, ``acceleration``, ``jerk`` (n,) (e.g. ``robot.limits``).
        """
        pairs = (
            ("velocity", self.qd_rad_s, limits.velocity),
            ("acceleration", self.qdd_rad_s2, limits.acceleration),
            ("jerk", self.qddd_rad_s3, limits.jerk),
        )
        return {name: np.abs(x).max(axis=0) / np.asarray(lim, float) for name, x, lim in pairs}


def joint_motion(joints: JointPath, time_s, s, s_dot, s_ddot, s_dddot, side="right") -> JointMotion:
    """Joint velocity, acceleration and jerk along the path by the chain rule.

    .. math::

        \\dot q = q' \\dot s, \\quad
        \\ddot q = q'' \\dot s^2 + q' \\ddot s, \\quad
        \\dddot q = q''' \\dot s^3 + 3 q'' \\dot s \\ddot s + q' \\dddot s

    Parameters
    ----------
    joints : JointPath
    time_s, s, s_dot, s_ddot, s_dddot : array_like, shape (M,)
        Sample times (s) and the path parameter with its time derivatives (m, m/s,
        m/s², m/s³) there.
    side : {"right", "left"}
        Which piece's derivatives at a piece boundary.
    """
    arrays = [
        np.atleast_1d(np.asarray(x, dtype=float)) for x in (time_s, s, s_dot, s_ddot, s_dddot)
    ]
    names = ("time_s", "s", "s_dot", "s_ddot", "s_dddot")
    for name, x in zip(names, arrays, strict=True):
        if x.shape != arrays[1].shape or x.ndim != 1 or not np.all(np.isfinite(x)):
            raise ValueError(f"{name} must be a finite 1-D array shaped like s {arrays[1].shape}")
    t, s, v, a, j = arrays
    return chain_rule(joints.evaluate(s, side), t, v, a, j)


def chain_rule(sample: JointPathSample, time_s, s_dot, s_ddot, s_dddot) -> JointMotion:
    """:func:`joint_motion` from q and its s-derivatives already evaluated (``sample``)
    and ṡ, s̈, s⃛ (M,) at the same samples (no IK solve)."""
    v_, a_, j_ = (np.asarray(x, dtype=float)[:, None] for x in (s_dot, s_ddot, s_dddot))
    g = (sample.q_rad, sample.dq_rad_m, sample.d2q_rad_m2, sample.d3q_rad_m3)
    qd, qdd, qddd = (chain_rule_order(g, k, v_, a_, j_) for k in (1, 2, 3))
    return JointMotion(time_s=np.asarray(time_s, dtype=float), s_m=sample.s_m,
                       q_rad=sample.q_rad, qd_rad_s=qd, qdd_rad_s2=qdd,
                       qddd_rad_s3=qddd)  # fmt: skip


def chain_rule_order(g, order: int, v, a, j=None) -> np.ndarray:
    """d^order q / dt^order (order 0…3) by the chain rule of :func:`joint_motion` from q's
    s-derivatives ``g[k]`` (indexable by k = 0…order, (M, n) each) and ṡ, s̈, s⃛ as
    columns (M, 1); only the ``g[k]`` the order needs are read (no s⃛ below order 3)."""
    if order == 0:
        return g[0]
    if order == 1:
        return g[1] * v
    if order == 2:
        return g[2] * v**2 + g[1] * a
    return g[3] * v**3 + 3 * g[2] * v * a + g[1] * j


def dense_joint_check(
    joints: JointPath, profile, duration_s: float, period_s: float = 2e-3
) -> JointMotion:
    """:func:`joint_motion` sampled every ``period_s`` (default 2 ms) over [0, duration_s].

    ``profile(t, order)`` must return :math:`d^k s/dt^k` at times ``t`` (M,) for order
    0…3 (m/s^k), vectorised, with s in [0, ``joints.length_m``]. The end time is always
    a sample. Use :meth:`JointMotion.limit_ratios` for the worst ratio per joint.
    """
    duration_s, period_s = float(duration_s), float(period_s)
    if not (np.isfinite(duration_s) and duration_s > 0):
        raise ValueError(f"duration_s must be finite and > 0, got {duration_s!r}")
    if not (np.isfinite(period_s) and period_s > 0):
        raise ValueError(f"period_s must be finite and > 0, got {period_s!r}")
    t = np.append(np.arange(0.0, duration_s, period_s), duration_s)
    return joint_motion(joints, t, *(profile(t, k) for k in range(4)))
