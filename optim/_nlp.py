"""The lifted NLP of :class:`optim.TimeEnergyProblem`: durations plus knot velocities.

Why lifted
----------
In the 5-3-5 hybrid every piece depends on *all* durations: the middle cubic spline
comes from a tridiagonal solve A(h) d = p. Written over h alone, every energy term and
every Bernstein row is a dense function of h, and the exact Hessian of the Lagrangian
is dense and expensive. Here the velocities vᵢ at the interior knots 1 … n-1 are extra
decision variables, so each piece depends only on its own duration and end states:

* middle piece i (cubic Hermite): hᵢ, (qᵢ, vᵢ), (qᵢ₊₁, vᵢ₊₁);
* first / last piece (quintic): h, its boundary state, the knot velocity and the knot
  acceleration of the neighbouring cubic (which is C² there by construction).

and the spline system becomes local equality constraints, one per joint and knot:

* C² at knots 2 … n-2: end acceleration of cubic i-1 = start acceleration of cubic i;
* C³ at knots 1 and n-1: quintic jerk = jerk of the adjacent cubic.

These (n-1)·dof equations are exactly the conditions that define the hybrid's middle
spline (the C² cubic interpolant with end velocities v₁, vₙ₋₁) and its default C³ join
velocities (:mod:`planning.hybrid535`), so on the constraint manifold the lifted NLP is
the same problem as the one over h alone; its Jacobian and Hessian are block-banded.

Redundant Bernstein rows are dropped: adjacent sub-intervals of a piece share their end
coefficient (the derivative's value there), and velocity and acceleration are
continuous across pieces (jerk at the two C³ joins), so the start coefficient of a
piece equals the end coefficient of the previous one.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import casadi as ca
import numpy as np

from planning import (
    hermite_cubic_rows,
    hermite_rows,
    hybrid535_coefficients,
    quintic_rows,
)

from . import _compiled
from .constraints import piece_rows


def piece_states(c, h, fractions):
    """q, q̇, q̈ (each dof × m) of one piece (c: (degree+1) × dof power rows) at τ = h·s.

    ``fractions``: m numbers, or a CasADi column (m × 1) of symbols (parameters).
    """
    if not isinstance(fractions, (ca.SX, ca.MX)):
        fractions = ca.DM(np.asarray(fractions, float))
    tau = h * fractions.T  # 1 × m
    m = c.shape[0]  # degree + 1
    powers = [ca.DM.ones(1, fractions.shape[0])]
    for _ in range(m - 1):
        powers.append(powers[-1] * tau)
    zero = 0 * powers[0]
    basis = ca.vertcat(*powers)
    d1 = ca.vertcat(*[k * powers[k - 1] if k >= 1 else zero for k in range(m)])
    d2 = ca.vertcat(*[k * (k - 1) * powers[k - 2] if k >= 2 else zero for k in range(m)])
    return c.T @ basis, c.T @ d1, c.T @ d2


def joint_space_functions(rne, integrand, dof: int) -> list:
    """[node_first, node_vjp, node_second] of :class:`_NodeDynamics`, in s = (q, q̇, q̈).

    ``node_first``: s → ([τ; e], its Jacobian); ``node_vjp``: (s, μ_τ, ρ) → (e, ∇_s of
    μ_τᵀτ + ρe); ``node_second``: (s, μ_τ, ρ) → (its Hessian, its gradient, ∇_s e).
    """
    n_s = 3 * dof
    s = ca.SX.sym("s", n_s)
    tau = rne(s[:dof], s[dof : 2 * dof], s[2 * dof :])
    v = ca.vertcat(tau, integrand(s[:dof], s[dof : 2 * dof], tau))
    mu_tau, rho = ca.SX.sym("mu_tau", dof), ca.SX.sym("rho")
    weighted = ca.dot(mu_tau, tau) + rho * v[dof]
    g_s, de_s = ca.gradient(weighted, s), ca.gradient(v[dof], s)
    return [
        ca.Function("node_first", [s], [v, ca.densify(ca.jacobian(v, s))]),
        ca.Function("node_vjp", [s, mu_tau, rho], [v[dof], ca.densify(g_s)]),
        ca.Function("node_second", [s, mu_tau, rho],
                    [ca.densify(ca.hessian(weighted, s)[0]), ca.densify(g_s), ca.densify(de_s)]),
    ]  # fmt: skip


class _NodeDynamics:
    r"""The dynamics of one kind of piece at its nodes, and their derivatives in x.

    ``out(x, c, f, w) = [τ(S(x, c, f)); h·w·e(S, τ)]`` (dof + 1): the torque at the
    fraction f of the piece (S = (q, q̇, q̈) there) and its energy integrand times h·w.
    The piece's energy is Σₖ outₖ[dof] over its quadrature nodes (w = the Gauss weights)
    and its torque rows are τ / τ_max at its torque nodes (w = 0).

    The dynamics are differentiated once, in the joint state s = (q, q̇, q̈), by three
    functions that depend only on the robot, the friction flag and the energy model
    (:func:`joint_space_functions`: [τ; e] and its Jacobian, the gradient of μᵀτ + ρe,
    its Hessian), so every kind of piece and every family shares them; ``compile``
    compiles them to C once per robot and model, and the chain rule below once per kind
    of piece (:mod:`optim._compiled`; the same bits).
    The chain rule to the piece's variables x is polynomial (SX): with J = ∂S/∂x,
    ρ = μ_e·w·h and g = ∂τ/∂sᵀ μ_τ + ρ ∂e/∂sᵀ,

    .. math::

        \nabla^2_x(\mu^T out) = J^T H_s J + \sum_i g_i \nabla^2_x S_i
            + \mu_e w (e_h\, \gamma^T + \gamma\, e_h^T), \quad \gamma = J^T \nabla_s e,

    e_h the unit vector of h = x[0] (every kind has h first).
    """

    def __init__(self, name, x, consts, c, h, node: list, compile: bool):
        """``node``: :func:`joint_space_functions` of the robot (shared by every kind)."""
        dof = c.shape[1]
        n_s = 3 * dof
        f, w = ca.SX.sym("f"), ca.SX.sym("w")
        q, qd, qdd = piece_states(c, h, f)
        state = ca.vertcat(q, qd, qdd)
        self._state = ca.Function(f"{name}_state", [x, consts, f], [state])

        # the chain rule to x (cheap polynomial SX), given the s-space results
        mu, value = ca.SX.sym("mu", dof + 1), ca.SX.sym("v", dof + 1)
        J, H_s = ca.SX.sym("J", dof + 1, n_s), ca.SX.sym("H", n_s, n_s)
        e, g, de = ca.SX.sym("e"), ca.SX.sym("g", n_s), ca.SX.sym("de", n_s)
        J_x = ca.jacobian(state, x)
        e_h = ca.DM.zeros(x.shape[0], 1)
        e_h[0] = 1.0
        jac = ca.vertcat(J[:dof, :] @ J_x, w * (h * J[dof, :] @ J_x + value[dof] * e_h.T))
        grad = J_x.T @ g + mu[dof] * w * e * e_h
        gamma = J_x.T @ de
        hess = (J_x.T @ H_s @ J_x + ca.hessian(ca.dot(g, state), x)[0]  # g: a constant here
                + mu[dof] * w * (e_h @ gamma.T + gamma @ e_h.T))  # fmt: skip
        base = [x, consts, f, w]
        chain = [
            self._state,
            ca.Function(f"{name}_jac_x", [*base, value, J], [ca.densify(jac)]),
            ca.Function(f"{name}_grad_x", [*base, mu, e, g], [ca.densify(grad)]),
            ca.Function(f"{name}_hess_x", [*base, mu, g, de, H_s], [ca.densify(hess)]),
        ]
        if compile:  # the chain: per kind of piece (node_*: compiled by the builder)
            chain = [_compiled.compiled(fn) for fn in chain]
        functions = node + chain
        (self._first, self._vjp, self._second,
         self._state, self._jac, self._grad, self._hess) = functions  # fmt: skip
        self.n_out, self.n_x, self.n_c = dof + 1, x.shape[0], consts.shape[0]

    def _mapped(self, which: str, count: int, summed: bool) -> ca.Function:
        """(x, c, f (1×m), w (1×m)[, μ ((dof+1)×m)]) → ``which`` at the m nodes."""
        X, C = ca.MX.sym("x", self.n_x), ca.MX.sym("c", self.n_c)
        F, W = ca.MX.sym("f", 1, count), ca.MX.sym("w", 1, count)
        M = ca.MX.sym("mu", self.n_out, count)
        S = self._state.map(count, [True, True, False], [False])(X, C, F)
        shared = lambda n: [True, True] + [False] * (n - 2)  # noqa: E731
        if which == "jacobian":
            V, J = self._first.map(count)(S)
            out = self._jac.map(count, shared(6), [summed])(X, C, F, W, V, J)
            return ca.Function(f"{which}_{count}", [X, C, F, W], [out])
        rho = M[self.n_out - 1, :] * W * X[0]  # μ_e·w·h, h = x[0]
        mu_tau = M[: self.n_out - 1, :]
        if which == "gradient":
            e, g = self._vjp.map(count)(S, mu_tau, rho)
            out = self._grad.map(count, shared(7), [summed])(X, C, F, W, M, e, g)
        else:
            H_s, g, de = self._second.map(count)(S, mu_tau, rho)
            out = self._hess.map(count, shared(8), [summed])(X, C, F, W, M, g, de, H_s)
        return ca.Function(f"{which}_{count}", [X, C, F, W, M], [out])

    def summed(self, which: str, count: int) -> ca.Function:
        """``which`` ("jacobian", "gradient" or "hessian") summed over ``count`` nodes."""
        return self._mapped(which, count, True)

    def each(self, count: int) -> ca.Function:
        """The node Jacobians at ``count`` nodes, side by side."""
        return self._mapped("jacobian", count, False)


@dataclass(frozen=True)
class _NodeSets:
    """Where a piece evaluates its dynamics: quadrature nodes, torque nodes, extra nodes.

    ``energy`` / ``weights``: Gauss fractions and weights; ``torque``: the fixed torque
    node fractions (empty without torque limits); ``extra_offset``: where the extra
    node fractions start in the piece's constants (``slots`` of them, 0: none);
    ``inv_torque``: 1 / τ_max (the torque rows are τ / τ_max).
    """

    energy: np.ndarray
    weights: np.ndarray
    torque: np.ndarray
    extra_offset: int
    slots: int
    inv_torque: np.ndarray | None


class _Piece:
    """One kind of piece: its outputs as an SX function and their derivatives in x.

    ``function``: (x local, constants) → outputs, in the order energy, kinematic rows,
    (torque rows), (extra torque rows), then the kind's own (join accelerations and
    jerks); ``jacobian``: → their dense Jacobians; ``gradient``: (x, constants, one seed
    per output) → ∇ of Σ seedₖᵀ outputₖ; ``hessian``: (x, constants, seeds of all but
    the energy) → its dense Hessian without the energy; ``energy_hessian``: (x,
    constants, energy seed) → the energy's. The energy and torque parts are sums over
    the piece's nodes of :class:`_NodeDynamics`; the rest is polynomial (SX, cheap).
    """

    def __init__(self, name, x, consts, outputs, nodes: _NodeSets, dynamics) -> None:
        self.n_x = x.shape[0]
        self.n_out = len(outputs)
        self.function = ca.Function(name, [x, consts], outputs)
        # the derivatives (and, when compiled, the C libraries) are made at first use:
        # a problem that is built but never solved compiles nothing
        self._spec = (name, x, consts, outputs, nodes, dynamics)

    @property
    def jacobian(self) -> ca.Function:
        return self._derivatives[0]

    @property
    def gradient(self) -> ca.Function:
        return self._derivatives[1]

    @property
    def hessian(self) -> ca.Function:
        return self._derivatives[2]

    @property
    def energy_hessian(self) -> ca.Function:
        return self._derivatives[3]

    @functools.cached_property
    def _derivatives(self) -> tuple:
        """(jacobian, gradient, hessian, energy_hessian); ``dynamics`` makes the nodes'."""
        name, x, consts, outputs, nodes, make_dynamics = self._spec
        dynamics = make_dynamics()
        has_torque, has_extra = nodes.torque.size > 0, nodes.slots > 0
        dynamic = [0] + [2] * has_torque + [2 + has_torque] * has_extra  # output indices
        cheap = [k for k in range(len(outputs)) if k not in dynamic]
        seeds = [ca.SX.sym(f"seed{k}", o.shape[0]) for k, o in enumerate(outputs)]
        cheap_sum = sum(ca.dot(seeds[k], outputs[k]) for k in cheap)
        cheap_seeds = [seeds[k] for k in cheap]
        cheap_jac = [ca.densify(ca.jacobian(outputs[k], x)) for k in cheap]
        cheap_jacobian = ca.Function(f"{name}_cheap_jac", [x, consts], cheap_jac)
        cheap_gradient = ca.Function(f"{name}_cheap_grad", [x, consts, *cheap_seeds],
                                     [ca.densify(ca.gradient(cheap_sum, x))])  # fmt: skip
        cheap_hessian = ca.Function(f"{name}_cheap_hess", [x, consts, *cheap_seeds],
                                    [ca.densify(ca.hessian(cheap_sum, x)[0])])  # fmt: skip

        X, C = ca.MX.sym("x", x.shape), ca.MX.sym("c", consts.shape)
        dof = dynamics.n_out - 1
        m_e, m_t = nodes.energy.size, nodes.torque.size
        f_e, w_e = ca.DM(nodes.energy).T, ca.DM(nodes.weights).T
        energy_seed = lambda s: ca.repmat(ca.vertcat(ca.DM.zeros(dof), s), 1, m_e)  # noqa: E731
        groups = []  # (fractions 1 × m, m, output index) of the torque node sets
        if has_torque:
            groups.append((ca.DM(nodes.torque).T, m_t, 2))
        if has_extra:
            groups.append((C[nodes.extra_offset :].T, nodes.slots, dynamic[-1]))
        inv = ca.DM(nodes.inv_torque) if nodes.inv_torque is not None else None

        def torque_mu(seed, m):  # torque-row seeds (node-major) → node seeds (dof + 1, m)
            return ca.vertcat(ca.diag(inv) @ ca.reshape(seed, dof, m), ca.DM.zeros(1, m))

        # Jacobians
        cheap_jac = cheap_jacobian(X, C)
        cheap_jac = [cheap_jac] if isinstance(cheap_jac, ca.MX) else list(cheap_jac)
        jac = [None] * len(outputs)
        for k, J in zip(cheap, cheap_jac, strict=True):
            jac[k] = J
        jac[0] = dynamics.summed("jacobian", m_e)(X, C, f_e, w_e)[dof, :]
        for fractions, m, k in groups:
            J = dynamics.each(m)(X, C, fractions, ca.DM.zeros(1, m))[:dof, :]
            J = ca.vertcat(*ca.horzsplit(J, self.n_x))  # node-major rows
            jac[k] = ca.diag(ca.repmat(inv, m, 1)) @ J
        jacobian = ca.Function(f"{name}_jac", [X, C], jac)

        # gradient of Σ seedᵀ output
        S = [ca.MX.sym(f"seed{k}", o.shape[0]) for k, o in enumerate(outputs)]
        grad = cheap_gradient(X, C, *[S[k] for k in cheap])
        grad += dynamics.summed("gradient", m_e)(X, C, f_e, w_e, energy_seed(S[0]))
        for fractions, m, k in groups:
            grad += dynamics.summed("gradient", m)(X, C, fractions, ca.DM.zeros(1, m),
                                                   torque_mu(S[k], m))  # fmt: skip
        gradient = ca.Function(f"{name}_grad", [X, C, *S], [grad])

        # Hessians: everything but the energy, and the energy (skipped at minimum time)
        hess = cheap_hessian(X, C, *[S[k] for k in cheap])
        for fractions, m, k in groups:
            hess += dynamics.summed("hessian", m)(X, C, fractions, ca.DM.zeros(1, m),
                                                  torque_mu(S[k], m))  # fmt: skip
        hessian = ca.Function(f"{name}_hess", [X, C, *S[1:]], [hess])
        energy = dynamics.summed("hessian", m_e)(X, C, f_e, w_e, energy_seed(S[0]))
        energy_hessian = ca.Function(f"{name}_energy_hess", [X, C, S[0]], [energy])
        return jacobian, gradient, hessian, energy_hessian


