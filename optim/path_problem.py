"""Time–energy optimal motion along a fixed path: the speed profile on an s-grid.

The path is fixed (a :class:`planning.JointPath`: q(s), q', q'', q''' exact on one IK
branch); what is optimised is the time law s(t). Its family is the constant-jerk
law of :class:`planning.TimeLaw` (Constantinescu & Croft 2000): knots at fixed path
parameters :math:`s_0 = 0 < s_1 < \\dots < s_N = L`, decision variables the path speed
:math:`v_k = \\dot s` and acceleration :math:`a_k = \\ddot s` at every knot and, per
piece, the duration :math:`h_k` and the path jerk :math:`j_k = \\dddot s`, tied by the
exact kinematics of a cubic

.. math::

    s_{k+1} - s_k = v_k h_k + a_k h_k^2/2 + j_k h_k^3/6, \\quad
    v_{k+1} = v_k + a_k h_k + j_k h_k^2/2, \\quad a_{k+1} = a_k + j_k h_k,

with :math:`v_0 = a_0 = v_N = a_N = 0` (rest, zero acceleration at both ends) and
:math:`\\dot s \\ge 0` at each piece's middle. At every knot the joint rates follow by
the chain rule from the exact q', q'', q''' there (Verscheure et al. 2009: velocity
and acceleration are linear in (ṡ², s̈) at fixed s, torque
:math:`\\tau = m(s)\\ddot s + c(s)\\dot s^2 + g(s)` + friction, here the robot's own
:meth:`kinematics.Robot.rne_casadi`):

* velocity :math:`|q'_j v_k| \\le \\dot q_{j,\\max}`,
* acceleration :math:`|q''_j v_k^2 + q'_j a_k| \\le \\ddot q_{j,\\max}`,
* jerk (``jerk_limits``; Debrouwere et al. 2013) :math:`|q'''_j v_k^3 + 3 q''_j v_k a_k
  + q'_j j| \\le \\dddot q_{j,\\max}` for the jerk of both pieces that meet at the knot
  (q''' of each side at a piece boundary of the path),
* torque :math:`|\\tau_j| \\le \\tau_{j,\\max}` (on by default when the robot has torque
  limits), and the tool speed :math:`|p'(s_k)|\\, v_k \\le v_{tool}` when given.

Between the knots
-----------------
The rows hold at the knots. Every result is then checked independently of the NLP
(:meth:`PathProblem.check`): the joint motion of the returned trajectory by the chain
rule every ``check_period_s`` (0.5 ms) plus both sides of every knot, torque by
:func:`kinematics.dynamics.rne` at the same samples (and the dense, maxima-refined
torque of :func:`kinematics.energy_metrics_and_values`), the tool speed likewise.
Where a limit is exceeded by more than 1e-6 relative, the rows of that limit at the
two knots of the piece are tightened by the ratio found (NLP bounds, nothing rebuilt)
and the problem is re-solved warm, up to ``refinement_rounds`` times; a trajectory
that still violates is a failed :class:`optim.Solution` (``Limit_Violation``) that
says which limit and by how much.

Objective
---------
:math:`w\\,T/T_{ref} + (1 - w)\\,E/E_{ref}` with :math:`T = \\sum h_k` and
:math:`E = \\int e_m(q, \\dot q, \\tau)\\,dt` of the energy model's integrand
(:class:`optim.EnergyObjective`), by the trapezoidal rule over the knots in time;
the Solution's energies are the exact ones (:func:`kinematics.energy_values`).
:meth:`PathProblem.solve_min_time` is lexicographic: the fastest, then the least
energy with :math:`T \\le T_{min}(1 + 10^{-9})`.
"""

from __future__ import annotations

import logging
import time
from dataclasses import replace

import casadi as ca
import numpy as np

from kinematics.energy_models import energy_metrics_and_values
from planning import JointPath, TimedJointPath, TimeLaw, joint_path

