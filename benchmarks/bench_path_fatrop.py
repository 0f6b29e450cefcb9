"""Fatrop against IPOPT on PathProblem's s-grid NLP, ordered stage by stage.

Run: ``python benchmarks/bench_path_fatrop.py [--task weld_seam] [--weight 1.0]``.

The NLP of :mod:`optim._path_nlp` (the minimum time, ``--weight`` 1, or a weighted sum,
no row tightened: the first round of a cold solve) written as an optimal control
problem for Fatrop (Vanroye et al. 2023): stage k's state :math:`x_k = (\\dot s_k,
\\ddot s_k, T_k)` (T the time so far, so the total time is a state and not a row over
all pieces), its control :math:`u_k = (h_k, \\dddot s_k)`, variables ordered
:math:`x_0, u_0, x_1, …, x_N`, constraints :math:`[\\text{gap}_0, \\text{rows}_0,
\\text{gap}_1, …]` with the gap :math:`x_{k+1} = f(x_k, u_k)` (the cubic's ṡ, s̈ and
T + h) and each stage's rows in :math:`(x_k, u_k)` only: the s equation, the monotone
row, the knot's velocity, acceleration, torque and tool-speed rows, the piece's jerk at
its start and (through f) at its end. The same rows as IPOPT's NLP, so the same optimum;
the script solves both from the same guess (``--warm``: from IPOPT's minimum-time
optimum, primal only) and prints T, iterations, wall time.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import casadi as ca
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import kinematics
import planning
from kinematics.dynamics import friction_casadi
from optim import PathProblem
from optim.options import DEFAULT_IPOPT_OPTIONS
from studies.cartesian import TASKS, load_cartesian_task


def stagewise(problem: PathProblem, weight: float):
    """(nlp dict, lbx, ubx, lbg, ubg, equality flags, pack(x_ipopt) -> x_stagewise)."""
    n, lim = problem.knots_m.size, problem.limits
    ds = np.diff(problem.knots_m)
    r, left = problem._right, problem._left
    xs = [ca.SX.sym(f"x{k}", 3) for k in range(n)]
    us = [ca.SX.sym(f"u{k}", 2) for k in range(n - 1)]
    zero = np.zeros_like(r.q_rad)  # τ = m s̈ + c ṡ² + g + friction, as optim._path_nlp
    g0 = problem.robot.rne(r.q_rad, zero, zero, friction=False)
    m0 = problem.robot.rne(r.q_rad, zero, r.dq_rad_m, friction=False) - g0
    c0 = problem.robot.rne(r.q_rad, r.dq_rad_m, r.d2q_rad_m2, friction=False) - g0
    friction = friction_casadi(problem.robot) if problem.options.friction else None
    rows_g, lbg, ubg, equality, cost = [], [], [], [], 0
    speed = None
    if problem.tool_speed_m_s is not None:
        speed = np.linalg.norm(problem.joints.path.derivative(problem.knots_m, 1), axis=1)

    def at_knot(k, vv, aa):
        qd = ca.DM(r.dq_rad_m[k]) * vv
        qdd = ca.DM(r.d2q_rad_m2[k]) * vv**2 + ca.DM(r.dq_rad_m[k]) * aa
        tau = ca.DM(m0[k]) * aa + ca.DM(c0[k]) * vv**2 + ca.DM(g0[k])
        if friction is not None:
            tau = tau + friction(qd)
        e = problem.energy_objective.function(ca.DM(r.q_rad[k]), qd, tau)
        return qd, qdd, tau, e

    def add(expr, lo, hi, eq=False):
        rows_g.append(expr)
        m = expr.numel()
        lbg.append(np.broadcast_to(lo, (m,)).astype(float))
        ubg.append(np.broadcast_to(hi, (m,)).astype(float))
        equality.extend([eq] * m)

    d1, d2, d3 = r.dq_rad_m, r.d2q_rad_m2, r.d3q_rad_m3
    l1, l2, l3 = left.dq_rad_m, left.d2q_rad_m2, left.d3q_rad_m3
    for k in range(n):
        x = xs[k]
        if k < n - 1:
            h, j = us[k][0], us[k][1]
            nxt = ca.vertcat(x[0] + x[1] * h + j * h**2 / 2, x[1] + j * h, x[2] + h)
            add(xs[k + 1] - nxt, 0.0, 0.0, True)  # the gap
            add((x[0] * h + x[1] * h**2 / 2 + j * h**3 / 6 - ds[k]) / ds[k], 0.0, 0.0, True)
            add(x[0] + x[1] * h / 2 + j * h**2 / 8, 0.0, np.inf)
        qd, qdd, tau, e = at_knot(k, x[0], x[1])
        add(qd / lim.velocity, -1.0, 1.0)
        add(qdd / lim.acceleration, -1.0, 1.0)
        if problem.torque_limits:
            add(tau / lim.torque, -1.0, 1.0)
        if speed is not None:
            add(x[0] * speed[k] / problem.tool_speed_m_s, -np.inf, 1.0)
        if k < n - 1 and problem.jerk_limits:
            v0, a0 = x[0], x[1]
            v1, a1 = nxt[0], nxt[1]
            js = ca.DM(d3[k]) * v0**3 + 3 * ca.DM(d2[k]) * v0 * a0 + ca.DM(d1[k]) * j
            je = (ca.DM(l3[k + 1]) * v1**3 + 3 * ca.DM(l2[k + 1]) * v1 * a1
                  + ca.DM(l1[k + 1]) * j)  # fmt: skip
            add(ca.vertcat(js / lim.jerk, je / lim.jerk), -1.0, 1.0)
        if k < n - 1:
            _, _, _, e1 = at_knot(k + 1, nxt[0], nxt[1])
            cost = cost + h * (e + e1) / 2
    par = ca.SX.sym("p", 3)
    total = xs[-1][2]
    f = par[0] * total / par[1] + (1 - par[0]) * cost / par[2]
    w = []
    for k in range(n):
        w.append(xs[k])
        if k < n - 1:
            w.append(us[k])
    xvec = ca.vertcat(*w)
    lbx, ubx = [], []
    for k in range(n):
        rest = k in (0, n - 1)
        lbx += [0.0, 0.0 if rest else -np.inf, 0.0 if k == 0 else -np.inf]
        ubx += [0.0 if rest else np.inf, 0.0 if rest else np.inf, 0.0 if k == 0 else np.inf]
        if k < n - 1:
            lo, hi = problem._lbx[3 * n - 1 + k], problem._ubx[3 * n - 1 + k]
            lbx += [1e-7, lo]
            ubx += [100.0, hi]
    nlp = {"x": xvec, "f": f, "g": ca.vertcat(*[ca.vec(g) for g in rows_g]), "p": par}

    def pack(x):
        vv, aa, hh, jj = problem._split(np.asarray(x, float))
        tt = np.concatenate([[0.0], np.cumsum(hh)])
        out = []
        for k in range(n):
            out += [vv[k], aa[k], tt[k]]
            if k < n - 1:
                out += [hh[k], jj[k]]
        return np.array(out)

    return (nlp, np.array(lbx), np.array(ubx), np.concatenate(lbg), np.concatenate(ubg),
            equality, pack)  # fmt: skip


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(
        prog="python benchmarks/bench_path_fatrop.py",
        description=__doc__.splitlines()[0],
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    parser.add_argument("--task", default="weld_seam", help="study task file name")
    parser.add_argument("--weight", type=float, default=1.0, help="w of w·T + (1 − w)·E")
    parser.add_argument(
        "--warm",
        action="store_true",
        help="start every solver from IPOPT's minimum-time optimum (primal only)",
    )
    args = parser.parse_args(argv)
    task = load_cartesian_task(TASKS / f"{args.task}.toml")
    robot = kinematics.load_robot(task.robot)
    path = planning.smooth_corners(task.points_m, task.tolerance_m, task.rotations,
                                   shape="clothoid")  # fmt: skip
    q0 = robot.ik_nearest(path.pose(0.0)[0], robot.configurations["ready"])
    joints = planning.joint_path(robot, path, q0)
    problem = PathProblem(robot, joints, tool_speed_m_s=task.tool_speed_m_s,
                          grid_points=task.grid_points)  # fmt: skip
    problem._build()
    x0 = problem._initial_guess(1.0)
    e_ref = problem._energy_scale
    p = [args.weight, 1.0, e_ref]
    _, tighten = problem._start_point(None)
    lbg, ubg = problem._bounds(1e6, tighten)
    if args.warm:  # the minimum time first (not timed), then every solver from it
        first = problem._solver(x0=x0, p=[1.0, 1.0, 1.0], lbx=problem._lbx, ubx=problem._ubx,
                                lbg=lbg, ubg=ubg)  # fmt: skip
        x0 = np.asarray(first["x"]).ravel()
    start = time.perf_counter()
    res = problem._solver(x0=x0, p=p, lbx=problem._lbx, ubx=problem._ubx, lbg=lbg, ubg=ubg)
    wall = time.perf_counter() - start
    st = problem._solver.stats()
    t_ipopt = float(np.sum(problem._split(np.asarray(res["x"]).ravel())[2]))
    per = 1e3 * wall / max(st["iter_count"], 1)
    print(f"IPOPT : {st['return_status']}, T = {t_ipopt:.9f} s, f = {float(res['f']):.9g}, "
          f"{st['iter_count']} iterations, {wall:.2f} s ({per:.1f} ms/iteration)")  # fmt: skip
    nlp, lbx, ubx, lbg2, ubg2, equality, pack = stagewise(problem, args.weight)
    for name, opts in (
        ("IPOPT, stage-wise order", {**DEFAULT_IPOPT_OPTIONS, "ipopt.mu_strategy": "monotone",
                                     "ipopt.mu_init": 1e-3}),
        ("Fatrop (structure_detection auto)", {"structure_detection": "auto",
                                               "equality": equality, "expand": True,
                                               "fatrop.print_level": 0, "print_time": False,
                                               "fatrop.tol": 1e-9, "fatrop.max_iter": 500,
                                               "fatrop.mu_init": 1e-3}),
    ):  # fmt: skip
        plugin = "ipopt" if name.startswith("IPOPT") else "fatrop"
        try:
            start = time.perf_counter()
            solver = ca.nlpsol("s", plugin, nlp, opts)
            built = time.perf_counter() - start
            start = time.perf_counter()
            out = solver(x0=pack(x0), p=p, lbx=lbx, ubx=ubx, lbg=lbg2, ubg=ubg2)
            wall = time.perf_counter() - start
        except RuntimeError as exc:  # reported, the comparison goes on
            print(f"{name}: failed: {type(exc).__name__}: {str(exc).splitlines()[-1][:300]}")
            continue
        st = solver.stats()
        x = np.asarray(out["x"]).ravel()
        iters = st.get("iter_count", -1)
        status = st.get("return_status") if plugin == "ipopt" else f"success={st.get('success')}"
        print(f"{name}: {status}, T = {x[-1]:.9f} s, "
              f"f = {float(out['f']):.9g}, {iters} iterations, {wall:.2f} s "
              f"({1e3 * wall / max(iters, 1):.1f} ms/iteration), built {built:.2f} s")  # fmt: skip


if __name__ == "__main__":
    main()
