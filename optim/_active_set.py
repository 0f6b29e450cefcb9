"""Whether the lexicographic stage 2 has a single minimum near stage 1's point.

Stage 2 minimises E over the sliver T ≤ T₁·(1 + δ) of the feasible set around stage 1's
KKT point z₁ (IPOPT's x, lam_x, lam_g; T linear in z, the sum of the durations). Every
direction is restricted to the null space of the equality rows (the hybrid's continuity,
the pinned variables), d = N y with N orthonormal. Let A be the strongly active rows
(constraint rows and variable bounds with |λᵢ| ≥ :data:`ACTIVE` · max|λ|), aᵢ = Nᵀ∇gᵢ,
Λ = diag|λᵢ|, sᵢ ≥ 0 the slack of row i to its (IPOPT-relaxed) bound on its multiplier's
side and C = Σ_A |λᵢ| sᵢ (stage 1's complementarity), and r = Nᵀ(∇T + Σ_A λᵢ∇gᵢ) what the
other rows and the dual residual leave.

Strict vertex (first order)
    A feasible point has, to first order, sign(λᵢ) aᵢ·y ≤ sᵢ on A, hence
    −λᵢ aᵢ·y ≥ |λᵢ aᵢ·y| − 2|λᵢ|sᵢ, and

        T(z) − T₁ = −Σ_A λᵢ aᵢ·y − r·y ≥ (σ_min(Λ M_A) − ‖r‖)‖y‖ − 2C.

    When c = σ_min(Λ M_A) − ‖r‖ > 0 (the strongly active gradients span every free
    direction: ∇T·d > 0 for each feasible d ≠ 0, the minimum-time set is locally the point
    z₁) the whole sliver lies within ρ = (T₁δ + 2C)/c of z₁, and two of its points differ
    in energy by at most ΔE = 2‖Nᵀ∇E‖ρ (+ O(ρ²)). Both stage-2 starts end in the sliver,
    so when ΔE/E is below the starts' tie the continuation cannot win. Sharper where ρ is
    small: stage 2's KKT point y* with multipliers ν has E(y) ≥ L(y) = E(y) + νᵀ(g(y) − b)
    for every feasible y, L(y*) = E(y*) and ∇L(y*) = 0, so E(y*) − E(y) ≤ ½‖∇²L‖(2ρ)²:
    every local minimum of stage 2 is within ΔE₂ = 2‖Nᵀ∇²(E + νᵀg)N‖ρ² of the least
    (ν: the least-squares multipliers of ∇E on the equality and strongly active rows and
    ∇T at z₁); min(ΔE, :data:`MARGIN`·ΔE₂)/E is compared with the tie.

Strict minimum (second order)
    Otherwise let D be the directions (within N) along which Λ M_A rises no faster than
    ‖r‖ or :data:`RANK_TOL` · σ_max (its singular values below that; the rest span S,
    with c = σ_min,S − ‖r‖ > 0): T is flat along D to first order. Feasibility gives
    λᵢ(gᵢ(z) − bᵢ) ≤ 0 for every row, so T(z) ≥ L(z), stage 1's Lagrangian with IPOPT's
    multipliers: L(z₁) = T₁ − Σᵢ|λᵢ|sᵢ over all rows, ∇L(z₁) the dual residual, Hessian
    H = Σᵢ λᵢ∇²gᵢ. If H_D ≻ 0 (smallest eigenvalue h: the second-order sufficient
    condition, z₁ is a strict local minimum of T) the sliver lies, to leading order in δ,
    in the ellipsoid ½ y_Dᵀ H_D y_D ≤ ε = T₁δ + Σᵢ|λᵢ|sᵢ, within ‖y_D‖ ≤ R = √(2ε/h): it
    shrinks to z₁ as √δ. Along the equality and strongly active rows E = E₁ + g·y +
    ½ yᵀQy, g = Dᵀ∇E and Q = Dᵀ∇²(E + νᵀg)D (ν: the least-squares multipliers of ∇E on
    those rows, whose curvature bends the path). E's minimum over the ellipsoid lies on
    its boundary, where g + Qy = −μH_Dy, so every KKT point has μ ≥ μ₀ =
    (‖g‖ − ‖Q‖R)/(‖H_D‖R). When μ₀h > ‖Q‖ the Lagrangian E + μ·½yᵀH_Dy is strictly
    convex for each such μ, so every KKT point is the global minimum over the (convex)
    ellipsoid: there is one, and both starts meet it; when also μ₀c > ‖P_S∇E‖ leaving the
    active rows into the interior (a rise of T at rate c) cannot lower E either. The
    ``margin`` min(μ₀h/‖Q‖, μ₀c/‖P_S∇E‖) must exceed :data:`MARGIN` (for the terms of
    relative order R neglected above). As μ₀ ≤ ‖g‖/(‖H_D‖R) whatever ‖Q‖ is, the test
    fails without Q when (‖g‖/(‖H_D‖R))·c/‖P_S∇E‖ ≤ :data:`MARGIN`, and that bound is
    reported (``margin_is_bound``): on a 200-waypoint path this skips the least-squares
    multipliers over 1 377 equality and active rows, and with the QR null space
    (:func:`_null_space`) the test takes 1.5 s CPU instead of 6.0 (the same verdict,
    margin ≤ 8.1e-2 against 8.1e-2, on random walks of 50, 100 and 200 waypoints and the
    shipped and held-out tasks).

Otherwise (H_D singular: free knot states along which no row binds, as in the quintic and
septic families) the minimum-time set is locally a manifold; E on it may have several
minima and nothing at z₁ tells which one another start reaches, so both starts run.

Not covered by the argument: torque nodes that stage 2 adds or tightens change its NLP
(they only shrink the sliver around a point stage 1 verified), and the starts compare
exact energies, whose gradient differs from the quadrature's by its small error.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.sparse

ACTIVE = 1e-6  # a row is strongly active when |λᵢ| ≥ this · max|λ|
RANK_TOL = 1e-6  # singular values of Λ M_A below this · σ_max span the flat directions D
MARGIN = 10.0  # the second-order case needs its margin above this


@dataclass(frozen=True)
class SliverTest:
    """What :func:`sliver_test` found at stage 1's point.

    ``kind``: "vertex" (first order), "strict minimum" (second order) or "manifold";
    ``unique``: whether stage 2 has a single minimum there (the continuation skipped);
    ``free_directions``: dim N; ``flat_directions``: dim D; ``energy_range``: ΔE/E₁ of a
    vertex (∞ otherwise); ``curvature``: h, H_D's smallest eigenvalue (NaN for a vertex);
    ``margin``: μ₀h/‖Q‖ (∞ for a vertex, 0 for a manifold), or an upper bound of it
    (``margin_is_bound``) where that bound already fails the test (:func:`sliver_test`).
    """

    kind: str
    unique: bool
    free_directions: int
    flat_directions: int
    energy_range: float
    curvature: float
    margin: float
    margin_is_bound: bool = False

    def describe(self) -> str:
        """One phrase for the Solution's message."""
        verdict = "one stage-2 minimum" if self.unique else "the continuation runs"
        if self.kind == "vertex":
            return f"a strict vertex (ΔE/E ≤ {self.energy_range:.1e}): {verdict}"
        if self.kind.startswith("not tested"):
            return f"{self.kind}: {verdict}"
        flat = f"{self.flat_directions} of {self.free_directions} directions flat"
        numbers = f"h = {self.curvature:.1e}, margin {'≤ ' * self.margin_is_bound}{self.margin:.1e}"
        return f"{self.kind} ({flat}, {numbers}): {verdict}"


