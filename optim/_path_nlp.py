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
from planning import piece_law

from ._path_check import sample_rows
from .options import DEFAULT_IPOPT_OPTIONS

__all__ = [
    "INSIDE_FRACTIONS",
    "JERKS_PER_PIECE",
    "JERK_OFF_FACTOR",
    "bounds",
    "build",
    "initial_guess",
    "parts",
    "rates",
    "solver",
    "split",
    "torque_rate_coefficients",
    "torque_rows",
]

#: With ``jerk_limits=False`` the path jerk |s⃛| of a piece is still bounded, by this factor
#: times the path jerk the joint jerk limits allow at rest at its knots (min_j J_j/|q'_j|):
#: without a bound IPOPT found the cubic's equations infeasible (the seam, 78 pieces).
JERK_OFF_FACTOR = 30.0
#: Where inside each piece the middle rows (``mid_rows``) bound the joint jerk, as fractions
#: of its s-interval (the time law's ṡ, s̈ at the same fractions of its duration). At the
#: middle alone the refinement had to tighten the rows more, and the motion was slower:
#: T_min of the shipped tasks' glue_contour 5.99078 -> 5.94350 s, contour12 4.08294 ->
#: 4.08026 s, weld_seam 5.13925 -> 5.13794 s with the quarters, the cold minimum time's
#: CPU time +40 % (8.9 -> 12.4 s on contour12). Per time law: the linear jerk bends the
#: joint jerk more between the rows; with the quarters the dense check found it up to
#: 1.0015× its limit inside pieces of contour12 (quintic), and the front's caps within
#: 2e-5 of T_min were infeasible once tightened (5 of 21 failed, 34 s); with sixths
#: T_min 3.959601 -> 3.959296 s and 21 of 21.
INSIDE_FRACTIONS = {"constant_jerk": (0.25, 0.5, 0.75),
                    "linear_jerk": (1 / 6, 1 / 3, 1 / 2, 2 / 3, 5 / 6)}  # fmt: skip
#: The decision variables of each piece's jerk: constant (one), linear from its start to
#: its end value (two, :class:`planning.TimeLaw`'s ``end_jerk_m_s3``)
JERKS_PER_PIECE = {"constant_jerk": 1, "linear_jerk": 2}
_MAX_PIECE_S = 100.0  # s
# IPOPT on the s-grid: the monotone barrier from a small μ took 31 iterations, 1.4 s
# (adaptive: 64, 4.2 s) for the 5-corner seam's cold minimum time (78 pieces, jerk on);
# on the 12-point contour task (131 pieces) it failed from the first two guesses (48 and
# 84 iterations, then 141 from the third), the adaptive one took 28 from the first
# MUMPS without its (permuting) scaling: the same 42 iterations and optimum (to 1e-15) on
# the seam's cold minimum time, IPOPT's CPU time 0.83 -> 0.53 s
# MUMPS's AMF ordering (pivot order 2) instead of its default: the cold minimum time of the
# task files contour12 9.78/9.04 -> 8.13/8.05 s CPU, weld_seam 11.90/10.89 -> 8.79/9.86 s
# (two runs each, alternated), T the same to 1 ulp and E to 1e-14
_PATH_IPOPT_OPTIONS = {"ipopt.mu_strategy": "monotone", "ipopt.mu_init": 1e-3,
                       "ipopt.mumps_permuting_scaling": 0, "ipopt.mumps_scaling": 0,
                       "ipopt.mumps_pivot_order": 2}  # fmt: skip
# The screened warm solves (PathProblem._ipopt) start their barrier at μ = 1e-9,
# the complementarity of the converged point they start from (IPOPT's tol), not at 1e-3,
# which first pulls every slack back toward the centre: contour12's 21-point ε front 818 ->
# 412 IPOPT iterations, 17.1 -> 9.8 s CPU (E within 1e-8 relative). Capped at 30
# iterations, after which the full solver (μ from 1e-3) takes over from the same start:
# on glue_contour, where 9 of 27 calls did, the front took 37.9 s against 37.2 s.
# μ₀ on a 7-cap chain of contour12: 1e-3 263 iterations, 1e-7 224, 1e-8 161, 1e-9 168,
# 1e-10 130 (E moved 3e-8), 1e-11 135; uncapped, 1e-9 and 1e-10 took 1 719 and 2 070 on
# glue_contour's (1e-3: 729).
WARM_SCREENED_OPTIONS = {"ipopt.mu_init": 1e-9, "ipopt.max_iter": 30}


