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
coarse-grid time, found by a budgeted search; nothing claims it is global. The winner
and the start are then re-solved on the fine grid (``fine_grid``, the lexicographic
:meth:`~optim.PathProblem.solve_min_time`, the dense check of every limit at
``check_period_s``); if the winner is not faster there than the start, the start is
returned (``improved`` is False). Every candidate path is a
:func:`planning.smooth_corners` path, so the tolerance holds by construction (and is
checked densely by the tests).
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

from .path_problem import PathProblem
from .solution import Solution

__all__ = ["BlendChoice", "choose_corner_blends"]

#: Name of the blend size in ``vary`` (``smooth_corners``'s ``blend_fraction``).
SIZE = "fraction"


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
        Wall time of the search and the two fine solves, s.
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

    @property
    def gain_s(self) -> float:
        """T_min of the start minus T_min of the choice, fine grid, s (≥ 0)."""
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
    coarse_grid: int = 60,
    coarse_check_s: float = 5e-4,
    fine_grid: int | None = None,
    measure: str = "polyline",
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
        ``grid_points`` of the search's PathProblems and of the final verification
        (``fine_grid`` None: PathProblem's default, by the path).
    coarse_check_s : float
        ``check_period_s`` of the search's PathProblems, s (the final ones: 0.5 ms or
        ``problem_kwargs["check_period_s"]``).
    **problem_kwargs
        Passed to every :class:`optim.PathProblem` (``jerk_limits``, ``torque_limits``,
        ``tool_speed_m_s``, ``energy``, ``options``, ...).

    Returns
    -------
    BlendChoice

    Raises
    ------
    ValueError
        An unknown parameter name, a bound or step out of range, or a start whose
        path cannot be built or solved (with the reason).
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
    coarse = {**problem_kwargs, "grid_points": coarse_grid, "check_period_s": coarse_check_s}
    clock = time.perf_counter()

    def build(values: dict) -> SmoothPath:
        params = {key: values[key] for key in values if key != SIZE}
        return smooth_corners(points_m, tolerance_m, orientations, measure=measure,
                              blend_fraction=values.get(SIZE, 1.0), shape=shape,
                              shape_params=params)  # fmt: skip

    def solve(path: SmoothPath) -> Solution:
        joints = joint_path(robot, path, q_start, rotation=rotation)
        return PathProblem(robot, joints, grid_points=fine_grid, **problem_kwargs).solve_min_time()

    try:
        start_path = build(start)
    except CornerSmoothingError as exc:
        raise ValueError(f"the start blends cannot be built: {exc}") from None
    corners = np.flatnonzero(start_path.blend_length_m > 0)
    n = start_path.points_m.shape[0]
    defaults = {**BLEND_SHAPES[shape], SIZE: 1.0}
    base = {key: np.broadcast_to(np.asarray(start.get(key, defaults[key]), float), (n,)).copy()
            for key in names}  # fmt: skip
    x = x0 = np.array([base[key][c] for c in corners for key in names])
    if np.any((x < lower) | (x > 1.0)):
        raise ValueError(f"start values must be in [lower, 1] = [{lower:g}, 1], got {x}")

    def values_of(vector: np.ndarray) -> dict:
        out = {key: v.copy() for key, v in base.items()}
        for k, value in enumerate(vector):
            out[names[k % len(names)]][corners[k // len(names)]] = value
        return {**start, **out}

    history: list[float] = []
    cache: dict[tuple, float] = {}
    failures: dict[tuple, str] = {}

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
    chosen_values = values_of(x)
    chosen = build(chosen_values)
    start_solution = solve(start_path)
    solution = solve(chosen)
    improved = (
        solution.success
        and start_solution.success
        and solution.total_time_s < start_solution.total_time_s
    )
    if not improved:
        chosen, solution = start_path, start_solution
        chosen_values = values_of(x0)
    values = {key: np.asarray(chosen_values[key], float) for key in names}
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
    )