def sliver_test(problem, first, slack: float, tie: float) -> SliverTest:
    """:class:`SliverTest` of ``problem``'s stage-1 Solution ``first`` for the cap
    T₁·(1 + ``slack``), the starts tying within ``tie`` (relative energy). Derivatives from
    the built solver (``nlp_jac_g``, ``nlp_grad_f``, ``nlp_hess_l``, one call each at z₁);
    bounds those of the last round of ``first``'s solve. A test that raises is reported
    as not unique (both starts run), never as a failed solve."""
    try:
        return _sliver_test(problem, first, slack, tie)
    except Exception as exc:  # the safe answer: both starts
        nan = float("nan")
        return SliverTest(f"not tested ({type(exc).__name__}: {exc})", False, 0, 0, nan, nan, nan)


def _sliver_test(problem, first, slack: float, tie: float) -> SliverTest:
    point = first.warm_start
    z, lam_x, lam_g = (np.asarray(point[k], float) for k in ("x0", "lam_x0", "lam_g0"))
    fractions = problem._refinement[0].ravel()
    p_time, p_energy = (np.concatenate([[w, 1.0, 1.0], fractions]) for w in (1.0, 0.0))
    jac_g, grad_f, hess_l = _derivatives(problem)
    g, jac = jac_g(z, p_time)
    g, jac = np.asarray(g).ravel(), scipy.sparse.csr_matrix(jac.sparse())
    grad_t = np.asarray(grad_f(z, p_time)[1]).ravel()
    grad_e = np.asarray(grad_f(z, p_energy)[1]).ravel()
    lbg, ubg = problem._round_bounds
    lbx, ubx = problem._z_lower, problem._z_upper
    free = lbx < ubx
    equal = lbg == ubg
    free_index = np.flatnonzero(free)
    basis = _null_space(jac[equal][:, free].toarray())
    n_free = basis.shape[1]
    # inequality rows with a finite bound on their multiplier's side: rows of g, then x
    rows = np.flatnonzero(~equal)
    lam = np.concatenate([lam_g[rows], lam_x[free]])
    side = np.concatenate([np.where(lam_g[rows] > 0, ubg[rows], lbg[rows]),
                           np.where(lam_x[free] > 0, ubx[free], lbx[free])])  # fmt: skip
    finite = np.isfinite(side)
    scale = np.max(np.abs(lam[finite]), initial=0.0)
    chosen = np.flatnonzero(finite & (np.abs(lam) >= ACTIVE * scale) & (scale > 0))
    relax = float({"ipopt.bound_relax_factor": 1e-8, **problem.options.ipopt_options}
                  ["ipopt.bound_relax_factor"])  # fmt: skip
    side = np.where(finite, side, 0.0)
    relaxed = side + np.sign(lam) * relax * np.maximum(1.0, np.abs(side))
    value = np.concatenate([g[rows], z[free]])
    slack_lam = np.where(finite, np.abs(lam) * np.maximum(np.sign(lam) * (relaxed - value), 0), 0)
    lam_a = lam[chosen]
    grads = _rows(jac, rows, free, chosen) @ basis  # aᵢ, (|A|, dim N)
    grad_e_n = basis.T @ grad_e[free]
    residual = float(np.linalg.norm(basis.T @ grad_t[free] + grads.T @ lam_a))
    # vt: every free direction (complete when fewer rows than directions, else thin)
    _, sigma, vt = np.linalg.svd(np.abs(lam_a)[:, None] * grads,
                                 full_matrices=chosen.size < n_free)  # fmt: skip
    sigma = np.concatenate([sigma, np.zeros(n_free - sigma.size)])
    # a direction is sharp when its first-order rise of T beats what the residual cancels
    flat = sigma <= max(RANK_TOL * (sigma[0] if sigma.size else 0.0), residual)
    sharpness = float(np.min(sigma[~flat], initial=np.inf) - residual)  # c on S
    energy, t_slack = float(first.nlp_objective_energy), float(first.total_time_s) * slack
    on = np.concatenate([np.flatnonzero(equal), rows[chosen[chosen < rows.size]]])

    def energy_hessian(*columns):
        """∇²(E + νᵀg) over the free variables, ν the least-squares multipliers of ∇E on
        the equality and strongly active rows (and ``columns``)."""
        nu = np.zeros_like(lam_g)
        system = np.column_stack([jac[on][:, free].toarray().T, *columns])
        cond = np.finfo(float).eps * max(system.shape)  # numpy.linalg.lstsq's default
        fit = scipy.linalg.lstsq(system, -grad_e[free], cond=cond, lapack_driver="gelsy")
        nu[on] = fit[0][: on.size]
        return _symmetric(hess_l(z, p_energy, 1.0, nu), free_index)

    if not flat.any():
        radius = (t_slack + 2.0 * float(slack_lam[chosen].sum())) / sharpness
        first_order = 2.0 * float(np.linalg.norm(grad_e_n)) * radius / energy
        curved = _quadratic(basis, energy_hessian(grad_t[free]))
        second_order = 2.0 * float(np.linalg.norm(curved, 2)) * radius**2 / energy
        spread = min(first_order, MARGIN * second_order)
        return SliverTest("vertex", bool(spread <= tie), n_free, 0, spread, float("nan"),
                          np.inf if spread <= tie else 0.0)  # fmt: skip
    flat_basis = basis @ vt[flat].T  # D in z's free coordinates
    h_d = _quadratic(flat_basis, _symmetric(hess_l(z, p_time, 0.0, lam_g), free_index))
    curvature = float(np.linalg.eigvalsh(h_d)[0])
    h_norm = float(np.linalg.norm(h_d, 2))
    if curvature <= RANK_TOL * max(h_norm, np.finfo(float).tiny):
        return SliverTest("manifold", False, n_free, int(flat.sum()), np.inf, curvature, 0.0)
    g_flat = float(np.linalg.norm(vt[flat] @ grad_e_n))
    g_sharp = float(np.linalg.norm(vt[~flat] @ grad_e_n))
    # the sliver: T ≥ L (every λᵢ(gᵢ − bᵢ) ≤ 0), L(z₁) = T₁ − Σ|λᵢ|sᵢ over all rows
    radius = np.sqrt(2.0 * (t_slack + float(slack_lam.sum())) / curvature)
    # μ₀ ≤ ‖g‖/(‖H_D‖R) whatever ‖Q‖ ≥ 0 is, so the margin's second term is at most
    # bound: when that fails the test, E's Hessian (the least-squares multipliers on every
    # equality row, the test's costliest part on long paths) is not needed
    bound = g_flat / (h_norm * radius) * sharpness / g_sharp if g_sharp > 0 else np.inf
    if bound <= MARGIN:
        return SliverTest("strict minimum", False, n_free, int(flat.sum()), np.inf, curvature,
                          float(bound), margin_is_bound=True)  # fmt: skip
    # E along the manifold of the equality and strongly active rows (their curvature bends
    # the path)
    q_norm = float(np.linalg.norm(_quadratic(flat_basis, energy_hessian()), 2))
    mu = (g_flat - q_norm * radius) / (h_norm * radius)
    margin = min(mu * curvature / q_norm if q_norm > 0 else np.inf,
                 mu * sharpness / g_sharp if g_sharp > 0 else np.inf)  # fmt: skip
    margin = margin if mu > 0 else min(mu, 0.0)
    return SliverTest("strict minimum", bool(margin > MARGIN), n_free, int(flat.sum()),
                      np.inf, curvature, float(margin))  # fmt: skip


