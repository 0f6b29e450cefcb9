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

from dataclasses import dataclass

import casadi as ca
import numpy as np

from planning import hermite_rows, hybrid535_coefficients

from ._pieces import _PieceBuilder, piece_states

__all__ = ["HermiteNLP", "LiftedNLP", "PieceAssembly", "_PieceBuilder", "piece_states"]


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
