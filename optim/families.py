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

from dataclasses import dataclass

import casadi as ca
import numpy as np

from kinematics.energy import gauss_legendre
from planning import HybridSpline535, PiecewisePolynomial, hybrid535_coefficients

from ._assembly import (
    BuiltNLP,
    _no_extra,
    _node_inputs,
    _params,
    _Terms,
    _torque_segments,
    assembled_solvers,
    compose,
)
from ._hermite_family import _Hermite
from ._hermite_family import _one_sided as _one_sided  # tests use it from here
from ._nlp import LiftedNLP, piece_states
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
        gl_nodes, gl_weights, torque_fractions, rne, params = _node_inputs(p, n)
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
        make_solver, parts = assembled_solvers(  # not expanded: the pieces give the derivatives
            "time_energy", nlp, dict(options), lambda: lifted.derivative_functions(
                lambda t, q: (lambda f, b: (f, b.g))(*compose(t, q)), params))  # fmt: skip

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
            "lifted", parts,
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
