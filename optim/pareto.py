"""Pareto fronts of total time vs energy: scalarisation sweeps and small, pure helpers.

Pure pieces (no solver needed, separately tested):

* :func:`non_dominated_mask` — which (T, E) points no other point dominates;
* :func:`knee_point` — the "best compromise" of a front (rule below);
* :func:`hypervolume_2d` — the area a front dominates up to a reference point.

Sweeps:

* :func:`pareto_front` — solve one :class:`optim.TimeEnergyProblem` at ``points``
  weights (``method="weighted"``: w from 1 to 0) or time caps (``method="epsilon"``:
  T_max between the minimum time and the time of the minimum-energy solution, by
  default where they add the most hypervolume, :mod:`optim._placement`) and
  return every point as a row of a :class:`pandas.DataFrame`; dominated points are
  flagged, failed points kept with ``success=False``.
* :func:`solve_point` — one point of a sweep as a row: a failed solve is a row, bad
  arguments raise.

Chains (warm starts kept, results independent of the worker count):

* :func:`front_chains` — the points of a front as two contiguous :class:`Chain` s, one
  from each single-objective optimum toward the middle; the rule depends only on
  (method, points);
* :func:`solve_link` — one point of a chain, warm-started from the primal-dual point
  of the last converged point before it in its chain (the chain's anchor at first).
  :func:`pareto_front` and the serial, process and Dask sweeps of
  :mod:`studies.sweep` all solve the same chains, so their rows are bit-identical.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from ._parallel import check_workers, map_forked
from ._placement import bisect, first_pass, model_fractions, spans
from ._validation import as_real_array, check_count, check_sweep_point, check_sweep_problem
from .solution import energy_column

__all__ = [
    "Chain",
    "front_chains",
    "hypervolume_2d",
    "knee_point",
    "nearest_anchor",
    "non_dominated_mask",
    "pareto_front",
    "solve_link",
    "solve_point",
]

METHODS = ("weighted", "epsilon")
#: the most points a front may have (a bound, so that a typo cannot exhaust the memory)
MAX_FRONT_POINTS = 10_000
SPACINGS = ("adaptive", "even", "hypervolume")
_DOMINANCE_RTOL = 1e-9  # pareto_front: differences below this x the objective's scale are ties


def _as_objectives(times, energies) -> tuple[np.ndarray, np.ndarray]:
    T, E = (np.asarray(values, dtype=float).ravel() for values in (times, energies))
    if T.shape != E.shape:
        raise ValueError(f"times and energies must have the same length, got {T.size}, {E.size}")
    return T, E


def non_dominated_mask(times, energies, *, tolerance=(0.0, 0.0)) -> np.ndarray:
    """True for the points that no other point dominates (both objectives minimised).

    Point *k* dominates point *i* when it is no worse in both objectives and strictly
    better in one, with absolute tolerances ``(tol_T, tol_E)``:

    .. math::
        T_k \\le T_i + \\text{tol}_T,\\; E_k \\le E_i + \\text{tol}_E,\\;
        (T_k < T_i - \\text{tol}_T \\;\\lor\\; E_k < E_i - \\text{tol}_E).

    Equal points do not dominate each other (both are kept). Non-finite points are
    never non-dominated and never dominate.

    Parameters
    ----------
    times, energies : array_like, shape (N,)
        Objectives, e.g. total time (s) and energy ((N·m)²·s).
    tolerance : (float, float)
        Absolute tolerances on the two objectives (differences within them are ties).

    Returns
    -------
    ndarray of bool, shape (N,)
    """
    T, E = _as_objectives(times, energies)
    tol_t, tol_e = (float(v) for v in tolerance)
    if tol_t < 0 or tol_e < 0 or not np.isfinite(tol_t + tol_e):
        raise ValueError(f"tolerance must be finite and >= 0, got {tolerance}")
    finite = np.isfinite(T) & np.isfinite(E)
    Tk, Ti = T[:, None], T[None, :]  # row k dominates column i?
    Ek, Ei = E[:, None], E[None, :]
    dominates = (Tk <= Ti + tol_t) & (Ek <= Ei + tol_e) & ((Tk < Ti - tol_t) | (Ek < Ei - tol_e))
    dominates &= finite[:, None] & finite[None, :]
    return finite & ~dominates.any(axis=0)


def _knee_index(times, energies) -> int:
    """Index of the knee of a non-dominated set (see :func:`knee_point`)."""
    T, E = _as_objectives(times, energies)
    if T.size == 0:
        raise ValueError("the front is empty: no successful non-dominated point")
    order = np.lexsort((E, T))
    T, E = T[order], E[order]
    span_t, span_e = T[-1] - T[0], E[0] - E[-1]
    if T.size < 3 or span_t <= 0 or span_e <= 0:
        return int(order[np.argmin(T)])
    x = (T - T[0]) / span_t  # 0 at the min-time end, 1 at the min-energy end
    y = (E - E[-1]) / span_e  # 1 at the min-time end, 0 at the min-energy end
    # distance below the chord x + y = 1 joining the normalised extremes
    distance = (1.0 - x - y) / np.sqrt(2.0)
    return int(order[np.argmax(distance)])


def knee_point(front: pd.DataFrame) -> pd.Series:
    """The knee (best compromise) of a front.

    Rule: among the successful, non-dominated rows, normalise total time and energy to
    [0, 1] by the front's extremes (the min-time and the min-energy point), and take the
    point with the largest distance below the straight line joining the two extremes
    (the point of "maximum bulge"; Das 1999, Deb & Gupta 2011). With fewer than three
    points, or a degenerate front (one objective constant), the min-time point is
    returned. Ties go to the faster point.

    Parameters
    ----------
    front : pandas.DataFrame
        Rows of :func:`pareto_front` (columns ``total_time_s``, the minimised energy's
        :func:`optim.solution.energy_column`, ``energy_N2m2s`` for ``torque_squared``,
        and, if present, ``success`` and ``dominated``).

    Returns
    -------
    pandas.Series
        The knee row (its index label in ``.name``).
    """
    if not isinstance(front, pd.DataFrame):
        raise TypeError(f"front must be a pandas.DataFrame of pareto_front rows, got "
                        f"{type(front).__name__}")  # fmt: skip
    energy = energy_column(front)
    for column in ("total_time_s", energy):
        if column not in front.columns:
            raise ValueError(f"front has no column {column!r}")
    keep = np.ones(len(front), dtype=bool)
    if "success" in front.columns:
        keep &= front["success"].to_numpy(dtype=bool)
    T = front["total_time_s"].to_numpy(dtype=float)
    E = front[energy].to_numpy(dtype=float)
    keep &= np.isfinite(T) & np.isfinite(E)
    keep &= non_dominated_mask(np.where(keep, T, np.nan), np.where(keep, E, np.nan))
    rows = np.flatnonzero(keep)
    if rows.size == 0:
        raise ValueError("the front is empty: no successful non-dominated point")
    return front.iloc[rows[_knee_index(T[rows], E[rows])]]


def hypervolume_2d(points, reference) -> float:
    """Area dominated by a set of 2-D points (both minimised) and bounded by ``reference``.

    .. math:: HV = \\lambda\\Big(\\bigcup_i [f_{1,i}, r_1] \\times [f_{2,i}, r_2]\\Big)

    Points not strictly better than the reference in both objectives contribute
    nothing; non-finite points are ignored.

    Parameters
    ----------
    points : array_like, shape (N, 2)
    reference : array_like, shape (2,)

    Returns
    -------
    float
        The hypervolume, in units of objective 1 × objective 2.
    """
    P = as_real_array(points, "points")
    if P.size == 0:
        P = P.reshape(0, 2)
    if P.ndim != 2 or P.shape[1] != 2:
        raise ValueError(f"points must have shape (N, 2), one (objective 1, objective 2) per "
                         f"row, got shape {P.shape}")  # fmt: skip
    r = as_real_array(reference, "reference")
    if r.shape != (2,) or not np.all(np.isfinite(r)):
        raise ValueError(f"reference must be 2 finite numbers, shape (2,), got {reference!r}")
    P = P[np.all(np.isfinite(P), axis=1) & (P[:, 0] < r[0]) & (P[:, 1] < r[1])]
    if P.shape[0] == 0:
        return 0.0
    P = P[np.lexsort((P[:, 1], P[:, 0]))]  # by f1, then f2
    best_f2 = np.minimum.accumulate(P[:, 1])
    keep = np.concatenate([[True], best_f2[1:] < best_f2[:-1]])  # staircase steps
    f1, f2 = P[keep, 0], best_f2[keep]
    widths = np.diff(np.concatenate([f1, [r[0]]]))
    return float(np.sum(widths * (r[1] - f2)))


# --- sweeps -------------------------------------------------------------------------


def sweep_parameters(method: str, points: int) -> np.ndarray:
    """The sweep parameter of each point: the weight (1 → 0) or the ε fraction (0 → 1).

    For ``"epsilon"`` point *k* has the time cap
    ``T_max = T_min + f_k (T_Emin − T_min)`` with ``f_k = k / (points − 1)``.
    """
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    if check_count(points, "points") > MAX_FRONT_POINTS:
        raise ValueError(f"points must be at most {MAX_FRONT_POINTS}, got {points!r}")
    if points == 1:
        return np.array([1.0 if method == "weighted" else 0.0])
    grid = np.linspace(0.0, 1.0, int(points))
    return grid[::-1].copy() if method == "weighted" else grid


def epsilon_anchors(problem, workers: int = 1) -> tuple[Any, Any]:
    """The two ends of an ε sweep: the min-time and the min-energy (uncapped) solutions.

    Cached by the problem (:meth:`optim.TimeEnergyProblem.single_objective_optima`),
    which also takes its normalisers from them; ``workers`` processes solve the minimum
    energy's starts (the same bits for every count).
    """
    return problem.single_objective_optima(workers=workers)


def _near_fast(method: str, parameter: float) -> bool:
    """Whether a sweep point is nearer the min-time end (w ≥ 0.5, or ε fraction < 0.5)."""
    return parameter >= 0.5 if method == "weighted" else parameter < 0.5


def nearest_anchor(method: str, parameter: float, anchors: tuple[Any, Any]) -> Any:
    """The end of the front nearer to a sweep point: a deterministic warm start.

    Weighted w ≥ 0.5 and ε fractions f < 0.5 start from the min-time solution,
    the others from the min-energy one, so a point's result does not depend on
    which points a worker happened to solve before it.
    """
    fastest, cheapest = anchors
    return fastest if _near_fast(method, parameter) else cheapest


@dataclass(frozen=True)
class Chain:
    """Contiguous points of one front, solved in order, each warm from the one before.

    Attributes
    ----------
    method : {"weighted", "epsilon"}
    anchor : int
        Which single-objective optimum the chain starts from: 0 the min-time one,
        1 the min-energy one (index into the ``anchors`` pair).
    parameters : tuple of float
        Sweep parameters (weights or ε fractions) in solve order: from the anchor's
        end of the front toward the middle.
    """

    method: str
    anchor: int
    parameters: tuple[float, ...]


def front_chains(method: str, points: int) -> tuple[Chain, ...]:
    """The chains of a front: the rule depends only on (method, points).

    The points nearer the min-time end (:func:`nearest_anchor`: w ≥ 0.5, or ε fraction
    f < 0.5) form one chain starting at that end; the others form a second chain
    starting at the min-energy end (w = 0 or f = 1), each ordered toward the middle,
    so neighbours on the front warm-start each other. Never depends on how many
    workers solve the chains; an empty chain (``points`` = 1) is left out.

    Returns
    -------
    tuple of Chain
        One or two chains; together they hold every parameter of
        :func:`sweep_parameters` exactly once.
    """
    parameters = [float(p) for p in sweep_parameters(method, points)]
    fast = tuple(p for p in parameters if _near_fast(method, p))
    cheap = tuple(p for p in reversed(parameters) if not _near_fast(method, p))
    return tuple(Chain(method, end, part) for end, part in ((0, fast), (1, cheap)) if part)


def _failed_row(status: str, message: str) -> dict[str, Any]:
    return {"success": False, "status": status, "message": message,
            "total_time_s": np.nan, "energy_N2m2s": np.nan}  # fmt: skip


def solve_point(
    problem,
    method: str,
    parameter: float,
    *,
    warm_start: Any = None,
    anchors: tuple[Any, Any] | None = None,
) -> dict[str, Any]:
    """Solve one point of a sweep and return it as a flat row.

    Bad arguments raise (TypeError for a ``problem`` that cannot be solved or a
    non-number ``parameter``, ValueError for an unknown ``method`` or a ``parameter``
    outside [0, 1]); a failed solve is a row with ``success=False``.

    Parameters
    ----------
    problem : optim.TimeEnergyProblem
    method : {"weighted", "epsilon"}
    parameter : float
        The weight w (weighted) or the fraction f ∈ [0, 1] of the ε range (epsilon).
    warm_start : None, bool or Solution
        None (default): the nearer anchor (:func:`nearest_anchor`), so the row depends
        on (problem, method, parameter) only; otherwise passed to the solver.
    anchors : (Solution, Solution), optional
        Min-time and min-energy solutions for the ε caps (computed when missing).

    Returns
    -------
    dict
        ``Solution.to_dict()`` plus ``method``, ``parameter``, ``weight``,
        ``max_time_s``, ``wall_time_s``; an exception of the solve becomes a row with
        ``success=False``, ``status="Exception"`` and the message.
    """
    check_sweep_problem(problem)
    return _solve_row(problem, method, parameter, warm_start, anchors)[0]


def _end_of_front(method: str, parameter: float) -> int | None:
    """Which anchor a sweep point is (0 min time, 1 min energy), or None: w = 1 and ε
    f = 0 are the (lexicographic) minimum time, w = 0 and f = 1 the minimum energy, so
    both methods of a front share their ends and no end dominates the other's."""
    if parameter in (0.0, 1.0):
        return int(parameter == (0.0 if method == "weighted" else 1.0))
    return None


