"""Roots of many bracketed functions at once, for the one pass of :mod:`kinematics.energy`.

The pass needs the zeros of kink functions (joint powers τⱼq̇ⱼ, drive powers, the bus
sum) in thousands of brackets of its 2 ms grid, and every evaluation of such a function
is a call of the dynamics. The root finders here are therefore *generators* of
requests: they yield the times (and bracket indices) where they need f, are sent the
values, and return the roots; :func:`_lockstep` drives several of them with one
dynamics evaluation per round (RNEA costs ~1 ms of Python per call whatever its size).
Every root is verified: f changes sign across root ± ``ROOT_TOLERANCE_S`` (or is at its
round-off there).
"""

from __future__ import annotations

import numpy as np

#: A root is accepted when the function changes sign across root ± this, s.
ROOT_TOLERANCE_S = 1e-10
#: Relative round-off of a kink function: |f| ≤ this × its largest |value| counts as 0.
_ROUND_OFF = 1e-13
#: Interior probes of a bracket (Chebyshev–Lobatto points of [0, 1] with its two ends).
_PROBES = 0.5 - 0.5 * np.cos(np.pi * np.arange(1, 4) / 4.0)
_PROBE_POWERS = np.concatenate([[0.0], _PROBES, [1.0]])[:, None] ** np.arange(5)[None, :]
_TO_POWER_BASIS = np.linalg.inv(_PROBE_POWERS)  # values at the 5 points → coefficients


def _illinois_steps(lo, hi, f_lo, f_hi, iterations: int = 30, xtol: float = 1e-10):
    """Roots in the brackets [lo, hi] (f_lo·f_hi < 0), all refined together (a generator).

    Illinois variant of regula falsi: it keeps the bracket and converges superlinearly
    on smooth functions; it stops once no root moves by ``xtol`` (s). It yields the
    trial times (one per bracket) and is sent the function of bracket k at trial k; it
    returns the roots.
    """
    side = np.zeros(lo.size, dtype=int)  # which end moved last: -1 lo, +1 hi
    mid = previous = 0.5 * (lo + hi)
    for _ in range(iterations):
        mid = (lo * f_hi - hi * f_lo) / (f_hi - f_lo)
        f_mid = yield mid
        left = np.sign(f_mid) == np.sign(f_lo)
        # Illinois: halve the value at the end that stays for the second time running
        f_hi = np.where(left & (side == -1), 0.5 * f_hi, f_hi)
        f_lo = np.where(~left & (side == 1), 0.5 * f_lo, f_lo)
        lo, f_lo = np.where(left, mid, lo), np.where(left, f_mid, f_lo)
        hi, f_hi = np.where(left, hi, mid), np.where(left, f_hi, f_mid)
        side = np.where(left, -1, 1)
        if np.all((hi - lo < 1e-12) | (f_mid == 0.0) | (np.abs(mid - previous) < xtol)):
            break
        previous = mid
    return mid


def _run(steps, fun):
    """Drive a generator of trial points alone: send it ``fun(point)`` until it returns."""
    try:
        point = next(steps)
        while True:
            point = steps.send(fun(point))
    except StopIteration as stop:
        return stop.value