def _null_space(a: np.ndarray) -> np.ndarray:
    """An orthonormal basis of the null space of ``a`` (m, n): the last columns of Q in a
    pivoted QR of aᵀ, the rank where |diag R| falls to ``scipy.linalg.null_space``'s
    default tolerance. The same subspace (projectors within 5e-14 on a 200-waypoint path's
    1 200 × 1 399 continuity rows) in 0.4 of the SVD's time."""
    if 0 in a.shape:  # no rows: every direction; no columns: none
        return np.eye(a.shape[1])
    q, r, _ = scipy.linalg.qr(a.T, mode="full", pivoting=True)
    d = np.abs(np.diag(r))
    rank = int(np.sum(d > max(a.shape) * np.finfo(float).eps * d[0])) if d[0] > 0 else 0
    return q[:, rank:]


def _symmetric(triu, index: np.ndarray) -> scipy.sparse.csr_matrix:
    """The full symmetric matrix of CasADi's upper triangle ``triu``, sparse, restricted
    to the rows and columns ``index``."""
    rows, cols = triu.sparsity().get_triplet()
    upper = scipy.sparse.csr_matrix((np.asarray(triu.nonzeros(), float), (rows, cols)),
                                    shape=triu.shape)  # fmt: skip
    full = (upper + upper.T - scipy.sparse.diags(upper.diagonal())).tocsr()
    return full[index][:, index]


def _quadratic(basis: np.ndarray, hessian) -> np.ndarray:
    """basisᵀ · hessian · basis (dense) of a sparse or dense ``hessian``."""
    return basis.T @ np.asarray(hessian @ basis)


def _rows(jac, rows, free, chosen) -> np.ndarray:
    """The gradients (free columns) of the chosen inequality rows: constraint rows
    first, then the identity rows of the variable bounds."""
    n_rows = rows.size
    out = np.zeros((chosen.size, int(free.sum())))
    of_g = chosen < n_rows
    out[of_g] = jac[rows[chosen[of_g]]][:, free].toarray()
    out[np.flatnonzero(~of_g), chosen[~of_g] - n_rows] = 1.0
    return out


def _derivatives(problem):
    """``nlp_jac_g``, ``nlp_grad_f``, ``nlp_hess_l`` of the problem's built solver (cached)."""
    if "_active_set_functions" not in problem.__dict__:
        solver = problem._solver
        problem.__dict__["_active_set_functions"] = tuple(
            solver.get_function(name) for name in ("nlp_jac_g", "nlp_grad_f", "nlp_hess_l")
        )
    return problem.__dict__["_active_set_functions"]
