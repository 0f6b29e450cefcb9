"""planning.TimeLaw: t(s) of a constant-jerk law, against scipy's brentq on each sample's
cubic (an independent root finder) and against s(t) = s itself; s(t) and its derivatives
against the Taylor polynomial of each piece written out."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq

from planning import TimeLaw


def _rest_to_rest_law(seed: int, pieces_per_phase: int = 3) -> TimeLaw:
    """A law from rest to rest with ṡ > 0 inside: jerk +J, −J, −J, +J over four phases
    of equal time (a jerk-limited bump), each split into pieces of random length, its
    knots by exact integration of the cubics."""
    rng = np.random.default_rng(seed)
    phase = rng.uniform(0.05, 0.2)
    h = np.concatenate([rng.dirichlet(np.ones(pieces_per_phase)) * phase for _ in range(4)])
    jerk = rng.uniform(5.0, 20.0) * np.repeat([1.0, -1.0, -1.0, 1.0], pieces_per_phase)
    s, v, a = [0.0], [0.0], [0.0]
    for hk, jk in zip(h, jerk, strict=True):
        s.append(s[-1] + v[-1] * hk + a[-1] * hk**2 / 2 + jk * hk**3 / 6)
        v.append(v[-1] + a[-1] * hk + jk * hk**2 / 2)
        a.append(a[-1] + jk * hk)
    return TimeLaw(np.concatenate([[0.0], np.cumsum(h)]), np.array(s), np.array(v),
                   np.array(a), jerk, s[-1])  # fmt: skip


def _brentq_time(law: TimeLaw, target: float) -> float:
    """t with s(t) = target by scipy's brentq on the cubic of the piece holding it (a knot
    itself: its breakpoint)."""
    i = int(np.clip(np.searchsorted(law.s_m, target, side="right") - 1, 0, law.s_m.size - 2))
    if target <= law.s_m[i]:
        return float(law.breakpoints[i])
    if target >= law.s_m[i + 1]:
        return float(law.breakpoints[i + 1])
    s0, v, a, j = law.s_m[i], law.v_m_s[i], law.a_m_s2[i], law.jerk_m_s3[i]
    tau = brentq(lambda x: s0 + x * (v + x * (a / 2 + x * j / 6)) - target, 0.0,
                 law.durations[i], xtol=1e-15, rtol=4 * np.finfo(float).eps)  # fmt: skip
    return float(law.breakpoints[i] + tau)


def test_time_at_matches_brentq_and_inverts_the_law():
    for seed in range(3):
        law = _rest_to_rest_law(seed)
        assert np.all(law.derivative(np.linspace(0, law.duration, 4001)[1:-1], 1) > 0)
        s = np.concatenate([np.linspace(0.0, law.length_m, 997), law.s_m])
        t = law.time_at(s)
        reference = np.array([_brentq_time(law, target) for target in s])
        speed = law.derivative(t, 1)
        moving = speed > 1e-3 * speed.max()  # where t(s) is well conditioned
        assert np.max(np.abs(t - reference)[moving]) < 1e-13
        assert np.max(np.abs(law.derivative(t, 0) - s)) < 8 * np.finfo(float).eps * law.length_m
        assert np.all(np.diff(t[:997]) >= 0)  # monotone in s
        np.testing.assert_array_equal(law.time_at(law.s_m), law.breakpoints)


def test_time_at_past_a_piece_end_gives_the_end():
    """The NLP meets its knots to its tolerance: s a little beyond what a piece reaches
    maps to that piece's end time, not past it."""
    law = _rest_to_rest_law(7)
    gap = 1e-9 * np.arange(law.s_m.size)  # each piece's cubic ends 1 nm short of its knot
    short = TimeLaw(law.breakpoints, law.s_m + gap, law.v_m_s, law.a_m_s2, law.jerk_m_s3,
                    law.length_m)  # fmt: skip
    t = short.time_at(short.s_m[1:] - 1e-10)  # in piece k, beyond its cubic's reach
    np.testing.assert_array_equal(t, short.breakpoints[1:])


def _taylor(law: TimeLaw, t: float, side: str) -> list[float]:
    """s, ṡ, s̈, s⃛ at t from the piece's Taylor polynomial, one sample at a time (the
    piece found by a loop: at a knot the one after it for ``side="right"``)."""
    b = law.breakpoints
    i = 0
    while i < b.size - 2 and (t > b[i + 1] or (side == "right" and t == b[i + 1])):
        i += 1
    x = t - b[i]
    s0, v, a, j, e = (float(c[i]) for c in (law.s_m, law.v_m_s, law.a_m_s2, law.jerk_m_s3,
                                            law.end_jerks))  # fmt: skip
    snap = (e - j) / law.durations[i]
    return [min(max(s0 + v * x + a * x**2 / 2 + j * x**3 / 6 + snap * x**4 / 24, 0.0),
                law.length_m),
            v + a * x + j * x**2 / 2 + snap * x**3 / 6, a + j * x + snap * x**2 / 2,
            j + snap * x]  # fmt: skip


def test_derivatives_are_the_taylor_polynomials_of_the_pieces():
    law = _rest_to_rest_law(3)
    # a jerk linear in each piece (its knots not integrated: each piece on its own)
    end_jerks = law.jerk_m_s3 * (1 + 0.3 * np.sin(np.arange(law.jerk_m_s3.size)))
    linear = TimeLaw(law.breakpoints, law.s_m, law.v_m_s, law.a_m_s2, law.jerk_m_s3,
                     law.length_m, end_jerks)  # fmt: skip
    t = np.concatenate([np.linspace(0.0, law.duration, 301), law.breakpoints])
    for each in (law, linear):
        for side in ("left", "right"):
            reference = np.array([_taylor(each, float(x), side) for x in t])
            values = each.derivatives(t, (0, 1, 2, 3), side)
            for order in range(4):
                scale = np.max(np.abs(reference[:, order]))
                np.testing.assert_allclose(values[order], reference[:, order], rtol=0,
                                           atol=1e-13 * scale)  # fmt: skip
                # one order alone: the same bits as that order among all four
                np.testing.assert_array_equal(each.derivative(t, order, side), values[order])
            np.testing.assert_array_equal(each.derivatives(t, (2, 0), side),
                                          (values[2], values[0]))  # fmt: skip


def test_a_bad_order_is_named():
    law = _rest_to_rest_law(0)
    for bad in (4, -1, True, "1"):
        with pytest.raises(ValueError, match=f"order must be 0, 1, 2 or 3, got {bad!r}"):
            law.derivatives([0.1], (1, bad))
    with pytest.raises(ValueError, match="got 4"):
        law.derivative(0.1, 4)