def _solve_row(problem, method, parameter, warm_start, anchors) -> tuple[dict[str, Any], Any]:
    """(row, Solution or None) of one point; see :func:`solve_point`."""
    start = time.perf_counter()
    parameter = check_sweep_point(method, parameter, METHODS)  # bad arguments raise, not rows
    weight, cap = (parameter, np.nan) if method == "weighted" else (np.nan, np.nan)
    solution = None
    try:
        if warm_start is None:
            anchors = anchors or epsilon_anchors(problem)
            warm_start = nearest_anchor(method, parameter, anchors)
        end = _end_of_front(method, parameter)
        if method == "weighted":
            solution = (problem.solve(parameter, warm_start=warm_start) if end is None
                        else (anchors or epsilon_anchors(problem))[end])  # fmt: skip
            row = solution.to_dict()
        else:
            fastest, cheapest = anchors or epsilon_anchors(problem)
            if fastest.success and cheapest.success:
                t_min = fastest.total_time_s
                t_max = max(cheapest.total_time_s, t_min)
                cap = t_min + parameter * (t_max - t_min)
                if end is None and t_max == t_min:  # every cap is T_min: the minimum time
                    end = 0  # is the least energy there (lexicographic, solve_min_time)
                solution = ((fastest, cheapest)[end] if end is not None
                            else problem.solve_min_energy(cap, warm_start=warm_start))  # fmt: skip
                row = solution.to_dict()
            else:  # no ε range: the point fails with the anchor's own status
                bad = fastest if not fastest.success else cheapest
                which = "min-time" if bad is fastest else "min-energy"
                row = _failed_row(bad.status, f"ε range unknown: {which} anchor failed: "
                                  f"{bad.message}")  # fmt: skip
    except Exception as exc:  # failure is data: a sweep never dies on one point
        row = _failed_row("Exception", f"{type(exc).__name__}: {exc}")
    row.update(
        method=method,
        parameter=parameter,
        weight=weight,
        max_time_s=cap,
        wall_time_s=time.perf_counter() - start,
    )
    return row, solution


