"""Trajectory families of :class:`optim.TimeEnergyProblem`: what the decision vector means.

A family turns a decision vector x into a numeric trajectory
(:class:`planning.PiecewisePolynomial`) and builds the NLP over it: its pieces as CasADi
functions of the decision variables, their knot states, its continuity rows, and the
rows of every limit in ``problem.constraints`` (:mod:`optim.constraints`) registered by
name (:class:`optim._blocks.Blocks`). The problem solves, verifies and refines torque
the same way for every family.

``"hybrid535"`` (the default, the paper's)
    quintic first and last segment, C² cubic spline between (:class:`planning.HybridSpline535`);
    x = the n segment durations. Formulations ``"dense"`` (over x alone) and ``"lifted"``
    (knot velocities as variables tied by the spline's C²/C³ equations, :mod:`optim._nlp`).
``"quintic"``
    one quintic per piece, (q, q̇, q̈) at every knot: C², the velocity and acceleration
    at every interior waypoint are decision variables. It contains the 5-3-5 (whose
    pieces are quintics and cubics with continuous q̇, q̈).
``"septic"``
    one degree-7 polynomial per piece, (q, q̇, q̈, q⃛) at every knot: C³, jerk continuous
    (the paper's future work); the jerk at the two ends is free, velocity and
    acceleration there are the boundary values. A snap limit is optional.

For ``"quintic"`` and ``"septic"``, ``via_points_per_segment = k`` splits every segment
into k+1 pieces at free knots (position, rates and the piece durations all free,
continuity kept). x = [piece durations (n(k+1)), free knot entries (knot-major, then
q, q̇, q̈(, q⃛), then joint)]; the waypoint positions and the boundary rates are not in x.
Their NLP is the piece-assembled one (``formulation="lifted"``; ``"dense"`` is refused:
there is no smaller set of variables to eliminate into). A piece-assembled NLP is not
expanded (its derivatives come from the pieces, :mod:`optim._pieces`): expanding its MX
graph into one SX graph cost 9 s of build at 50 waypoints, growing linearly.

A family is a part
------------------
``TimeEnergyProblem(family=part)`` takes any object with ``name``, ``n_pieces(n_segments)``
and ``make(problem)``; what ``make`` returns is bound to the problem and gives ``name``,
``n_pieces``, ``n_var``, ``formulation``, ``trajectory(x)``, ``piece_durations(x)``,
``segment_durations(x)``, ``check_x(X)``, ``x_from_trajectory``, ``initial_guess``,
``bounds``, ``x_of_z(z)`` and ``build(options, lower, upper)`` (a :class:`BuiltNLP`), as
the three below do. The problem names none of them.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import casadi as ca
import numpy as np

from kinematics.energy import gauss_legendre
from planning import HermiteSpline, HybridSpline535, PiecewisePolynomial, hybrid535_coefficients

from ._blocks import Blocks
from ._nlp import HermiteNLP, LiftedNLP, piece_states
from ._validation import check_count, check_size
from .constraints import piece_rows

__all__ = ["FAMILIES", "FORMULATIONS", "Hybrid535", "Quintic", "Septic", "family_spec"]

FAMILIES = ("hybrid535", "quintic", "septic")
FORMULATIONS = ("auto", "dense", "lifted")


@dataclass(frozen=True)
class Hybrid535:
    """The paper's 5-3-5 family, as a part to pass: ``family=Hybrid535("dense")``.

    ``formulation``: ``"auto"`` (= ``"lifted"``), ``"lifted"`` or ``"dense"`` (module
    docstring). :meth:`make` gives the family bound to a problem (what the problem calls).
    """

    formulation: str = "auto"
    name = "hybrid535"

    def __post_init__(self) -> None:
        if not isinstance(self.formulation, str) or self.formulation not in FORMULATIONS:
            raise ValueError(
                f"formulation must be one of {', '.join(map(repr, FORMULATIONS))}, "
                f"got {self.formulation!r}"
            )

    def n_pieces(self, n_segments: int) -> int:
        """Polynomial pieces of a path of ``n_segments`` segments (its size)."""
        return n_segments

    def make(self, problem) -> _Hybrid535:
        return _Hybrid535(problem, "lifted" if self.formulation == "auto" else self.formulation)


@dataclass(frozen=True)
class Quintic:
    """One quintic per piece, C² (``family=Quintic(via_points_per_segment=1)``)."""

    via_points_per_segment: int = 0
    name = "quintic"
    order = 2

    def __post_init__(self) -> None:
        via = self.via_points_per_segment
        if isinstance(via, bool) or via != 0:
            check_count(via, "via_points_per_segment")
        check_size(int(via), "via_points_per_segment")
        object.__setattr__(self, "via_points_per_segment", int(via))

    def n_pieces(self, n_segments: int) -> int:
        return n_segments * (self.via_points_per_segment + 1)

    def make(self, problem) -> _Hermite:
        return _Hermite(problem, self.order, self.via_points_per_segment)


@dataclass(frozen=True)
class Septic(Quintic):
    """One degree-7 polynomial per piece, C³ (``family=Septic(via_points_per_segment=0)``)."""

    name = "septic"
    order = 3


def family_spec(family, via_points_per_segment=None, formulation=None):
    """The family part of ``family`` (a part, or its name with the old keywords).

    A name (``"hybrid535"``, ``"quintic"``, ``"septic"``) is a shortcut for the part with
    ``via_points_per_segment`` / ``formulation``; a part (any object with ``name``,
    ``n_pieces`` and ``make``) is used as given, and takes its options itself.
    """
    if not isinstance(family, str):
        if not all(hasattr(family, a) for a in ("name", "n_pieces", "make")):
            raise ValueError(f"family must be one of {', '.join(map(repr, FAMILIES))} or a "
                             f"family part (optim.families), got {family!r}")  # fmt: skip
        for key, value in (("via_points_per_segment", via_points_per_segment),
                           ("formulation", formulation)):  # fmt: skip
            if value is not None:
                raise TypeError(f"{key}= is an option of the family part; give it to "
                                f"{type(family).__name__}(...), not to the problem")  # fmt: skip
        return family
    via = 0 if via_points_per_segment is None else via_points_per_segment
    requested = "auto" if formulation is None else formulation
    if isinstance(via, bool) or via != 0:
        check_count(via, "via_points_per_segment")
    if not isinstance(requested, str) or requested not in FORMULATIONS:
        Hybrid535(requested)  # raises, naming the formulations
    if family not in FAMILIES:
        raise ValueError(f"family must be one of {', '.join(map(repr, FAMILIES))}, got {family!r}")
    if family == "hybrid535":
        if via:
            raise ValueError(
                "via_points_per_segment is for family='quintic' or 'septic'; the 5-3-5 has "
                f"no free knots, got {via!r}"
            )
        return Hybrid535(requested)
    if requested == "dense":
        raise ValueError(
            f"formulation='dense' is only for family='hybrid535'; the {family} NLP "
            "is over its knot states and piece durations (use 'lifted' or 'auto')"
        )
    return (Quintic if family == "quintic" else Septic)(via)


@dataclass(frozen=True)
class BuiltNLP:
    """What a family builds: the solver and how to move between x and the NLP's z.

    ``make_solver(extra=None)`` creates the IPOPT solver (``extra``: options over the
    problem's; the NLP's exact derivatives, compiled): the problem calls it at its first solve.
    """

    make_solver: Callable[..., ca.Function]
    blocks: Blocks
    evaluate: ca.Function  # x -> (T s, E (N·m)²·s, worst bound ratio)
    lift: ca.Function | None  # x -> z (None: z = x)
    n_z: int
    z_lower: np.ndarray
    z_upper: np.ndarray
    formulation: str


def compose(terms, params, segment_sums=None, segment_bounds=None):
    """(objective, blocks) of an NLP from its terms; the block order is fixed.

    g = [continuity, hull, total_time, (segment_durations), torque, extra_torque]; the
    hull rows lie in [-1, 1], T ≤ cap (set per solve), torque in [-1, 1], extra torque
    rows free until a solve activates them.
    """
    weight, t_ref, e_ref = params[0], params[1], params[2]
    objective = weight * terms.total_time / t_ref + (1 - weight) * terms.energy / e_ref
    blocks = Blocks()
    if terms.equalities.shape[0]:
        blocks.add("continuity", terms.equalities, 0.0, 0.0)
    blocks.add("hull", terms.kinematic, -1.0, 1.0)
    blocks.add("total_time", terms.total_time, -np.inf, np.inf)
    if segment_sums is not None:
        blocks.add("segment_durations", segment_sums, *segment_bounds)
    if terms.torque is not None:
        blocks.add("torque", terms.torque, -1.0, 1.0)
    if terms.extra_torque is not None:
        blocks.add("extra_torque", terms.extra_torque, -np.inf, np.inf)
    return objective, blocks


def _params(problem, n_pieces: int):
    """w, T_ref, E_ref, then the extra torque node fractions (piece-major)."""
    return ca.MX.sym("p", 3 + n_pieces * problem._slots)


def _no_extra(problem, n_pieces: int) -> ca.DM:
    return ca.DM(np.concatenate([[1.0, 1.0, 1.0], np.zeros(n_pieces * problem._slots)]))


class _Hybrid535:
    """The paper's 5-3-5 hybrid spline bound to a problem; x = the segment durations, s."""

    name = "hybrid535"

    def __init__(self, problem, formulation: str) -> None:
        self.p = problem
        self.n_pieces = problem.n_segments
        self.n_var = problem.n_segments
        self.formulation = formulation

    def x_of_z(self, z) -> np.ndarray:
        """The decision vector of an NLP point (the durations lead in both formulations)."""
        return np.asarray(z, float)[: self.n_var].copy()

    def trajectory(self, x) -> PiecewisePolynomial:
        return HybridSpline535(self.p.waypoints, x, **self.p.boundary.as_kwargs())

    def piece_durations(self, x) -> np.ndarray:
        return np.asarray(x, dtype=float)

    def segment_durations(self, x) -> np.ndarray:
        return np.asarray(x, dtype=float)

    def check_x(self, X: np.ndarray) -> None:
        if not np.all(np.isfinite(X)) or np.any(X <= 0):
            row = int(np.flatnonzero(~(np.isfinite(X) & (X > 0)).all(axis=1))[0])
            raise ValueError(f"x must be finite positive durations, row {row} is {X[row]}")

    def x_from_trajectory(self, trajectory, durations) -> np.ndarray:
        return np.asarray(durations, dtype=float).copy()

    def initial_guess(self, durations) -> np.ndarray:
        return np.asarray(durations, dtype=float)

    def bounds(self, lower, upper) -> tuple[np.ndarray, np.ndarray]:
        return lower, upper

    def build(self, options: dict, lower, upper) -> BuiltNLP:
        if self.formulation == "lifted":
            return self._build_lifted(options, lower, upper)
        return self._build_dense(options, lower, upper)

    def _build_lifted(self, options: dict, lower, upper) -> BuiltNLP:
        """The lifted NLP (optim._nlp): sparse derivatives, cheap Hessian on long paths."""
        p, n = self.p, self.n_pieces
        gl_nodes, gl_weights = gauss_legendre(p.quadrature_nodes)
        torque_fractions = np.linspace(0.0, 1.0, p.torque_nodes) if p.torque_limits else None
        rne = p.robot.rne_casadi(friction=p.friction)
        params = _params(p, n)
        lifted = LiftedNLP(p, rne, gl_nodes, gl_weights, torque_fractions,
                           params[3:] if p._slots else None)  # fmt: skip
        terms = lifted.terms
        z = lifted.z
        objective, blocks = compose(terms, params)
        # the first piece has all torque nodes, the others drop their first (the
        # previous piece's last)
        _torque_segments(blocks, p, [p.torque_nodes] + [p.torque_nodes - 1] * (n - 1))
        n_z = z.shape[0]
        nlp = {"x": z, "p": params, "f": objective, "g": blocks.g}
        options = dict(options)  # not expanded: the pieces give the derivatives

        def make_solver(extra=None):
            derivatives = lifted.derivative_functions(
                lambda t, q: (lambda f, b: (f, b.g))(*compose(t, q)), params
            )
            return ca.nlpsol("time_energy", "ipopt", nlp, {**options, **(extra or {}),
                                                          **derivatives})  # fmt: skip

        # the same quantities over the durations alone, for evaluate(): the knot
        # velocities of the 5-3-5 hybrid put the lifted point on the constraint manifold
        limit_rows = [terms.kinematic] + ([terms.torque] if terms.torque is not None else [])
        worst = ca.mmax(ca.fabs(ca.vertcat(*limit_rows)))
        lifted_eval = ca.Function("lifted", [z, params], [terms.total_time, terms.energy, worst])
        h = ca.MX.sym("h", n)
        evaluate = ca.Function("evaluate", [h], lifted_eval.call([lifted.lift(h), _no_extra(p, n)]))
        return BuiltNLP(
            make_solver, blocks, evaluate, lifted.lift, n_z,
            np.concatenate([lower, np.full(n_z - n, -np.inf)]),
            np.concatenate([upper, np.full(n_z - n, np.inf)]),
            "lifted",
        )  # fmt: skip

    def _build_dense(self, options: dict, lower, upper) -> BuiltNLP:
        """The NLP over the durations alone (dense in h; cheapest to build for few segments)."""
        p, n = self.p, self.n_pieces
        h_sym = ca.SX.sym("h", n)
        coefficients = hybrid535_coefficients(p.waypoints, h_sym, **p.boundary.as_kwargs())

        # -- limit bounds: scaled Bernstein coefficients, must lie in [-1, 1] --
        hull = ca.vertcat(
            *[
                piece_rows(
                    p.constraints,
                    c[:4, :] if 0 < i < n - 1 else c,
                    h_sym[i],
                    p.hull_subdivisions,
                    {},
                )
                for i, c in enumerate(coefficients)
            ]
        )

        # -- joint states at the quadrature and torque nodes of every segment --
        gl_nodes, gl_weights = gauss_legendre(p.quadrature_nodes)
        torque_fractions = np.linspace(0.0, 1.0, p.torque_nodes)
        q_e, qd_e, qdd_e, w_e = _states_at(coefficients, h_sym, gl_nodes, gl_weights)
        states_fn = ca.Function("states", [h_sym], [q_e, qd_e, qdd_e, w_e])
        q_t, qd_t, qdd_t, _ = _states_at(coefficients, h_sym, torque_fractions, None)
        torque_states_fn = ca.Function("torque_states", [h_sym], [q_t, qd_t, qdd_t])
        if p._slots:  # extra torque nodes: their fractions of each segment are parameters
            slots = ca.SX.sym("s", p._slots, n)
            q_x, qd_x, qdd_x, _ = _states_at(coefficients, h_sym, slots, None)
            extra_states_fn = ca.Function("extra_states", [h_sym, slots], [q_x, qd_x, qdd_x])
        bounds_fn = ca.Function("bounds", [h_sym], [hull])
        rne = p.robot.rne_casadi(friction=p.friction)

        # -- the NLP, in MX so that the big SX pieces stay separate functions --
        h = ca.MX.sym("h", n)
        params = _params(p, n)
        q, qd, qdd, w_quad = states_fn(h)
        tau = rne.map(q.shape[1], "serial")(q, qd, qdd)
        torque = extra = None
        if p.torque_limits:
            q_t_mx, qd_t_mx, qdd_t_mx = torque_states_fn(h)
            torque = p.torque_constraint.rows(rne.map(q_t_mx.shape[1], "serial")(
                q_t_mx, qd_t_mx, qdd_t_mx))  # fmt: skip
            if p._slots:
                fractions = ca.reshape(params[3:], p._slots, n)
                q_x, qd_x, qdd_x = extra_states_fn(h, fractions)
                extra = p.torque_constraint.rows(rne.map(q_x.shape[1], "serial")(q_x, qd_x, qdd_x))
        energy = ca.sum2(p.energy_objective.integrand(q, qd, tau) * w_quad)
        terms = _Terms(ca.sum1(h), energy, ca.MX(0, 1),
                       bounds_fn(h), torque, extra)  # fmt: skip
        objective, blocks = compose(terms, params)
        _torque_segments(blocks, p, [p.torque_nodes] * n)
        nlp = {"x": h, "p": params, "f": objective, "g": blocks.g}
        options = dict(options)

        def make_solver(extra=None):
            return ca.nlpsol("time_energy", "ipopt", nlp, {**options, **(extra or {})})

        limit_rows = [terms.kinematic] + ([torque] if torque is not None else [])
        worst = ca.mmax(ca.fabs(ca.vertcat(*limit_rows)))
        evaluate = ca.Function("evaluate", [h], [terms.total_time, terms.energy, worst])
        return BuiltNLP(make_solver, blocks, evaluate, None, n, lower, upper, "dense")


