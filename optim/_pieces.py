"""The pieces of the piece-assembled NLPs (:mod:`optim._nlp`): values and exact derivatives.

A *piece* is one polynomial of a trajectory family as a CasADi function of its own few
decision variables (its duration and end states): its energy over its quadrature nodes,
the rows of every limit of the problem (:mod:`optim.constraints`), its torque rows at
its torque nodes. Its Jacobian, gradient and Hessian are assembled from per-node
derivatives of the dynamics (:class:`_NodeDynamics`, compiled to C by
:mod:`optim._compiled` when asked) plus the polynomial rest, so that every kind of piece
and every family shares the expensive part.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import casadi as ca
import numpy as np

from planning import hermite_cubic_rows, quintic_rows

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


# Measured compile time of one function at -O1 on the 2-core machine, idle (the robot's
# joint-space derivatives: about 4 s for three; a kind of piece's chain rule: about 1 s
# for four), for the message announcing a first compile
_NODE_COMPILE_S = 1.4
_CHAIN_COMPILE_S = 0.3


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
            chain = _compiled.compiled_all(chain, f"the {name} pieces", _CHAIN_COMPILE_S)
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
                what = f"{self.p.robot.name} ({self.p.energy_model} energy)"
                node = _compiled.compiled_all(node, what, _NODE_COMPILE_S)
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
