"""Where the ε caps of a front go: the hypervolume-optimal placement on a model of the front.

No solver of its own. :func:`optim.pareto_front` (``spacing="adaptive"``) solves a first
pass of caps by hypervolume bisection (:func:`bisect`, the solves passed in), then asks
:func:`model_fractions` where the remaining caps add the most hypervolume on a model of
the front through the first pass.

Coordinates are normalised by the front's ends: x = (T − T_min)/(T(E_min) − T_min) and
y = (E − E_min)/(E(T_min) − E_min), both in [0, 1]; x is the ε fraction of the cap.

The hypervolume a staircase a = p₀, p₁, …, p_m, p_{m+1} = b (x increasing, y decreasing)
adds between two neighbours a and b over the single step a → b is

.. math:: \\Delta HV = \\sum_{k=0}^{m} (x_{k+1} - x_k)(y_a - y_k),

independent of the reference point; points placed to maximise the sum over all gaps
maximise the front's hypervolume (Auger et al., "Theory of the hypervolume indicator:
optimal μ-distributions", FOGA 2009). Within a gap the best m points on the model are
found by dynamic programming over a fine sample of the model, and the caps are shared
out between the gaps by a second dynamic programme over the gaps' gain tables.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ._parallel import forked_pool
from .solution import energy_column

#: samples of the model inside each gap (positions are chosen among them)
GAP_SAMPLES = 160


def model_curve(x, y, samples: int = 4001) -> tuple[np.ndarray, np.ndarray]:
    """A dense sample of a convex, decreasing front through the points (x, y).

    Monotone cubic (PCHIP, Fritsch & Carlson 1980) interpolation of v(u) in the
    coordinates turned by 45°, u = x − y and v = x + y: u increases along a decreasing
    front, and both the steep end (x = 0) and the flat end (y = 0) become slopes of
    ±1 there instead of an infinite slope in y(x). The sample is made monotone
    (x non-decreasing, y non-increasing) and passes through every given point.

    Parameters
    ----------
    x, y : array_like, shape (N,), N ≥ 2
        Normalised front points, sorted by x, y decreasing.

    Returns
    -------
    (ndarray, ndarray)
        The sample's x and y.
    """
    from scipy.interpolate import PchipInterpolator

    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    u, v = x - y, x + y
    if np.any(np.diff(u) <= 0):
        raise ValueError("model_curve: the points must be sorted, x increasing, y decreasing")
    grid = np.union1d(np.linspace(u[0], u[-1], samples), u)
    w = PchipInterpolator(u, v)(grid)
    xs, ys = 0.5 * (grid + w), 0.5 * (w - grid)
    return np.maximum.accumulate(xs), np.minimum.accumulate(ys)


def gap_gains(a, b, xs, ys, most: int) -> tuple[np.ndarray, list[list[float]]]:
    """Best hypervolume gain of 0…``most`` model points strictly inside the gap a → b.

    Parameters
    ----------
    a, b : (float, float)
        The gap's ends (x, y), x_a < x_b, y_a > y_b.
    xs, ys : ndarray
        The model's dense sample (:func:`model_curve`).
    most : int
        The most points to place in this gap.

    Returns
    -------
    (ndarray, list of list of float)
        ``gains[m]`` (−inf where m points do not fit) and the x of those m points.
    """
    (xa, ya), (xb, yb) = a, b
    inside = (xs > xa) & (xs < xb)
    pick = np.flatnonzero(inside)
    if pick.size > GAP_SAMPLES:
        pick = pick[np.linspace(0, pick.size - 1, GAP_SAMPLES).round().astype(int)]
    X = np.concatenate([[xa], xs[pick], [xb]])
    Y = np.concatenate([[ya], np.clip(ys[pick], yb, ya), [yb]])
    n = X.size
    # value[m, i]: the best gain from point i to b with m more points after i
    value = np.full((most + 1, n), -np.inf)
    after = np.zeros((most + 1, n), dtype=int)
    value[0, :-1] = (xb - X[:-1]) * (ya - Y[:-1])
    value[0, -1] = 0.0
    step = (X[None, :] - X[:, None]) * (ya - Y[:, None])  # step[i, j]: from i to j
    later = np.triu(np.ones((n, n), dtype=bool), 1)
    later[:, -1] = False  # the m points are interior: b is not one of them
    for m in range(1, most + 1):
        total = np.where(later, step + value[m - 1][None, :], -np.inf)
        after[m] = np.argmax(total, axis=1)
        value[m] = total[np.arange(n), after[m]]
    gains, positions = value[:, 0].copy(), []
    for m in range(most + 1):
        chosen, i = [], 0
        for left in range(m, 0, -1):
            i = int(after[left, i])
            chosen.append(float(X[i]))
        positions.append(chosen if np.isfinite(gains[m]) else [])
    return gains, positions


def model_fractions(x, y, count: int) -> list[float]:
    """The x (ε fractions) of ``count`` more points that add the most hypervolume.

    The model (:func:`model_curve`) passes through the solved points (x, y); every gap
    between neighbours gets the number of points that maximises the total gain
    (dynamic programme over the gaps' :func:`gap_gains` tables), at the positions that
    maximise its own gain. Deterministic: a function of (x, y, count) alone.

    Parameters
    ----------
    x, y : array_like, shape (N,), N ≥ 2
        The solved points, normalised (see the module), sorted by x, y decreasing.
    count : int
        How many points to place (≥ 0).

    Returns
    -------
    list of float
        Sorted, all strictly inside (x₀, x_{N−1}) and distinct from the given x.
    """
    if count <= 0:
        return []
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    xs, ys = model_curve(x, y)
    tables = [gap_gains((x[i], y[i]), (x[i + 1], y[i + 1]), xs, ys, count)
              for i in range(x.size - 1)]  # fmt: skip
    # best[g, k]: the best total gain of the first g gaps with k points
    best = np.full((len(tables) + 1, count + 1), -np.inf)
    best[0, 0] = 0.0
    share = np.zeros((len(tables) + 1, count + 1), dtype=int)
    for g, (gains, _) in enumerate(tables):
        for k in range(count + 1):
            options = best[g, k::-1] + gains[: k + 1]  # j points in gap g, k − j before
            j = int(np.argmax(options))
            best[g + 1, k], share[g + 1, k] = options[j], j
    if not np.isfinite(best[-1, count]):
        raise ValueError(f"model_fractions: {count} points do not fit between the given ones")
    fractions, k = [], count
    for g in range(len(tables), 0, -1):
        j = int(share[g, k])
        fractions.extend(tables[g - 1][1][j])
        k -= j
    return sorted(fractions)


def first_pass(points: int) -> int:
    """How many of an adaptive front's ``points`` are placed by bisection: 2n/5 rounded
    up, at least 3 (fewer points than that are all bisection). Measured on dense fronts
    of pick_and_place and two random tasks: 2n/5 came within 0.03 % of the best
    21-point hypervolume of the dense front, 5 of 21 up to 0.2 % below it."""
    return min(int(points), max(3, -(-2 * int(points) // 5)))


def spans(anchors) -> tuple[float, float]:
    """(T(E_min) − T_min, E(T_min) − E_min) of the anchors, each at least 0; E the
    minimised model's exact energy (``Solution.objective_energy``)."""
    span_t = max(anchors[1].total_time_s - anchors[0].total_time_s, 0.0)
    span_e = max(anchors[0].objective_energy - anchors[1].objective_energy, 0.0)
    return span_t, span_e


def bisect(link: Callable, solved: list, points: int, span_t: float, span_e: float,
           workers: int = 1) -> list:  # fmt: skip
    """Greedy hypervolume bisection: ``solved``, (f, row, state) sorted by f, grown in
    place to ``points`` entries and returned. Each step the gap between neighbours with
    the largest (ΔT / span_t)·(ΔE / span_e) (by a failed point: Δf²; ties: the faster)
    gets a point at its middle f, ``link((f, state))`` → (row, state) warm from the
    faster neighbour's state (T below the cap: feasible); ``link`` never raises.

    On ``workers`` > 1 (:func:`optim._parallel.forked_pool`) the idle workers solve the
    likeliest next picks whose faster end is solved (the open gaps by area, this one's
    left half at a quarter of its area), never more solves at once than points still
    missing, and a pick waits only for its own solve. A point depends on its gap's ends
    alone (its f on both, its start on the faster), so the rows are the same bits for
    every ``workers``; points solved ahead and never picked are dropped."""

    def area(left, right) -> float:
        (fa, a, _), (fb, b, _) = left, right
        if not (a["success"] and b["success"]) or span_t <= 0 or span_e <= 0:
            return (fb - fa) ** 2
        energy = energy_column(a)  # the minimised model's, as the anchors' span
        dt, de = b["total_time_s"] - a["total_time_s"], a[energy] - b[energy]
        return dt / span_t * (de / span_e)

    def gap(i: int) -> tuple[float, float]:  # (f at its faster end, f at its middle)
        return solved[i][0], 0.5 * (solved[i][0] + solved[i + 1][0])

    with forked_pool(link, workers) as pool:
        running = {}  # gap -> Future of its point's (row, state)
        while len(solved) < points:
            gaps = [area(solved[k], solved[k + 1]) for k in range(len(solved) - 1)]
            i = int(np.argmax(gaps))
            if gap(i) not in running:
                running[gap(i)] = pool.submit((gap(i)[1], solved[i][2]))
            half = (gap(i)[0], 0.5 * (gap(i)[0] + gap(i)[1]))  # its left end: solved[i]
            guesses = [(gaps[k], gap(k), k) for k in range(len(gaps)) if k != i]
            guesses = sorted([g for g in [*guesses, (gaps[i] / 4, half, i)]
                              if g[1] not in running], key=lambda g: -g[0])  # fmt: skip
            busy = sum(not future.done() for future in running.values())
            room = min(pool.workers, points - len(solved)) - busy
            for _, key, k in guesses[: max(room, 0) if pool.workers > 1 else 0]:
                running[key] = pool.submit((key[1], solved[k][2]))
            solved.insert(i + 1, (gap(i)[1], *running.pop(gap(i)).result()))
    return solved