def split(p, x):
    """(ṡ at the knots, s̈ at the knots, piece durations, start jerks, end jerks or None
    (a constant jerk)) of the decision variables ``x`` (numbers or CasADi)."""
    n = p._n
    v, a, h, jerks = x[:n], x[n : 2 * n], x[2 * n : 3 * n - 1], x[3 * n - 1 :]
    if JERKS_PER_PIECE[p.time_law] == 1:
        return v, a, h, jerks, None
    return v, a, h, jerks[: n - 1], jerks[n - 1 :]


def _columns(p, x):
    """``x`` (m × 1) as m × dof, one column per joint: a product of the law's values
    (ṡ², ṡ s̈, …) is formed once per sample and broadcast, not once per joint (the joint
    path's constants differ per joint, the law's values do not). On contour12 (236 knots)
    that cut the SX instructions of the Lagrangian's Hessian by 35 % (constant jerk,
    742 -> 482 k) and 24 % (linear jerk), of the constraint Jacobian by 29–30 %."""
    return ca.repmat(x, 1, p.dof)


def rates(p, v, a, j, sample):
    """Joint velocity, acceleration and (with the piece jerk j) jerk rows at knots."""
    dq, d2q, d3q = (ca.DM(sample.derivative(k)) for k in (1, 2, 3))
    vv = v * v
    qd = dq * _columns(p, v)
    qdd = d2q * _columns(p, vv) + dq * _columns(p, a)
    if j is None:
        return qd, qdd, None
    qddd = d3q * _columns(p, vv * v) + 3 * d2q * _columns(p, v * a) + dq * _columns(p, j)
    return qd, qdd, qddd


def _law_at(v0, a0, j, je, h, t):
    """(s − s_k, ṡ, s̈, s⃛) at time t into every piece (:func:`planning.piece_law`): the
    jerk linear in time from j to je over the piece's duration h (je None: constant j)."""
    return piece_law(v0, a0, j, None if je is None else (je - j) / h, t)


def _inside_rows(p, v0, a0, j, je, h, order: int):
    """The joint acceleration (``order`` 1) or jerk (2) at the inside points of every piece:
    the law at each fraction of :data:`INSIDE_FRACTIONS` of the piece's time, the joint path
    at that of its s (``p._inside``), stacked point by point ((points · pieces) × dof)."""
    rows = []
    for fraction, sample in p._inside:
        _, v, a, jerk = _law_at(v0, a0, j, je, h, fraction * h)
        rows.append(rates(p, v, a, jerk if order == 2 else None, sample)[order])
    return ca.vertcat(*rows)


def _scaled(rows, limit):
    """Each column j of ``rows`` (m × dof) divided by ``limit[j]`` (elementwise: a product
    with a dense diagonal matrix made CasADi's graph, and nlpsol, several times larger)."""
    return rows * ca.repmat(ca.DM(1.0 / np.asarray(limit, float)).T, rows.shape[0], 1)


def torque_rows(p, v, a, qd):
    """τ at every knot (n × dof), affine in (ṡ², s̈) plus friction (module docstring)."""
    m, c, g = _torque_coefficients(p, p._right)
    tau = ca.DM(m) * _columns(p, a) + ca.DM(c) * _columns(p, v * v) + ca.DM(g)
    if p.options.friction:
        friction = friction_casadi(p.robot)
        tau = tau + ca.horzcat(*(friction(qd[k, :].T) for k in range(qd.shape[0]))).T
    return tau


