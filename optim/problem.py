"""Time–energy optimal trajectories through waypoints: the NLP built from parts.

Problem
-------
Given joint waypoints q₀…qₙ, choose the segment durations h = (h₀…hₙ₋₁) of a
trajectory *family* (:mod:`optim.families`; by default the paper's 5-3-5 hybrid
spline, :class:`planning.HybridSpline535`: quintic first and last segment, cubic
non-uniform B-spline in between; ``"quintic"`` and ``"septic"`` also free the knot
rates) to solve

.. math::

    \\min_h\\; J(h) = w\\,\\frac{T(h)}{T_{ref}} + (1-w)\\,\\frac{E(h)}{E_{ref}},
    \\qquad T = \\sum_i h_i, \\quad E = \\int_0^T \\sum_j \\tau_j(t)^2\\,dt

subject to, for every joint *j* and every instant, the position limits
q_min,j ≤ qⱼ ≤ q_max,j and |q̇ⱼ| ≤ vⱼ, |q̈ⱼ| ≤ aⱼ, |q⃛ⱼ| ≤ jⱼ, optionally
|τⱼ| ≤ τⱼ,max, duration bounds and (ε-constraint variant) T ≤ T_max.

How the limits hold *everywhere*
--------------------------------
Each piece of the spline is a polynomial in local time. Its derivatives are
written in the Bernstein basis over ``hull_subdivisions`` equal sub-intervals (the
position over 2, see :mod:`optim.constraints`;
:func:`planning.bernstein_coefficients`); by the convex-hull property a
polynomial lies between its smallest and largest Bernstein coefficient, so
bounding the coefficients bounds the derivative at every instant. The bound is
slightly conservative (it tightens quadratically with the subdivisions); every
:class:`Solution` is re-checked independently with the exact extrema of the
polynomial pieces. Torque is not polynomial. Its bound (on by default whenever
the limits have torque values) is imposed at ``torque_nodes`` points per segment,
and every solution is checked densely (a 2 ms grid plus the quadrature nodes, every
local maximum of |τⱼ| refined between the samples, see
:func:`kinematics.energy.energy_metrics`). When that check finds |τⱼ| above its
limit between the nodes, a node is added at each violating maximum (up to
``torque_refinement_nodes`` extra nodes per segment, NLP parameters, so nothing is
rebuilt) and the NLP is re-solved from its own solution, until the check holds to
1 + 1e-6 or the extra nodes run out (then the solution fails and says so). Every
solve starts from no extra nodes: its result does not depend on earlier solves.

Normalisers
-----------
``T_ref`` and ``E_ref`` are the two single-objective optima: the minimum time
(w = 1) and the minimum energy (w = 0, within the duration bounds). With these,
w = 1 and w = 0 are the two ends of the front and the weights mean the same
across tasks (both terms are 1 at their own optimum). They are computed at the
first weighted solve (always in the same way: min-time cold, then min-energy from
it and from the initial guess, the lower NLP objective winning), or given by the
user (``references=``). If either optimum fails there is no fallback:
:attr:`TimeEnergyProblem.references` raises :class:`ReferenceSolveError` and a weighted
solve returns a failed Solution (status ``Reference_Failed``) that
says why. The ε-constraint solves do not use E_ref: their objective is E scaled
by the energy of the initial guess, a constant of the problem.

Determinism
-----------
By default (``warm_start=None``) a weighted point starts from the nearer of the two
single-objective optima (:func:`optim.pareto.nearest_anchor`) and an ε point
likewise, and the min-time solve starts cold: a result is a function of the problem
and its parameter only, whatever was solved before. ``warm_start=True`` (start
from the previous solve) is faster in interactive loops but history-dependent.

Parts
-----
A problem is a family (its pieces as CasADi functions of its decision variables, its
knot states and continuity rows, its numeric trajectory) and a list of limits
(:mod:`optim.constraints`: position, velocity, acceleration, jerk, optional snap,
torque), each giving its NLP rows and its own exact verification. The rows are kept in
a named block registry (``problem.blocks``: ``"continuity"``, ``"hull"``,
``"total_time"``, ``"segment_durations"``, ``"torque"``, ``"extra_torque"``).

Two equivalent formulations of the 5-3-5 (``formulation=``)
-----------------------------------------------------------
``"dense"``: the NLP is over h alone (every piece a dense function of h through the
spline's tridiagonal solve). ``"lifted"`` (:mod:`optim._nlp`): the knot velocities
(and the two join accelerations) are extra variables tied by the spline's own C²/C³
equations, every piece depends only on its own variables, and the exact Hessian of the
Lagrangian is assembled from per-node Hessians of the dynamics (which ``compiled``
turns into C code). Both have the same optimum; ``evaluate`` and ``bounds`` are over
the durations only in both. ``"auto"`` (default) is lifted: compiled, a warm solve of
pick_and_place costs 1.8 ms per Hessian against 18 ms dense (the dense NLP is
differentiated by CasADi's virtual machine over the whole graph). Uncompiled (no C
compiler), the lifted NLP is 1.2–1.9× slower than the dense one on the 7-segment tasks
(``benchmarks/bench_optim.py``): there ``formulation="dense"`` is the faster choice.
The quintic and septic families are always piece-assembled.

Energy in the NLP
-----------------
E is integrated with ``quadrature_nodes`` Gauss–Legendre nodes per segment
(nodes from :func:`kinematics.energy.gauss_legendre`, the same rule the
reported energy uses with more nodes), with Coulomb friction smoothed as
tanh(q̇/ε) (ε = ``kinematics.dynamics.DEFAULT_COULOMB_SMOOTHING_RAD_S``) so that it
is differentiable. The reported ``energy_N2m2s`` is of the exact model (sign(q̇)
friction), from :func:`kinematics.energy.energy_metrics` on the numeric trajectory,
with the quadrature split at every velocity reversal; the NLP's own value is kept
as ``Solution.nlp_energy_N2m2s``.

``energy=`` picks another energy model for E (:mod:`optim.objective`): copper loss,
electrical energy with or without regeneration, positive mechanical work, all in J. It
is one part, its integrand at the same quadrature nodes (non-smooth models through a
smooth surrogate); everything else is unchanged. Every Solution reports the exact
value of *every* model the robot supports (``Solution.energy_values``), whichever was
optimised (``Solution.energy_model``).
"""

from __future__ import annotations

import dataclasses
import functools
import logging
import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from kinematics import JointLimits, Robot
from kinematics.energy_models import DEFAULT_POWER_SMOOTHING_W, energy_metrics_and_values
from planning import HybridSpline535, PiecewisePolynomial