def _roots(lo, hi, f_lo, f_hi, floor):
    """Roots of f in the brackets [lo, hi] (f_lo·f_hi < 0), each within ``ROOT_TOLERANCE_S``.

    A generator of requests ``(t, k)``: it is sent f of bracket ``k[i]`` at ``t[i]`` and
    returns the roots. Round 1 samples f at three interior Chebyshev–Lobatto points of
    every bracket; the root of the quartic through these and the two ends is found by
    Illinois steps on the polynomial (no evaluation of f). Round 2 checks it: f must
    change sign across root ± ``ROOT_TOLERANCE_S``, or be at most ``floor`` (per bracket,
    its round-off) in magnitude on one side. Where it does not (f not smooth enough
    there, e.g. C¹ only at the nodes of an interpolated joint path), the smaller
    confirmed bracket goes on to :func:`_probed_roots` (probes in geometric steps
    around a secant estimate, a few rounds).
    Two rounds suffice where the quartic's error on the bracket (of order
    h⁵·max|f⁽⁵⁾|/(5!·2⁸), h ≤ 2 ms) is below |f′|·``ROOT_TOLERANCE_S``.
    """
    m = lo.size
    if m == 0:
        return np.empty(0)
    every = np.arange(m)
    h = hi - lo
    probe = lo[:, None] + h[:, None] * _PROBES[None, :]
    f_probe = yield probe.ravel(), np.repeat(every, _PROBES.size)
    t_all = np.column_stack([lo, probe, hi])
    f_all = np.column_stack([f_lo, np.reshape(f_probe, probe.shape), f_hi])
    # the first sub-bracket with a sign change, or with a zero at its right end
    change = (f_all[:, :-1] * f_all[:, 1:] < 0.0) | (f_all[:, 1:] == 0.0)
    i = np.argmax(change, axis=1)
    a, z, f_a, f_z = t_all[every, i], t_all[every, i + 1], f_all[every, i], f_all[every, i + 1]
    coef = f_all @ _TO_POWER_BASIS.T  # quartic in s = (t - lo) / h

    def quartic(t):
        return np.polynomial.polynomial.polyval((t - lo) / h, coef.T, tensor=False)

    root = _run(_illinois_steps(a, z, f_a, f_z, iterations=60, xtol=1e-3 * ROOT_TOLERANCE_S),
                quartic)  # fmt: skip
    root = np.where(f_z == 0.0, z, root)
    left = np.maximum(root - ROOT_TOLERANCE_S, a)
    right = np.minimum(root + ROOT_TOLERANCE_S, z)
    f_check = yield np.concatenate([left, right]), np.concatenate([every, every])
    f_left, f_right = f_check[:m], f_check[m:]
    noise = np.minimum(np.abs(f_left), np.abs(f_right)) <= floor
    bad = np.nonzero((f_z != 0.0) & (f_left * f_right > 0.0) & ~noise)[0]
    if bad.size:  # the smaller confirmed bracket: [a, left] or [right, z]
        low = np.sign(f_left[bad]) == np.sign(f_a[bad])
        b_lo = np.where(low, right[bad], a[bad])
        b_hi = np.where(low, z[bad], left[bad])
        fb_lo = np.where(low, f_right[bad], f_a[bad])
        fb_hi = np.where(low, f_z[bad], f_left[bad])
        root[bad] = yield from _probed_roots(b_lo, b_hi, fb_lo, fb_hi, floor[bad], bad)
    return root


#: Probe offsets of :func:`_probed_roots` from its estimate, in ROOT_TOLERANCE_S: 1, 4,
#: 16, … up to 4¹³ (1.7 ms, the widest bracket of the 2 ms grid after round 2).
_OFFSETS = 4.0 ** np.arange(14)