def torque_rate_coefficients(p, sample) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(m', c', g') at the samples, each M × dof: the s-derivatives of the coefficients of
    :func:`torque_rows` along the path, on the side of ``sample`` (q‴ may jump at a knot,
    and so may c').

    Exact, by forward differentiation of :func:`kinematics.dynamics.rne_casadi` (friction
    off) along the path: with :math:`D(q, \\dot q, \\ddot q; \\delta)` the directional
    derivative of rne, :math:`g' = D(q, 0, 0; q', 0, 0)`,
    :math:`m' = D(q, 0, q'; q', 0, q'') - g'`, :math:`c' = D(q, q', q''; q', q'', q''') - g'`.
    """
    syms = [ca.SX.sym(name, p.dof) for name in ("q", "qd", "qdd", "dq", "dqd", "dqdd")]
    tau = p.robot.rne_casadi(friction=False)(*syms[:3])
    derivative = ca.jtimes(tau, ca.vertcat(*syms[:3]), ca.vertcat(*syms[3:]))
    rate = ca.Function("rne_rate", syms, [derivative]).map(sample.q_rad.shape[0])

    def along(*columns):
        return np.asarray(rate(*(c.T for c in columns))).T

    q, dq, d2q, d3q = sample.q_rad, sample.dq_rad_m, sample.d2q_rad_m2, sample.d3q_rad_m3
    zero = np.zeros_like(q)
    g1 = along(q, zero, zero, dq, zero, zero)
    return along(q, zero, dq, dq, zero, d2q) - g1, along(q, dq, d2q, dq, d2q, d3q) - g1, g1


def _torque_coefficients(p, sample) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(m, c, g) of :func:`torque_rows` at the samples (M × dof each, N·m per unit)."""
    zero = np.zeros_like(sample.q_rad)
    g = p.robot.rne(sample.q_rad, zero, zero, friction=False)
    m = p.robot.rne(sample.q_rad, zero, sample.dq_rad_m, friction=False) - g
    c = p.robot.rne(sample.q_rad, sample.dq_rad_m, sample.d2q_rad_m2, friction=False) - g
    return m, c, g


def _energy(p, v, a, j, je, h, qd, tau):
    """E: the model's integrand e(t) over each piece by the trapezoidal rule with its
    Euler–Maclaurin end correction,

    .. math::

        \\int_{t_k}^{t_k + h_k} e\\,dt \\approx \\frac{h_k}{2}(e_k + e_{k+1})
        - \\frac{h_k^2}{12}\\left(\\dot e_{k+1}^- - \\dot e_k^+\\right),

    exact for cubics in t, error :math:`O(h^5)` per piece (the trapezoid's :math:`O(h^3)`)
    where e is smooth, as it is within a piece (the time law is a cubic, the joint path
    smooth between knots). :math:`\\dot e^\\pm` are the rates inside the piece (its jerk
    :math:`j_k`, the path's q‴ on that side), by the chain rule
    :math:`\\dot e = e_q \\dot q + e_{\\dot q} \\ddot q + e_\\tau \\dot\\tau`, with
    :math:`\\dot\\tau = m'\\dot s\\ddot s + m\\dddot s + c'\\dot s^3 + 2c\\dot s\\ddot s
    + g'\\dot s + \\tau_f'(\\dot q)\\,\\ddot q` (:func:`torque_rate_coefficients`).
    Why: on the 12-point contour task (129 knots) the trapezoid alone was 0.59 % above the
    exact energy of the minimum-time motion, more than the whole front's energy span
    (7e-6 relative): the front ordered quadrature error. With the correction: 6e-5.
    """
    q = ca.DM(p._right.q_rad.T)
    e = ca.horzcat(*(p.energy_objective.function(q[:, k], qd[k, :].T, tau[:, k])
                     for k in range(p._n)))  # fmt: skip  # 1 × n: the integrand per knot
    syms = [ca.SX.sym(name, p.dof) for name in ("q", "qd", "tau", "dq", "dqd", "dtau")]
    e_rate = ca.jtimes(p.energy_objective.function(*syms[:3]), ca.vertcat(*syms[:3]),
                       ca.vertcat(*syms[3:]))  # fmt: skip
    rate = ca.Function("energy_rate", syms, [e_rate])  # ė(q, q̇, τ; q̇, q̈, τ̇)
    friction = None
    if p.options.friction:  # d/dt τ_f(q̇) = τ_f'(q̇) q̈
        speed, change = ca.SX.sym("qd", p.dof), ca.SX.sym("qdd", p.dof)
        rate_of_friction = ca.jtimes(friction_casadi(p.robot)(speed), speed, change)
        friction = ca.Function("friction_rate", [speed, change], [rate_of_friction])
    both = (rate, friction)
    starts = _integrand_rates(p, both, p._right, slice(0, -1), v[:-1], a[:-1], j, tau[:, :-1])
    end_jerk = j if je is None else je
    ends = _integrand_rates(p, both, p._left, slice(1, None), v[1:], a[1:], end_jerk,
                            tau[:, 1:])  # fmt: skip
    if je is None:
        return ca.sum1(h * (e[:-1].T + e[1:].T) / 2 - h**2 * (ends - starts) / 12)
    middle = _middle_integrand(p, v[:-1], a[:-1], j, je, h)
    return ca.sum1(h * (7 * e[:-1].T + 16 * middle + 7 * e[1:].T) / 30
                   - h**2 * (ends - starts) / 60)  # fmt: skip


#: The path parameters, as fractions of each piece's s-interval, through which
#: :func:`_middle_integrand` interpolates the joint path and the torque coefficients:
#: four inside points of the linear jerk's rows (their samples are reused) around the
#: law's s at the middle time (below the middle when the piece speeds up, as it does
#: from rest). Through both knots and all five inside points (degree 6) the NLP energy
#: was 4.8e-8 off the exact one on the test path (16 grid points); through these four
#: 4.4e-8 (through 1/3, 1/2, 2/3: 1.9e-7; 1/6, 1/2, 5/6: 6.3e-7), and the Hessian of
#: the objective takes 11.8 instead of 15.4 ms (contour12, septic, 229 knots)
ENERGY_NODES = INSIDE_FRACTIONS["linear_jerk"][:4]  # 1/6, 1/3, 1/2, 2/3


def _middle_integrand(p, v0, a0, j, je, h):
    """The integrand e at the middle time of every piece of the linear-jerk law (m × 1).

    The law's s there is a decision variable, so q, q' and the torque coefficients m, c,
    g (module docstring) are interpolated in s: the polynomial through their exact values
    at :data:`ENERGY_NODES` of the piece (IK and rne at fixed s), in the fraction u of
    the s-interval that the law has covered.
    With the end rates of :func:`_energy` the rule :math:`\\frac{h}{30}(7e_k + 16e_{mid}
    + 7e_{k+1}) + \\frac{h^2}{60}(\\dot e_k^+ - \\dot e_{k+1}^-)` is exact for quintics in
    t. Why: the linear jerk puts :math:`(j^e - j)^2 t^4/h^2` terms into e, which the
    trapezoid with its end correction (exact for cubics) missed: its NLP energy was 2e-5
    off the exact one on contour12's minimum time, 2.2e-4 on the two-corner test path
    (44 knots; with this rule 4.4e-8).
    """
    ds = np.diff(p.knots_m)
    advance, speed, acceleration, _ = _law_at(v0, a0, j, je, h, h / 2)
    u = advance / ca.DM(ds)
    weights = []
    for i, node in enumerate(ENERGY_NODES):
        w = 1
        for k, other in enumerate(ENERGY_NODES):
            if k != i:
                w = w * (u - other) / (node - other)
        weights.append(w)
    inside = dict(p._inside)  # the jerk rows' samples (none with mid_rows=False)
    samples = [inside[f] if f in inside else
               p.joints.evaluate((1 - f) * p.knots_m[:-1] + f * p.knots_m[1:], "right")
               for f in ENERGY_NODES]  # fmt: skip

    def interpolated(values):  # values[i]: (m × dof) at node i
        return sum(ca.repmat(w, 1, p.dof) * ca.DM(x) for w, x in zip(weights, values, strict=True))

    coefficients = [_torque_coefficients(p, sample) for sample in samples]
    q = interpolated([sample.q_rad for sample in samples])
    dq = interpolated([sample.dq_rad_m for sample in samples])
    m, c, g = (interpolated([k[i] for k in coefficients]) for i in range(3))
    qd = dq * _columns(p, speed)
    tau = m * _columns(p, acceleration) + c * _columns(p, speed * speed) + g
    if p.options.friction:
        friction = friction_casadi(p.robot)
        tau = tau + ca.horzcat(*(friction(qd[k, :].T) for k in range(qd.shape[0]))).T
    return ca.vertcat(*(p.energy_objective.function(q[k, :].T, qd[k, :].T, tau[k, :].T)
                        for k in range(qd.shape[0])))  # fmt: skip


def _integrand_rates(p, functions, sample, rows, v, a, j, tau):
    """ė at the knots ``rows`` of ``sample`` (a side), inside the pieces of jerk j (m × 1);
    ``functions``: the integrand's and the friction's rate (None: no friction)."""
    rate, friction = functions
    r = sample_rows(sample, rows)
    m, c, _ = _torque_coefficients(p, r)
    m1, c1, g1 = torque_rate_coefficients(p, r)
    qd, qdd, _ = rates(p, v, a, None, r)
    tau_rate = (ca.DM(m1 + 2 * c) * _columns(p, v * a) + ca.DM(m) * _columns(p, j)
                + ca.DM(c1) * _columns(p, v * v * v) + ca.DM(g1) * _columns(p, v))  # fmt: skip
    if friction is not None:
        tau_rate = tau_rate + ca.horzcat(*(friction(qd[k, :].T, qdd[k, :].T)
                                           for k in range(qd.shape[0]))).T  # fmt: skip
    q = ca.DM(r.q_rad.T)
    return ca.vertcat(*(rate(q[:, k], qd[k, :].T, tau[:, k], qd[k, :].T, qdd[k, :].T,
                             tau_rate[k, :].T) for k in range(qd.shape[0])))  # fmt: skip


def _options(p, strategy: str) -> dict:
    return {**DEFAULT_IPOPT_OPTIONS, **_PATH_IPOPT_OPTIONS, "ipopt.mu_strategy": strategy,
            **(p.options.ipopt_options or {})}  # fmt: skip


def solver(p, strategy: str):
    """IPOPT on the NLP of :func:`build` with the barrier ``strategy`` ("monotone", the
    default, or "adaptive": the fallback of a failed cold start), built once each, with
    the constraint Jacobian of :func:`_jacobian`."""
    if strategy not in p._solvers:
        p._solvers[strategy] = ca.nlpsol(f"path_{strategy}", "ipopt", p._nlp,
                                         {**_options(p, strategy), "jac_g": p._jac_g})  # fmt: skip
    return p._solvers[strategy]


def _jacobian(x, par, rows) -> ca.Function:
    """(g, ∂g/∂x) of the row blocks ``rows`` (SX), each block's Jacobian taken on its own.

    CasADi's Jacobian of the whole g runs in reverse mode over every row (the total-time
    row depends on every duration, so forward mode would need one sweep per piece): 1.3–1.9
    s on the 12-point contour's 6 675 rows at 128 knots, where each block alone, taking the
    cheaper direction, takes 0.14–0.18 s. nlpsol creation on weld_seam's 318 knots 8.3 ->
    5.1 s (0.7 s of it this Jacobian); one IPOPT solve there ends at the same x to 2e-11."""
    g = ca.vertcat(*rows)
    jac = ca.vertcat(*(ca.jacobian(block, x) for block in rows))
    return ca.Function("jac_g", [x, par], [g, jac], ["x", "p"], ["g", "jac_g_x"])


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
        "jac_g": ca.Function("jac_g", [x, par], p._jac_g(x, par), names[0],
                             ["g", "jac_g_x"]),
        "hess_lag": ca.Function("hess_lag", [x, par, sigma, lam],
                                [full.get_function("nlp_hess_l")(x, par, sigma, lam)], names[1],
                                ["triu_hess"]),
    }  # fmt: skip
    return p._nlp, _options(p, "monotone"), derivatives


def build(p) -> None:
    n = p._n
    x = ca.SX.sym("x", 3 * n - 1 + JERKS_PER_PIECE[p.time_law] * (n - 1))
    v, a, h, j, je = split(p, x)  # each piece's jerk at its start, at its end (None: j)
    ds = np.diff(p.knots_m)
    rows, kinds = [], []

    def add(expr, kind):
        rows.append(ca.vec(expr))
        kinds.append((kind, expr.numel()))

    v0, a0, v1, a1 = v[:-1], a[:-1], v[1:], a[1:]
    advance, v_end, a_end, _ = _law_at(v0, a0, j, je, h, h)
    v_mid = _law_at(v0, a0, j, je, h, h / 2)[1]  # ṡ at each piece's middle time
    add((advance - ds) / ds, "eq_s")
    add(v_end - v1, "eq_v")
    add(a_end - a1, "eq_a")
    add(v_mid, "monotone")
    qd, qdd, _ = rates(p, v, a, None, p._right)
    lim = p.limits
    add(_scaled(qd, lim.velocity), "velocity")
    add(_scaled(qdd, lim.acceleration), "acceleration")
    if p.mid_rows and not p.jerk_limits:
        # without jerk limits s̈ may swing inside a piece: the acceleration at the inside
        # points too (jerk off on glue_contour: failed, 1.29× after 8 refinement rounds, now
        # 2.8170 s; bench_cartesian's seam 1.8763 -> 1.8700 s, contour 2.6888 -> 2.6763 s)
        add(_scaled(_inside_rows(p, v0, a0, j, je, h, 1), lim.acceleration), "acceleration_mid")
    if p.jerk_limits:
        # piece k's jerk at its start knot (right side) and its end knot (left side)
        _, _, start = rates(p, v0, a0, j, sample_rows(p._right, slice(0, -1)))
        _, _, end = rates(p, v1, a1, j if je is None else je, sample_rows(p._left, slice(1, None)))
        add(_scaled(ca.vertcat(start, end), lim.jerk), "jerk")
        if p.mid_rows:
            add(_scaled(_inside_rows(p, v0, a0, j, je, h, 2), lim.jerk), "jerk_mid")
    tau = torque_rows(p, v, a, qd).T  # dof × n
    if p.torque_limits:
        add(_scaled(tau.T, lim.torque), "torque")
    if p.tool_speed_m_s is not None:
        speed = np.linalg.norm(p.joints.path.derivative(p.knots_m, 1), axis=1)
        add(v * ca.DM(speed / p.tool_speed_m_s), "tool_speed")
        if p.mid_rows:
            middle = 0.5 * (p.knots_m[:-1] + p.knots_m[1:])
            mid_speed = np.linalg.norm(p.joints.path.derivative(middle, 1), axis=1)
            add(v_mid * ca.DM(mid_speed / p.tool_speed_m_s), "tool_speed_mid")
    total = ca.sum1(h)
    add(total, "total_time")
    energy = _energy(p, v, a, j, je, h, qd, tau)
    par = ca.SX.sym("p", 3)  # w, T_ref, E_ref
    f = par[0] * total / par[1] + (1 - par[0]) * energy / par[2]
    g = ca.vertcat(*rows)
    p._kinds = kinds
    p._eval = ca.Function("path_eval", [x], [total, energy])
    p._nlp = {"x": x, "f": f, "g": g, "p": par}
    p._jac_g = _jacobian(x, par, rows)
    p._solvers = {}
    p._solver = solver(p, "monotone")
    jerks = JERKS_PER_PIECE[p.time_law] * (n - 1)
    lbx = np.concatenate([np.zeros(n), np.full(n, -np.inf), np.full(n - 1, 1e-7),
                          np.full(jerks, -np.inf)])  # fmt: skip
    ubx = np.concatenate([np.full(2 * n, np.inf), np.full(n - 1, _MAX_PIECE_S),
                          np.full(jerks, np.inf)])  # fmt: skip
    if not p.jerk_limits:  # keep the NLP scaled: |s⃛| ≤ factor × what the jerk limits allow at rest
        j_rest = np.min(p.limits.jerk / np.maximum(np.abs(p._right.dq_rad_m), 1e-12), axis=1)
        j_cap = JERK_OFF_FACTOR * np.minimum(j_rest[:-1], j_rest[1:])  # per piece, both ends
        j_cap = np.tile(j_cap, JERKS_PER_PIECE[p.time_law])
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
        else:  # the rows are vec(m × columns): column (joint) by column
            factor = _mid_factor(tighten, kind)
            blocks = size // factor.size  # the middle jerk rows: one block per inside point
            f = np.tile(factor, (blocks, 1)).ravel(order="F")
            hi.append(f)
            lo.append(np.full(size, -np.inf) if kind.startswith("tool_speed") else -f)
    return np.concatenate(lo), np.concatenate(hi)


#: The middle rows and the rows whose tightening they share (per piece: the tighter one of
#: its two knots' rows, or of its start and end jerk rows).
MID_ROWS = {"jerk_mid": "jerk", "tool_speed_mid": "tool_speed",
            "acceleration_mid": "acceleration"}  # fmt: skip


def _mid_factor(tighten: dict, kind: str) -> np.ndarray:
    """The tightening factors of a limit's rows; a middle row's: its piece's (MID_ROWS)."""
    if kind not in MID_ROWS:
        return tighten[kind]
    factor = tighten[MID_ROWS[kind]]
    half = factor.shape[0] // 2 if kind == "jerk_mid" else factor.shape[0] - 1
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
    jerk = np.diff(a) / h  # constant on each piece: the same at its start and its end
    return np.concatenate([v, a, h, *[jerk] * JERKS_PER_PIECE[p.time_law]])


def slowed(p, x, k: float) -> np.ndarray:
    """The decision variables of the law of ``x`` at a k times slower clock, s(t/k): ṡ/k,
    s̈/k², piece durations × k, jerks / k³."""
    v, a, h, j, je = split(p, x)
    return np.concatenate([v / k, a / k**2, h * k, j / k**3, *([] if je is None else [je / k**3])])