def solve_link(
    problem,
    method: str,
    parameter: float,
    anchors: tuple[Any, Any],
    anchor: int,
    warm_point: dict | None = None,
) -> tuple[dict[str, Any], dict | None]:
    """Solve one point of a :class:`Chain` (``method``, the weight or ε fraction
    ``parameter`` of :func:`solve_point`); a failed solve is a row, bad arguments raise.

    The point warm-starts from ``warm_point``, the primal-dual point (``x0``,
    ``lam_x0``, ``lam_g0``) of the last converged point before it in its chain (the
    state the previous call returned), or, when None (the chain's first point, or
    nothing converged yet), from the chain's anchor ``anchors[anchor]`` (``anchors``:
    :func:`epsilon_anchors`; ``anchor``: :attr:`Chain.anchor`). The row is thus a
    function of (problem, chain, position in the chain) alone, whichever process
    solves it. Returns the row (as :func:`solve_point`) and the state for the chain's
    next point: this solve's primal-dual point if it converged, else ``warm_point``.
    """
    start = anchors[anchor]
    if warm_point is not None:  # the anchor carries the point: a Solution of this problem
        point = {name: np.asarray(value, dtype=float) for name, value in warm_point.items()}
        start = dataclasses.replace(start, warm_start=point)
    row, solution = _solve_row(problem, method, parameter, start, anchors)
    reached = getattr(solution, "warm_start", None)
    return row, (warm_point if reached is None else reached)