from ._compiled import use_compiled
from .constraints import TorqueLimit, kinematic_constraints
from .families import FORMULATIONS, Hybrid535, make_family
from .lower_bound import time_lower_bound
from .objective import energy_objective
from .pareto import nearest_anchor
from .solution import Evaluation, Solution

__all__ = ["ReferenceSolveError", "TimeEnergyProblem"]

_log = logging.getLogger(__name__)

_LIMIT_TOLERANCE = 1e-6  # relative: a success must satisfy every limit to this
_T_CAP_NONE = np.inf
# Solves (rounds) at most in one torque refinement: extra nodes first, then tightening.
_MAX_TORQUE_ROUNDS = 12


class ReferenceSolveError(RuntimeError):
    """A single-objective optimum (the normalisers T_ref, E_ref) could not be found."""


@dataclass(frozen=True)
class _Boundary:
    start_velocity: np.ndarray
    start_acceleration: np.ndarray
    end_velocity: np.ndarray
    end_acceleration: np.ndarray

    def as_kwargs(self) -> dict:
        return {name: getattr(self, name) for name in self.__dataclass_fields__}


class TimeEnergyProblem:
    """The time–energy NLP of one task, built once and re-solved.

    Parameters
    ----------
    robot : kinematics.Robot
        Robot with inertial parameters (``robot.rne_casadi`` is used).
    waypoints : array_like, shape (n+1, dof)
        Joint waypoints, rad; at least 4 (first, last and one middle segment).
    limits : kinematics.JointLimits, optional
        Defaults to ``robot.limits``.
    family : {"hybrid535", "quintic", "septic"}
        The trajectory family (:mod:`optim.families`): the paper's 5-3-5 (x = the
        segment durations); one quintic per piece with free knot velocity and
        acceleration (C²); one septic per piece with free knot velocity, acceleration
        and jerk (C³).
    via_points_per_segment : int
        Quintic and septic only: free knots inside every segment (k ≥ 0).
    formulation : {"auto", "dense", "lifted"}
        How the 5-3-5 NLP is written (module docstring); "dense" is for the 5-3-5 only.
    snap_limit_rad_s4 : float or array_like, optional
        |q⁗ⱼ| ≤ limit everywhere (rad/s⁴), imposed and verified like the other rates.
    torque_limits : bool, optional
        Bound |τⱼ| ≤ ``limits.torque``. Default: on whenever the limits have torque
        values; ``False`` turns it off (``Solution.torque_limits_enforced`` then says
        so, and the torque ratio is still reported).
    start_velocity, start_acceleration, end_velocity, end_acceleration : array_like
        Boundary conditions of the quintic end segments, (dof,) or scalar.
    min_duration_s, max_duration_s : float, optional
        Bounds on each segment duration. The lower bound defaults to the largest
        of 1 ms and the mean-velocity bound maxⱼ |Δqⱼ| / vⱼ (no feasible segment
        can be faster); the upper bound to 20× the initial guess of the segment.
    quadrature_nodes : int
        Gauss–Legendre nodes per segment for E inside the NLP.
    hull_subdivisions : int
        Sub-intervals per segment for the Bernstein bounds.
    torque_nodes : int
        Points per segment where the torque bound is imposed.
    torque_refinement_nodes : int
        Extra torque nodes per segment that a solve may add where the dense check
        finds a violation between the nodes (see the module docstring).
    references : (float, float), optional
        (T_ref s, E_ref (N·m)²·s); default: the single-objective optima.
    friction : bool
        Include the model's friction in τ.
    ipopt_options : dict, optional
        Extra IPOPT options (e.g. ``{"tol": 1e-10}``).
    energy : str
        The energy model E of the objective (:mod:`optim.objective`,
        :mod:`kinematics.energy_models`): ``"torque_squared"`` (∫Στ² dt, (N·m)²·s, the
        default), ``"copper_loss"``, ``"electrical_regen"``, ``"electrical_no_regen"``
        or ``"mechanical_positive_work"`` (J). The electrical ones need ``robot.drives``
        (else a ValueError here). ``E_ref`` and ``references[1]`` are in its unit.
    energy_smoothing_W : float
        ``s`` (W) of the smooth max(·, 0) of the non-smooth models in the NLP (each
        ``max`` term overestimated by at most s/2 W); the reported values are exact.
    compiled : bool, optional
        Evaluate the dynamics' derivatives at the nodes (the bulk of every IPOPT
        iteration) as C code compiled once and cached on disk (:mod:`optim._compiled`):
        the dynamics per robot and energy model (about 4 s on the first solve), the
        chain rule per kind of piece (about 1 s each, shared by every robot). ``False``:
        CasADi's virtual machine, several times slower per iteration. The
        results are bit-identical either way. Default: ``$TIME_ENERGY_COMPILE`` ("0" or
        "1") if set, else True whenever a C compiler (``$CC``, default ``cc``) is found.
    """

    def __init__(
        self,
        robot: Robot,
        waypoints,
        limits: JointLimits | None = None,
        *,
        family: str = "hybrid535",
        via_points_per_segment: int = 0,
        formulation: str = "auto",
        snap_limit_rad_s4=None,
        torque_limits: bool | None = None,
        start_velocity=0.0,
        start_acceleration=0.0,
        end_velocity=0.0,
        end_acceleration=0.0,
        min_duration_s: float | None = None,
        max_duration_s: float | None = None,
        quadrature_nodes: int = 8,
        hull_subdivisions: int = 4,
        torque_nodes: int = 12,
        torque_refinement_nodes: int = 4,
        references: tuple[float, float] | None = None,
        friction: bool = True,
        ipopt_options: dict | None = None,
        energy: str = "torque_squared",
        energy_smoothing_W: float = DEFAULT_POWER_SMOOTHING_W,
        compiled: bool | None = None,
    ) -> None:
        self.robot = _check_robot(robot)
        self.energy_objective = energy_objective(robot, energy, energy_smoothing_W)
        self.limits = _check_limits(robot.limits if limits is None else limits, robot)
        self.waypoints = _check_waypoints(waypoints, robot.n_joints, self.limits)
        self.dof = self.waypoints.shape[1]
        if isinstance(via_points_per_segment, bool) or via_points_per_segment != 0:
            _check_count(via_points_per_segment, "via_points_per_segment")
        if not isinstance(formulation, str) or formulation not in FORMULATIONS:
            raise ValueError(
                f"formulation must be one of {', '.join(map(repr, FORMULATIONS))}, "
                f"got {formulation!r}"
            )
        if snap_limit_rad_s4 is not None:
            snap_limit_rad_s4 = _check_vector(snap_limit_rad_s4, "snap_limit_rad_s4", self.dof)
            if np.any(snap_limit_rad_s4 <= 0):
                raise ValueError(f"snap_limit_rad_s4 must be > 0, got {snap_limit_rad_s4}")
        self.snap_limit_rad_s4 = snap_limit_rad_s4
        self.constraints = kinematic_constraints(self.limits, snap_limit_rad_s4)
        self.n_segments = self.waypoints.shape[0] - 1
        self.boundary = _Boundary(
            *(
                _check_vector(value, name, self.dof)
                for name, value in (
                    ("start_velocity", start_velocity),
                    ("start_acceleration", start_acceleration),
                    ("end_velocity", end_velocity),
                    ("end_acceleration", end_acceleration),
                )
            )
        )
        _check_boundary(self.boundary, self.limits)
        for name, value in (("torque_limits", torque_limits), ("friction", friction)):
            if not (value is None and name == "torque_limits") and not isinstance(
                value, (bool, np.bool_)
            ):
                raise TypeError(
                    f"{name} must be True or False, got {type(value).__name__} {value!r}"
                )
        if torque_limits is None:
            torque_limits = self.limits.torque is not None
        if torque_limits and self.limits.torque is None:
            raise ValueError("torque_limits=True but the limits have no torque values")
        self.torque_limits = bool(torque_limits)
        self.torque_constraint = TorqueLimit(self.limits.torque) if self.torque_limits else None
        self.friction = bool(friction)
        for name, value in (
            ("quadrature_nodes", quadrature_nodes),
            ("hull_subdivisions", hull_subdivisions),
            ("torque_nodes", torque_nodes),
        ):
            _check_count(value, name)
        if isinstance(torque_refinement_nodes, bool) or torque_refinement_nodes != 0:
            _check_count(torque_refinement_nodes, "torque_refinement_nodes")
        self.quadrature_nodes = int(quadrature_nodes)
        self.hull_subdivisions = int(hull_subdivisions)
        self.torque_nodes = int(torque_nodes)
        # extra torque nodes per segment (NLP parameters); none without torque limits
        self._slots = int(torque_refinement_nodes) if self.torque_limits else 0
        for name, value in (("min_duration_s", min_duration_s), ("max_duration_s", max_duration_s)):
            if value is not None:
                _check_positive(value, name)
        if references is not None:
            references = _check_references(references)
        ipopt_options = _check_ipopt_options(ipopt_options)

        self._compile_requested = compiled  # None: automatic, falls back when it fails
        self.compiled = use_compiled(compiled)
        self.family = make_family(family, self, int(via_points_per_segment))
        self.formulation = self.family.formulation(formulation)
        durations = self._initial_guess()
        self._segment_lower, self._segment_upper = self._duration_bounds(
            min_duration_s, max_duration_s
        )
        durations = np.clip(durations, self._segment_lower, self._segment_upper)
        self._lower, self._upper = self.family.bounds(self._segment_lower, self._segment_upper)
        self._x_init = np.clip(self.family.initial_guess(durations), self._lower, self._upper)
        self._references = None
        if references is not None:
            self.set_references(*references)
        self._warm: dict | None = None
        self._optima: tuple[Solution, Solution] | None = None

        start = time.perf_counter()
        self._build(ipopt_options)
        self.build_time_s = time.perf_counter() - start

    # --- public API ----------------------------------------------------------

    @property
    def n_var(self) -> int:
        """Number of decision variables of the family (5-3-5: the segment durations)."""
        return self.family.n_var

    @property
    def family_name(self) -> str:
        """``"hybrid535"``, ``"quintic"`` or ``"septic"``."""
        return self.family.name

    @property
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper) bounds of the decision vector (s, and rad/sⁱ for knot states)."""
        return self._lower.copy(), self._upper.copy()

    @functools.cached_property
    def lower_bound_s(self) -> float:
        """Proven lower bound on T for any trajectory through these waypoints within these
        velocity/acceleration/jerk limits (:func:`optim.time_lower_bound`), s.

        It assumes rest (zero velocity and acceleration) at both ends: NaN when the
        problem's boundary conditions are not at rest. Computed once.
        """
        b = self.boundary
        at_rest = all(
            np.all(v == 0.0)
            for v in (b.start_velocity, b.start_acceleration, b.end_velocity, b.end_acceleration)
        )
        return float(time_lower_bound(self.limits, self.waypoints)) if at_rest else float("nan")

    @property
    def references(self) -> tuple[float, float]:
        """(T_ref s, E_ref (N·m)²·s), computing the single-objective optima if needed.

        Raises :class:`ReferenceSolveError` (naming the status and message) when either
        optimum fails: there is no silent fallback to, e.g., the initial guess.
        """
        if self._references is None:
            fastest, cheapest = self.single_objective_optima()
            for which, optimum in (("minimum-time", fastest), ("minimum-energy", cheapest)):
                if not optimum.success:
                    raise ReferenceSolveError(
                        f"the {which} optimum failed ({optimum.status}: {optimum.message}); "
                        "no normalisers, give them with references=(T_ref, E_ref)"
                    )
            self._references = (float(fastest.total_time_s), float(cheapest.objective_energy))
        return self._references

    @property
    def energy_model(self) -> str:
        """The energy model the objective minimises (``energy=`` of the constructor)."""
        return self.energy_objective.model

    def set_references(self, time_s: float, energy_N2m2s: float) -> None:
        """Fix the normalisers instead of computing them.

        ``energy_N2m2s`` is in the unit of :attr:`energy_model` (J for all but
        ``torque_squared``).
        """
        for name, value in (("time_s", time_s), ("energy_N2m2s", energy_N2m2s)):
            if not np.isfinite(value) or value <= 0:
                raise ValueError(f"reference {name} must be finite and > 0, got {value}")
        self._references = (float(time_s), float(energy_N2m2s))

    def decision_vector(self, solution: Solution) -> np.ndarray:
        """The decision vector of a solution in this problem's family.

        A solution of this problem gives its own; a solution of another family through the
        same waypoints is mapped in (its knot states at its waypoint times, via knots
        evenly between): a 5-3-5 maps exactly into ``"quintic"``, approximately (its jerk
        jumps averaged) into ``"septic"``, and any family into ``"hybrid535"`` by its
        segment durations.
        """
        if solution.family == self.family.name and solution.warm_start is not None:
            z = np.asarray(solution.warm_start["x0"], dtype=float)
            if z.shape == (self._n_nlp,):
                return self._x_of_z(z)
        if solution.trajectory is None or not np.all(np.isfinite(solution.durations_s)):
            raise ValueError("the solution has no trajectory (a failed solve) to start from")
        if len(solution.durations_s) != self.n_segments:
            raise ValueError("the solution comes from a different problem (other waypoints)")
        knots = np.concatenate([[0.0], np.cumsum(solution.durations_s)])
        at_knots = solution.trajectory.evaluate(np.clip(knots, 0, solution.trajectory.duration))
        if not np.allclose(at_knots, self.waypoints, rtol=0.0, atol=1e-8):
            raise ValueError("the solution comes from a different problem (other waypoints)")
        return self.family.x_from_trajectory(solution.trajectory, solution.durations_s)

    def trajectory(self, x) -> PiecewisePolynomial:
        """The numeric trajectory (the family's piecewise polynomial) of a decision vector."""
        x = np.asarray(x, dtype=float).reshape(self.n_var)
        return self.family.trajectory(x)

    def evaluate(self, x) -> Evaluation:
        """T, E and the worst bound ratio of decision vectors, exactly as the NLP sees them.

        Parameters
        ----------
        x : array_like, shape (n_var,) or (N, n_var)

        Returns
        -------
        Evaluation
            ``worst_limit_ratio`` is the largest Bernstein-bound ratio of position
            (within its range), velocity, acceleration, jerk (and torque at its nodes,
            when enforced): ≤ 1 is feasible for the NLP, which implies the position
            and rate limits everywhere.
        """
        x = _as_real_array(x, "x")
        single = x.ndim == 1
        X = np.atleast_2d(x)
        if X.ndim != 2 or X.shape[1] != self.n_var:
            raise ValueError(f"x must have {self.n_var} entries per row, got shape {x.shape}")
        if X.shape[0] == 0:
            raise ValueError(f"x is an empty batch (shape {x.shape}); give at least one row")
        self.family.check_x(X)
        out = self._evaluate_many(X.shape[0])(X.T)
        T, E, worst = (np.asarray(v).ravel() for v in out)
        model = self.energy_model
        if single:
            T, E, worst = float(T[0]), float(E[0]), float(worst[0])
        nan = np.nan if single else np.full(T.shape, np.nan)
        e_n2m2s = E if model == "torque_squared" else nan
        return Evaluation(T, e_n2m2s, worst, energy=E, energy_model=model)

    def single_objective_optima(self) -> tuple[Solution, Solution]:
        """(minimum-time, minimum-energy) solutions: the two ends of every front.

        Solved once, deterministically, and cached; they also give the default
        normalisers T_ref and E_ref. The minimum time starts cold. The minimum energy is
        solved from two starts, the minimum-time optimum and the initial guess, and the
        lower NLP objective wins (the first on a tie): E is not convex in the durations,
        and on the Puma 560 cycle the start from the minimum-time optimum ends in a
        local minimum 0.6 % above the other in the NLP objective (0.2 % in the exact
        energy; lifted formulation).
        """
        if self._optima is None:
            fastest = self.solve_min_time(warm_start=False)
            cheapest = self.solve_min_energy(None, warm_start=fastest)
            cold = self.solve_min_energy(None, warm_start=False)
            if cold.success and (
                not cheapest.success or cold.nlp_objective_energy < cheapest.nlp_objective_energy
            ):
                cheapest = cold
            self._optima = (fastest, cheapest)
        return self._optima

    def solve(self, weight: float, *, warm_start: bool | Solution | None = None) -> Solution:
        """Minimise w·T/T_ref + (1−w)·E/E_ref (w ∈ [0, 1]).

        ``warm_start``: None (default) starts from the nearer single-objective optimum
        (w ≥ 0.5: the minimum-time one), so the result depends on the problem and w
        only; a :class:`Solution` of this problem starts there; True from the previous
        converged solve (history-dependent); False from the initial guess.
        If the normalisers cannot be computed the result is a failed Solution with
        status ``Reference_Failed``.
        """
        weight = float(weight)
        if not np.isfinite(weight) or not 0.0 <= weight <= 1.0:
            raise ValueError(f"weight must be in [0, 1], got {weight}")
        if self._infeasible_reason is not None:  # the solve reports it
            return self._solve(weight, 1.0, 1.0, _T_CAP_NONE, False, weight=weight)
        try:
            t_ref, e_ref = self.references
        except ReferenceSolveError as exc:
            return self._failed("Reference_Failed", str(exc), weight, None, time.perf_counter())
        if warm_start is None:
            warm_start = nearest_anchor("weighted", weight, self.single_objective_optima())
        return self._solve(weight, t_ref, e_ref, _T_CAP_NONE, warm_start, weight=weight)

    def solve_min_time(self, *, warm_start: bool | Solution | None = None) -> Solution:
        """Minimum total time (w = 1), without needing the references.

        ``warm_start`` None (default) or False: from the initial guess (deterministic).
        """
        start_from = False if warm_start is None else warm_start
        return self._solve(1.0, 1.0, 1.0, _T_CAP_NONE, start_from, weight=1.0)

    def solve_min_energy(
        self, max_time_s: float | None = None, *, warm_start: bool | Solution | None = None
    ) -> Solution:
        """ε-constraint: minimise E subject to T ≤ ``max_time_s`` (None: no cap).

        The objective is E divided by the energy of the initial guess, a constant of
        the problem (never the lazily computed E_ref), so the result does not depend on
        what was solved before. ``warm_start`` None (default): from the nearer
        single-objective optimum (cap in the faster half of [T_min, T(E_min)]: the
        minimum-time one); otherwise as in :meth:`solve`.
        """
        cap = _T_CAP_NONE if max_time_s is None else float(max_time_s)
        if np.isnan(cap) or cap <= 0:
            raise ValueError(f"max_time_s must be > 0, got {max_time_s}")
        if warm_start is None:
            fastest, cheapest = self.single_objective_optima()
            if fastest.success and cheapest.success and np.isfinite(cap):
                span = max(cheapest.total_time_s - fastest.total_time_s, 0.0)
                fraction = (cap - fastest.total_time_s) / span if span > 0 else 1.0
                warm_start = nearest_anchor("epsilon", fraction, (fastest, cheapest))
            else:
                warm_start = cheapest if cheapest.success else fastest
        return self._solve(0.0, 1.0, self._energy_scale, cap, warm_start, max_time_s=max_time_s)

    # --- construction ----------------------------------------------------------

    def _initial_guess(self) -> np.ndarray:
        """Per-segment durations that satisfy the limits, from a uniform time scaling.

        Start from the jerk-limited rest-to-rest time of each segment's largest
        joint move, then scale all durations by the factor that brings the
        exact peak ratios to 0.95 (velocity ∝ 1/c, acceleration ∝ 1/c², jerk ∝ 1/c³
        under uniform time scaling h → c·h).
        """
        dq = np.abs(np.diff(self.waypoints, axis=0))  # (n, dof)
        lim = self.limits
        h = np.max(
            np.maximum.reduce(
                [
                    dq / lim.velocity,
                    2 * np.sqrt(dq / lim.acceleration),
                    2 * np.cbrt(2 * dq / lim.jerk),
                ]
            ),
            axis=1,
        )
        h = np.maximum(h, 1e-2)
        for _ in range(3):
            traj = HybridSpline535(self.waypoints, h, **self.boundary.as_kwargs())
            r_v, r_a, r_j = (
                np.max(traj.peak_abs(k) / lim_k)
                for k, lim_k in ((1, lim.velocity), (2, lim.acceleration), (3, lim.jerk))
            )
            scale = max(r_v, np.sqrt(r_a), np.cbrt(r_j)) / 0.95
            h = h * scale
            if abs(scale - 1.0) < 1e-3:
                break
        return h

    def _duration_bounds(self, lower, upper, durations=None) -> tuple[np.ndarray, np.ndarray]:
        """Per-segment duration bounds; records (not raises) limits that make them empty.

        A user's own ``min_duration_s >= max_duration_s`` is bad input (ValueError).
        The default lower bound comes from the velocity limits (no segment can be
        faster than its largest move at the peak speed); when that alone exceeds the
        upper bound, the limits are impossible for this task, which is an outcome:
        every solve then returns ``success=False`` with status ``Infeasible_Limits``.
        """
        dq = np.abs(np.diff(self.waypoints, axis=0))
        mean_velocity_bound = np.maximum(np.max(dq / self.limits.velocity, axis=1), 1e-3)
        lo = (
            mean_velocity_bound
            if lower is None
            else np.full(self.n_segments, _check_positive(lower, "min_duration_s"))
        )
        hi = (
            20.0 * (self._initial_guess() if durations is None else durations)
            if upper is None
            else np.full(self.n_segments, _check_positive(upper, "max_duration_s"))
        )
        if lower is not None and upper is not None and lower >= upper:
            raise ValueError(f"min_duration_s {lower} s must be below max_duration_s {upper} s")
        self._infeasible_reason = None
        if np.any(mean_velocity_bound > hi):
            i = int(np.argmax(mean_velocity_bound - hi))
            self._infeasible_reason = (
                f"segment {i} needs at least {mean_velocity_bound[i]:.6g} s at the velocity "
                f"limits but max_duration_s is {hi[i]:.6g} s"
            )
        lo = np.minimum(lo, hi)
        return lo, hi

    def _build(self, ipopt_options: dict) -> None:
        options = {
            "ipopt.print_level": 0,
            "ipopt.sb": "yes",
            "print_time": False,
            "ipopt.tol": 1e-9,
            "ipopt.acceptable_tol": 1e-6,
            "ipopt.max_iter": 500,
            "ipopt.warm_start_init_point": "yes",
            "ipopt.warm_start_bound_push": 1e-6,
            "ipopt.warm_start_mult_bound_push": 1e-6,
            # a warm start's slacks and bound fractions stay near the previous optimum
            # too: 11-25 % fewer iterations per chained front point on the five tasks
            # measured (pick_and_place 110 -> 82 per 21-point ε front), E within 2.2e-8
            "ipopt.warm_start_bound_frac": 1e-6,
            "ipopt.warm_start_slack_bound_frac": 1e-6,
            "ipopt.warm_start_slack_bound_push": 1e-6,
            "ipopt.mu_strategy": "adaptive",
            "error_on_fail": False,
            # the multipliers of the parameters are never used; CasADi computes them
            # after every solve by default: 0.7 s of a 21-point ε front (2.5 s -> 1.8 s)
            "calc_lam_p": False,
        }
        options.update(
            {f"ipopt.{k}" if not k.startswith("ipopt.") else k: v for k, v in ipopt_options.items()}
        )
        built = self.family.build(self.formulation, options, self._segment_lower,
                                  self._segment_upper)  # fmt: skip
        self._nlp = built
        self.blocks = built.blocks
        self._eval_fn = built.evaluate
        self._n_nlp = built.n_z
        self._z_lower, self._z_upper = built.z_lower, built.z_upper
        self._eval_cache: dict[int, ca.Function] = {}
        self._z_init = self._lift(self._x_init)
        self._energy_scale = float(self._eval_fn(self._x_init)[1])

    def build_solver(self) -> float:
        """Create the IPOPT solver now instead of at the first solve; its seconds.

        The solver (the NLP's exact derivatives, compiled to C when ``compiled`` and not
        yet in the cache) is made at the first solve, so a problem that is only built or
        evaluated compiles nothing. ``build_time_s`` covers the NLP's functions; this the
        rest (also kept as ``solver_build_time_s``; 0.0 if the solver existed).
        """
        if "_solver" in self.__dict__:
            return 0.0
        start = time.perf_counter()
        try:
            solver = self._nlp.make_solver()
        except Exception as exc:
            if not (self.compiled and self._compile_requested is None):
                raise
            # automatic compiling failed (e.g. a read-only cache): the VM gives the same bits
            _log.warning("compiling the NLP's node derivatives failed (%s: %s); using CasADi's "
                         "virtual machine instead (same results, slower)",
                         type(exc).__name__, exc)  # fmt: skip
            self.compiled = False
            solver = self._nlp.make_solver()
        self.__dict__["_solver"] = solver
        self.solver_build_time_s = time.perf_counter() - start
        return self.solver_build_time_s

    @functools.cached_property
    def _solver(self) -> ca.Function:
        self.build_solver()
        return self.__dict__["_solver"]

    def _lift(self, x) -> np.ndarray:
        """The NLP point z of a decision vector x (x itself for the dense 5-3-5)."""
        if self._nlp.lift is None:
            return np.asarray(x, float).copy()
        return np.asarray(self._nlp.lift(np.asarray(x, float))).ravel()

    def _x_of_z(self, z) -> np.ndarray:
        """The decision vector of an NLP point."""
        if self._nlp.lift is None:
            return np.asarray(z, float)[: self.n_var].copy()
        if isinstance(self.family, Hybrid535):  # lifted 5-3-5: the durations lead
            return np.asarray(z, float)[: self.n_var].copy()
        return np.asarray(z, float)[self.family._free].copy()

    def _evaluate_many(self, count: int) -> ca.Function:
        if count not in self._eval_cache:
            self._eval_cache[count] = self._eval_fn.map(count, "serial")
        return self._eval_cache[count]

    # --- solving ------------------------------------------------------------------

    def _solve(self, w, t_ref, e_ref, t_cap, warm_start, *, weight=None, max_time_s=None):
        """IPOPT, then torque refinement rounds; every outcome becomes a Solution.

        Each round solves with the extra torque nodes found so far (none at first),
        checks the result independently, and, if the only violation is torque between
        the nodes, adds a node at every violating maximum and re-solves from the
        round's primal-dual point. Pure: the rounds depend only on the arguments.
        """
        try:
            self.build_solver()  # once; not part of the solve time
        except Exception as exc:  # e.g. the C compiler failed: a failed point, not a crash
            message = f"building the solver failed: {type(exc).__name__}: {exc}"
            return self._failed("Exception", message, weight, max_time_s, time.perf_counter())
        start = time.perf_counter()
        if self._infeasible_reason is not None:
            return self._failed(
                "Infeasible_Limits", self._infeasible_reason, weight, max_time_s, start
            )
        n, slots = self.family.n_pieces, self._slots
        fractions, used = np.zeros((n, slots)), np.zeros(n, dtype=int)
        bound = np.ones(n)  # |τ/τ_max| ≤ bound at the nodes of each piece
        point = self._start_point(warm_start)
        iterations = 0
        blocks = self.blocks
        extra_rows, torque_rows = blocks.slice("extra_torque"), blocks.slice("torque")
        try:
            for _ in range(_MAX_TORQUE_ROUNDS):
                lbg, ubg = blocks.bounds()
                ubg[blocks.slice("total_time")] = t_cap
                if "extra_torque" in blocks:
                    active = np.repeat((np.arange(slots)[None, :] < used[:, None]).ravel(),
                                       self.dof)  # fmt: skip
                    lbg[extra_rows] = np.where(active, -1.0, -np.inf)
                    ubg[extra_rows] = np.where(active, 1.0, np.inf)
                for name, rows in (("torque", torque_rows), ("extra_torque", extra_rows)):
                    if name in blocks:
                        row_bound = bound[blocks[name].segment]
                        lbg[rows] *= row_bound
                        ubg[rows] *= row_bound
                result = self._solver(
                    p=np.concatenate([[w, t_ref, e_ref], fractions.ravel()]),
                    lbx=self._z_lower,
                    ubx=self._z_upper,
                    lbg=lbg,
                    ubg=ubg,
                    **point,
                )
                stats = self._solver.stats()
                z = np.asarray(result["x"]).ravel()
                x = self._x_of_z(z)
                status = str(stats.get("return_status", "unknown"))
                converged = bool(stats.get("success", False)) and np.all(np.isfinite(x))
                iterations += int(stats.get("iter_count", 0))
                if converged:
                    point = {
                        "x0": z,
                        "lam_x0": np.asarray(result["lam_x"]).ravel(),
                        "lam_g0": np.asarray(result["lam_g"]).ravel(),
                    }
                    self._warm = point
                solution, violations = self._verified(
                    x, converged, status, iterations, weight, max_time_s, t_cap, start,
                    int(used.sum()), float(bound.min()),
                )  # fmt: skip
                if violations is None:
                    return solution
                self._refine_torque(violations, self.family.piece_durations(x), fractions,
                                    used, bound)  # fmt: skip
            return dataclasses.replace(
                solution,
                message=solution.message
                + f"; still violated after {_MAX_TORQUE_ROUNDS} rounds, {int(used.sum())} extra"
                f" torque nodes and the nodal bound tightened to {bound.min():.9f}",
            )
        except Exception as exc:  # a failed point is data, never a crash of the sweep
            return self._failed(
                "Exception", f"{type(exc).__name__}: {exc}", weight, max_time_s, start
            )

    def _refine_torque(self, violations, durations, fractions, used, bound) -> None:
        """Answer torque violations between the nodes, in place.

        A piece with a free extra node gets one at each of its violating maxima
        (worst first); a piece whose extra nodes are all used has its nodal bound
        tightened by its worst ratio r (bound ← bound / r): on an arc where the torque
        rides its limit the bulge between nodes shrinks only as the square of their
        spacing, so more nodes alone would converge slowly. ``violations``: (times s,
        ratios) from :meth:`_verified`; ``durations``: of the pieces.
        """
        times, ratios = violations
        n = durations.size
        b = np.concatenate([[0.0], np.cumsum(durations)])
        segment = np.clip(np.searchsorted(b, times, side="right") - 1, 0, n - 1)
        full = used >= self._slots
        for i in np.unique(segment[full[segment]]):
            bound[i] /= float(np.max(ratios[segment == i])) * (1.0 + 1e-8)
        for k in np.argsort(-ratios, kind="stable"):
            i = segment[k]
            fraction = float(np.clip((times[k] - b[i]) / durations[i], 0.0, 1.0))
            if not full[i] and used[i] < self._slots and fraction not in fractions[i, : used[i]]:
                fractions[i, used[i]] = fraction
                used[i] += 1

    def _start_point(self, warm_start) -> dict:
        """x0 (and multipliers) to start from; extra torque nodes start inactive.

        ``warm_start``: a bool, a :class:`Solution` (of this problem: its primal-dual
        point; of another family through the same waypoints: its trajectory mapped into
        this family, :meth:`decision_vector`) or a decision vector.
        """
        point = None
        if isinstance(warm_start, Solution):
            point = warm_start.warm_start
            if point is not None and (
                point["lam_g0"].shape != (self.blocks.size,)
                or point["x0"].shape != (self._n_nlp,)
                or warm_start.family != self.family.name
            ):
                if warm_start.trajectory is None:
                    raise ValueError("warm_start Solution comes from a different problem")
                # another family or other limits through the same waypoints: its path
                # (raises for other waypoints)
                return {"x0": self._lift(np.clip(self.decision_vector(warm_start), *self.bounds))}
        elif isinstance(warm_start, np.ndarray):
            x = np.asarray(warm_start, dtype=float)
            if x.shape != (self.n_var,):
                raise ValueError(f"warm_start decision vector must have {self.n_var} entries, "
                                 f"got shape {x.shape}")  # fmt: skip
            return {"x0": self._lift(np.clip(x, *self.bounds))}
        elif warm_start:
            point = self._warm
        if point is None:  # cold, or a failed solve: no usable primal-dual point
            return {"x0": self._z_init}
        point = {key: np.array(value, dtype=float) for key, value in point.items()}
        point["lam_g0"][self.blocks.slice("extra_torque")] = 0.0
        return point

    def _verified(
        self, x, converged, status, iterations, weight, max_time_s, t_cap, start, extra_nodes,
        nodal_bound=1.0,
    ):  # fmt: skip
        """Check an IPOPT result independently of the NLP; (Solution, torque violations).

        The violations are (times s, ratios) of the torque maxima above their limits
        when torque is the only limit broken (so that more torque nodes can help),
        else None.
        """
        if not np.all(np.isfinite(x)):
            message = "IPOPT returned non-finite durations"
            return self._failed(status, message, weight, max_time_s, start, iterations), None
        trajectory = self.trajectory(x)
        limits = self.limits
        # every limit's own exact check (optim.constraints): position range, rates
        ratios = {k.name: k.ratio(trajectory) for k in self.constraints}
        # one pass: the dense torque check and the exact value of every energy model
        metrics, exact = energy_metrics_and_values(
            trajectory, self.robot, friction=self.friction, torque_limits_Nm=limits.torque
        )
        torque_ratio = TorqueLimit.ratio(metrics)
        worst = max(float(np.max(r)) for r in ratios.values())
        message = f"converged; {'/'.join(ratios)} limits verified exactly"
        if self.torque_limits:
            message += ", torque densely (2 ms grid, maxima refined)"
        if extra_nodes:
            message += f" after adding {extra_nodes} torque nodes where it was exceeded"
        if nodal_bound < 1.0:
            message += f" and tightening the nodal torque bound to {nodal_bound:.9f}"
        success, violations = converged, None
        if not converged:
            message = f"IPOPT did not converge ({status})"
            if np.isfinite(t_cap) and self._optima is not None and self._optima[0].success:
                t_min = self._optima[0].total_time_s
                if t_cap < t_min:
                    message += f": time cap {t_cap:.6g} s is below the minimum time {t_min:.6g} s"
        elif worst > 1.0 + _LIMIT_TOLERANCE:
            success, status = False, "Limit_Violation"
            message = f"independent check: peak/limit ratio {worst:.9f} > 1"
        elif self.torque_limits and np.max(torque_ratio) > 1.0 + _LIMIT_TOLERANCE:
            success, status = False, "Limit_Violation"
            j = int(np.argmax(torque_ratio))
            message = (
                f"independent dense check: peak torque ratio {torque_ratio[j]:.9f} > 1 on "
                f"joint {j + 1} between the NLP's torque nodes"
            )
            peaks = metrics.torque_peaks
            over = peaks.abs_torque_Nm / limits.torque[peaks.joint]
            bad = over > 1.0 + _LIMIT_TOLERANCE
            violations = (peaks.time_s[bad], over[bad])
        nlp_energy = float(self._eval_fn(x)[1])
        objective = self.energy_objective
        solution = Solution(
            success=success,
            status=status,
            message=message,
            weight=weight,
            max_time_s=max_time_s,
            durations_s=self.family.segment_durations(x).copy(),
            total_time_s=float(np.sum(self.family.piece_durations(x))),
            energy_N2m2s=float(metrics.torque_squared_N2m2s),
            mechanical_work_J=float(metrics.mechanical_work_J),
            peak_velocity_ratio=ratios["velocity"],
            peak_acceleration_ratio=ratios["acceleration"],
            peak_jerk_ratio=ratios["jerk"],
            peak_torque_ratio=torque_ratio,
            peak_position_ratio=ratios["position"],
            iterations=iterations,
            solve_time_s=time.perf_counter() - start,
            trajectory=trajectory,
            warm_start=self._warm if converged else None,
            torque_limits_enforced=self.torque_limits,
            extra_torque_nodes=extra_nodes,
            nlp_energy_N2m2s=nlp_energy if objective.model == "torque_squared" else np.nan,
            family=self.family.name,
            peak_snap_ratio=ratios.get("snap"),
            lower_bound_s=self.lower_bound_s,
            energy_model=objective.model,
            nlp_objective_energy=nlp_energy,
            energy_values=_energy_value_dict(exact),
        )
        return solution, violations

    def _failed(self, status, message, weight, max_time_s, start, iterations=0) -> Solution:
        nan = np.full(self.dof, np.nan)
        return Solution(
            success=False,
            status=status,
            message=message,
            weight=weight,
            max_time_s=max_time_s,
            durations_s=np.full(self.n_segments, np.nan),
            total_time_s=np.nan,
            energy_N2m2s=np.nan,
            mechanical_work_J=np.nan,
            peak_velocity_ratio=nan,
            peak_acceleration_ratio=nan,
            peak_jerk_ratio=nan,
            peak_torque_ratio=nan,
            peak_position_ratio=nan,
            iterations=iterations,
            solve_time_s=time.perf_counter() - start,
            trajectory=None,
            torque_limits_enforced=self.torque_limits,
            family=self.family.name,
            lower_bound_s=self.lower_bound_s,
            energy_model=self.energy_model,
        )


def _energy_value_dict(values) -> dict[str, float]:
    """``Solution.energy_values`` from an :class:`kinematics.EnergyValues`."""
    return {f"energy_{k}": v for k, v in values.to_dict().items() if k != "duration_s"}


def _as_real_array(value, name: str) -> np.ndarray:
    """``value`` as a float array; bool, complex, string or other non-numbers raise TypeError."""
    try:
        array = np.asarray(value)
    except ValueError:  # ragged nested lists
        raise ValueError(f"{name} must be a regular array of numbers, got {value!r}") from None
    if array.dtype == object:  # mixed: check the elements
        flat = list(np.ravel(array))
        if flat and all(isinstance(v, (int, float, np.integer, np.floating)) for v in flat):
            if not any(isinstance(v, (bool, np.bool_)) for v in flat):
                return np.asarray(flat, dtype=float).reshape(array.shape)
    elif array.dtype.kind in "iuf":
        return array.astype(float)
    kinds = {"b": "bool", "c": "complex", "U": "string", "S": "bytes", "O": "non-numeric"}
    raise TypeError(
        f"{name} must be real numbers, got {kinds.get(array.dtype.kind, array.dtype)} "
        f"values: {value!r}"
    )


def _check_positive(value, name: str) -> float:
    value = _as_real_array(value, name)
    if value.shape != ():
        raise ValueError(f"{name} must be a single number, got shape {value.shape}")
    value = float(value)
    if not np.isfinite(value) or value <= 0:
        raise ValueError(f"{name} must be finite and > 0, got {value}")
    return value


def _check_count(value, name: str) -> int:
    """A positive integer (an int or an integral float); bool and strings are refused."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.number)):
        raise TypeError(f"{name} must be a positive integer, got {type(value).__name__} {value!r}")
    if not np.isfinite(value) or int(value) != value or value < 1:
        raise ValueError(f"{name} must be a positive integer, got {value!r}")
    return int(value)


def _check_vector(value, name: str, dof: int) -> np.ndarray:
    array = _as_real_array(value, name)
    if array.shape not in ((), (dof,)):
        raise ValueError(f"{name} must be a number or {dof} values, got shape {array.shape}")
    array = np.broadcast_to(array, (dof,)).copy()
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return array


def _check_robot(robot) -> Robot:
    """A :class:`kinematics.Robot` with dynamics and mass (the energy objective needs both)."""
    if not isinstance(robot, Robot):
        raise TypeError(f"robot must be a kinematics.Robot, got {type(robot).__name__} {robot!r}")
    where = f"robot {robot.name!r} ({robot.source})"
    if robot.dynamics is None:
        raise ValueError(
            f"{where} has no dynamics: its file has no [dynamics] section, but the "
            "energy objective and the torques need one"
        )
    _check_energy_model(robot)
    return robot


def _check_energy_model(robot: Robot) -> None:
    """Raise when E = ∫Στ² dt cannot normalise the objective: a robot without mass.

    With zero moving mass (links and payload) there is no gravity or inertial torque,
    E is (nearly) zero and E/E_ref divides by zero deep inside IPOPT.
    """
    dyn = robot.dynamics
    total = dyn.total_mass_kg + dyn.payload.mass_kg
    if not total > 0.0:
        raise ValueError(
            f"robot {robot.name!r} ({robot.source}): total moving mass is {total} kg "
            "(links + payload); the energy objective needs a model with mass"
        )


def _check_limits(limits, robot: Robot) -> JointLimits:
    if not isinstance(limits, JointLimits):
        raise TypeError(
            f"limits must be a kinematics.JointLimits (None: the robot's), "
            f"got {type(limits).__name__} {limits!r}"
        )
    if limits.velocity.shape != (robot.n_joints,):
        raise ValueError(
            f"limits are for {limits.velocity.shape[0]} joints, the robot has {robot.n_joints}"
        )
    return limits


def _check_boundary(boundary: _Boundary, limits: JointLimits) -> None:
    """Boundary velocities/accelerations must lie within the velocity/acceleration limits."""
    for name in ("start_velocity", "end_velocity", "start_acceleration", "end_acceleration"):
        kind, unit = ("velocity", "rad/s") if "velocity" in name else ("acceleration", "rad/s²")
        value, limit = getattr(boundary, name), getattr(limits, kind)
        over = np.abs(value) > limit
        if np.any(over):
            j = int(np.argmax(over))
            raise ValueError(
                f"{name} of joint {j + 1} is {value[j]:.6g} {unit}, beyond its {kind} "
                f"limit {limit[j]:.6g} {unit}"
            )


def _check_references(references) -> tuple[float, float]:
    values = _as_real_array(references, "references")
    if values.shape != (2,):
        raise ValueError(f"references must be (T_ref s, E_ref (N·m)²·s), got {references!r}")
    return (
        _check_positive(values[0], "references[0] (T_ref)"),
        _check_positive(values[1], "references[1] (E_ref)"),
    )


def _check_ipopt_options(options) -> dict:
    """IPOPT options with the ``ipopt.`` prefix, each checked by IPOPT itself.

    An unknown name or a value of the wrong type would otherwise only fail at the
    end of the (expensive) NLP build. Each option is tried on a one-variable NLP
    (a few ms), so the message names the culprit.
    """
    if options is None:
        return {}
    if not isinstance(options, dict):
        raise TypeError(f"ipopt_options must be a dict, got {type(options).__name__} {options!r}")
    checked = {}
    x = ca.SX.sym("x")
    quiet = {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False}
    for key, value in options.items():
        if not isinstance(key, str) or not key:
            raise TypeError(f"ipopt_options keys must be option names, got {key!r}")
        name = key if key.startswith("ipopt.") else f"ipopt.{key}"
        try:
            ca.nlpsol("option_check", "ipopt", {"x": x, "f": x**2}, {**quiet, name: value})
        except RuntimeError as exc:
            reason = str(exc).strip().splitlines()[-1].split(": ", 1)[-1]
            raise ValueError(
                f"ipopt_options: IPOPT rejects {key!r} = {value!r} ({reason})"
            ) from None
        checked[name] = value
    return checked


def _check_waypoints(
    waypoints,
    dof: int,
    limits: JointLimits,
    minimum: int = 4,
    why: str = "the 5-3-5 spline needs at least 4 waypoints (quintic, cubic, quintic)",
) -> np.ndarray:
    """Waypoints (n+1, dof) as floats: finite, within the position limits, no repeats."""
    try:
        W = _as_real_array(waypoints, "waypoints")
    except ValueError:
        raise ValueError(f"waypoints must be a numeric (n+1, dof) array: {waypoints!r}") from None
    if W.ndim != 2 or W.shape[1] != dof:
        raise ValueError(f"waypoints must have shape (n+1, {dof}), got {W.shape}")
    if W.shape[0] < minimum:
        raise ValueError(f"{why}, got {W.shape[0]}")
    if not np.all(np.isfinite(W)):
        row, col = np.argwhere(~np.isfinite(W))[0]
        raise ValueError(f"waypoint {row} joint {col + 1} is not finite: {W[row, col]}")
    lower, upper = limits.position[:, 0], limits.position[:, 1]
    outside = (W < lower) | (W > upper)
    if np.any(outside):
        row, col = np.argwhere(outside)[0]
        raise ValueError(
            f"waypoint {row} joint {col + 1} = {W[row, col]:.6g} rad is outside its position "
            f"limits [{lower[col]:.6g}, {upper[col]:.6g}] rad"
        )
    repeated = np.all(np.diff(W, axis=0) == 0.0, axis=1)
    if np.any(repeated):
        i = int(np.argmax(repeated))
        raise ValueError(
            f"waypoints {i} and {i + 1} are identical; a zero-length segment has no "
            "well-defined duration (remove the repeated waypoint)"
        )
    return W
