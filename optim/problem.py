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
the starts of ``energy_starts``, the least exact energy winning), or given by the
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
A problem is assembled from parts, each an object the user may make and pass (a name
is a shortcut for the default part):

* a **family** (:mod:`optim.families`; ``family=Quintic(via_points_per_segment=1)`` or
  ``"quintic"``): its pieces as CasADi functions of its decision variables, its knot
  states and continuity rows, its numeric trajectory;
* **limits** (:mod:`optim.constraints`): the robot's position, velocity, acceleration,
  jerk, optional snap and torque, plus any limit part given as ``constraints=[...]``,
  each giving its NLP rows and its own exact verification (:mod:`optim._verify`);
* the **objective**'s energy model (:mod:`optim.objective`; ``objective=`` or
  ``energy=``);
* the numerical **options** (:class:`optim.ProblemOptions`; ``options=`` or keywords).

The problem composes them and knows none by name. The rows are kept in a named block
registry (``problem.blocks``: ``"continuity"``, ``"hull"``, ``"total_time"``,
``"segment_durations"``, ``"torque"``, ``"extra_torque"``). The solve loop is in
:mod:`optim._solve`, the argument checks in :mod:`optim._validation` (with the size
limits that guard every allocation, ``SIZE_LIMITS``).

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
import time

import casadi as ca
import numpy as np

from kinematics import JointLimits, Robot
from planning import PiecewisePolynomial

from ._compiled import use_compiled
from ._durations import duration_bounds, initial_durations
from ._lexicographic import cheaper_of, min_energy_start, min_time, optima
from ._parallel import check_workers
from ._solve import decision_vector, make_solver, solve_rounds
from ._validation import (
    as_real_array,
    check_limits,
    check_rest_torque,
    check_robot,
    check_size,
    check_time_cap,
    check_warm_start,
    check_waypoints,
    check_weight,
)
from ._verify import failed
from .constraints import limit_parts
from .families import family_spec
from .lower_bound import time_lower_bound
from .objective import objective_part
from .options import DEFAULT_IPOPT_OPTIONS, Boundary, ProblemOptions, split_keywords
from .pareto import nearest_anchor
from .solution import Evaluation, Solution

__all__ = ["ReferenceSolveError", "TimeEnergyProblem"]

_T_CAP_NONE = np.inf


class ReferenceSolveError(RuntimeError):
    """A single-objective optimum (the normalisers T_ref, E_ref) could not be found."""