class _PieceBuilder:
    def __init__(self, problem, rne, gl_nodes, gl_weights, torque_fractions, slots: int):
        self.p = problem
        self.rne = rne
        self.gl_nodes, self.gl_weights = gl_nodes, gl_weights
        self.torque_fractions = torque_fractions
        self.slots = slots
        self._node_functions: dict[bool, list] = {}

    def terms(self, c, h, cubic: bool, drop: dict, extra=None) -> list:
        """[energy, kinematic rows(, torque rows(, extra torque rows))] of a piece.

        ``c``: its power rows; ``extra``: the fractions (symbols) of its extra torque
        nodes, or None.
        """
        q, qd, qdd = piece_states(c, h, self.gl_nodes)
        tau = self.rne.map(len(self.gl_nodes))(q, qd, qdd)
        e = self.p.energy_objective.integrand(q, qd, tau)  # the model's integrand, 1 × m
        energy = h * ca.sum2(e * ca.DM(self.gl_weights).T)
        rows = piece_rows(self.p.constraints, c[:4, :] if cubic else c, h,
                          self.p.hull_subdivisions, drop)  # fmt: skip
        out = [energy, rows]
        if self.torque_fractions is not None:
            q, qd, qdd = piece_states(c, h, self._torque_fractions(drop))
            tau = self.rne.map(q.shape[1])(q, qd, qdd)
            out.append(self.p.torque_constraint.rows(tau))
        if extra is not None:
            q, qd, qdd = piece_states(c, h, extra)
            tau = self.rne.map(extra.shape[0])(q, qd, qdd)
            out.append(self.p.torque_constraint.rows(tau))
        return out

    def _torque_fractions(self, drop: dict) -> np.ndarray:
        if self.torque_fractions is None:
            return np.zeros(0)
        fractions = np.asarray(self.torque_fractions, dtype=float)
        return fractions[1:] if drop.get("torque_start", False) else fractions

    def piece(self, name, x, consts, c, h, outputs, drop, extra_offset: int) -> _Piece:
        """The :class:`_Piece` of ``outputs`` (from :meth:`terms` plus the kind's own)."""
        limit = self.p.torque_constraint
        nodes = _NodeSets(
            np.asarray(self.gl_nodes, dtype=float),
            np.asarray(self.gl_weights, dtype=float),
            self._torque_fractions(drop),
            extra_offset,
            self.slots,
            None if limit is None else 1.0 / np.asarray(limit.limit_Nm, dtype=float),
        )
        p = self.p

        def dynamics():  # when the solver is made (p.compiled may have fallen back then)
            return _NodeDynamics(name, x, consts, c, h, self._joint_space(p.compiled), p.compiled)

        return _Piece(name, x, consts, outputs, nodes, dynamics)

    def _joint_space(self, compile: bool) -> list:
        """The robot's :func:`joint_space_functions`, made (and compiled) once."""
        if compile not in self._node_functions:
            node = joint_space_functions(self.rne, self.p.energy_objective.integrand, self.p.dof)
            if compile:
                node = [_compiled.compiled(fn) for fn in node]
            self._node_functions[compile] = node
        return self._node_functions[compile]

    def _extra(self, consts, offset: int):
        """The extra torque node fractions at the end of a piece's constants, or None."""
        return consts[offset:] if self.slots else None

    def cubic(self) -> _Piece:
        """x = [h, v0, v1], constants [q0, q1]; outputs e, kin, (torque), acc0, acc1, jerk."""
        dof = self.p.dof
        x, consts = ca.SX.sym("x", 1 + 2 * dof), ca.SX.sym("c", 2 * dof + self.slots)
        h, v0, v1 = x[0], x[1 : 1 + dof].T, x[1 + dof :].T
        q0, q1 = consts[:dof].T, consts[dof : 2 * dof].T
        rows = hermite_cubic_rows(h, q0, v0, q1, v1)
        zero = ca.SX.zeros(1, dof)
        c = ca.vertcat(*rows, zero, zero)
        drop = {1: (True, False), 2: (True, False), "torque_start": True}
        out = self.terms(c, h, True, drop, self._extra(consts, 2 * dof))
        acc_start = 2.0 * rows[2].T
        acc_end = (2.0 * rows[2] + 6.0 * rows[3] * h).T
        outputs = [*out, acc_start, acc_end, 6.0 * rows[3].T]
        return self.piece("cubic_piece", x, consts, c, h, outputs, drop, 2 * dof)

    def quintic(self, first: bool) -> _Piece:
        """x = [h, v, a] of the knot state; constants the other three end values.

        Outputs e, kin, (torque), jerk at start, jerk at end.
        """
        dof = self.p.dof
        x, consts = ca.SX.sym("x", 1 + 2 * dof), ca.SX.sym("c", 4 * dof + self.slots)
        h, v, a = x[0], x[1 : 1 + dof].T, x[1 + dof :].T
        k = [consts[i * dof : (i + 1) * dof].T for i in range(4)]
        if first:  # constants q0, v0, a0, q1; ends at knot 1 (v, a)
            rows = quintic_rows(h, k[0], k[1], k[2], k[3], v, a)
            drop = {3: (False, True)}  # its end jerk is the first cubic's (C³)
        else:  # constants q0, q1, v1, a1; starts at knot n-1 (v, a)
            rows = quintic_rows(h, k[0], v, a, k[1], k[2], k[3])
            drop = {1: (True, False), 2: (True, False), 3: (True, False), "torque_start": True}
        c = ca.vertcat(*rows)
        out = self.terms(c, h, False, drop, self._extra(consts, 4 * dof))
        jerk_start = 6.0 * rows[3].T
        jerk_end = (6.0 * rows[3] + 24.0 * rows[4] * h + 60.0 * rows[5] * h * h).T
        return self.piece("quintic_first" if first else "quintic_last", x, consts, c, h,
                          [*out, jerk_start, jerk_end], drop, 4 * dof)  # fmt: skip


