"""How much hypervolume k points on a 2-D front can reach: exact best subsets and a bound.

Pure numpy, no solver. Both objectives are minimised (total time T, energy E).

* :func:`best_subset_hypervolume` — the largest hypervolume of at most k of n given
  points, exactly, by dynamic programming over the points sorted by T (O(k·n²)).
* :func:`front_hypervolume_bound` — from a dense sample of a front (every point on the
  front, e.g. verified ε solves), a lower and a rigorous upper bound on the hypervolume
  that any k points *of that front* reach.

Why the upper bound holds. Let the dense points p_0, …, p_{n−1} lie on a front that is
non-increasing in E as T grows (a Pareto front), sorted by T, with p_0 its minimum-time
end and p_{n−1} its minimum-energy end. Any point q of the front with T_i ≤ T_q ≤ T_{i+1}
has E_{i+1} ≤ E_q ≤ E_i, so the bracket's ideal corner c_i = (T_i, E_{i+1}) weakly
dominates it. Replacing every point of a k-set by a dominating point never lowers the
hypervolume, so any k front points reach at most the best hypervolume of k corners
(a corner set may hold fewer than k distinct corners; "at most k" covers that). Points
of the front outside [T_0, T_{n−1}] do not exist (T_0 is the minimum time) or are
dominated by p_{n−1} (E is at its minimum there). The best k of the dense points
themselves are k points of the front, so their hypervolume is a lower bound of the best
k-point hypervolume; the two close as the sample gets denser (each corner lies within
its bracket's box of the front). A sample denser where the front bends (bisecting the
largest boxes, ``pareto_front(spacing="hypervolume")``) narrows the gap most.

A convex front (``convex=True``) gives a tighter bound: between p_i and p_{i+1} it lies
on or above the lines through (p_{i−1}, p_i) and through (p_{i+1}, p_{i+2}) (a convex
function lies above the extension of every chord beyond it), so every front point of
the bracket is weakly dominated by the point below it on the polyline p_i → (the lines'
crossing) → p_{i+1}; that polyline is non-increasing, so the ideal corners of its
``subdivisions`` equal steps bound it as above. The sample must itself be convex (its
chord slopes non-decreasing), else the assumption is refuted and a ValueError says where.

The bound is for the front the sample lies on (for the framework, the front of its
local optima); a point off it (better, from another optimiser) is not covered.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["HypervolumeBound", "best_subset_hypervolume", "front_hypervolume_bound"]


def _front_points(times, energies) -> np.ndarray:
    """The finite points as an (n, 2) array sorted by (T, E), the dominated ones removed."""
    T = np.asarray(times, dtype=float).ravel()
    E = np.asarray(energies, dtype=float).ravel()
    if T.shape != E.shape:
        raise ValueError(f"times and energies must have the same length, got {T.size}, {E.size}")
    P = np.column_stack([T, E])
    P = P[np.all(np.isfinite(P), axis=1)]
    P = P[np.lexsort((P[:, 1], P[:, 0]))]
    best = np.minimum.accumulate(P[:, 1]) if P.size else P[:, 1]
    keep = np.concatenate([[True], best[1:] < best[:-1]]) if P.size else np.zeros(0, bool)
    return P[keep]


def best_subset_hypervolume(points, reference, k: int) -> tuple[float, np.ndarray]:
    """The largest hypervolume of at most ``k`` of the points, and which points reach it.

    With the points sorted by T (E then decreasing on the non-dominated ones) a chosen
    subset i_1 < … < i_m has the hypervolume

    .. math:: HV = \\sum_{j=1}^{m} (T_{i_{j+1}} - T_{i_j})\\,(r_E - E_{i_j}),
              \\qquad T_{i_{m+1}} = r_T,

    so ``value[m, i]`` = the best sum from point i on with m more points after it obeys
    ``value[m, i] = max_{j > i} (T_j − T_i)(r_E − E_i) + value[m−1, j]``, solved for
    m < k (O(k·n²) time, O(k·n) memory). Exact: the best of all subsets of size ≤ k.

    Parameters
    ----------
    points : array_like, shape (n, 2)
        (T, E) points; dominated, non-finite and points not strictly better than the
        reference in both objectives are dropped first (they add nothing).
    reference : array_like, shape (2,)
        The reference point (r_T, r_E).
    k : int
        The most points to choose (≥ 1).

    Returns
    -------
    (float, ndarray of int)
        The hypervolume (units of T × E) and the indices into ``points`` of the chosen
        points, sorted by T (empty when no point counts).
    """
    if int(k) != k or k < 1:
        raise ValueError(f"k must be a positive integer, got {k!r}")
    k = int(k)
    r = np.asarray(reference, dtype=float).ravel()
    if r.shape != (2,) or not np.all(np.isfinite(r)):
        raise ValueError(f"reference must be 2 finite numbers, got {reference!r}")
    given = np.asarray(points, dtype=float).reshape(-1, 2)
    index = np.flatnonzero(np.all(np.isfinite(given), axis=1) & (given[:, 0] < r[0])
                           & (given[:, 1] < r[1]))  # fmt: skip
    order = index[np.lexsort((given[index, 1], given[index, 0]))]
    P = given[order]
    if P.shape[0]:
        best = np.minimum.accumulate(P[:, 1])
        keep = np.concatenate([[True], best[1:] < best[:-1]])
        order, P = order[keep], P[keep]
    n = P.shape[0]
    if n == 0:
        return 0.0, np.zeros(0, dtype=int)
    m_max = min(k, n) - 1
    height = r[1] - P[:, 1]
    step = (P[None, :, 0] - P[:, None, 0]) * height[:, None]  # step[i, j]: i then j
    later = np.triu(np.ones((n, n), dtype=bool), 1)
    value = np.empty((m_max + 1, n))
    after = np.zeros((m_max + 1, n), dtype=int)
    value[0] = (r[0] - P[:, 0]) * height
    for m in range(1, m_max + 1):
        total = np.where(later, step + value[m - 1][None, :], -np.inf)
        after[m] = np.argmax(total, axis=1)
        value[m] = total[np.arange(n), after[m]]
    m, i = np.unravel_index(int(np.argmax(value)), value.shape)  # best start, any size ≤ k
    hv, chosen = float(value[m, i]), [int(i)]
    for left in range(int(m), 0, -1):
        i = after[left, i]
        chosen.append(int(i))
    return hv, order[np.array(chosen, dtype=int)]


@dataclass(frozen=True)
class HypervolumeBound:
    """What k points of a sampled front can reach (:func:`front_hypervolume_bound`).

    Attributes
    ----------
    k : int
        The number of points.
    lower : float
        The best hypervolume of k of the sample's own points (reached by them).
    upper : float
        No k points of the front reach more (the best k of the brackets' ideal corners).
    lower_points, upper_points : ndarray, shape (≤ k, 2)
        The (T, E) points that reach ``lower`` and ``upper``.
    samples : int
        The non-dominated points of the sample used.
    """

    k: int
    lower: float
    upper: float
    lower_points: np.ndarray
    upper_points: np.ndarray
    samples: int


def _convex_candidates(P: np.ndarray, subdivisions: int) -> np.ndarray:
    """Ideal corners of the steps of each bracket's lower polyline (see the module)."""
    dT, dE = np.diff(P[:, 0]), np.diff(P[:, 1])
    slope = dE / dT
    rise = np.diff(slope)
    tol = 1e-9 * np.max(np.abs(slope)) if slope.size else 0.0
    if np.any(rise < -tol):
        j = int(np.flatnonzero(rise < -tol)[0])
        raise ValueError(
            f"front_hypervolume_bound(convex=True): the sample is not convex at "
            f"T = {P[j + 1, 0]!r} (chord slopes {slope[j]!r} then {slope[j + 1]!r})"
        )
    n, corners = P.shape[0], []
    for i in range(n - 1):
        x = np.linspace(P[i, 0], P[i + 1, 0], subdivisions + 1)
        low = np.full_like(x, P[i + 1, 1])
        if i >= 1:  # the chord before, extended
            low = np.maximum(low, P[i, 1] + slope[i - 1] * (x - P[i, 0]))
        if i + 2 <= n - 1:  # the chord after, extended back
            low = np.maximum(low, P[i + 1, 1] + slope[i + 1] * (x - P[i + 1, 0]))
        low = np.minimum(np.minimum.accumulate(low), P[i, 1])
        corners.append(np.column_stack([x[:-1], low[1:]]))
    return np.vstack(corners)


def front_hypervolume_bound(
    times, energies, reference, k: int, *, convex: bool = False, subdivisions: int = 4
) -> HypervolumeBound:
    """Lower and upper bound on the hypervolume that any ``k`` points of a front reach.

    The front is given by a dense sample of its points (the minimum-time and the
    minimum-energy end included); see the module for why the corners
    c_i = (T_i, E_{i+1}) of adjacent sample points bound every point of the front between
    them. ``upper`` is :func:`best_subset_hypervolume` over the corners and the sample
    (a sample point is dominated by its corner, so adding it changes nothing but keeps
    the ends), ``lower`` over the sample alone.

    Parameters
    ----------
    times, energies : array_like, shape (n,)
        The sample (s, (N·m)²·s); non-finite and dominated points are dropped.
    reference : array_like, shape (2,)
        The hypervolume's reference point (T, E).
    k : int
        The number of points (≥ 1).
    convex : bool
        Assume the front convex between the samples (checked on the sample): a tighter
        upper bound (see the module).
    subdivisions : int
        Steps per bracket of the convex bound's polylines (≥ 1; more is tighter, the
        cost grows with their square).

    Returns
    -------
    HypervolumeBound
    """
    P = _front_points(times, energies)
    if P.shape[0] == 0:
        raise ValueError("front_hypervolume_bound: the sample has no finite point")
    if int(subdivisions) != subdivisions or subdivisions < 1:
        raise ValueError(f"subdivisions must be a positive integer, got {subdivisions!r}")
    corners = (_convex_candidates(P, int(subdivisions)) if convex
               else np.column_stack([P[:-1, 0], P[1:, 1]]))  # fmt: skip
    candidates = np.vstack([P, corners])
    lower, low_idx = best_subset_hypervolume(P, reference, k)
    upper, up_idx = best_subset_hypervolume(candidates, reference, k)
    return HypervolumeBound(
        k=int(k),
        lower=lower,
        upper=upper,
        lower_points=P[low_idx],
        upper_points=candidates[up_idx],
        samples=int(P.shape[0]),
    )