class TimeEnergyProblem:
    """The time–energy NLP of one task, built once and re-solved.

    Parameters
    ----------
    robot : kinematics.Robot
        Robot with inertial parameters (``robot.rne_casadi`` is used).
    waypoints : array_like, shape (n+1, dof)
        Joint waypoints, rad; at least 4 (first, last and one middle segment), at most
        10 000.
    limits : kinematics.JointLimits, optional
        Defaults to ``robot.limits``.
    family : str or family part
        The trajectory family (:mod:`optim.families`): ``Hybrid535(formulation)``, the
        paper's 5-3-5 (x = the segment durations); ``Quintic(via_points_per_segment)``,
        one quintic per piece with free knot velocity and acceleration (C²);
        ``Septic(via_points_per_segment)``, free knot jerk too (C³). The names
        ``"hybrid535"``, ``"quintic"``, ``"septic"`` are shortcuts, with the keywords
        ``via_points_per_segment`` (k ≥ 0 free knots inside every segment, ≤ 100) and
        ``formulation`` ({"auto", "dense", "lifted"}, module docstring).
    constraints : sequence of limit parts
        Limits beyond the robot's (:mod:`optim.constraints`: any object with ``name``,
        ``order``, ``piece_rows`` and ``ratio``): imposed on every piece, verified
        exactly, reported in ``Solution.limit_ratios`` and required by ``success``.
    objective : EnergyObjective or str, optional
        The energy model E of the objective (:mod:`optim.objective`,
        :func:`optim.objective.energy_objective`); the keywords ``energy`` (a model
        name: ``"torque_squared"`` (∫Στ² dt, (N·m)²·s, the default), ``"copper_loss"``,
        ``"electrical_regen"``, ``"electrical_no_regen"``,
        ``"mechanical_positive_work"`` (J); the electrical ones need ``robot.drives``)
        and ``energy_smoothing_W`` (``s`` of the smooth max(·, 0) in the NLP, W) are
        shortcuts. ``E_ref`` and ``references[1]`` are in its unit.
    options : ProblemOptions, optional
        Numerical options (:class:`optim.ProblemOptions`); each of its fields may also be
        given as a keyword (which then wins): ``quadrature_nodes`` (Gauss–Legendre
        nodes per segment for E in the NLP), ``hull_subdivisions`` (sub-intervals per
        segment for the Bernstein bounds), ``torque_nodes`` (points per segment where
        the torque bound is imposed), ``torque_refinement_nodes`` (extra torque nodes
        per segment a solve may add where the dense check finds a violation),
        ``min_duration_s`` / ``max_duration_s`` (bounds on each segment duration; the
        lower one defaults to the largest of 1 ms and maxⱼ |Δqⱼ| / vⱼ, the upper one to
        20× the initial guess), ``references`` ((T_ref s, E_ref); default: the
        single-objective optima), ``friction``, ``ipopt_options`` (e.g.
        ``{"tol": 1e-10}``) and ``compiled`` (the node derivatives as C code compiled
        once and cached, :mod:`optim._compiled`; bit-identical to CasADi's virtual
        machine, several times faster; default ``$TIME_ENERGY_COMPILE`` ("0"/"1") if
        set, else whenever a C compiler is found).

    Other Parameters
    ----------------
    snap_limit_rad_s4 : float or array_like, optional
        Keyword: |q⁗ⱼ| ≤ limit everywhere (rad/s⁴), imposed and verified like the rates.
    torque_limits : bool, optional
        Keyword: bound |τⱼ| ≤ ``limits.torque``. Default: on whenever the limits have
        torque values; ``False`` turns it off (``Solution.torque_limits_enforced`` then
        says so, and the torque ratio is still reported).
    start_velocity, start_acceleration, end_velocity, end_acceleration : array_like
        Keywords: boundary conditions of the end segments, (dof,) or scalar.

    Raises
    ------
    TypeError, ValueError
        One line naming the argument and value, before anything is built: a robot
        without dynamics or mass, waypoints outside the limits, a size beyond
        :data:`optim._validation.SIZE_LIMITS`, a rate limit so small that a segment
        would last over 1e9 s, a torque limit (enforced) below the gravity torque at an
        end waypoint where the trajectory rests, an unknown keyword, ….
    """

    def __init__(
        self,
        robot: Robot,
        waypoints,
        limits: JointLimits | None = None,
        *,
        family="hybrid535",
        constraints=(),
        objective=None,
        options: ProblemOptions | None = None,
        **keywords,
    ) -> None:
        routed = split_keywords(keywords)
        self.robot = check_robot(robot)
        energy = routed["objective"]
        self.energy_objective = objective_part(robot, objective, energy.get("energy"),
                                               energy.get("energy_smoothing_W"))  # fmt: skip
        self.limits = check_limits(robot.limits if limits is None else limits, robot)
        self.waypoints = check_waypoints(waypoints, robot.n_joints, self.limits)
        self.dof = self.waypoints.shape[1]
        self.n_segments = self.waypoints.shape[0] - 1
        spec = family_spec(family, **routed["family"])
        check_size(spec.n_pieces(self.n_segments), "pieces of the trajectory", "pieces")
        self.constraints, self.torque_constraint = limit_parts(
            self.limits, self.waypoints, constraints, **routed["limits"]
        )
        self.boundary = Boundary.checked(self.dof, self.limits, **routed["boundary"])
        self.torque_limits = self.torque_constraint is not None
        check_rest_torque(robot, self.waypoints, self.limits, self.boundary, self.torque_limits)
        options = ProblemOptions() if options is None else options
        if not isinstance(options, ProblemOptions):
            raise TypeError(f"options must be an optim.ProblemOptions, got {options!r}")
        if routed["options"]:
            options = dataclasses.replace(options, **routed["options"])
        self.options = options
        self.friction = options.friction
        self.quadrature_nodes = options.quadrature_nodes
        self.hull_subdivisions = options.hull_subdivisions
        self.torque_nodes = options.torque_nodes
        # extra torque nodes per segment (NLP parameters); none without torque limits
        self._slots = options.torque_refinement_nodes if self.torque_limits else 0

        self._compile_requested = options.compiled  # None: automatic, falls back on failure
        self.compiled = use_compiled(options.compiled)
        self.family = spec.make(self)
        self.formulation = self.family.formulation
        durations = self._initial_guess()
        self._segment_lower, self._segment_upper = self._duration_bounds(
            options.min_duration_s, options.max_duration_s
        )
        durations = np.clip(durations, self._segment_lower, self._segment_upper)
        self._lower, self._upper = self.family.bounds(self._segment_lower, self._segment_upper)
        self._x_init = np.clip(self.family.initial_guess(durations), self._lower, self._upper)
        self._references = None
        if options.references is not None:
            self.set_references(*options.references)
        self._warm: dict | None = None
        self._optima: tuple[Solution, Solution] | None = None
        self._cold_min_time: tuple | None = None  # (Solution, its warm point, its nodes)

        start = time.perf_counter()
        self._build(options.ipopt_options)
        self.build_time_s = time.perf_counter() - start

    # --- public API ----------------------------------------------------------

    @property
    def n_var(self) -> int:
        """Number of decision variables of the family (5-3-5: the segment durations)."""
        return self.family.n_var

    @property
    def family_name(self) -> str:
        """The family's name (``"hybrid535"``, ``"quintic"``, ``"septic"``, or a part's)."""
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
        at_rest = all(self.boundary.at_rest())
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
        return decision_vector(self, solution)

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
        x = as_real_array(x, "x")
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

    def single_objective_optima(self, *, workers: int = 1) -> tuple[Solution, Solution]:
        """(minimum-time, minimum-energy) solutions: the two ends of every front.

        Solved once, deterministically, and cached; they also give the default
        normalisers T_ref and E_ref. The minimum time is lexicographic and starts cold
        (:meth:`solve_min_time`). The minimum energy is solved from each start of
        ``energy_starts`` (default: the minimum-time optimum, the initial guess, the
        minimum-time durations stretched by 1.15 and the stop-and-go timing) and the
        least exact energy wins (the first on a tie; :func:`optim._lexicographic.optima`):
        E is not convex in the durations (on the Puma 560 cycle the starts end 1.2 %
        apart); the starts' spread is kept as ``energy_spread`` and, beyond 1e-6, said in
        the message. Where that motion is faster than the minimum time and no costlier, it
        is both ends (:func:`optim._lexicographic.front_ends`); :meth:`solve_min_time`
        still returns its own. ``workers``: processes for the minimum energy's starts
        (:func:`optim._parallel.map_forked`; the same bits for every count).
        """
        check_workers(workers)
        if self._optima is None:
            self._optima = optima(self, workers=workers)
        return self._optima

    def solve(self, weight: float, *, warm_start: bool | Solution | None = None) -> Solution:
        """Minimise w·T/T_ref + (1−w)·E/E_ref (w ∈ [0, 1]).

        ``warm_start``: None (default) starts from the nearer single-objective optimum
        (w ≥ 0.5: the minimum-time one; w = 1 and w = 0 are those optima), so the
        result depends on the problem and w only; a :class:`Solution` of this problem
        starts there; True from the previous converged solve (history-dependent); False
        from the initial guess.
        If the normalisers cannot be computed the result is a failed Solution with
        status ``Reference_Failed``.
        """
        check_warm_start(warm_start, self.n_var)
        weight = check_weight(weight)
        if self._infeasible_reason is not None:  # the solve reports it
            return self._solve(weight, 1.0, 1.0, _T_CAP_NONE, False, weight=weight)
        try:
            t_ref, e_ref = self.references
        except ReferenceSolveError as exc:
            return self._failed("Reference_Failed", str(exc), weight, None, time.perf_counter())
        if warm_start is None:
            anchors = self.single_objective_optima()
            if weight in (0.0, 1.0):  # an end of the front: the anchor itself
                return dataclasses.replace(anchors[0 if weight else 1], weight=weight)
            warm_start = nearest_anchor("weighted", weight, anchors)
        return self._solve(weight, t_ref, e_ref, _T_CAP_NONE, warm_start, weight=weight)

    def solve_min_time(self, *, warm_start: bool | Solution | None = None) -> Solution:
        """Least energy among the minimum-time trajectories (w = 1), without the references.

        Two stages (:func:`optim._lexicographic.min_time`): minimise T (T₁), then the
        energy subject to T ≤ T₁·(1 + 1e-9), warm; the Solution records T₁, stage 1's
        energy and δ. ``warm_start`` None (default) or False: from the initial guess; that
        cold solve is a pure function of the problem, so it is solved once and kept (the
        fronts' time anchor reuses it).
        """
        check_warm_start(warm_start, self.n_var)
        if warm_start is not None and warm_start is not False:
            return min_time(self, warm_start)
        if self._cold_min_time is None:
            solution = min_time(self, False)
            nodes = self.__dict__.get("_refinement")  # later solves change it in place
            self._cold_min_time = (solution, self._warm, _copied(nodes))
        solution, self._warm, nodes = self._cold_min_time
        if nodes is not None:  # what a history-dependent warm_start=True continues from
            self._refinement = _copied(nodes)
        return solution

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
        check_warm_start(warm_start, self.n_var)
        cap = check_time_cap(max_time_s)  # None: no cap, inf
        anchor = None
        if warm_start is None:
            warm_start = min_energy_start(self.single_objective_optima(), cap)
            anchor = None if np.isfinite(cap) else warm_start
        result = self._solve(0.0, 1.0, self._energy_scale, cap, warm_start, max_time_s=max_time_s)
        return result if anchor is None else cheaper_of(result, anchor)

    # --- construction ----------------------------------------------------------

    def _initial_guess(self) -> np.ndarray:
        """Durations that satisfy the limits (:func:`optim._durations.initial_durations`)."""
        return initial_durations(self.waypoints, self.limits, self.boundary)

    def _duration_bounds(self, lower, upper, durations=None) -> tuple[np.ndarray, np.ndarray]:
        """Per-segment duration bounds; records (not raises) limits that make them empty."""
        initial = self._initial_guess if durations is None else (lambda: durations)
        lo, hi, self._infeasible_reason = duration_bounds(self.waypoints, self.limits, lower,
                                                          upper, initial)  # fmt: skip
        return lo, hi

    def _build(self, ipopt_options: dict) -> None:
        options = {**DEFAULT_IPOPT_OPTIONS, **ipopt_options}
        built = self.family.build(options, self._segment_lower, self._segment_upper)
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
        return make_solver(self)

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
        return self.family.x_of_z(z)

    def _evaluate_many(self, count: int) -> ca.Function:
        if count not in self._eval_cache:
            self._eval_cache[count] = self._eval_fn.map(count, "serial")
        return self._eval_cache[count]

    # --- solving (optim._solve) and checking (optim._verify) ----------------------

    def _solve(self, w, t_ref, e_ref, t_cap, warm_start, *, weight=None, max_time_s=None):
        """IPOPT, then torque refinement rounds (:func:`optim._solve.solve_rounds`)."""
        return solve_rounds(self, w, t_ref, e_ref, t_cap, warm_start, weight=weight,
                            max_time_s=max_time_s)  # fmt: skip

    def _failed(self, status, message, weight, max_time_s, start, iterations=0) -> Solution:
        """A failed Solution that says why (:func:`optim._verify.failed`)."""
        return failed(self, status, message, weight, max_time_s, start, iterations)


def _copied(arrays):
    """A copy of a tuple of arrays (None stays None)."""
    return None if arrays is None else tuple(np.array(a) for a in arrays)