from ._lexicographic import TIME_SLACK
from ._path_check import (
    dense_ratios,
    fine_samples,
    finite_positive,
    knot_grid,
    sample_rows,
    tighten_used,
    tightening,
)
from ._verify import LIMIT_TOLERANCE, _energy_value_dict, failed
from .objective import objective_part
from .options import DEFAULT_IPOPT_OPTIONS, ProblemOptions
from .pareto import nearest_anchor
from .solution import Solution

__all__ = ["PathProblem"]

_log = logging.getLogger("optim.path_problem")

#: With ``jerk_limits=False`` the path jerk |s⃛| of a piece is still bounded, by this factor
#: times the path jerk the joint jerk limits allow at rest at its knots (min_j J_j/|q'_j|):
#: without a bound IPOPT found the cubic's equations infeasible (the seam, 78 pieces).
JERK_OFF_FACTOR = 30.0
_T_CAP_NONE = 1e6
# a cold start that IPOPT ends as infeasible is retried from these slower guesses (the
# 12-point contour, 100 knots, jerk on: infeasible from the first, solved from the second)
_COLD_SLOWDOWNS = (4.0, 16.0)
_STRUCTURAL = (
    "eq_s",
    "eq_v",
    "eq_a",
    "monotone",
    "total_time",
)  # rows that are no limit  # s: no time cap
_MAX_PIECE_S = 100.0
# IPOPT on the s-grid: the monotone barrier from a small μ took 31 iterations, 1.4 s
# (adaptive: 64, 4.2 s) for the 5-corner seam's cold minimum time (78 pieces, jerk on)
_PATH_IPOPT_OPTIONS = {"ipopt.mu_strategy": "monotone", "ipopt.mu_init": 1e-3}