def _probed_roots(lo, hi, f_lo, f_hi, floor, which):
    """Roots of f in the brackets [lo, hi] (f_lo·f_hi < 0), each verified to lie within
    ``ROOT_TOLERANCE_S`` of the returned time: a generator of requests ``(t, k)``, bracket
    ``i`` being ``which[i]``, that returns the roots.

    Every round probes, per bracket, its midpoint and the estimate e ± τ·4ᵏ (τ =
    ``ROOT_TOLERANCE_S``, k = 0, 1, … while τ·4ᵏ is below the widest open bracket) in
    one request. A bracket is done when f changes sign across [e − τ, e + τ], or is
    within ``floor`` (its round-off) on one side of it: the root is e. Otherwise the
    bracket becomes the neighbouring probes with a sign change, ≤ 3·|root − e| wide and
    at most half the old one, and the next estimate is its secant point, so on a
    smooth (or C¹) f the error squares each round; a few rounds replace the ~15 of
    Illinois steps on such brackets. At most 60 rounds (the midpoint halves the bracket
    each round, 2 ms → 1e-18 s), after which the bracket's midpoint is returned.
    """
    tol = ROOT_TOLERANCE_S
    root = np.empty(lo.size)
    active = np.arange(lo.size)
    e = (lo * f_hi - hi * f_lo) / (f_hi - f_lo)
    for _ in range(60):
        if active.size == 0:
            break
        width = np.max(hi - lo)
        off = tol * _OFFSETS[: max(1, int(np.searchsorted(_OFFSETS * tol, width)))]
        trial = np.column_stack([e[:, None] - off[None, ::-1], e, e[:, None] + off[None, :],
                                 0.5 * (lo + hi)])  # fmt: skip
        # probes beyond an end are that end (its f is known): only the inner ones asked
        below, above = trial <= lo[:, None], trial >= hi[:, None]
        trial = np.where(below, lo[:, None], np.where(above, hi[:, None], trial))
        inner = ~(below | above)
        f_trial = np.where(below, f_lo[:, None], f_hi[:, None])
        owner = np.broadcast_to(which[active, None], trial.shape)
        f_trial[inner] = yield trial[inner], owner[inner]
        c = off.size  # column of e; e - tol and e + tol are its neighbours
        f_left, f_right = f_trial[:, c - 1], f_trial[:, c + 1]
        noise = np.minimum(np.abs(f_left), np.abs(f_right)) <= floor
        done = (f_left * f_right <= 0.0) | noise
        root[active[done]] = e[done]
        keep = ~done
        # the first neighbouring pair (sorted, with the bracket's ends) with a sign change
        order = np.argsort(trial[keep], axis=1, kind="stable")
        t_all = np.column_stack([lo[keep], np.take_along_axis(trial[keep], order, 1), hi[keep]])
        f_all = np.column_stack([f_lo[keep], np.take_along_axis(f_trial[keep], order, 1),
                                 f_hi[keep]])  # fmt: skip
        change = (f_all[:, :-1] * f_all[:, 1:] < 0.0) | (f_all[:, 1:] == 0.0)
        i = np.argmax(change, axis=1)
        rows = np.arange(i.size)
        lo, hi = t_all[rows, i], t_all[rows, i + 1]
        f_lo, f_hi = f_all[rows, i], f_all[rows, i + 1]
        active, floor = active[keep], floor[keep]
        zero = f_hi == 0.0
        root[active[zero]] = hi[zero]
        lo, hi, f_lo, f_hi = lo[~zero], hi[~zero], f_lo[~zero], f_hi[~zero]
        active, floor = active[~zero], floor[~zero]
        e = (lo * f_hi - hi * f_lo) / (f_hi - f_lo)
    root[active] = 0.5 * (lo + hi)
    return root


def _on_column(steps, columns, column):
    """A root generator of requests (t, k) as a dynamics task for :func:`_lockstep`.

    The task yields times and is sent (q̇, τ) there (all joints); bracket ``k`` is
    column ``column[k]`` of ``columns(q̇, τ)``.
    """
    try:
        t, k = next(steps)
        while True:
            qd, tau = yield t
            t, k = steps.send(columns(qd, tau)[np.arange(t.size), column[k]])
    except StopIteration as stop:
        return stop.value


def _lockstep(state, tasks) -> list:
    """Run generator tasks together with one dynamics evaluation per round.

    Each task yields times and is sent (q̇, τ) there (all joints); ``state(t)`` answers
    all requests of a round at once (RNEA costs ~1 ms of Python overhead per call
    whatever its size). Returns the tasks' return values, in order.
    """
    results: list = [None] * len(tasks)
    requests: dict = {}

    def advance(i, sent):
        try:
            requests[i] = tasks[i].send(sent)
        except StopIteration as stop:
            results[i] = stop.value
            requests.pop(i, None)

    for i in range(len(tasks)):
        advance(i, None)
    while requests:
        keys = list(requests)
        qd, tau = state(np.concatenate([requests[i] for i in keys]))
        bounds = np.cumsum([0] + [requests[i].size for i in keys])
        for i, a, z in zip(keys, bounds[:-1], bounds[1:], strict=True):
            advance(i, (qd[a:z], tau[a:z]))
    return results
