"""The NLP of :class:`optim.PathProblem` on its s-grid (private): rows, bounds, first guess.

The rows and the objective are those of the module docstring of :mod:`optim.path_problem`.
Torque is written in the form of Verscheure et al. (2009): at a knot q is a number, so

.. math::

    \\tau = m(s)\\,\\ddot s + c(s)\\,\\dot s^2 + g(s) + \\tau_f(q'(s)\\,\\dot s),\\qquad
    m = M q', \\quad c = M q'' + C(q, q') q', \\quad g = g(q),

with m, c, g from the robot's own :func:`kinematics.dynamics.rne` at the knots
(:math:`g = \\mathrm{rne}(q, 0, 0)`, :math:`m = \\mathrm{rne}(q, 0, q') - g`,
:math:`c = \\mathrm{rne}(q, q', q'') - g`, friction off; the Coriolis term is quadratic in
q̇) and the friction :math:`\\tau_f` of :func:`kinematics.dynamics.friction_casadi` (the
smooth Coulomb model of ``rne_casadi``): the same τ as ``rne_casadi`` at every knot,
to round-off, as a graph of a few operations per joint instead of a Newton–Euler
recursion per knot (the seam, 122 knots: the NLP built in 0.2 s instead of 6 s).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from kinematics.dynamics import friction_casadi

from ._path_check import sample_rows
from .options import DEFAULT_IPOPT_OPTIONS

__all__ = [
    "JERK_OFF_FACTOR",
    "bounds",
    "build",
    "initial_guess",
    "parts",
    "rates",
    "solver",
    "torque_rows",
]

#: With ``jerk_limits=False`` the path jerk |s⃛| of a piece is still bounded, by this factor
#: times the path jerk the joint jerk limits allow at rest at its knots (min_j J_j/|q'_j|):
#: without a bound IPOPT found the cubic's equations infeasible (the seam, 78 pieces).
JERK_OFF_FACTOR = 30.0
_MAX_PIECE_S = 100.0  # s
# IPOPT on the s-grid: the monotone barrier from a small μ took 31 iterations, 1.4 s
# (adaptive: 64, 4.2 s) for the 5-corner seam's cold minimum time (78 pieces, jerk on);
# on the 12-point contour task (131 pieces) it failed from the first two guesses (48 and
# 84 iterations, then 141 from the third), the adaptive one took 28 from the first
# MUMPS without its (permuting) scaling: the same 42 iterations and optimum (to 1e-15) on
# the seam's cold minimum time, IPOPT's CPU time 0.83 -> 0.53 s
_PATH_IPOPT_OPTIONS = {"ipopt.mu_strategy": "monotone", "ipopt.mu_init": 1e-3,
                       "ipopt.mumps_permuting_scaling": 0, "ipopt.mumps_scaling": 0}  # fmt: skip


def rates(p, v, a, j, sample):
    """Joint velocity, acceleration and (with the piece jerk j) jerk rows at knots."""
    dq, d2q, d3q = (ca.DM(sample.derivative(k)) for k in (1, 2, 3))
    v, a = ca.repmat(v, 1, p.dof), ca.repmat(a, 1, p.dof)
    qd = dq * v
    qdd = d2q * v * v + dq * a
    qddd = None if j is None else d3q * v**3 + 3 * d2q * v * a + dq * ca.repmat(j, 1, p.dof)
    return qd, qdd, qddd


def _scaled(rows, limit):
    """Each column j of ``rows`` (m × dof) divided by ``limit[j]`` (elementwise: a product
    with a dense diagonal matrix made CasADi's graph, and nlpsol, several times larger)."""
    return rows * ca.repmat(ca.DM(1.0 / np.asarray(limit, float)).T, rows.shape[0], 1)


def torque_rows(p, v, a, qd):
    """τ at every knot (n × dof), affine in (ṡ², s̈) plus friction (module docstring)."""
    r = p._right
    zero = np.zeros_like(r.q_rad)
    g = p.robot.rne(r.q_rad, zero, zero, friction=False)
    m = p.robot.rne(r.q_rad, zero, r.dq_rad_m, friction=False) - g
    c = p.robot.rne(r.q_rad, r.dq_rad_m, r.d2q_rad_m2, friction=False) - g
    v, a = ca.repmat(v, 1, p.dof), ca.repmat(a, 1, p.dof)
    tau = ca.DM(m) * a + ca.DM(c) * v * v + ca.DM(g)
    if p.options.friction:
        friction = friction_casadi(p.robot)
        tau = tau + ca.horzcat(*(friction(qd[k, :].T) for k in range(qd.shape[0]))).T
    return tau


def _options(p, strategy: str) -> dict:
    return {**DEFAULT_IPOPT_OPTIONS, **_PATH_IPOPT_OPTIONS, "ipopt.mu_strategy": strategy,
            **(p.options.ipopt_options or {})}  # fmt: skip


def solver(p, strategy: str):
    """IPOPT on the NLP of :func:`build` with the barrier ``strategy`` ("monotone", the
    default, or "adaptive": the fallback of a failed cold start), built once each."""
    if strategy not in p._solvers:
        p._solvers[strategy] = ca.nlpsol(f"path_{strategy}", "ipopt", p._nlp,
                                         _options(p, strategy))  # fmt: skip
    return p._solvers[strategy]


def parts(p) -> tuple[dict, dict, dict]:
    """(NLP, IPOPT options of the warm solver, its exact ``grad_f``, ``jac_g``, ``hess_lag``):
    what the row screening of warm front solves (:mod:`optim._screen`) builds its reduced
    solvers from. The derivatives are the warm solver's own (``nlp_grad_f``, ``nlp_jac_g``,
    ``nlp_hess_l`` of the same SX graph; taking them anew cost 1.3 s on the 12-point contour)."""
    full = solver(p, "monotone")
    x, par = ca.MX.sym("x", p._nlp["x"].shape[0]), ca.MX.sym("p", p._nlp["p"].shape[0])
    sigma, lam = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", p._nlp["g"].shape[0])
    names = (["x", "p"], ["x", "p", "lam_f", "lam_g"])
    derivatives = {
        "grad_f": ca.Function("grad_f", [x, par], full.get_function("nlp_grad_f")(x, par),
                              names[0], ["f", "grad_f_x"]),
        "jac_g": ca.Function("jac_g", [x, par], full.get_function("nlp_jac_g")(x, par),
                             names[0], ["g", "jac_g_x"]),
        "hess_lag": ca.Function("hess_lag", [x, par, sigma, lam],
                                [full.get_function("nlp_hess_l")(x, par, sigma, lam)], names[1],
                                ["triu_hess"]),
    }  # fmt: skip
    return p._nlp, _options(p, "monotone"), derivatives


def build(p) -> None:
    n = p._n
    x = ca.SX.sym("x", 4 * n - 2)
    v, a, h, j = p._split(x)
    ds = np.diff(p.knots_m)
    rows, kinds = [], []

    def add(expr, kind):
        rows.append(ca.vec(expr))
        kinds.append((kind, expr.numel()))

    v0, a0, v1, a1 = v[:-1], a[:-1], v[1:], a[1:]
    add((v0 * h + a0 * h**2 / 2 + j * h**3 / 6 - ds) / ds, "eq_s")
    add(v0 + a0 * h + j * h**2 / 2 - v1, "eq_v")
    add(a0 + j * h - a1, "eq_a")
    add(v0 + a0 * h / 2 + j * h**2 / 8, "monotone")
    qd, qdd, _ = rates(p, v, a, None, p._right)
    lim = p.limits
    add(_scaled(qd, lim.velocity), "velocity")
    add(_scaled(qdd, lim.acceleration), "acceleration")
    # the law's ṡ and s̈ at each piece's middle time (the joint path at the middle of its s)
    v_mid, a_mid = v0 + a0 * h / 2 + j * h**2 / 8, a0 + j * h / 2
    if p.jerk_limits:
        # piece k's jerk at its start knot (right side) and its end knot (left side)
        _, _, start = rates(p, v0, a0, j, sample_rows(p._right, slice(0, -1)))
        _, _, end = rates(p, v1, a1, j, sample_rows(p._left, slice(1, None)))
        add(_scaled(ca.vertcat(start, end), lim.jerk), "jerk")
        if p.mid_rows:
            _, _, middle = rates(p, v_mid, a_mid, j, p._middle)
            add(_scaled(middle, lim.jerk), "jerk_mid")
    q = ca.DM(p._right.q_rad.T)
    tau = torque_rows(p, v, a, qd).T  # dof × n
    if p.torque_limits:
        add(_scaled(tau.T, lim.torque), "torque")
    if p.tool_speed_m_s is not None:
        speed = np.linalg.norm(p.joints.path.derivative(p.knots_m, 1), axis=1)
        add(v * ca.DM(speed / p.tool_speed_m_s), "tool_speed")
        if p.mid_rows:
            mid_speed = np.linalg.norm(p.joints.path.derivative(p._middle.s_m, 1), axis=1)
            add(v_mid * ca.DM(mid_speed / p.tool_speed_m_s), "tool_speed_mid")
    total = ca.sum1(h)
    add(total, "total_time")
    e = ca.horzcat(
        *(p.energy_objective.function(q[:, k], qd[k, :].T, tau[:, k]) for k in range(n))
    )  # 1 × n, the model's integrand per knot
    energy = ca.sum1(h * (e[:-1].T + e[1:].T) / 2)
    par = ca.SX.sym("p", 3)  # w, T_ref, E_ref
    f = par[0] * total / par[1] + (1 - par[0]) * energy / par[2]
    g = ca.vertcat(*rows)
    p._kinds = kinds
    p._eval = ca.Function("path_eval", [x], [total, energy])
    p._nlp = {"x": x, "f": f, "g": g, "p": par}
    p._solvers = {}
    p._solver = solver(p, "monotone")
    lbx = np.concatenate(
        [np.zeros(n), np.full(n, -np.inf), np.full(n - 1, 1e-7), np.full(n - 1, -np.inf)]
    )
    ubx = np.concatenate(
        [
            np.full(n, np.inf),
            np.full(n, np.inf),
            np.full(n - 1, _MAX_PIECE_S),
            np.full(n - 1, np.inf),
        ]
    )
    if not p.jerk_limits:  # keep the NLP scaled: |s⃛| ≤ factor × what the jerk limits allow at rest
        j_rest = np.min(p.limits.jerk / np.maximum(np.abs(p._right.dq_rad_m), 1e-12), axis=1)
        j_cap = JERK_OFF_FACTOR * np.minimum(j_rest[:-1], j_rest[1:])
        lbx[3 * n - 1 :], ubx[3 * n - 1 :] = -j_cap, j_cap
    for i in (0, n - 1):  # at rest, zero acceleration
        lbx[i] = ubx[i] = 0.0
        lbx[n + i] = ubx[n + i] = 0.0
    p._lbx, p._ubx = lbx, ubx


def bounds(p, cap: float, tighten: dict) -> tuple[np.ndarray, np.ndarray]:
    """lbg, ubg: equalities 0, monotone ≥ 0, limit rows in [-f, f] (f the tightening
    factor per knot, or per jerk row), the time row ≤ cap."""
    lo, hi = [], []
    for kind, size in p._kinds:
        if kind.startswith("eq"):
            lo.append(np.zeros(size)), hi.append(np.zeros(size))
        elif kind == "monotone":
            lo.append(np.zeros(size)), hi.append(np.full(size, np.inf))
        elif kind == "total_time":
            lo.append(np.zeros(1)), hi.append(np.array([cap]))
        else:
            factor = _mid_factor(tighten, kind)
            cols = size // factor.size
            f = np.tile(factor, cols)
            lo.append(-f) if kind != "tool_speed" else lo.append(np.full(size, -np.inf))
            hi.append(f)
    return np.concatenate(lo), np.concatenate(hi)


#: The middle rows and the rows whose tightening they share (per piece: the tighter one of
#: its two knots' rows, or of its start and end jerk rows).
MID_ROWS = {"jerk_mid": "jerk", "tool_speed_mid": "tool_speed"}


def _mid_factor(tighten: dict, kind: str) -> np.ndarray:
    """The tightening factors of a limit's rows; a middle row's: its piece's (MID_ROWS)."""
    if kind not in MID_ROWS:
        return tighten[kind]
    factor = tighten[MID_ROWS[kind]]
    half = factor.size // 2 if kind == "jerk_mid" else factor.size - 1
    return np.minimum(factor[:half], factor[-half:])


def initial_guess(p, slowdown: float = 1.0) -> np.ndarray:
    """A slow septic-smoothstep law (zero ṡ, s̈, s⃛ at the ends) scaled within the limits."""
    L, s = p.joints.length_m, p.knots_m
    u = np.linspace(0.0, 1.0, 20001)
    sigma = u**4 * (35 - 84 * u + 70 * u**2 - 20 * u**3)
    d1 = 140 * u**3 * (1 - u) ** 3
    d2 = 420 * u**2 * (1 - u) ** 2 * (1 - 2 * u)
    d3 = 840 * u * (1 - u) * (1 - 5 * u + 5 * u**2)
    uk = np.interp(s / L, sigma, u)
    v1, a1, j1 = (L * np.interp(uk, u, d) for d in (d1, d2, d3))
    r = p._right
    lim = p.limits
    ratios = [
        np.max(np.abs(r.dq_rad_m * v1[:, None]) / lim.velocity),
        np.sqrt(np.max(np.abs(r.d2q_rad_m2 * v1[:, None] ** 2 + r.dq_rad_m * a1[:, None])
                       / lim.acceleration)),
        np.cbrt(np.max(np.abs(r.d3q_rad_m3 * v1[:, None] ** 3
                              + 3 * r.d2q_rad_m2 * (v1 * a1)[:, None]
                              + r.dq_rad_m * j1[:, None]) / lim.jerk)),
    ]  # fmt: skip
    if p.tool_speed_m_s is not None:
        ratios.append(np.max(v1) / p.tool_speed_m_s)
    T0 = 2.0 * slowdown * max(ratios)
    t = T0 * uk
    v, a = v1 / T0, a1 / T0**2
    h = np.diff(t)
    jerk = np.diff(a) / h
    return np.concatenate([v, a, h, jerk])