class PieceAssembly:
    """An NLP over z whose terms are sums of pieces, each a function of a few entries of z.

    Subclasses set ``pieces`` (:class:`_Piece` kinds), ``indices`` (per kind, the
    (n_x, count) entries of z each piece uses), ``consts`` (per kind, (n_c, count)),
    ``mapped`` (per kind: evaluate with ``map`` over the count columns), ``z`` and
    ``n_z``, and define :meth:`assemble` (terms, affine in the piece outputs).
    """

    pieces: tuple
    indices: tuple
    consts: tuple
    mapped: tuple
    z: ca.MX
    n_z: int

    def assemble(self, z, outputs):  # pragma: no cover - defined by subclasses
        raise NotImplementedError

    def _local_x(self, z=None):
        z = self.z if z is None else z
        out = []
        for idx in self.indices:
            x = z[idx.ravel(order="F").tolist()]
            out.append(ca.reshape(x, idx.shape[0], idx.shape[1]))
        return out

    def _piece_outputs(self) -> list:
        parts = zip(self.pieces, self._local_x(), self.consts, self.mapped, strict=True)
        return [
            piece.function.map(x.shape[1], "serial")(x, c) if mapped
            else piece.function.call([x, c])
            for piece, x, c, mapped in parts
        ]  # fmt: skip

    def _scatter(self, blocks, n_rows: int, row_of, symmetric: bool) -> ca.MX:
        """One sparse MX matrix from the per-piece dense blocks (column-major each).

        ``blocks``: per kind, the mapped values, shape (r, count·k) with piece i in
        columns i·k … (i+1)·k - 1 (k = its local variables); ``row_of(kind, i)``: the
        r global rows of piece i. Duplicate (row, column) entries are summed; with
        ``symmetric`` only the upper triangle (row ≤ column) is kept.
        """
        rows, cols, src, offset = [], [], [], 0
        for kind, (B, idx) in enumerate(zip(blocks, self.indices, strict=True)):
            k = idx.shape[0]
            r = B.shape[0]
            for i in range(idx.shape[1]):
                gr, gc = row_of(kind, i), idx[:, i]
                a, c = np.meshgrid(np.arange(r), np.arange(k), indexing="ij")
                keep = gr[a] <= gc[c] if symmetric else np.ones(a.shape, bool)
                rows.append(gr[a][keep])
                cols.append(gc[c][keep])
                src.append((offset + (i * k + c) * r + a)[keep])  # column-major
            offset += B.numel()
        rows, cols, src = np.concatenate(rows), np.concatenate(cols), np.concatenate(src)
        n_z = self.n_z
        keys, target = np.unique(cols * n_rows + rows, return_inverse=True)  # column-major
        sp = ca.Sparsity.triplet(n_rows, n_z, (keys % n_rows).tolist(), (keys // n_rows).tolist())
        scatter = ca.DM(
            ca.Sparsity.triplet(keys.size, offset, target.tolist(), src.tolist()),
            np.ones(src.size),
        )
        stacked = ca.vertcat(*[ca.vec(B) for B in blocks])
        return ca.MX(sp, ca.mtimes(scatter, stacked))

    def derivative_functions(self, compose, p: ca.MX) -> dict:
        """``grad_f``, ``jac_g`` and ``hess_lag`` of IPOPT, assembled from the pieces.

        ``compose(terms, p)`` gives (f, g). Both are affine in the pieces' outputs y
        and in z, with coefficients independent of z: f = c_y(p)ᵀ y + c_z(p)ᵀ z,
        g = A y + B z (A, B constant). With J_p the dense Jacobian of piece p's outputs
        over its own variables (P_p selects them from z) and J_y = Σ_p (rows of p) J_p P_p,

        .. math::

            \\nabla f = J_y^T c_y + c_z, \\quad \\partial g/\\partial z = A J_y + B,
            \\quad \\nabla^2_z(\\sigma f + \\lambda^T g) = \\sum_p P_p^T H_p P_p,

        H_p the dense Hessian of Σ_k μ_{p,k}ᵀ y_{p,k} over the piece's variables, with
        seeds μ = σ c_y + Aᵀλ linear in (σ, λ) and independent of z. Nothing is expanded
        over the whole path: every function is evaluated piece by piece, so building costs
        the same for 8 or 200 waypoints.
        """
        z = self.z
        free = [[ca.MX.sym("y", o.shape) for o in group] for group in self.outputs]
        flat = [y for group in free for y in group]
        y_all = ca.vertcat(*[ca.vec(y) for y in flat])
        objective, g = compose(self.assemble(z, free), p)
        zero_y = [ca.DM.zeros(y.shape) for y in flat]
        # the affine coefficients: exact, evaluated once at y = 0, z = 0
        coefficients = ca.Function("affine", [z, *flat],
                                   [ca.jacobian(g, y_all), ca.jacobian(g, z)])  # fmt: skip
        A, B = (ca.sparsify(ca.DM(m)) for m in coefficients(ca.DM.zeros(self.n_z), *zero_y))
        c_fn = ca.Function("c", [z, *flat, p], [ca.gradient(objective, y_all),
                                                ca.gradient(objective, z)])  # fmt: skip
        c_y, c_z = c_fn(z, *zero_y, p)

        # J_y: rows of y_all (group, output, vec of (rows, count)), columns of z
        starts, offset = [], 0
        for group in free:
            part = []
            for y in group:
                part.append(offset)
                offset += y.numel()
            starts.append(part)
        local_x = self._local_x()
        jac_values = []
        for piece, x, c, mapped in zip(self.pieces, local_x, self.consts, self.mapped,
                                       strict=True):  # fmt: skip
            fn = piece.jacobian.map(x.shape[1], "serial") if mapped else piece.jacobian
            jac_values.append(fn.call([x, c]))
        n_y = offset
        # one block per (kind, output); stack the outputs of a kind as extra rows
        blocks, row_maps = [], []
        for kind, group in enumerate(free):
            rows_per = [y.shape[0] for y in group]
            blocks.append(ca.vertcat(*jac_values[kind]))
            row_maps.append((starts[kind], rows_per))

        def row_of(kind, i):
            base, rows_per = row_maps[kind]
            return np.concatenate([b + i * r + np.arange(r)
                                   for b, r in zip(base, rows_per, strict=True)])  # fmt: skip

        jac = ca.mtimes(A, self._scatter(blocks, n_y, row_of, symmetric=False)) + B
        f_val, g_val = compose(self.terms, p)

        def split(flat_seeds):
            out, k = [], 0
            for group in free:
                part = []
                for y in group:
                    part.append(ca.reshape(flat_seeds[k : k + y.numel()], y.shape))
                    k += y.numel()
                out.append(part)
            return out

        # ∇f = J_yᵀ c_y + c_z by one reverse sweep per piece (cheaper than J_y)
        gradients, to_z = [], []
        for piece, x, c, s, mapped, idx in zip(self.pieces, local_x, self.consts, split(c_y),
                                               self.mapped, self.indices, strict=True):  # fmt: skip
            fn = piece.gradient.map(x.shape[1], "serial") if mapped else piece.gradient
            gradients.append(ca.vec(fn(x, c, *s)))
            to_z.append(idx.ravel(order="F"))
        to_z = np.concatenate(to_z)
        gather = ca.DM(ca.Sparsity.triplet(self.n_z, to_z.size, to_z.tolist(),
                                           list(range(to_z.size))), 1.0)  # fmt: skip
        grad = ca.mtimes(gather, ca.vertcat(*gradients)) + c_z

        sigma, lam = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", g.shape[0])
        seeds = split(sigma * c_y + ca.mtimes(A.T, lam))
        # when every energy seed is 0 (minimum time) the energy's Hessian (8 of the 20
        # dynamics evaluations of a piece) is skipped, not computed and multiplied by 0
        energy_off = sum(ca.sum2(ca.fabs(s[0])) for s in seeds) == 0
        hess_blocks = []
        for piece, x, c, s, mapped in zip(self.pieces, local_x, self.consts, seeds, self.mapped,
                                          strict=True):  # fmt: skip
            count = x.shape[1]
            fn = piece.hessian.map(count, "serial") if mapped else piece.hessian
            energy = piece.energy_hessian.map(count, "serial") if mapped else piece.energy_hessian
            skipped = ca.MX.zeros(piece.n_x, piece.n_x * (count if mapped else 1))
            energy_block = ca.if_else(energy_off, skipped, energy(x, c, s[0]), True)
            hess_blocks.append(fn(x, c, *s[1:]) + energy_block)
        hess = self._scatter(hess_blocks, self.n_z, lambda kind, i: self.indices[kind][:, i],
                             symmetric=True)  # fmt: skip
        names = (["x", "p"], ["x", "p", "lam_f", "lam_g"])
        return {
            "grad_f": ca.Function("grad_f", [z, p], [f_val, grad], names[0], ["f", "grad_f_x"]),
            "jac_g": ca.Function("jac_g", [z, p], [g_val, jac], names[0], ["g", "jac_g_x"]),
            "hess_lag": ca.Function(
                "hess_lag", [z, p, sigma, lam], [hess], names[1], ["triu_hess"]
            ),
        }


@dataclass(frozen=True)
class LiftedTerms:
    """Objective and constraint terms of the lifted NLP (MX, affine in the piece outputs)."""

    total_time: ca.MX
    energy: ca.MX
    equalities: ca.MX  # scaled C²/C³ residuals and the lifted knot accelerations, = 0
    kinematic: ca.MX  # Bernstein coefficient / limit, in [-1, 1]
    torque: ca.MX | None  # τ / τ_max at the torque nodes, in [-1, 1]
    extra_torque: ca.MX | None = None  # τ / τ_max at the extra (parameter) nodes


class LiftedNLP(PieceAssembly):
    """The lifted NLP: z = [h (n); v₁ … vₙ₋₁ (dof each); a₁, aₙ₋₁ (dof each)].

    ``terms``: the :class:`LiftedTerms` at z; ``lift``: h ↦ z of the 5-3-5 hybrid with
    these durations (the point of the constraint manifold);
    :meth:`derivative_functions`: IPOPT's exact derivatives from the pieces.
    """

    def __init__(self, problem, rne, gl_nodes, gl_weights, torque_fractions, extra=None):
        n, dof = problem.n_segments, problem.dof
        self.n, self.dof, self.m = n, dof, n - 2
        self.limits = problem.limits
        W, b = problem.waypoints, problem.boundary
        slots = 0 if extra is None else extra.shape[0] // n  # extra torque nodes per piece
        builder = _PieceBuilder(problem, rne, gl_nodes, gl_weights, torque_fractions, slots)
        self.pieces = (builder.quintic(True), builder.quintic(False), builder.cubic())
        self.has_torque = torque_fractions is not None
        self.has_extra = slots > 0

        self.n_z = n + dof * (n - 1) + 2 * dof
        v_index = lambda k: n + (k - 1) * dof + np.arange(dof)  # noqa: E731  knot k
        self.a_first = n + dof * (n - 1) + np.arange(dof)
        self.a_last = self.a_first + dof
        idx_mid = np.stack(
            [np.concatenate([[i], v_index(i), v_index(i + 1)]) for i in range(1, n - 1)], axis=1
        )  # (1 + 2 dof, m)
        self.indices = (
            np.concatenate([[0], v_index(1), self.a_first])[:, None],
            np.concatenate([[n - 1], v_index(n - 1), self.a_last])[:, None],
            idx_mid,
        )
        self.consts = (
            ca.DM(np.concatenate([W[0], b.start_velocity, b.start_acceleration, W[1]])),
            ca.DM(np.concatenate([W[n - 1], W[n], b.end_velocity, b.end_acceleration])),
            ca.DM(np.concatenate([W[1 : n - 1].T, W[2:n].T], axis=0)),
        )
        if slots:  # the extra fractions (segment-major parameters) follow each piece's
            self.consts = (
                ca.vertcat(self.consts[0], extra[:slots]),
                ca.vertcat(self.consts[1], extra[(n - 1) * slots :]),
                ca.vertcat(self.consts[2], ca.reshape(extra[slots:-slots], slots, n - 2)),
            )
        self.mapped = (False, False, True)
        self.z = ca.MX.sym("z", self.n_z)
        self.outputs = self._piece_outputs()
        self.terms = self.assemble(self.z, self.outputs)

        h_sym = ca.SX.sym("h", n)
        coeffs = hybrid535_coefficients(W, h_sym, **b.as_kwargs())
        z_of_h = ca.vertcat(
            h_sym,
            *[coeffs[k][1, :].T for k in range(1, n)],  # knot velocities v₁ … vₙ₋₁
            2.0 * coeffs[1][2, :].T,  # a₁: the first cubic's start acceleration
            2.0 * coeffs[n - 1][2, :].T,  # a_{n-1}: the last quintic's start acceleration
        )
        self.lift = ca.Function("lift", [h_sym], [z_of_h])

    def assemble(self, z, outputs) -> LiftedTerms:
        first, last, mid = outputs
        n, m = self.n, self.m
        acc_start, acc_end, jerk = mid[-3], mid[-2], mid[-1]
        inv_acc = ca.DM(1.0 / self.limits.acceleration)
        inv_jerk = ca.DM(1.0 / self.limits.jerk)
        equalities = [
            (z[self.a_first.tolist()] - acc_start[:, 0]) * inv_acc,  # the lifted a₁ …
            (first[-1] - jerk[:, 0]) * inv_jerk,  # … and C³ at knot 1
        ]
        if m > 1:  # C² at knots 2 … n-2
            gap = (acc_end[:, : m - 1] - acc_start[:, 1:]) * ca.repmat(inv_acc, 1, m - 1)
            equalities.append(ca.vec(gap))
        equalities += [
            (last[-2] - jerk[:, m - 1]) * inv_jerk,  # C³ at knot n-1
            (z[self.a_last.tolist()] - acc_end[:, m - 1]) * inv_acc,  # the lifted a_{n-1}
        ]
        torque = extra = None
        if self.has_torque:
            torque = ca.vertcat(first[2], ca.vec(mid[2]), last[2])
        if self.has_extra:
            extra = ca.vertcat(first[3], ca.vec(mid[3]), last[3])
        return LiftedTerms(
            total_time=ca.sum1(z[:n]),
            energy=first[0] + ca.sum2(mid[0]) + last[0],
            equalities=ca.vertcat(*equalities),
            kinematic=ca.vertcat(first[1], ca.vec(mid[1]), last[1]),
            torque=torque,
            extra_torque=extra,
        )


class HermiteNLP(PieceAssembly):
    """The NLP of a Hermite family: z = [piece durations (P); knot states].

    Knot k holds (q, q̇, …, q⁽ʳ⁾) of every joint, ``(r+1)·dof`` entries, knot-major; the
    fixed ones (waypoint positions, the boundary velocity and acceleration) are pinned by
    equal bounds. Piece p (degree 2r+1, :func:`planning.hermite_rows`) depends on its
    duration and its two knot states only, so adjacent pieces are C^r by construction:
    there are no continuity rows. Its end values of orders ≤ r are knot entries, bounded
    by the variable bounds, so their Bernstein rows are left out.
    """

    def __init__(self, layout, problem, rne, gl_nodes, gl_weights, torque_fractions, extra=None):
        P, r, dof = layout.n_pieces, layout.order, problem.dof
        slots = 0 if extra is None else extra.shape[0] // P
        builder = _PieceBuilder(problem, rne, gl_nodes, gl_weights, torque_fractions, slots)
        width = (r + 1) * dof
        x = ca.SX.sym("x", 1 + 2 * width)
        consts = ca.SX.sym("c", slots)
        h = x[0]
        state = lambda offset: [x[offset + i * dof : offset + (i + 1) * dof].T  # noqa: E731
                                for i in range(r + 1)]  # fmt: skip
        c = ca.vertcat(*hermite_rows(h, state(1), state(1 + width)))
        drop = {order: (True, True) for order in range(r + 1)}
        drop["torque_start"] = True
        outputs = builder.terms(c, h, False, drop, consts if slots else None)
        self.pieces = (builder.piece("hermite_piece", x, consts, c, h, outputs, drop, 0),)
        knot0 = P + width * np.arange(P)  # first entry of each piece's start knot
        self.indices = (np.vstack([np.arange(P)[None, :],
                                   knot0[None, :] + np.arange(2 * width)[:, None]]),)  # fmt: skip
        self.consts = (ca.reshape(extra, slots, P) if slots else ca.DM(0, P),)
        self.mapped = (True,)
        self.n_z = P + (P + 1) * width
        self.n_pieces = P
        self.has_torque = torque_fractions is not None
        self.has_extra = slots > 0
        self.z = ca.MX.sym("z", self.n_z)
        self.outputs = self._piece_outputs()
        self.terms = self.assemble(self.z, self.outputs)

    def assemble(self, z, outputs) -> LiftedTerms:
        (out,) = outputs
        return LiftedTerms(
            total_time=ca.sum1(z[: self.n_pieces]),
            energy=ca.sum2(out[0]),
            equalities=ca.MX(0, 1),
            kinematic=ca.vec(out[1]),
            torque=ca.vec(out[2]) if self.has_torque else None,
            extra_torque=ca.vec(out[3 if self.has_torque else 2]) if self.has_extra else None,
        )
