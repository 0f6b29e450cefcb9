"""Each corner's blend chosen for the fastest motion along the path: an outer search.

The path of :func:`planning.smooth_corners` is fixed once its blends are: their shape
parameters (``shape_params``, e.g. the septic blend's ``reach`` and ``spread``) and
size (``blend_fraction``, a fraction of the largest blend the tolerance and the
no-overlap rule allow), per corner, all in (0, 1]. :func:`choose_corner_blends` makes
them decision variables of the minimum-time problem,

.. math:: \\min_{x \\in [x_{lo}, 1]^m} T_{min}(x), \\qquad x = (x_{c,p})_{c \\in
          \\text{corners},\\, p \\in \\text{vary}},

where :math:`T_{min}(x)` is :meth:`optim.PathProblem.solve_min_time` (jerk, velocity,
acceleration and torque limits) along the joint path of the blends :math:`x`.

What it is, honestly
--------------------
An *outer, derivative-free* optimisation, not one NLP: the joint path goes through
inverse kinematics, so the blend geometry cannot be written into the s-grid problem.
The outer loop is a compass (coordinate) search with step halving (Kolda, Lewis &
Torczon, "Optimization by direct search", SIAM Review 45(3), 2003, section 3): from
the start, try each coordinate ± ``step`` in turn, keep the first improvement, and
halve the step after a sweep without one, until the step is below ``min_step`` or
``max_evaluations`` solves are used; first with one parameter of every corner moved
together (a shared shape), then each corner's own. Each inner solve is a cheap
PathProblem: ``coarse_grid`` knots, its dense check every ``coarse_check_s``, the
first (minimum-time) stage only and no exact energies; a solve that fails (or a blend
that cannot be built) counts as +inf. The result is a local optimum of the
coarse-grid time, found by a budgeted search; nothing claims it is global. Every
candidate path is a :func:`planning.smooth_corners` path, so the tolerance holds by
construction (and is checked densely by the tests).

Candidate starts, and what is guaranteed
----------------------------------------
Before the search, every *candidate start* is solved on the grid the choice is judged
on (``fine_grid``, the lexicographic :meth:`~optim.PathProblem.solve_min_time`, the
dense check of every limit at ``check_period_s``): ``start`` first, then
``candidates``; by default (septic blends with ``reach`` and ``spread`` varied) the
quintic Hermite blend of the issue's reference, which *is* the septic of ``reach``
13/14 and ``spread`` 10/13 (:mod:`planning._polynomial_blend`, the same curve), at
full size. The search starts from the fastest of them there, and its winner is
re-solved on ``fine_grid``; the choice is the fastest successful one of the winner and
all candidate starts on ``fine_grid`` (ties: the earlier, ``start`` first). So, by
construction,

    T_fine(choice) ≤ T_fine(every successfully solved candidate start),

in particular never slower than the default blend nor than the quintic reference on
the grid it is judged on, whatever the search does. The search's coarse grid only
steers it: T_min is ranked differently on a coarse and a fine grid (a finer grid
tightens its knot rows less between the knots, more for some shapes than others: on
the benchmark's contour the default septic beats the quintic at 60 to 300 knots and
loses at 400), so a coarse winner may not be faster on ``fine_grid`` (it then is not
chosen); ``coarse_grid = fine_grid`` ranks the search's trials exactly as the choice is
judged (up to the lexicographic stage's 1e-9 slack), at the fine solve's cost per
trial. Everything is deterministic: a fixed trial order, first improvement, ties to
the earlier, IPOPT cold-started.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from planning import (
    BLEND_SHAPES,
    CornerSmoothingError,
    JointPathError,
    SmoothPath,
    joint_path,
    smooth_corners,
)

from ._path_grid import check_rounds
from .path_problem import PathProblem, refined_min_time
from .solution import Solution

__all__ = ["QUINTIC_AS_SEPTIC", "BlendChoice", "choose_corner_blends"]

#: Name of the blend size in ``vary`` (``smooth_corners``'s ``blend_fraction``).
SIZE = "fraction"
#: The septic parameters of the quintic Hermite blend (its degree raised twice:
#: :mod:`planning._polynomial_blend`; tests/test_corners.py checks it is the same curve).
QUINTIC_AS_SEPTIC = {"reach": 13 / 14, "spread": 10 / 13}


@dataclass(frozen=True, eq=False)
class BlendChoice:
    """The blends :func:`choose_corner_blends` chose, and what they gain.

    Attributes
    ----------
    path, start_path : planning.SmoothPath
        The chosen path, and the path of the start values.
    solution, start_solution : optim.Solution
        Minimum time on the fine grid along each (dense check included).
    values : dict of str to ndarray (N,)
        The chosen value per point of every varied parameter (1 at points without a
        blend); ``"fraction"`` is ``blend_fraction``.
    improved : bool
        Whether the chosen blends are faster on the fine grid than the start (else the
        start is returned as the choice).
    evaluations : int
        Coarse-grid solves used.
    history_s : ndarray (evaluations,)
        Coarse-grid T_min of every evaluation in order (inf: failed).
    search_time_s : float
        Wall time of the search and the fine solves, s.
    candidates : tuple of dict
        The varied parameters' values (as ``values``) of every candidate start:
        ``start`` first, then ``candidates`` (module docstring).
    candidate_solutions : tuple of optim.Solution
        Each candidate start's minimum time on the fine grid (the first is
        ``start_solution``; a candidate that cannot be built: None).
    search_start : int
        Index in ``candidates`` of the one the search started from (the fastest on the
        fine grid).
    fine_evaluations : int
        Fine-grid solves used (every candidate's, and the search winner's unless it is
        one of them).
    search_cpu_s : float
        CPU time (``time.process_time``) of the whole call, s.
    fine_grid : int
        ``grid_points`` of every fine solve (the grid the choice is judged on).
    """

    path: SmoothPath
    start_path: SmoothPath
    solution: Solution
    start_solution: Solution
    values: dict
    improved: bool
    evaluations: int
    history_s: np.ndarray
    search_time_s: float
    candidates: tuple = ()
    candidate_solutions: tuple = ()
    search_start: int = 0
    fine_evaluations: int = 2
    search_cpu_s: float = float("nan")
    fine_grid: int = 0

    @property
    def candidate_gains_s(self) -> np.ndarray:
        """T_min of each candidate start minus T_min of the choice, fine grid, s (≥ 0 for
        every successful candidate; NaN for one that failed or could not be built)."""
        t = self.solution.total_time_s
        return np.array([sol.total_time_s - t if sol is not None and sol.success else np.nan
                         for sol in self.candidate_solutions])  # fmt: skip

    @property
    def gain_s(self) -> float:
        """T_min of the start minus T_min of the choice, fine grid, s (≥ 0 when the start's
        fine solve succeeded)."""
        return self.start_solution.total_time_s - self.solution.total_time_s


def _check_vary(shape: str, vary, start) -> tuple[tuple[str, ...], dict]:
    if shape not in BLEND_SHAPES:
        raise ValueError(f"shape must be one of {sorted(BLEND_SHAPES)}, got {shape!r}")
    known = (*BLEND_SHAPES[shape], SIZE)
    names = tuple(known if vary is None else vary)
    bad = [name for name in names if name not in known]
    if bad or not names or len(set(names)) != len(names):
        raise ValueError(f"vary must be distinct names among {list(known)} (shape {shape!r}), "
                         f"got {vary!r}")  # fmt: skip
    start = {} if start is None else dict(start)
    bad = sorted(set(start) - set(known))
    if bad:
        raise ValueError(f"start has {bad}, not parameters of shape {shape!r} ({list(known)})")
    return names, start


def _check_candidates(shape: str, names: tuple[str, ...], candidates) -> list[dict]:
    if candidates is None:
        if shape != "septic" or not set(QUINTIC_AS_SEPTIC) <= set(names):
            return []
        return [{**QUINTIC_AS_SEPTIC, **({SIZE: 1.0} if SIZE in names else {})}]
    out = []
    for candidate in candidates:
        candidate = dict(candidate)
        bad = sorted(set(candidate) - set(names))
        if bad:
            raise ValueError(f"candidate {candidate} sets {bad}, not varied ({list(names)})")
        out.append(candidate)
    return out


def _positive(value, name: str, upper: float = np.inf) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 < value < upper:
        raise ValueError(f"{name} must be a number in (0, {upper:g}), got {value!r}")
    return float(value)


def choose_corner_blends(
    robot,
    points_m,
    tolerance_m: float,
    q_start,
    *,
    rotation=None,
    orientations=None,
    shape: str = "septic",
    vary=None,
    start=None,
    lower: float = 0.2,
    step: float = 0.4,
    min_step: float = 0.05,
    max_evaluations: int = 60,
    shared: bool = True,
    coarse_grid: int | None = 60,
    coarse_check_s: float = 5e-4,
    fine_grid: int | None = None,
    fine_refinements: int = 0,
    measure: str = "polyline",
    candidates=None,
    **problem_kwargs,
) -> BlendChoice:
    """Per-corner blend parameters minimising the jerk-limited T_min (module docstring).

    Parameters
    ----------
    robot : kinematics.Robot
    points_m, tolerance_m, orientations, measure
        As for :func:`planning.smooth_corners` (m).
    q_start : array_like (n,)
        IK solution at the first point, rad (the branch; the first point never moves).
    rotation : array_like (3, 3), optional
        A fixed tool rotation when the path has no orientations
        (:func:`planning.joint_path`).
    shape : str
        Blend shape (``"septic"``, ``"quintic"`` or ``"clothoid"``).
    vary : sequence of str, optional
        The parameters chosen per corner: the shape's (``shape_params``) and
        ``"fraction"`` (``blend_fraction``); default all of them.
    start : mapping, optional
        Start value of each parameter (a number or N numbers in (0, 1]); default the
        shape's defaults (:data:`planning.BLEND_SHAPES`) at full size.
    lower : float
        Lower bound of every varied parameter, in (0, 1).
    step, min_step : float
        First and smallest step of the compass search.
    max_evaluations : int
        Budget of coarse-grid solves (the start's included).
    shared : bool
        Search first with each parameter moved at every corner together (False: each
        corner's own from the start).
    coarse_grid, fine_grid : int
        ``grid_points`` of the search's PathProblems and of the grid the choice is judged
        on (the candidate starts' and the final solves; ``fine_grid`` None: PathProblem's
        default for the start's path, then the same for every path; ``coarse_grid`` None:
        ``fine_grid``). ``coarse_grid`` equal to ``fine_grid`` ranks the search's trials
        as the choice is judged (module docstring); a coarser one is cheaper but may rank
        them otherwise.
    coarse_check_s : float
        ``check_period_s`` of the search's PathProblems, s (the final ones: 0.5 ms or
        ``problem_kwargs["check_period_s"]``).
    fine_refinements : int
        Rounds of :meth:`optim.PathProblem.refined` of every fine solve's grid (0: none;
        ``studies.cartesian`` refines twice); the guarantee then holds on each path's own
        refined grid (:func:`optim.refined_min_time`: the finest whose solve succeeds).
    candidates : sequence of mapping, optional
        More candidate starts, each as ``start`` (values of varied parameters only, the
        rest as ``start``; clipped to [``lower``, 1]), solved on ``fine_grid`` with
        ``start``: the search starts from the fastest, and the choice is never slower
        there than any of them (module docstring). Default: for ``shape="septic"`` with
        ``reach`` and ``spread`` varied, the quintic Hermite blend
        (:data:`QUINTIC_AS_SEPTIC`, at full size if ``fraction`` is varied); else none.
        ``()``: ``start`` alone.
    **problem_kwargs
        Passed to every :class:`optim.PathProblem` (``jerk_limits``, ``torque_limits``,
        ``tool_speed_m_s``, ``energy``, ``options``, ...).

    Returns
    -------
    BlendChoice

    Raises
    ------
    ValueError
        An unknown parameter name, a bound or step out of range, a candidate with a
        parameter not varied, or a start whose path cannot be built or solved (with
        the reason). A candidate (not ``start``) that cannot be built or solved is
        kept with no solution (None, or its failed one) and is never chosen.
    """
    names, start = _check_vary(shape, vary, start)
    lower = _positive(lower, "lower", 1.0)
    step = _positive(step, "step", 1.0)
    min_step = _positive(min_step, "min_step", step + 1e-12)
    if (
        isinstance(max_evaluations, bool)
        or not isinstance(max_evaluations, int)
        or max_evaluations < 1
    ):
        raise ValueError(f"max_evaluations must be an int >= 1, got {max_evaluations!r}")
    if "grid_points" in problem_kwargs:
        raise ValueError("pass coarse_grid and fine_grid, not grid_points")
    check_rounds(fine_refinements, 0, "fine_refinements")
    extra = _check_candidates(shape, names, candidates)
    clock, cpu = time.perf_counter(), time.process_time()

    def build(values: dict) -> SmoothPath:
        params = {key: values[key] for key in values if key != SIZE}
        return smooth_corners(points_m, tolerance_m, orientations, measure=measure,
                              blend_fraction=values.get(SIZE, 1.0), shape=shape,
                              shape_params=params)  # fmt: skip

    fine: list[int | None] = [fine_grid]  # None: the start's default, then for every path
    fine_solves: list[int] = [0]
    fine_period: list[float] = [np.nan]  # the fine solves' check period, s

    def solve(path: SmoothPath) -> Solution:
        joints = joint_path(robot, path, q_start, rotation=rotation)
        problem = PathProblem(robot, joints, grid_points=fine[0], **problem_kwargs)
        fine[0], fine_solves[0] = problem.grid_points, fine_solves[0] + 1
        fine_period[0] = problem.check_period_s
        return refined_min_time(problem, fine_refinements)[1]

    try:
        start_path = build(start)
    except CornerSmoothingError as exc:
        raise ValueError(f"the start blends cannot be built: {exc}") from None
    corners = np.flatnonzero(start_path.blend_length_m > 0)
    n = start_path.points_m.shape[0]
    defaults = {**BLEND_SHAPES[shape], SIZE: 1.0}
    base = {key: np.broadcast_to(np.asarray(start.get(key, defaults[key]), float), (n,)).copy()
            for key in names}  # fmt: skip

    def vector_of(values: dict) -> np.ndarray:
        full = {key: np.broadcast_to(np.asarray(values.get(key, base[key]), float), (n,))
                for key in names}  # fmt: skip
        return np.array([full[key][c] for c in corners for key in names])

    def values_of(vector: np.ndarray) -> dict:
        out = {key: v.copy() for key, v in base.items()}
        for k, value in enumerate(vector):
            out[names[k % len(names)]][corners[k // len(names)]] = value
        return {**start, **out}

    starts = [vector_of(base)]
    if np.any((starts[0] < lower) | (starts[0] > 1.0)):
        raise ValueError(f"start values must be in [lower, 1] = [{lower:g}, 1], got {starts[0]}")
    for values in extra:
        vector = np.clip(vector_of(values), lower, 1.0)
        if not any(np.array_equal(vector, seen) for seen in starts):
            starts.append(vector)
    # every candidate start on the grid the choice is judged on; the fastest starts the search
    start_solution = solve(start_path)
    judged: list[tuple[np.ndarray, SmoothPath, Solution | None]] = [
        (starts[0], start_path, start_solution)
    ]
    for vector in starts[1:]:
        try:
            path = build(values_of(vector))
            judged.append((vector, path, solve(path)))
        except (CornerSmoothingError, JointPathError):
            judged.append((vector, None, None))

    def fine_time(entry) -> float:
        sol = entry[2]
        return sol.total_time_s if sol is not None and sol.success else np.inf

    search_start = int(np.argmin([fine_time(entry) for entry in judged]))  # ties: the first
    x = judged[search_start][0]

    coarse_grid = fine[0] if coarse_grid is None else coarse_grid
    coarse = {**problem_kwargs, "grid_points": coarse_grid, "check_period_s": coarse_check_s}
    history: list[float] = []
    cache: dict[tuple, float] = {}
    failures: dict[tuple, str] = {}

    # the search's first trial is its start's fine solve's first stage when it is the same
    # NLP (same grid and check period): its T is taken, not solved again (one PathProblem
    # and its cold solve fewer per call; every trial and the choice are unchanged)
    judged_start = judged[search_start][2]
    same_nlp = coarse_grid == fine[0] and coarse_check_s == fine_period[0] and not fine_refinements
    if same_nlp and judged_start is not None and judged_start.success:
        key = tuple(np.round(x, 12))  # the first trial, cost(x) below: counted as one
        cache[key], failures[key] = judged_start.first_stage_time_s, judged_start.message
        history.append(cache[key])

    def cost(vector: np.ndarray) -> float:
        key = tuple(np.round(vector, 12))
        if key not in cache:
            try:
                joints = joint_path(robot, build(values_of(vector)), q_start, rotation=rotation)
                problem = PathProblem(robot, joints, **coarse)
                sol = problem.solve_min_time(lexicographic=False, exact=False)
                cache[key] = sol.total_time_s if sol.success else np.inf
                failures[key] = sol.message
            except (CornerSmoothingError, JointPathError) as exc:
                cache[key], failures[key] = np.inf, str(exc)
            history.append(cache[key])
        return cache[key]

    best = cost(x)
    if not np.isfinite(best):
        raise ValueError(
            f"the start blends give no successful coarse solve (grid {coarse_grid}, "
            f"check {coarse_check_s:g} s): {failures[tuple(np.round(x, 12))]}"
        )
    # stage 1 moves one parameter at every corner together, stage 2 one at one corner
    groups = [np.arange(p, x.size, len(names)) for p in range(len(names))]
    stages = [groups] if shared else []
    if corners.size > 1 or not shared:
        stages.append([np.array([k]) for k in range(x.size)])
    for stage in stages:
        h = step
        while h >= min_step and len(history) < max_evaluations:
            moved = False
            for group in stage:
                for sign in (-1.0, 1.0):
                    if len(history) >= max_evaluations:
                        break
                    trial = x.copy()
                    trial[group] = np.clip(x[group] + sign * h, lower, 1.0)
                    if np.array_equal(trial, x):
                        continue
                    value = cost(trial)
                    if value < best:
                        x, best, moved = trial, value, True
                        break
            if not moved:
                h *= 0.5
    if not any(np.array_equal(x, entry[0]) for entry in judged):
        path = build(values_of(x))
        judged.append((x, path, solve(path)))
    # the fastest on the fine grid of the winner and every candidate start (ties: the first)
    pick = int(np.argmin([fine_time(entry) for entry in judged]))
    chosen_vector, chosen, solution = judged[pick]
    chosen_values = values_of(chosen_vector)
    improved = pick != 0 and solution.success  # faster than the start, or it failed
    values = {key: np.asarray(chosen_values[key], float) for key in names}
    n_candidates = len(starts)
    return BlendChoice(
        path=chosen,
        start_path=start_path,
        solution=solution,
        start_solution=start_solution,
        values=values,
        improved=bool(improved),
        evaluations=len(history),
        history_s=np.array(history),
        search_time_s=time.perf_counter() - clock,
        candidates=tuple(
            {key: np.asarray(values_of(v)[key], float) for key in names}
            for v, _, _ in judged[:n_candidates]
        ),
        candidate_solutions=tuple(sol for _, _, sol in judged[:n_candidates]),
        search_start=search_start,
        fine_evaluations=fine_solves[0],
        search_cpu_s=time.process_time() - cpu,
        fine_grid=int(fine[0]),
    )