def flag_dominated(frame: pd.DataFrame) -> pd.DataFrame:
    """Add ``dominated`` (among successful rows) and ``on_front`` columns, in place.

    Judged on ``total_time_s`` and the energy the front minimised
    (:func:`optim.solution.energy_column`: ``energy_N2m2s`` or ``energy_<model>_J``).
    Ties within 1e-9 × the objective's magnitude are not dominance. Failed rows have
    ``dominated=False`` and ``on_front=False``.
    """

    def column(name: str, default) -> np.ndarray:
        if name in frame.columns:
            return frame[name].to_numpy(dtype=type(default))
        return np.full(len(frame), default)

    ok = column("success", False)
    T = np.where(ok, column("total_time_s", np.nan), np.nan)
    E = np.where(ok, column(energy_column(frame), np.nan), np.nan)
    scale_t = np.nanmax(np.abs(T)) if ok.any() else 0.0
    scale_e = np.nanmax(np.abs(E)) if ok.any() else 0.0
    tolerance = (_DOMINANCE_RTOL * scale_t, _DOMINANCE_RTOL * scale_e)
    front = non_dominated_mask(T, E, tolerance=tolerance) & ok
    frame["dominated"] = ok & ~front
    frame["on_front"] = front
    return frame


def pareto_front(
    problem,
    points: int = 21,
    method: str = "weighted",
    *,
    spacing: str | None = None,
    workers: int = 1,
) -> pd.DataFrame:
    """Sweep a time–energy front of one problem (built once, re-solved warm).

    The two single-objective optima are computed first (deterministically); the
    points are then solved along the two chains of :func:`front_chains`, each point
    warm-started from the last converged one before it in its chain, so each row is a
    function of (problem, method, points, parameter) alone and equals the row
    :mod:`studies.sweep` computes for it, serial or parallel, in any order of chains.

    Bad arguments raise before anything is solved (TypeError for a ``problem`` that is
    not a problem, ValueError for a bad ``points``, ``method`` or ``spacing``); failed
    solves are rows.

    Parameters
    ----------
    problem : optim.TimeEnergyProblem or optim.PathProblem
    points : int
        Number of points (≥ 1).
    method : {"weighted", "epsilon", "both"}
        ``"weighted"``: minimise w·T/T_ref + (1−w)·E/E_ref for w = 1, …, 0 (evenly).
        ``"epsilon"``: minimise E subject to T ≤ T_max for T_max evenly from the
        minimum time to the total time of the minimum-energy solution (the weighted
        sum crowds points where the front is flat; the caps space them evenly in T).
        ``"both"``: the weighted rows, then the epsilon rows (``points`` each;
        ``dominated``/``on_front`` flagged per method), as ``python -m studies.pareto``.
    spacing : {"adaptive", "even", "hypervolume"}, optional
        Where the ε caps go (ε only; the weighted sweep is always even in w). Default
        (None): ``"adaptive"`` for ε. ``"adaptive"``: ``"hypervolume"`` bisection for
        the first ⌈2n/5⌉ points (:func:`optim._placement.first_pass`), then the remaining
        caps where they add the most hypervolume on a model of the front through the first pass
        (:func:`optim._placement.model_fractions`: a monotone cubic through the solved
        points, the caps shared out between the gaps by dynamic programming), each solved
        warm from the first-pass point just faster than it, so their order does not
        matter (:func:`_adaptive_rows`). ``"even"``: the fixed grid of
        :func:`sweep_parameters`, solved as the chains of :func:`front_chains` (what
        :mod:`studies.sweep` solves). ``"hypervolume"``: both ends first, then each new
        cap bisects the gap between neighbouring points whose staircase leaves the
        largest area undominated, (ΔT/T_span)·(ΔE/E_span), warm from the faster
        neighbour (:func:`_bisection`). All are deterministic: the caps depend
        only on the problem and ``points``.
    workers : int
        Processes forked from this one (:mod:`optim._parallel`) for the front's
        independent parts: the minimum energy's starts (when the anchors are not solved
        yet), the two chains (``"even"``, weighted), the bisection's open gaps
        (``"hypervolume"``, ``"adaptive"``'s first pass: :func:`_bisection`) and
        ``"adaptive"``'s second pass. The rows are the same bits for every ``workers``.

    Returns
    -------
    pandas.DataFrame
        One row per point in sweep order: the columns of ``Solution.to_dict()`` plus
        ``method``, ``parameter``, ``weight``, ``max_time_s`` (NaN where not
        applicable), ``wall_time_s``, ``dominated`` (bool) and ``on_front``
        (successful and non-dominated). Failed points are kept with ``success=False``
        and their status and message.
    """
    check_sweep_problem(problem)
    if spacing is not None and spacing not in SPACINGS:
        raise ValueError(f"spacing must be one of {SPACINGS}, got {spacing!r}")
    if method not in (*METHODS, "both"):
        raise ValueError(f"method must be one of {(*METHODS, 'both')}, got {method!r}")
    check_workers(workers)
    if method == "both":
        parts = [pareto_front(problem, points, m, spacing=spacing if m == "epsilon" else None,
                              workers=workers)
                 for m in METHODS]  # fmt: skip
        return pd.concat(parts, ignore_index=True)
    if spacing not in (None, "even") and method != "epsilon":
        raise ValueError(f"spacing={spacing!r} places ε caps; method {method!r} has none")
    if spacing is None:
        spacing = "adaptive" if method == "epsilon" else "even"
    parameters = sweep_parameters(method, points)
    try:
        anchors = epsilon_anchors(problem, workers)
    except Exception as exc:  # recorded on every point below
        message = f"{type(exc).__name__}: {exc}"
        rows = [{**_failed_row("Exception", message), "method": method, "parameter": float(p),
                 "weight": float(p) if method == "weighted" else np.nan, "max_time_s": np.nan}
                for p in parameters]  # fmt: skip
        return flag_dominated(pd.DataFrame(rows))
    if spacing == "hypervolume":
        rows = [row for _, row, _ in _bisection(problem, points, anchors, workers=workers)]
        return flag_dominated(pd.DataFrame(rows))
    if spacing == "adaptive":
        return flag_dominated(pd.DataFrame(_adaptive_rows(problem, points, anchors, workers)))

    def solve_chain(chain: Chain) -> dict[float, dict[str, Any]]:
        state, rows = None, {}
        for parameter in chain.parameters:
            rows[parameter], state = solve_link(problem, method, parameter, anchors,
                                                chain.anchor, state)  # fmt: skip
        return rows

    by_parameter = {}
    for rows in map_forked(solve_chain, front_chains(method, points), workers):
        by_parameter.update(rows)
    return flag_dominated(pd.DataFrame([by_parameter[float(p)] for p in parameters]))


