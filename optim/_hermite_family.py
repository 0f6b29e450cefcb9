"""The Hermite families of :mod:`optim.families` bound to a problem (quintic, septic).

One Hermite polynomial of degree 2r+1 per piece (r = 2 quintic, 3 septic), its knot
states (q, q̇, …, q⁽ʳ⁾) and the piece durations the decision variables
(:class:`optim._nlp.HermiteNLP`); ``via_points_per_segment = k`` splits every segment
into k+1 pieces at free knots (:mod:`optim.families`).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from planning import HermiteSpline, HybridSpline535, PiecewisePolynomial

from ._assembly import (
    BuiltNLP,
    _no_extra,
    _node_inputs,
    _torque_segments,
    assembled_solvers,
    compose,
)
from ._nlp import HermiteNLP


class _Hermite:
    """One Hermite polynomial of degree 2r+1 per piece (r = 2 quintic, 3 septic), bound."""

    formulation = "lifted"

    def __init__(self, problem, order: int, via_points_per_segment: int) -> None:
        self.p = problem
        self.name = {2: "quintic", 3: "septic"}[order]
        self.order = order
        self.via = int(via_points_per_segment)
        n, dof = problem.n_segments, problem.dof
        self.n_pieces = P = n * (self.via + 1)
        width = (order + 1) * dof
        self.n_z = P + (P + 1) * width
        # fixed entries of z and their values: waypoint positions, boundary rates
        fixed = np.zeros(self.n_z, dtype=bool)
        values = np.zeros(self.n_z)
        knot = lambda k, i: P + k * width + i * dof + np.arange(dof)  # noqa: E731
        self._knot = knot
        for s, q in enumerate(problem.waypoints):
            fixed[knot(s * (self.via + 1), 0)] = True
            values[knot(s * (self.via + 1), 0)] = q
        b = problem.boundary
        for k, v, a in ((0, b.start_velocity, b.start_acceleration),
                        (P, b.end_velocity, b.end_acceleration)):  # fmt: skip
            fixed[knot(k, 1)], values[knot(k, 1)] = True, v
            fixed[knot(k, 2)], values[knot(k, 2)] = True, a
        self._fixed, self._values = fixed, values
        self._free = np.flatnonzero(~fixed)
        self.n_var = self._free.size
        # bounds of the knot entries: position range, rate limits
        lim = problem.limits
        lo, hi = np.full(self.n_z, -np.inf), np.full(self.n_z, np.inf)
        limit = [None, lim.velocity, lim.acceleration, lim.jerk]
        for k in range(P + 1):
            lo[knot(k, 0)], hi[knot(k, 0)] = lim.position[:, 0], lim.position[:, 1]
            for i in range(1, order + 1):
                lo[knot(k, i)], hi[knot(k, i)] = -limit[i], limit[i]
        self._knot_lo, self._knot_hi = lo, hi

    # --- x <-> z, trajectories ----------------------------------------------------

    def z_of_x(self, x) -> np.ndarray:
        z = self._values.copy()
        z[self._free] = np.asarray(x, dtype=float)
        return z

    def piece_durations(self, x) -> np.ndarray:
        return np.asarray(x, dtype=float)[: self.n_pieces]

    def segment_durations(self, x) -> np.ndarray:
        d = self.piece_durations(x)
        return d.reshape(self.p.n_segments, self.via + 1).sum(axis=1)

    def knot_states(self, x) -> np.ndarray:
        """(P+1, r+1, dof) knot states of x, rad/sⁱ."""
        z = self.z_of_x(x)
        return z[self.n_pieces :].reshape(self.n_pieces + 1, self.order + 1, self.p.dof)

    def trajectory(self, x) -> PiecewisePolynomial:
        d = self.piece_durations(x)
        return HermiteSpline(np.concatenate([[0.0], np.cumsum(d)]), self.knot_states(x))

    def check_x(self, X: np.ndarray) -> None:
        if not np.all(np.isfinite(X)):
            row = int(np.flatnonzero(~np.isfinite(X).all(axis=1))[0])
            raise ValueError(f"x must be finite, row {row} is {X[row]}")
        d = X[:, : self.n_pieces]
        if np.any(d <= 0):
            row = int(np.flatnonzero((d <= 0).any(axis=1))[0])
            raise ValueError(
                f"x[:{self.n_pieces}] (the piece durations) must be > 0, row {row} is {d[row]}"
            )

    def x_from_trajectory(self, trajectory, durations, pieces=None) -> np.ndarray:
        """x of the knot states of ``trajectory`` with segment ``durations``.

        Via knots split each segment evenly, or into the piece durations ``pieces``
        ((n·(k+1),) s, summing to ``durations`` per segment). Each state is the mean of
        both one-sided limits (a jump, e.g. the 5-3-5's jerk for the septic, is
        averaged); continuous derivatives are reproduced to round-off, so a 5-3-5 maps
        exactly into quintic.
        """
        durations = np.asarray(durations, dtype=float)
        d = np.repeat(durations / (self.via + 1), self.via + 1)
        if pieces is not None:
            d = np.asarray(pieces, dtype=float).reshape(self.n_pieces)
        t = np.clip(np.concatenate([[0.0], np.cumsum(d)]), 0.0, trajectory.duration)
        states = np.stack(
            [(_one_sided(trajectory, t, i, "left") + _one_sided(trajectory, t, i, "right")) / 2.0
             for i in range(self.order + 1)], axis=1
        )  # fmt: skip
        z = np.concatenate([d, states.ravel()])
        z[self._fixed] = self._values[self._fixed]
        return z[self._free]

    def initial_guess(self, durations) -> np.ndarray:
        """The 5-3-5 at ``durations`` in this family, time-scaled to 0.95 of the limits."""
        p = self.p
        hybrid = HybridSpline535(p.waypoints, durations, **p.boundary.as_kwargs())
        x = self.x_from_trajectory(hybrid, durations)
        for _ in range(3):
            traj = self.trajectory(x)
            ratios = [np.max(k.ratio(traj)) ** (1.0 / k.order) for k in p.constraints if k.order]
            scale = max(ratios) / 0.95
            x = self._time_scaled(x, scale)
            if abs(scale - 1.0) < 1e-3:
                break
        return x

    def _time_scaled(self, x, c: float) -> np.ndarray:
        """x of the same path at durations c·d (rates divided by c, c², c³)."""
        z = self.z_of_x(x)
        z[: self.n_pieces] *= c
        for k in range(self.n_pieces + 1):
            for i in range(1, self.order + 1):
                z[self._knot(k, i)] /= c**i
        z[self._fixed] = self._values[self._fixed]  # the boundary rates stay as given
        return z[self._free]

    def bounds(self, lower, upper) -> tuple[np.ndarray, np.ndarray]:
        """Bounds of x: piece durations within the segment bounds (split), knot limits."""
        k = self.via + 1
        lo_d = np.repeat(np.asarray(lower) / k, k) if self.via == 0 else np.full(
            self.n_pieces, 1e-3)  # fmt: skip
        hi_d = np.repeat(np.asarray(upper), k)
        lo = np.concatenate([lo_d, self._knot_lo[self.n_pieces :]])
        hi = np.concatenate([hi_d, self._knot_hi[self.n_pieces :]])
        return lo[self._free], hi[self._free]

    def set_via_timing(self, fixed: bool, differences=None) -> None:
        """Fix (or free) the times of the via knots: equal pieces in every segment.

        Fixed, the rows ``via_timing`` (dᵢ,ⱼ₊₁ − dᵢ,ⱼ = 0 for the pieces j of segment i,
        s) bound to 0 leave the segment durations and the via knot states free but put
        every via knot at j/(k+1) of its segment; with ``differences`` (those rows' values,
        s, segment by segment; NaN: that row free) bound to them instead; free (the
        default) unbounded.
        The NLP is the same either way, so a solve of one warm-starts the other with its
        multipliers (:func:`optim.via_point_min_time`).
        """
        if not self.via:
            raise ValueError(f"the {self.name} has no via points (via_points_per_segment=0)")
        blocks = self.p.blocks
        block = blocks["via_timing"]
        bound = np.full(block.lower.shape, 0.0 if fixed else np.inf)
        lower, upper = -bound, bound
        if fixed and differences is not None:
            d = np.asarray(differences, dtype=float).reshape(block.lower.shape)
            lower, upper = np.where(np.isnan(d), -np.inf, d), np.where(np.isnan(d), np.inf, d)
        blocks._blocks["via_timing"] = type(block)(block.name, block.rows, lower, upper,
                                                   block.segment)  # fmt: skip

    def x_of_z(self, z) -> np.ndarray:
        """The decision vector of an NLP point (its free entries)."""
        return np.asarray(z, float)[self._free].copy()

    def build(self, options: dict, lower, upper) -> BuiltNLP:
        p, P = self.p, self.n_pieces
        gl_nodes, gl_weights, torque_fractions, rne, params = _node_inputs(p, P)
        nlp_parts = HermiteNLP(self, p, rne, gl_nodes, gl_weights, torque_fractions,
                               params[3:] if p._slots else None)  # fmt: skip
        z = nlp_parts.z
        sums = segment_bounds = ties = None
        if self.via:  # the segment durations keep their bounds
            n, k = p.n_segments, self.via + 1
            pieces = ca.reshape(z[:P], k, n)  # column i: the pieces of segment i
            sums = ca.sum1(pieces).T
            segment_bounds = (np.asarray(lower, float), np.asarray(upper, float))
            ties = ca.vec(pieces[1:, :] - pieces[:-1, :])  # s; 0: equal pieces

        def composed(terms, q):
            f, blocks = compose(terms, q, sums, segment_bounds)
            if ties is not None:  # free unless a solve fixes the via times (set_via_timing)
                blocks.add("via_timing", ties, -np.inf, np.inf)
            return f, blocks

        objective, blocks = composed(nlp_parts.terms, params)
        _torque_segments(blocks, p, [p.torque_nodes - 1] * P)
        nlp = {"x": z, "p": params, "f": objective, "g": blocks.g}
        make_solver, _ = assembled_solvers(  # not expanded: the pieces give the derivatives
            f"time_energy_{self.name}", nlp, dict(options), lambda: nlp_parts.derivative_functions(
                lambda t, q: (lambda f, b: (f, b.g))(*composed(t, q)), params))  # fmt: skip

        lo_full = np.concatenate([np.zeros(P), self._knot_lo[P:]])
        hi_full = np.concatenate([np.zeros(P), self._knot_hi[P:]])
        x_lo, x_hi = self.bounds(lower, upper)
        lo_full[self._free], hi_full[self._free] = x_lo, x_hi
        lo_full[self._fixed] = hi_full[self._fixed] = self._values[self._fixed]

        # evaluate(): T, E and the worst ratio of the hull, torque and knot-bound rows
        terms = nlp_parts.terms
        x = ca.MX.sym("x", self.n_var)
        scatter = ca.DM(ca.Sparsity.triplet(self.n_z, self.n_var, self._free.tolist(),
                                            list(range(self.n_var))), 1.0)  # fmt: skip
        lift = ca.Function("lift", [x], [ca.DM(self._values) + ca.mtimes(scatter, x)])
        centre = np.where(np.isfinite(lo_full), (lo_full + hi_full) / 2.0, 0.0)[P:]
        half = np.where(np.isfinite(lo_full), (hi_full - lo_full) / 2.0, 1.0)[P:]
        knot_ratio = (z[P:] - ca.DM(centre)) / ca.DM(np.where(half > 0, half, 1.0))
        knot_ratio = knot_ratio[np.flatnonzero(half > 0).tolist()]
        rows = [terms.kinematic, knot_ratio] + ([terms.torque] if terms.torque is not None
                                                  else [])  # fmt: skip
        worst = ca.mmax(ca.fabs(ca.vertcat(*rows)))
        values = ca.Function("values", [z, params], [terms.total_time, terms.energy, worst])
        evaluate = ca.Function("evaluate", [x], values.call([lift(x), _no_extra(p, P)]))
        # no row screening (parts None): warm ε solves of pick_and_place screened took 55-158
        # IPOPT iterations instead of 33-61 (quintic, septic; energies equal to 2e-8 only)
        return BuiltNLP(make_solver, blocks, evaluate, lift, self.n_z, lo_full, hi_full, "lifted")


def _one_sided(trajectory, t, order: int, side: str) -> np.ndarray:
    """q⁽ᵒʳᵈᵉʳ⁾ (len(t), dof) at times t, the limit from the ``side`` ("left"/"right")."""
    bp = trajectory.breakpoints
    piece = np.clip(np.searchsorted(bp, t, side="right" if side == "right" else "left") - 1,
                    0, trajectory.n_pieces - 1)  # fmt: skip
    local = t - bp[piece]
    c = trajectory.coefficients[piece]  # (len(t), m, dof)
    out = np.zeros((t.size, c.shape[2]))
    for k in range(order, c.shape[1]):
        factor = float(np.prod(np.arange(k - order + 1, k + 1)))
        out += factor * c[:, k, :] * (local ** (k - order))[:, None]
    return out