class PathProblem:
    """Time–energy optimal motion along a fixed path (module docstring).

    Parameters
    ----------
    robot : kinematics.Robot
        With limits (velocity, acceleration, jerk; torque optional) and dynamics.
    path : planning.JointPath or a pose path
        A joint path, or a pose path (e.g. :func:`planning.smooth_corners`) followed on
        the IK branch of ``q_start`` (:func:`planning.joint_path`).
    q_start : array_like (n,), optional
        Start configuration, rad (required with a pose path; checked against a joint
        path's start when given).
    jerk_limits : bool
        Impose the robot's jerk limits. Off, the jerk is still reported
        (``peak_jerk_ratio``, hence ``worst_limit_ratio``) but not enforced nor required
        for ``success``, as torque with ``torque_limits=False``; the path jerk is then
        bounded by :data:`JERK_OFF_FACTOR` for the NLP's sake.
    torque_limits : bool, optional
        Impose the torque limits; None: whenever the robot has them.
    tool_speed_m_s : float, optional
        Largest tool speed |ṗ|, m/s.
    energy : str
        Energy model (:mod:`kinematics.energy_models`).
    grid_points : int
        Knots placed by the local joint-limit time (more are added at the path's piece
        boundaries and near both ends).
    options : optim.ProblemOptions, optional
        ``friction`` and ``ipopt_options`` are used.
    check_period_s : float
        Period of the independent dense check, s.
    refinement_rounds : int
        Re-solves with tightened rows at most, per solve.
    """

    def __init__(
        self,
        robot,
        path,
        *,
        q_start=None,
        jerk_limits: bool = True,
        torque_limits: bool | None = None,
        tool_speed_m_s: float | None = None,
        energy: str = "torque_squared",
        grid_points: int = 120,
        options: ProblemOptions | None = None,
        check_period_s: float = 5e-4,
        refinement_rounds: int = 8,
    ) -> None:
        start = None if q_start is None else np.asarray(q_start, dtype=float)
        if start is not None and (
            start.shape != (robot.n_joints,) or not np.all(np.isfinite(start))
        ):
            raise ValueError(f"q_start must be {robot.n_joints} finite joint angles (rad), "
                             f"got {q_start!r}")  # fmt: skip
        if isinstance(path, JointPath):
            if start is not None and np.max(np.abs(path.grid.q_rad[0] - start)) > 1e-6:
                raise ValueError("q_start is not the start of the joint path (another IK branch?): "
                                 f"{np.round(start, 6)} vs {np.round(path.grid.q_rad[0], 6)} "
                                 "rad")  # fmt: skip
            joints = path
        else:
            if start is None:
                raise ValueError(
                    "q_start is required to follow a pose path (it picks the IK branch)"
                )
            joints = joint_path(robot, path, start)
        if (
            not isinstance(grid_points, (int, np.integer))
            or isinstance(grid_points, bool)
            or not 8 <= grid_points <= 5000
        ):
            raise ValueError(f"grid_points must be an int in [8, 5000], got {grid_points!r}")
        for name, flag in (("jerk_limits", jerk_limits),):
            if not isinstance(flag, (bool, np.bool_)):
                raise TypeError(f"{name} must be True or False, got {flag!r}")
        if torque_limits is not None and not isinstance(torque_limits, (bool, np.bool_)):
            raise TypeError(f"torque_limits must be True, False or None, got {torque_limits!r}")
        limits = robot.limits
        if torque_limits is None:
            torque_limits = limits.torque is not None
        if torque_limits and limits.torque is None:
            raise ValueError("torque_limits=True but the robot has no torque limits")
        for name in ("velocity", "acceleration", "jerk"):
            values = np.asarray(getattr(limits, name), float)
            if not (np.all(np.isfinite(values)) and np.all(values > 0)):
                raise ValueError(f"robot {name} limits must be finite and > 0, got {values}")
        self.tool_speed_m_s = (
            None if tool_speed_m_s is None else finite_positive(tool_speed_m_s, "tool_speed_m_s")
        )
        self.check_period_s = finite_positive(check_period_s, "check_period_s")
        self.robot, self.joints, self.limits = robot, joints, limits
        self.jerk_limits, self.torque_limits = bool(jerk_limits), bool(torque_limits)
        self.options = ProblemOptions() if options is None else options
        self.energy_objective = objective_part(robot, energy)
        self.energy_model = self.energy_objective.model
        #: the models whose exact values a Solution reports (``Solution.energy_values``):
        #: torque squared and the one minimised (every supported model costs ~10x more
        #: trajectory samples, the electrical ones' power roots: 150 000 on the seam)
        self.energy_models = tuple(dict.fromkeys(("torque_squared", self.energy_model)))
        self.refinement_rounds = int(refinement_rounds)
        self.dof = robot.n_joints
        self.knots_m = knot_grid(joints, limits, int(grid_points))
        self.n_segments = self.knots_m.size - 1
        self.family_name = "path_time_law"
        self.lower_bound_s = float("nan")
        self._right = joints.evaluate(self.knots_m, "right")
        self._left = joints.evaluate(self.knots_m, "left")
        self._check_static()
        self._fine = fine_samples(joints, limits, self.knots_m, self.check_period_s,
                                  self.tool_speed_m_s)  # fmt: skip
        # the same joint path, its Taylor start points the fine samples: IK at any s
        # converges in one or two Newton steps (the values are those of joint_path)
        self._dense_joints = replace(joints, grid=self._fine)
        self._optima = None
        self._solver = None
        self._references = None
        self._x_init = self._initial_guess()

    # --- construction -------------------------------------------------------------

    def _check_static(self) -> None:
        """Raise when no motion along the path can hold the limits (gravity torque)."""
        if not self.torque_limits:
            return
        g = self.robot.rne(self._right.q_rad, 0 * self._right.q_rad, 0 * self._right.q_rad,
                           friction=False)  # fmt: skip
        ratio = np.abs(g) / self.limits.torque
        if np.max(ratio) >= 1.0:
            k, j = np.unravel_index(np.argmax(ratio), ratio.shape)
            raise ValueError(f"the gravity torque of joint {j + 1} at s = {self.knots_m[k]:.4g} m "
                             f"is {ratio[k, j]:.3g}× its limit: no motion along the path "
                             "holds it")  # fmt: skip

    @property
    def _n(self) -> int:
        return self.knots_m.size

    def _split(self, x):
        n = self._n
        return x[:n], x[n : 2 * n], x[2 * n : 3 * n - 1], x[3 * n - 1 :]

    def _rates(self, v, a, j, sample):
        """Joint velocity, acceleration and (with the piece jerk j) jerk rows at knots."""
        dq, d2q, d3q = (ca.DM(sample.derivative(k)) for k in (1, 2, 3))
        v, a = ca.repmat(v, 1, self.dof), ca.repmat(a, 1, self.dof)
        qd = dq * v
        qdd = d2q * v * v + dq * a
        qddd = None if j is None else d3q * v**3 + 3 * d2q * v * a + dq * ca.repmat(j, 1, self.dof)
        return qd, qdd, qddd

    def _build(self) -> None:
        n = self._n
        x = ca.SX.sym("x", 4 * n - 2)
        v, a, h, j = self._split(x)
        ds = np.diff(self.knots_m)
        rows, kinds = [], []

        def add(expr, kind):
            rows.append(ca.vec(expr))
            kinds.append((kind, expr.numel()))

        v0, a0, v1, a1 = v[:-1], a[:-1], v[1:], a[1:]
        add((v0 * h + a0 * h**2 / 2 + j * h**3 / 6 - ds) / ds, "eq_s")
        add(v0 + a0 * h + j * h**2 / 2 - v1, "eq_v")
        add(a0 + j * h - a1, "eq_a")
        add(v0 + a0 * h / 2 + j * h**2 / 8, "monotone")
        qd, qdd, _ = self._rates(v, a, None, self._right)
        lim = self.limits
        add(qd @ ca.DM(np.diag(1 / lim.velocity)), "velocity")
        add(qdd @ ca.DM(np.diag(1 / lim.acceleration)), "acceleration")
        if self.jerk_limits:
            # piece k's jerk at its start knot (right side) and its end knot (left side)
            _, _, start = self._rates(v0, a0, j, sample_rows(self._right, slice(0, -1)))
            _, _, end = self._rates(v1, a1, j, sample_rows(self._left, slice(1, None)))
            add(ca.vertcat(start, end) @ ca.DM(np.diag(1 / lim.jerk)), "jerk")
        rne = self.robot.rne_casadi(friction=self.options.friction)
        q = ca.DM(self._right.q_rad.T)
        # one inlined call per knot: q is a number there, so the SX graph folds to
        # τ = m(s) s̈ + c(s) ṡ² + g(s) + friction (Verscheure et al. 2009)
        tau = ca.horzcat(*(rne(q[:, k], qd[k, :].T, qdd[k, :].T) for k in range(n)))  # dof × n
        if self.torque_limits:
            add((ca.DM(np.diag(1 / lim.torque)) @ tau).T, "torque")
        if self.tool_speed_m_s is not None:
            speed = np.linalg.norm(self.joints.path.derivative(self.knots_m, 1), axis=1)
            add(v * ca.DM(speed / self.tool_speed_m_s), "tool_speed")
        total = ca.sum1(h)
        add(total, "total_time")
        e = ca.horzcat(
            *(self.energy_objective.function(q[:, k], qd[k, :].T, tau[:, k]) for k in range(n))
        )  # 1 × n, the model's integrand per knot
        energy = ca.sum1(h * (e[:-1].T + e[1:].T) / 2)
        p = ca.SX.sym("p", 3)  # w, T_ref, E_ref
        f = p[0] * total / p[1] + (1 - p[0]) * energy / p[2]
        g = ca.vertcat(*rows)
        self._kinds = kinds
        self._eval = ca.Function("path_eval", [x], [total, energy])
        opts = {
            **DEFAULT_IPOPT_OPTIONS,
            **_PATH_IPOPT_OPTIONS,
            **(self.options.ipopt_options or {}),
        }
        self._solver = ca.nlpsol("path", "ipopt", {"x": x, "f": f, "g": g, "p": p}, opts)
        lbx = np.concatenate(
            [np.zeros(n), np.full(n, -np.inf), np.full(n - 1, 1e-7), np.full(n - 1, -np.inf)]
        )
        ubx = np.concatenate(
            [
                np.full(n, np.inf),
                np.full(n, np.inf),
                np.full(n - 1, _MAX_PIECE_S),
                np.full(n - 1, np.inf),
            ]
        )
        if (
            not self.jerk_limits
        ):  # keep the NLP scaled: |s⃛| ≤ factor × what the jerk limits allow at rest
            j_rest = np.min(
                self.limits.jerk / np.maximum(np.abs(self._right.dq_rad_m), 1e-12), axis=1
            )
            j_cap = JERK_OFF_FACTOR * np.minimum(j_rest[:-1], j_rest[1:])
            lbx[3 * n - 1 :], ubx[3 * n - 1 :] = -j_cap, j_cap
        for i in (0, n - 1):  # at rest, zero acceleration
            lbx[i] = ubx[i] = 0.0
            lbx[n + i] = ubx[n + i] = 0.0
        self._lbx, self._ubx = lbx, ubx

    def _bounds(self, cap: float, tighten: dict) -> tuple[np.ndarray, np.ndarray]:
        """lbg, ubg: equalities 0, monotone ≥ 0, limit rows in [-f, f] (f the tightening
        factor per knot, or per jerk row), the time row ≤ cap."""
        lo, hi = [], []
        for kind, size in self._kinds:
            if kind.startswith("eq"):
                lo.append(np.zeros(size)), hi.append(np.zeros(size))
            elif kind == "monotone":
                lo.append(np.zeros(size)), hi.append(np.full(size, np.inf))
            elif kind == "total_time":
                lo.append(np.zeros(1)), hi.append(np.array([cap]))
            else:
                factor = tighten[kind]
                cols = size // factor.size
                f = np.tile(factor, cols)
                lo.append(-f) if kind != "tool_speed" else lo.append(np.full(size, -np.inf))
                hi.append(f)
        return np.concatenate(lo), np.concatenate(hi)

    def _initial_guess(self, slowdown: float = 1.0) -> np.ndarray:
        """A slow septic-smoothstep law (zero ṡ, s̈, s⃛ at the ends) scaled within the limits."""
        L, s = self.joints.length_m, self.knots_m
        u = np.linspace(0.0, 1.0, 20001)
        sigma = u**4 * (35 - 84 * u + 70 * u**2 - 20 * u**3)
        d1 = 140 * u**3 * (1 - u) ** 3
        d2 = 420 * u**2 * (1 - u) ** 2 * (1 - 2 * u)
        d3 = 840 * u * (1 - u) * (1 - 5 * u + 5 * u**2)
        uk = np.interp(s / L, sigma, u)
        v1, a1, j1 = (L * np.interp(uk, u, d) for d in (d1, d2, d3))
        r = self._right
        lim = self.limits
        ratios = [
            np.max(np.abs(r.dq_rad_m * v1[:, None]) / lim.velocity),
            np.sqrt(np.max(np.abs(r.d2q_rad_m2 * v1[:, None] ** 2 + r.dq_rad_m * a1[:, None])
                           / lim.acceleration)),
            np.cbrt(np.max(np.abs(r.d3q_rad_m3 * v1[:, None] ** 3
                                  + 3 * r.d2q_rad_m2 * (v1 * a1)[:, None]
                                  + r.dq_rad_m * j1[:, None]) / lim.jerk)),
        ]  # fmt: skip
        if self.tool_speed_m_s is not None:
            ratios.append(np.max(v1) / self.tool_speed_m_s)
        T0 = 2.0 * slowdown * max(ratios)
        t = T0 * uk
        v, a = v1 / T0, a1 / T0**2
        h = np.diff(t)
        jerk = np.diff(a) / h
        return np.concatenate([v, a, h, jerk])

    # --- references -------------------------------------------------------------

    @property
    def references(self) -> tuple[float, float]:
        """(T_ref, E_ref): the minimum time and the minimum energy (single-objective optima)."""
        if self._references is None:
            fastest, cheapest = self.single_objective_optima()
            if not (fastest.success and cheapest.success):
                raise RuntimeError(f"references unavailable: {fastest.message}; {cheapest.message}")
            self._references = (fastest.total_time_s, cheapest.nlp_objective_energy)
        return self._references

    @property
    def _energy_scale(self) -> float:
        return max(float(self._eval(self._x_init)[1]), 1e-12)

    # --- solves --------------------------------------------------------------------

    def solve_min_time(self, *, warm_start=None, lexicographic: bool = True,
                       exact: bool = True) -> Solution:  # fmt: skip
        """The least-energy motion among the fastest: min T, then min E with
        T ≤ T_min (1 + :data:`optim._lexicographic.TIME_SLACK`) from the first stage's optimum
        (``lexicographic=False``: the first stage alone, whichever fastest motion IPOPT
        ends at, with exact energies unless ``exact=False``: NaN, a cheaper T_min)."""
        if not lexicographic:
            return self._solve(1.0, 1.0, 1.0, _T_CAP_NONE, warm_start, weight=1.0, exact=exact)
        fastest = self._solve(1.0, 1.0, 1.0, _T_CAP_NONE, warm_start, weight=1.0, exact=False)
        if not fastest.success:
            return fastest
        cap = fastest.total_time_s * (1.0 + TIME_SLACK)
        second = self._solve(0.0, 1.0, self._energy_scale, cap, fastest, weight=1.0,
                             t_cap_label=cap)  # fmt: skip
        if second.success and second.nlp_objective_energy <= fastest.nlp_objective_energy:
            return second
        # the first stage's optimum, now with its exact energies
        return self._solve(1.0, 1.0, 1.0, _T_CAP_NONE, fastest, weight=1.0)

    def solve_min_energy(self, max_time_s: float | None = None, *, warm_start=None) -> Solution:
        """Minimise E subject to T ≤ ``max_time_s`` (None: no cap)."""
        cap = _T_CAP_NONE if max_time_s is None else finite_positive(max_time_s, "max_time_s")
        if warm_start is None and max_time_s is not None:
            fastest, cheapest = self.single_objective_optima()
            if fastest.success and cheapest.success:
                span = max(cheapest.total_time_s - fastest.total_time_s, 0.0)
                fraction = (cap - fastest.total_time_s) / span if span > 0 else 1.0
                warm_start = nearest_anchor("epsilon", fraction, (fastest, cheapest))
        return self._solve(0.0, 1.0, self._energy_scale, cap, warm_start, max_time_s=max_time_s)

    def solve(self, weight: float, *, warm_start=None) -> Solution:
        """Minimise w·T/T_ref + (1 − w)·E/E_ref."""
        weight = float(weight)
        if not (np.isfinite(weight) and 0.0 <= weight <= 1.0):
            raise ValueError(f"weight must be in [0, 1], got {weight}")
        t_ref, e_ref = self.references
        if warm_start is None:
            warm_start = nearest_anchor("weighted", weight, self.single_objective_optima())
        return self._solve(weight, t_ref, e_ref, _T_CAP_NONE, warm_start, weight=weight)

    def single_objective_optima(self) -> tuple[Solution, Solution]:
        """(minimum-time, minimum-energy) solutions, cached: the ends of every front."""
        if self._optima is None:
            fastest = self.solve_min_time()
            cheapest = self._solve(0.0, 1.0, self._energy_scale, _T_CAP_NONE,
                                   fastest if fastest.success else None)  # fmt: skip
            self._optima = (fastest, cheapest)
        return self._optima

    def _start_point(self, warm_start) -> tuple[dict, dict]:
        """(IPOPT start, row tightening factors) of a warm start: a Solution of this
        problem or its ``warm_start`` dict (the primal-dual point and the factors it was
        solved with, ``tighten_<limit>``), else the initial guess and no tightening."""
        tighten = {k: np.ones(2 * (self._n - 1) if k == "jerk" else self._n)
                   for k, _ in self._kinds if k not in _STRUCTURAL}  # fmt: skip
        if isinstance(warm_start, Solution):
            warm_start = warm_start.warm_start
        if not isinstance(warm_start, dict):
            return {"x0": self._x_init}, tighten
        point = {k: v for k, v in warm_start.items() if not k.startswith("tighten_")}
        for k in tighten:
            tighten[k] = np.asarray(warm_start.get(f"tighten_{k}", tighten[k]), float)
        return point, tighten

    def _solve(self, w, t_ref, e_ref, cap, warm_start, *, weight=None, max_time_s=None,
               t_cap_label=None, exact=True) -> Solution:  # fmt: skip
        if self._solver is None:
            self._build()
        start = time.perf_counter()
        point, tighten = self._start_point(warm_start)
        cold = point.get("x0") is self._x_init
        retries = [{"x0": self._initial_guess(f)} for f in _COLD_SLOWDOWNS] if cold else []
        iterations = 0
        for _ in range(self.refinement_rounds + 1 + len(retries)):
            lbg, ubg = self._bounds(cap, tighten)
            result = self._solver(
                p=[w, t_ref, e_ref], lbx=self._lbx, ubx=self._ubx, lbg=lbg, ubg=ubg, **point
            )
            stats = self._solver.stats()
            iterations += int(stats.get("iter_count", 0))
            x = np.asarray(result["x"]).ravel()
            status = str(stats.get("return_status", "unknown"))
            converged = bool(stats.get("success", False)) and np.all(np.isfinite(x))
            point = {"x0": x, "lam_x0": np.asarray(result["lam_x"]).ravel(),
                     "lam_g0": np.asarray(result["lam_g"]).ravel()}  # fmt: skip
            _log.debug("round: %s, T = %.9g, iterations %d", status,
                       float(np.sum(self._split(x)[2])),
                       int(stats.get("iter_count", 0)))  # fmt: skip
            if not converged and retries and not np.any(tighten_used(tighten)):
                point = retries.pop(0)  # a cold start failed: from a slower guess
                continue
            if not converged or np.any(self._split(x)[2] <= 0):
                break
            dense = self.check(self.trajectory(x))
            worst = tightening(self.trajectory(x), dense, self._enforced())
            _log.debug("violations: %s", {k: float(1 / np.min(f)) for k, f in worst.items()})
            if not worst:
                break
            for kind, factor in worst.items():  # tighten the rows of the violating pieces
                tighten[kind] = tighten[kind] * factor
        point.update({f"tighten_{k}": f for k, f in tighten.items()})
        cap_label = cap if t_cap_label is None else t_cap_label
        return self._verified(x, converged, status, iterations, weight, max_time_s, cap_label,
                              start, point, exact)  # fmt: skip

    # --- the independent check ------------------------------------------------------

    def law(self, x) -> TimeLaw:
        v, a, h, j = self._split(np.asarray(x, float))
        return TimeLaw(np.concatenate([[0.0], np.cumsum(h)]), self.knots_m.copy(), v.copy(),
                       a.copy(), j.copy(), self.joints.length_m)  # fmt: skip

    def trajectory(self, x) -> TimedJointPath:
        return TimedJointPath(self._dense_joints, self.law(x))

    def check(self, trajectory: TimedJointPath) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Every limit's ratio at dense samples: {name: (times s (M,), ratios (M, n))};
        see :func:`optim._path_check.dense_ratios`."""
        return dense_ratios(
            trajectory, self._fine, self._left, self.knots_m, self.robot, self.limits,
            friction=self.options.friction, tool_speed_m_s=self.tool_speed_m_s,
            check_period_s=self.check_period_s, path=self.joints.path,
        )  # fmt: skip

    def _enforced(self) -> list[str]:
        names = ["velocity", "acceleration", "position"]
        if self.jerk_limits:
            names.append("jerk")
        if self.torque_limits:
            names.append("torque")
        if self.tool_speed_m_s is not None:
            names.append("tool_speed")
        return names

    def _verified(self, x, converged, status, iterations, weight, max_time_s, cap, start, warm,
                  exact=True):  # fmt: skip
        """The Solution of one NLP result, checked densely (:meth:`check`) and with the
        exact energies (:func:`kinematics.energy_metrics_and_values`; NaN unless ``exact``:
        the first stage of :meth:`solve_min_time` compares NLP energies only)."""
        nan = np.full(self.dof, np.nan)
        if not np.all(np.isfinite(x)) or np.any(self._split(x)[2] <= 0):
            return self._failed(status, "the solver returned no usable time law", weight,
                                max_time_s,
                                start, iterations)  # fmt: skip
        trajectory = self.trajectory(x)
        dense = self.check(trajectory)
        metrics, values = None, None
        if exact:
            metrics, values = energy_metrics_and_values(
                trajectory, self.robot, models=self.energy_models, friction=self.options.friction,
                torque_limits_Nm=None,  # the dense check holds the torque samples (rne, 0.5 ms)
            )  # fmt: skip
        peaks = {k: np.max(r, axis=0) for k, (_, r) in dense.items()}
        peaks.setdefault("torque", nan)
        total = float(trajectory.duration)
        cap_ratio = total / cap if cap < _T_CAP_NONE else float("nan")
        enforced = self._enforced()
        worst_name = max(enforced, key=lambda k: float(np.max(peaks[k])))
        worst = float(np.max(peaks[worst_name]))
        s_dot_min = -float(np.max(dense["s_dot"][1]))
        success = converged
        message = (f"converged; {'/'.join(enforced)} held at every "
                   f"{self.check_period_s * 1e3:g} ms "
                   f"sample and both sides of every knot (chain rule, rne)")  # fmt: skip
        if not converged:
            message = f"IPOPT did not converge ({status})"
        elif worst > 1.0 + LIMIT_TOLERANCE:
            success, status = False, "Limit_Violation"
            message = (f"independent dense check: peak/limit ratio {worst:.9f} > 1 ({worst_name}) "
                       f"after {self.refinement_rounds} refinement rounds")  # fmt: skip
        elif s_dot_min < -1e-9:
            success, status = False, "Limit_Violation"
            message = f"the path speed turns negative ({s_dot_min:.3g} m/s) inside a piece"
        elif np.isfinite(cap_ratio) and cap_ratio > 1.0 + LIMIT_TOLERANCE:
            success, status = False, "Limit_Violation"
            message = f"T = {total:.12g} s exceeds the time cap {cap:.12g} s"
        E_nlp = float(self._eval(x)[1])
        ratios = {k: peaks[k] for k in ("position", "velocity", "acceleration", "jerk")}
        if self.tool_speed_m_s is not None:
            ratios["tool_speed"] = peaks["tool_speed"]
        solution = Solution(
            success=success, status=status, message=message, weight=weight, max_time_s=max_time_s,
            durations_s=trajectory.durations.copy(), total_time_s=total,
            energy_N2m2s=float(metrics.torque_squared_N2m2s) if exact else np.nan,
            mechanical_work_J=float(metrics.mechanical_work_J) if exact else np.nan,
            peak_velocity_ratio=peaks["velocity"], peak_acceleration_ratio=peaks["acceleration"],
            peak_jerk_ratio=peaks["jerk"], peak_torque_ratio=peaks["torque"],
            peak_position_ratio=peaks["position"], iterations=iterations,
            solve_time_s=time.perf_counter() - start, trajectory=trajectory,
            warm_start=warm if converged else None, torque_limits_enforced=self.torque_limits,
            nlp_energy_N2m2s=E_nlp if self.energy_model == "torque_squared" else np.nan,
            family=self.family_name, lower_bound_s=np.nan, energy_model=self.energy_model,
            energy_values=_energy_value_dict(values) if exact else None, nlp_objective_energy=E_nlp,
            limit_ratios=ratios, time_cap_ratio=cap_ratio,
        )  # fmt: skip
        return solution

    def _failed(self, status, message, weight, max_time_s, start, iterations=0) -> Solution:
        """A failed Solution that says why (:func:`optim._verify.failed`)."""
        return failed(self, status, message, weight, max_time_s, start, iterations)