@dataclass(frozen=True)
class _Terms:
    total_time: ca.MX
    energy: ca.MX
    equalities: ca.MX
    kinematic: ca.MX
    torque: ca.MX | None
    extra_torque: ca.MX | None


def _torque_segments(blocks: Blocks, problem, nodes_per_piece) -> None:
    """Record the piece of every torque row (node-major, dof rows per node) in ``blocks``."""
    dof, slots = problem.dof, problem._slots
    pieces = len(nodes_per_piece)
    segments = {
        "torque": np.repeat(np.repeat(np.arange(pieces), nodes_per_piece), dof),
        "extra_torque": np.repeat(np.repeat(np.arange(pieces), slots), dof),
    }
    for name, segment in segments.items():
        if name in blocks:
            block = blocks[name]
            blocks._blocks[name] = type(block)(block.name, block.rows, block.lower,
                                               block.upper, segment)  # fmt: skip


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

    def x_from_trajectory(self, trajectory, durations) -> np.ndarray:
        """x of the knot states of ``trajectory`` with segment ``durations``.

        Via knots split each segment evenly. Each state is the mean of both one-sided
        limits (a jump, e.g. the 5-3-5's jerk for the septic, is averaged); continuous
        derivatives are reproduced to round-off, so a 5-3-5 maps exactly into quintic.
        """
        durations = np.asarray(durations, dtype=float)
        d = np.repeat(durations / (self.via + 1), self.via + 1)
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

    def x_of_z(self, z) -> np.ndarray:
        """The decision vector of an NLP point (its free entries)."""
        return np.asarray(z, float)[self._free].copy()

    def build(self, options: dict, lower, upper) -> BuiltNLP:
        p, P = self.p, self.n_pieces
        gl_nodes, gl_weights = gauss_legendre(p.quadrature_nodes)
        torque_fractions = np.linspace(0.0, 1.0, p.torque_nodes) if p.torque_limits else None
        rne = p.robot.rne_casadi(friction=p.friction)
        params = _params(p, P)
        nlp_parts = HermiteNLP(self, p, rne, gl_nodes, gl_weights, torque_fractions,
                               params[3:] if p._slots else None)  # fmt: skip
        z = nlp_parts.z
        sums = segment_bounds = None
        if self.via:  # the segment durations keep their bounds
            n, k = p.n_segments, self.via + 1
            sums = ca.sum1(ca.reshape(z[:P], k, n)).T
            segment_bounds = (np.asarray(lower, float), np.asarray(upper, float))

        def composed(terms, q):
            f, blocks = compose(terms, q, sums, segment_bounds)
            return f, blocks

        objective, blocks = composed(nlp_parts.terms, params)
        _torque_segments(blocks, p, [p.torque_nodes - 1] * P)
        nlp = {"x": z, "p": params, "f": objective, "g": blocks.g}
        options = dict(options)  # not expanded: the pieces give the derivatives

        def make_solver(extra=None):
            derivatives = nlp_parts.derivative_functions(
                lambda t, q: (lambda f, b: (f, b.g))(*composed(t, q)), params
            )
            return ca.nlpsol(f"time_energy_{self.name}", "ipopt", nlp,
                             {**options, **(extra or {}), **derivatives})  # fmt: skip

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


def _states_at(coefficients, h, fractions, weights):
    """q, q̇, q̈ (each dof × n·m) at local times h_i·s_k of every segment.

    ``coefficients[i]`` holds the power-basis coefficients (6, dof) of segment i
    in local time (:func:`optim._nlp.piece_states` per piece). With ``weights``
    (Gauss–Legendre on [0, 1]) also returns the quadrature weight h_i·w_k of each
    column (1 × n·m).
    """
    symbolic = isinstance(fractions, ca.SX)  # (slots, n): one column per segment
    states = [
        piece_states(c, h[i], fractions[:, i] if symbolic else fractions)
        for i, c in enumerate(coefficients)
    ]
    q, qd, qdd = (ca.horzcat(*column) for column in zip(*states, strict=True))
    if weights is None:
        return q, qd, qdd, None
    w = ca.horzcat(*[h[i] * ca.DM(np.asarray(weights, float)).T for i in range(len(coefficients))])
    return q, qd, qdd, w
