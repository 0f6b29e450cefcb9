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
:math:`\\dot s \\ge 0` at each piece's middle. With ``time_law="linear_jerk"`` each
piece's jerk runs linearly in time from its own start value :math:`j_k` to its own end
value :math:`j^e_k` (two variables per piece; the terms :math:`(j^e_k - j_k)h_k^3/24`,
:math:`(j^e_k - j_k)h_k^2/6`, :math:`(j^e_k - j_k)h_k/2` join the three rows): it holds
the constant jerk, so on the same knots it is never slower, and its error falls faster
with the grid (where a jerk limit binds, the joint jerk follows it inside each piece to
second order instead of first). At every knot the joint rates follow by the chain rule
from the exact q', q'', q''' there (Verscheure et al. 2009: velocity and acceleration
are linear in (ṡ², s̈) at fixed s, torque :math:`\\tau = m(s)\\ddot s + c(s)\\dot s^2 + g(s)`
+ friction, here the robot's own :meth:`kinematics.Robot.rne_casadi`):

* velocity :math:`|q'_j v_k| \\le \\dot q_{j,\\max}`,
* acceleration :math:`|q''_j v_k^2 + q'_j a_k| \\le \\ddot q_{j,\\max}`,
* jerk (``jerk_limits``; Debrouwere et al. 2013) :math:`|q'''_j v_k^3 + 3 q''_j v_k a_k
  + q'_j j| \\le \\dddot q_{j,\\max}` for the jerk of both pieces that meet at the knot
  (q''' of each side at a piece boundary of the path),
* torque :math:`|\\tau_j| \\le \\tau_{j,\\max}` (on by default when the robot has torque
  limits), and the tool speed :math:`|p'(s_k)|\\, v_k \\le v_{tool}` when given.

Between the knots
-----------------
The rows hold at the knots and (``mid_rows``, default) the joint jerk also at a quarter,
the middle and three quarters of each piece, the tool speed at its middle: the law's ṡ,
s̈ at that fraction f of the piece's time (:math:`v_k + a_k f h_k + j_k (f h_k)^2/2`,
:math:`a_k + j_k f h_k`) with the joint path's q', q'', q''' at the same fraction of its
s-interval (no new variables; :data:`optim._path_nlp.INSIDE_FRACTIONS`); without jerk
limits the joint acceleration there instead of the jerk. With knot rows alone the optimum
chattered between the knots (s̈ alternating in sign from knot to knot at the tool-speed
limit of weld_seam), the refinement then tightened the rows and the motion was slower:
weld_seam's T_min 5.2370 -> 5.1393 s with the middle rows (100 knots), the 12-point
contour's 4.0742 -> 4.0675 s (120 knots). Every result is then checked independently of
the NLP (:meth:`PathProblem.check`): the joint motion of the returned trajectory by the
chain rule every ``check_period_s`` (0.5 ms) plus both sides of every knot, torque by
:func:`kinematics.dynamics.rne` at the same samples, the tool speed likewise
(:func:`optim._path_check.dense_ratios`: q and its s-derivatives by IK at fine path
parameters at most 0.1 mm apart, solved once per problem; the samples in between,
where the motion is slow, screened by their Hermite interpolant with its error bound
and solved by IK wherever a ratio comes within 1e-3 of its limit).
Where a limit is exceeded by more than 1e-6 relative, the rows of that limit and joint in
the piece are tightened by the ratio found (NLP bounds, nothing rebuilt) and the problem
is re-solved warm, up to ``refinement_rounds`` times; a trajectory that still violates
is a failed :class:`optim.Solution` (``Limit_Violation``) saying which limit, how much.

Warm solves
-----------
Every solve from a primal-dual point (a front's points, the refinement rounds, the
lexicographic stage 2) is screened (:mod:`optim._screen`, :meth:`PathProblem._ipopt`):
a KKT point of the full NLP, the optimum unchanged (the 12-point contour's 21-point ε
front 11.2 -> 6.4 s CPU, every T and E within 8e-10 of the unscreened front).

Objective
---------
:math:`w\\,T/T_{ref} + (1 - w)\\,E/E_{ref}` with :math:`T = \\sum h_k` and
:math:`E = \\int e_m(q, \\dot q, \\tau)\\,dt` of the energy model's integrand
(:class:`optim.EnergyObjective`), by the trapezoidal rule over the knots in time with its
Euler–Maclaurin end correction (the integrand's rates inside both ends of each piece,
:func:`optim._path_nlp.torque_rate_coefficients`: 6e-5 from the exact energy of the
12-point contour's minimum time, where the trapezoid alone was 0.59 % off);
the Solution's energies are the exact ones (:func:`kinematics.energy_values`) of the
motion along the Hermite interpolant of the fine IK samples
(:class:`planning.DenseJointPath`: q, q', q'' within its measured error bound, ~1e-8
of q''; the energies agree with IK at every sample to ~1e-11 relative).
:meth:`PathProblem.solve_min_time` is lexicographic (least energy at T ≤ T_min(1 + 1e-9)).
"""

from __future__ import annotations

import logging
import time
from dataclasses import replace
from functools import partial

import numpy as np

from planning import TimedJointPath, TimeLaw, dense_joint_path

from . import _path_nlp as _nlp
from . import _screen
from ._lexicographic import TIME_SLACK, cheaper_of, front_ends, least_energy, min_energy_start
from ._parallel import check_workers, map_forked
from ._path_check import (
    check_arguments,
    check_grid_points,
    check_static,
    check_warm_start,
    checked_limits,
    default_grid_points,
    dense_ratios,
    fine_samples,
    knot_grid,
    start_joints,
    tighten_used,
    tightening,
)
from ._path_grid import (
    REFINE_FRACTION,
    check_fraction,
    check_initial_law,
    check_knots,
    check_rounds,
    law_point,
    refine,
)
from ._path_solution import T_CAP_NONE, path_solution
from ._validation import check_time_cap, check_weight
from ._verify import failed
from .objective import objective_part
from .options import ProblemOptions
from .pareto import nearest_anchor
from .solution import Solution

__all__ = ["TIME_LAWS", "PathProblem", "refined_min_time"]

_log = logging.getLogger("optim.path_problem")

JERK_OFF_FACTOR = _nlp.JERK_OFF_FACTOR
#: The time laws of ``PathProblem(time_law=)`` (module docstring)
TIME_LAWS = tuple(_nlp.JERKS_PER_PIECE)
PATH_ENERGY_STARTS = ("min_time", "stretched")  # the ProblemOptions.energy_starts a path has
STRETCH = 1.15  # "stretched": the minimum-time law slowed by this factor
# a cold start that IPOPT ends as infeasible is retried: the same guess with the adaptive
# barrier (the contour task: 28 iterations, where the monotone one failed from the first
# two guesses), then slower guesses (the 12-point contour, 100 knots, jerk on: infeasible
# from the first, solved from the second)
_COLD_RETRIES = (("adaptive", 1.0), ("monotone", 4.0), ("monotone", 16.0))
_STRUCTURAL = ("eq_s", "eq_v", "eq_a", "monotone", "total_time")  # rows that are no limit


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
    grid_points : int, optional
        Knots placed by the local joint-limit time (more are added at the path's piece
        boundaries and near both ends); None: as many as that time asks for
        (:func:`optim._path_check.default_grid_points`: 120 on the 5-corner seam of
        ``benchmarks/bench_cartesian.py``, 202 on the paper's 12-point contour).
    knots_m : array_like, optional
        The knots themselves, m, instead of ``grid_points``: from 0 to the path's length,
        strictly increasing, with the path's piece boundaries (:meth:`refined` makes them).
    initial_law : planning.TimeLaw, optional
        A law along the same path whose values at the knots start every cold solve
        (:func:`optim._path_grid.law_point`); None: a slow smoothstep within the limits.
    options : optim.ProblemOptions, optional
        ``friction``, ``ipopt_options`` and ``energy_starts`` (those of
        :data:`PATH_ENERGY_STARTS`) are used.
    check_period_s : float
        Period of the independent dense check, s (at most 2 ms, the controller period;
        the samples it needs, at most 1 000 000, are counted before any is made).
    refinement_rounds : int
        Re-solves with tightened rows at most, per solve.
    mid_rows : bool
        Also bound the jerk inside each piece and the tool speed at its middle (module
        docstring).
    time_law : str
        "constant_jerk" (Constantinescu & Croft 2000) or "linear_jerk": each piece's
        jerk linear in time from a start to an end value of its own (the quartic
        :class:`planning.TimeLaw`; a superset, so never slower on the same grid), whose
        minimum time converges faster with the grid (module docstring).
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
        grid_points: int | None = None,
        options: ProblemOptions | None = None,
        check_period_s: float = 5e-4,
        refinement_rounds: int = 8,
        mid_rows: bool = True,
        time_law: str = "constant_jerk",
        knots_m=None,
        initial_law: TimeLaw | None = None,
    ) -> None:
        check_arguments(jerk_limits=jerk_limits, torque_limits=torque_limits, mid_rows=mid_rows,
                        refinement_rounds=refinement_rounds, options=options,
                        time_law=time_law, time_laws=TIME_LAWS)  # fmt: skip
        joints = start_joints(robot, path, q_start)
        check_grid_points(grid_points)
        self.time_law = time_law
        limits, torque_limits, self.tool_speed_m_s, self.check_period_s = checked_limits(
            robot, torque_limits, tool_speed_m_s, check_period_s)  # fmt: skip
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
        self._arguments = {"jerk_limits": self.jerk_limits, "torque_limits": self.torque_limits,
                           "tool_speed_m_s": self.tool_speed_m_s, "energy": energy,
                           "options": self.options, "check_period_s": self.check_period_s,
                           "refinement_rounds": self.refinement_rounds, "mid_rows": mid_rows,
                           "time_law": time_law}  # fmt: skip
        if knots_m is not None:
            if grid_points is not None:
                raise ValueError("give grid_points or knots_m, not both")
            self.knots_m = check_knots(knots_m, joints)
            self.grid_points = None  # refined() sets its problem's: the grid it started on
        else:
            if grid_points is None:
                grid_points = default_grid_points(joints, limits, self.tool_speed_m_s)
            self.grid_points = int(grid_points)
            self.knots_m = knot_grid(joints, limits, int(grid_points), self.jerk_limits,
                                     self.tool_speed_m_s)  # fmt: skip
        self._initial_law = check_initial_law(initial_law, joints)
        self.grid_refinements = 0  # rounds of refined() that made these knots
        self.n_segments = self.knots_m.size - 1
        self.family_name = "path_time_law"
        self.lower_bound_s = float("nan")
        self._right = joints.evaluate(self.knots_m, "right")
        self._left = joints.evaluate(self.knots_m, "left")
        self.mid_rows = bool(mid_rows)
        # the joint path inside each piece, where the middle rows bound the jerk
        self._inside = tuple(
            (f, joints.evaluate((1 - f) * self.knots_m[:-1] + f * self.knots_m[1:], "right"))
            for f in (_nlp.INSIDE_FRACTIONS[self.time_law] if self.mid_rows else ())
        )
        check_static(robot, self._right, limits, self.torque_limits, self.knots_m)
        self._fine = fine_samples(joints, limits, self.knots_m, self.check_period_s,
                                  self.tool_speed_m_s)  # fmt: skip
        # the same joint path, its Taylor start points the fine samples: IK at any s
        # converges in one or two Newton steps (the values are those of joint_path)
        self._dense_joints = replace(joints, grid=self._fine)
        # the energy pass's q, q', q'' between the fine samples (planning.DenseJointPath:
        # Hermite, error measured on every 8th interval; 3e-9 of q'' on the seam)
        self._interp = dense_joint_path(joints, self._fine, error_stride=8)
        self._optima = None
        self._min_time = None  # the cold lexicographic minimum time, once solved
        self._solver = None
        self._references = None
        self._scale = None  # _energy_scale, once the NLP is built
        self._x_init = self._initial_guess()

    # --- construction -------------------------------------------------------------

    @property
    def _n(self) -> int:
        return self.knots_m.size

    def _split(self, x):
        return _nlp.split(self, x)

    def _rates(self, v, a, j, sample):
        return _nlp.rates(self, v, a, j, sample)

    def _build(self) -> None:
        _nlp.build(self)

    def _bounds(self, cap: float, tighten: dict) -> tuple[np.ndarray, np.ndarray]:
        return _nlp.bounds(self, cap, tighten)

    def _initial_guess(self, slowdown: float = 1.0) -> np.ndarray:
        if self._initial_law is None:
            return _nlp.initial_guess(self, slowdown)
        x = law_point(self.knots_m, self._initial_law, _nlp.JERKS_PER_PIECE[self.time_law])
        return x if slowdown == 1.0 else _nlp.slowed(self, x, slowdown)

    def refined(self, solution: Solution | None = None, *, fraction: float = REFINE_FRACTION,
                rounds: int = 1) -> PathProblem:  # fmt: skip
        """The same problem on finer knots: the ``fraction`` of the pieces with the most
        slack time (no enforced limit active, :func:`optim._path_grid.slack_time`) in
        ``solution`` bisected in s; every cold solve starts from ``solution``'s law slowed
        by :data:`optim._path_grid.REFINE_START_SLOWDOWN` (on these knots exactly the same
        motion, before the slowdown). ``solution``: a successful solve of this problem;
        None: its first-stage minimum time (``solve_min_time(lexicographic=False)``).
        ``rounds`` > 1 refines the result again from its own first-stage minimum time.
        A pure function of the arguments; a failed solve raises ValueError with its message.
        The result's ``grid_points`` is this problem's and ``grid_refinements`` counts the
        rounds since the problem built on them (None and 0 for ``knots_m`` given)."""
        return refine(self, solution, check_fraction(fraction), check_rounds(rounds))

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
    def _energy_scale(self) -> float:  # that of the smoothstep on every grid and start
        if self._scale is None:  # once: the NLP's energy of the 20 001-point smoothstep
            if self._solver is None:  # a warm first solve asks before _solve builds
                self._build()
            self._scale = max(float(self._eval(_nlp.initial_guess(self))[1]), 1e-12)
        return self._scale

    # --- solves --------------------------------------------------------------------

    def solve_min_time(self, *, warm_start=None, lexicographic: bool = True,
                       exact: bool = True) -> Solution:  # fmt: skip
        """The least-energy motion among the fastest: min T, then min E with
        T ≤ T_min (1 + :data:`optim._lexicographic.TIME_SLACK`) from the first stage's optimum
        (``lexicographic=False``: the first stage alone, whichever fastest motion IPOPT
        ends at, with exact energies unless ``exact=False``: NaN, a cheaper T_min)."""
        check_warm_start(warm_start)
        if not lexicographic:
            return self._solve(1.0, 1.0, 1.0, T_CAP_NONE, warm_start, weight=1.0, exact=exact)
        if warm_start is None:  # cold: a pure function of the problem, solved once
            if self._min_time is None:
                self._min_time = self._lexicographic_min_time(None)
            return self._min_time
        return self._lexicographic_min_time(warm_start)

    def _lexicographic_min_time(self, warm_start) -> Solution:
        """Stage 1 (min T), then stage 2 (min E at T ≤ T₁(1 + δ)) from its optimum; the
        result says so (``first_stage_time_s``, ``first_stage_iterations``,
        ``time_slack``, its message) and counts both stages' iterations and solve time,
        as :func:`optim._lexicographic.min_time` does for joint waypoints. Stage 1 skips
        the exact energies (``first_stage_energy`` is NaN; the message gives its NLP
        energy)."""
        fastest = self._solve(1.0, 1.0, 1.0, T_CAP_NONE, warm_start, weight=1.0, exact=False)
        if not fastest.success:
            return fastest
        t1, e1 = fastest.total_time_s, fastest.nlp_objective_energy
        cap = t1 * (1.0 + TIME_SLACK)
        second = self._solve(0.0, 1.0, self._energy_scale, cap, fastest, weight=1.0,
                             t_cap_label=cap)  # fmt: skip
        kept = second.success and second.nlp_objective_energy <= e1
        # else stage 1's optimum, now with exact energies (re-solved: 47 iterations, weld_seam)
        final = second if kept else self._verified(
            fastest.warm_start["x0"], True, fastest.status, 0, 1.0, None, T_CAP_NONE,
            time.perf_counter(), fastest.warm_start, trajectory=fastest.trajectory)  # fmt: skip
        runs = (fastest, second) if kept else (fastest, second, final)
        if kept:
            saved = 1.0 - second.nlp_objective_energy / e1
            how = (f"stage 2 least energy at T ≤ T₁·(1 + {TIME_SLACK:g}) saved {saved:.3%} of "
                   f"the NLP energy")  # fmt: skip
        else:
            why = "gained nothing" if second.success else f"failed ({second.status})"
            how = f"stage 2 {why}: stage 1 kept"
        return replace(
            final,
            message=f"{final.message}; lexicographic: stage 1 T₁ = {t1:.12g} s, {how}",
            first_stage_time_s=t1,
            first_stage_iterations=fastest.iterations,
            time_slack=TIME_SLACK,
            iterations=sum(run.iterations for run in runs),
            solve_time_s=sum(run.solve_time_s for run in runs),
        )

    def solve_min_energy(self, max_time_s: float | None = None, *, warm_start=None) -> Solution:
        """Minimise E subject to T ≤ ``max_time_s`` (None or inf: no cap).

        ``warm_start`` None (default): from the nearer end of the front
        (:meth:`single_objective_optima`; without a cap, its minimum-energy end, so the
        result is the front's energy anchor re-solved, whatever start that one won from)."""
        check_warm_start(warm_start)
        limit = check_time_cap(max_time_s)  # inf: no cap, the NLP's bound T_CAP_NONE
        cap = min(limit, T_CAP_NONE)
        anchor = None
        if warm_start is None:
            warm_start = min_energy_start(self.single_objective_optima(), limit)
            anchor = None if np.isfinite(limit) else warm_start
        result = self._solve(0.0, 1.0, self._energy_scale, cap, warm_start, max_time_s=max_time_s)
        return result if anchor is None else cheaper_of(result, anchor)

    def solve(self, weight: float, *, warm_start=None) -> Solution:
        """Minimise w·T/T_ref + (1 − w)·E/E_ref."""
        check_warm_start(warm_start)
        weight = check_weight(weight)
        t_ref, e_ref = self.references
        if warm_start is None:
            warm_start = nearest_anchor("weighted", weight, self.single_objective_optima())
        return self._solve(weight, t_ref, e_ref, T_CAP_NONE, warm_start, weight=weight)

    def single_objective_optima(self, *, workers: int = 1) -> tuple[Solution, Solution]:
        """(minimum-time, minimum-energy) solutions, cached: the ends of every front.

        The minimum energy is solved from each start of ``options.energy_starts`` a path has
        (:data:`PATH_ENERGY_STARTS`: the minimum-time motion, and it slowed by :data:`STRETCH`)
        on ``workers`` processes (:func:`optim._parallel.map_forked`, the same bits), the least
        exact energy winning (:func:`optim._lexicographic.least_energy`): the s-grid NLP is not
        convex (the slowed start: 1.45e-5 lower on the 12-point contour, as low as a cold start
        in 2–5× less time on five paths). A minimum energy no lower than the fastest motion's
        (a local minimum of its refined NLP) makes the fastest motion both ends, one faster and
        no costlier makes itself both (:func:`optim._lexicographic.front_ends`)."""
        check_workers(workers)
        if self._optima is None:
            fastest = self.solve_min_time()
            names = [n for n in self.options.energy_starts if n in PATH_ENERGY_STARTS]
            starts = [self._energy_start(n, fastest) for n in names or ["min_time"]]
            solve = partial(self._solve, 0.0, 1.0, self._energy_scale, T_CAP_NONE)
            self._optima = front_ends(fastest, least_energy(map_forked(solve, starts, workers)))
        return self._optima

    def _energy_start(self, name: str, fastest: Solution):
        """A start of the minimum energy: the minimum time or its law slowed by :data:`STRETCH`
        (None, the initial guess, if it failed)."""
        if name == "min_time" or not fastest.success:
            return fastest if fastest.success else None
        return {"x0": _nlp.slowed(self, np.asarray(fastest.warm_start["x0"], float), STRETCH)}

    def _start_point(self, warm_start) -> tuple[dict, dict]:
        """(IPOPT start, row tightening factors) of a warm start: a Solution of this
        problem or its ``warm_start`` dict (the primal-dual point and the factors it was
        solved with, ``tighten_<limit>``), else the initial guess and no tightening."""
        rows = {"jerk": 2 * (self._n - 1)}  # the start and end jerk row of every piece
        tighten = {k: np.ones((rows.get(k, self._n), size // rows.get(k, self._n)))
                   for k, size in self._kinds
                   if k not in _STRUCTURAL and k not in _nlp.MID_ROWS}  # fmt: skip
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
        """One solve with its refinement rounds (the warm ones screened, :meth:`_ipopt`)."""
        if self._solver is None:
            self._build()
        start = time.perf_counter()
        point, tighten = self._start_point(warm_start)
        cold = point.get("x0") is self._x_init
        retries = list(_COLD_RETRIES) if cold else []  # (barrier, slowdown of the guess)
        iterations, solver, found = 0, self._solver, {}
        for _ in range(self.refinement_rounds + 1 + len(retries)):
            dense = None
            lbg, ubg = self._bounds(cap, tighten)
            args = {"p": [w, t_ref, e_ref], "lbx": self._lbx, "ubx": self._ubx, "lbg": lbg,
                    "ubg": ubg, **point}  # fmt: skip
            result, stats = self._ipopt(solver, args)
            solver = self._solver  # every round after the first: warm, monotone
            iterations += int(stats.get("iter_count", 0))
            x = np.asarray(result["x"]).ravel()
            status = str(stats.get("return_status", "unknown"))
            converged = bool(stats.get("success", False)) and np.all(np.isfinite(x))
            point = {"x0": x, "lam_x0": np.asarray(result["lam_x"]).ravel(),
                     "lam_g0": np.asarray(result["lam_g"]).ravel()}  # fmt: skip
            _log.debug("round: %s, T = %.9g, iterations %d", status, np.sum(self._split(x)[2]),
                       stats.get("iter_count", 0))  # fmt: skip
            if not converged and retries and not np.any(tighten_used(tighten)):
                strategy, slowdown = retries.pop(0)  # a cold start failed: retried
                point = {"x0": self._initial_guess(slowdown)}
                solver = _nlp.solver(self, strategy)
                continue
            if not converged or np.any(self._split(x)[2] <= 0):
                break
            trajectory = self.trajectory(x)
            dense = self.check(trajectory)
            worst = tightening(trajectory, dense, self._enforced())
            _log.debug("violations: %s", {k: float(1 / np.min(f)) for k, f in worst.items()})
            if not worst:
                break
            for kind, factor in worst.items():  # tighten the rows of the violating pieces
                tighten[kind] = tighten[kind] * factor
            found = {k: float(np.max(dense[k][1])) for k in worst}
        point.update({f"tighten_{k}": f for k, f in tighten.items()})
        cap_label = cap if t_cap_label is None else t_cap_label
        solution = self._verified(x, converged, status, iterations, weight, max_time_s,
                                  cap_label, start, point, exact, dense,
                                  trajectory if dense is not None else None)  # fmt: skip
        if found and not converged:  # say why a re-solve after a tightening failed
            seen = ", ".join(f"{k} {r:.6f}" for k, r in found.items())
            at = f" at T ≤ {cap:.9g} s" if cap < T_CAP_NONE else ""
            why = (f"{solution.message}, after the dense check found peak/limit {seen} between "
                   f"the knots and the rows there were tightened: the tightened NLP{at} may "
                   "have no solution")  # fmt: skip
            solution = replace(solution, message=why)
        return solution

    def _ipopt(self, solver, args: dict) -> tuple[dict, dict]:
        """(result, stats) of one IPOPT call ``solver(**args)``.

        A warm call (a start with multipliers, the warm solver) is screened when
        :data:`optim._screen.ENABLED`: IPOPT on the rows within :data:`optim._screen.MARGIN`
        of a bound at the warm start only (the equalities always), then every row checked
        at the result and the left-out rows near or over a bound added and re-solved until
        none is, else the full solver from the same start
        (:meth:`optim._screen.Screening.solve`); the screened solves from a small barrier
        (:data:`optim._path_nlp.WARM_SCREENED_OPTIONS`). The result is a KKT point of the
        full NLP (the left-out rows hold with room to spare, zero multipliers), and goes
        through the same dense check and refinement as any other. Why: at a warm front
        point of the 12-point contour (129 knots, 5 139 rows) IPOPT's own work was ~90 % of
        the solve and grows with the rows, of which a few hundred are near a bound.
        """
        if _screen.ENABLED and "lam_g0" in args and solver is self._solver:
            screening = _screen.screening(self, lambda: _nlp.parts(self))
            return screening.solve(solver, args, _nlp.WARM_SCREENED_OPTIONS)
        result = solver(**args)
        return result, solver.stats()

    # --- the independent check ------------------------------------------------------

    def law(self, x) -> TimeLaw:
        v, a, h, j, je = self._split(np.asarray(x, float))
        return TimeLaw(np.concatenate([[0.0], np.cumsum(h)]), self.knots_m.copy(), v.copy(),
                       a.copy(), j.copy(), self.joints.length_m,
                       None if je is None else je.copy())  # fmt: skip

    def trajectory(self, x) -> TimedJointPath:
        return TimedJointPath(self._dense_joints, self.law(x))

    def check(self, trajectory: TimedJointPath) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Every limit's ratio at dense samples: {name: (times s (M,), ratios (M, n))};
        see :func:`optim._path_check.dense_ratios`."""
        return dense_ratios(
            trajectory, self._fine, self._left, self.knots_m, self.robot, self.limits,
            friction=self.options.friction, tool_speed_m_s=self.tool_speed_m_s,
            check_period_s=self.check_period_s, path=self.joints.path,
            interpolant=self._interp,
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

    def _verified(self, *args, **kwargs) -> Solution:
        return path_solution(self, *args, **kwargs)

    def _failed(self, status, message, weight, max_time_s, start, iterations=0) -> Solution:
        """A failed Solution that says why (:func:`optim._verify.failed`)."""
        return failed(self, status, message, weight, max_time_s, start, iterations)


def refined_min_time(problem: PathProblem, rounds: int) -> tuple[PathProblem, Solution]:
    """(problem, minimum time) of ``problem`` (an :class:`optim.PathProblem`) with its grid
    refined ``rounds`` times (:meth:`optim.PathProblem.refined`; 0: as it is), taken on
    the finest grid whose :meth:`~optim.PathProblem.solve_min_time` succeeds. A refined
    grid whose own first-stage minimum time fails is neither refined further nor used;
    where the finest grid's lexicographic minimum time fails, the grid before it is
    tried (the returned problem's ``grid_refinements`` says which was kept). Where none
    succeeds: ``problem`` and its failed Solution, which says why."""
    grids = [problem]
    for _ in range(check_rounds(rounds, 0)):
        try:
            grids.append(grids[-1].refined())
        except ValueError:  # that grid's first-stage minimum time failed: dropped
            if len(grids) > 1:
                grids.pop()
            break
    for grid in reversed(grids):
        solution = grid.solve_min_time()
        if solution.success:
            break
    return grid, solution