def _bisection(problem, points: int, anchors, solved=None, workers: int = 1) -> list[tuple]:
    """(f, row, chain state) of ε points placed greedily where the front's staircase loses
    the most hypervolume (:func:`optim._placement.bisect`, on ``workers``), sorted by f:
    from the ends (the anchors) or ``solved`` (such a list), until there are ``points``."""
    if solved is None:  # the ends (one for one point): the anchors (_end_of_front)
        solved = [(float(end), *solve_link(problem, "epsilon", float(end), anchors, end))
                  for end in (0, 1)[:points]]  # fmt: skip
    return bisect(lambda job: solve_link(problem, "epsilon", job[0], anchors, 0, job[1]),
                  solved, points, *spans(anchors), workers)  # fmt: skip


def _adaptive_rows(problem, points: int, anchors, workers: int = 1) -> list[dict[str, Any]]:
    """ε rows: the first pass by bisection, the rest at the model's hypervolume optimum.

    The successful first-pass points, normalised by the anchors' spans, define the model
    (:func:`optim._placement.model_fractions`); each remaining cap is solved warm from
    the first-pass point just faster than it (its primal-dual point), so the rows do not
    depend on the order of the second pass, which ``workers`` processes share
    (:func:`optim._parallel.map_forked`). When the model cannot be made (a degenerate
    front, fewer than two usable points), bisection goes on. Returns the rows sorted by f.
    """
    solved = _bisection(problem, first_pass(points), anchors, workers=workers)
    span_t, span_e = spans(anchors)
    ok = [(f, r, s) for f, r, s in solved if r["success"]]
    x = np.array([(r["total_time_s"] - anchors[0].total_time_s) / span_t if span_t > 0 else 0
                  for _, r, _ in ok])  # fmt: skip
    y = np.array([(r[energy_column(r)] - anchors[1].objective_energy) / span_e if span_e > 0
                  else 0 for _, r, _ in ok])  # fmt: skip
    usable = len(ok) >= 2 and span_t > 0 and span_e > 0
    order = np.argsort(x, kind="stable") if usable else np.arange(len(ok))
    x, y = x[order], y[order]
    usable = usable and bool(np.all(np.diff(x - y) > 0))
    if not usable:
        return [row for _, row, _ in _bisection(problem, points, anchors, solved, workers)]
    starts = [ok[i][2] for i in order]
    fractions = [float(f) for f in model_fractions(x, y, points - len(solved))]

    def solve(f: float) -> dict[str, Any]:
        state = starts[int(np.searchsorted(x, f)) - 1]  # the point just faster
        return solve_link(problem, "epsilon", f, anchors, 0, state)[0]

    rows = map_forked(solve, fractions, workers)
    solved += [(f, row, None) for f, row in zip(fractions, rows, strict=True)]
    return [row for _, row, _ in sorted(solved, key=lambda item: item[0])]
