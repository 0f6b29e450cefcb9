"""Fatrop against IPOPT on the same NLP, and where a warm solve's time goes.

Run: ``PYTHONPATH=. python benchmarks/bench_fatrop.py [--task pick_and_place] [--caps 5]
[--options] [--screen [--margin 0.3]]``

1. **Profile of a warm ε solve** (``solve_min_energy`` at ``--caps`` caps evenly inside
   (T_min, T(E_min)), each warm from the minimum-time optimum, as the fronts do): the
   wall time of the call split into IPOPT (the solver calls, torque rounds included),
   the independent check (:func:`optim._verify.verified`: the exact limit ratios and
   the dense torque/energy pass) and the rest, with the solver calls per solve and
   IPOPT iterations.
2. **Fatrop** (``casadi.nlpsol(..., "fatrop", ...)``, ``structure_detection="auto"``,
   ``equality`` from the rows' bounds) on the very NLP IPOPT solves (the lifted and the
   dense formulation), put in place of ``problem._solver`` so the same caps, warm starts,
   torque rounds and checks apply; the same optimum (energy to 1e-6 relative) and the
   time per solve against IPOPT's in the same run. Where CasADi cannot make the Fatrop
   solver the error (the stage structure it detected) is printed instead.
3. **IPOPT's options for warm solves** (``--options``, lifted formulation): each variant
   of :data:`OPTION_VARIANTS` is made as a second solver of the same problem
   (``problem._nlp.make_solver(extra)``) and put in place of ``problem._solver``, so the
   anchors, caps and checks are the same; per variant the wall and CPU seconds per warm
   solve, IPOPT iterations, and the largest relative energy difference to the default
   options at the same caps (the same optimum means ≤ 1e-9). Variants are solved in
   turn, twice, so load drifts hit all of them.
4. **Row screening** (``--screen``, the prototype of :mod:`optim._screen`, which the
   problem now uses for its warm front solves; ``benchmarks/bench_screen.py`` measures
   that against the unscreened solves): each IPOPT
   call of the warm ε solves above is repeated on the NLP reduced to the rows within
   ``--margin`` (fraction of the row's range) of a bound at the warm start, the
   equalities kept (the lifted family's pieces still give every row's derivatives, and
   the reduced Jacobian and Hessian take the rows from them); the full rows are then
   evaluated at the result, the violated ones added and the reduced NLP re-solved from
   that result, until none is violated. Per call: rows kept, rounds, iterations, and the
   objective's relative difference to the full solve from the same start.
"""

from __future__ import annotations

import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import casadi as ca
import numpy as np
from _common import uptime

import optim._solve
from studies._cli import make_parser, task_spec
from studies._common import build_problem
from studies.tasks import load_task


class _Timed:
    """A callable with the wall time and the number of its calls summed."""

    def __init__(self, fn):
        self.fn, self.seconds, self.calls, self.clocks = fn, 0.0, 0, {}

    def __call__(self, *args, **kwargs):
        start = time.perf_counter()
        try:
            return self.fn(*args, **kwargs)
        finally:
            self.seconds += time.perf_counter() - start
            self.calls += 1
            stats = getattr(self.fn, "stats", None)
            for key, value in (stats() if callable(stats) else {}).items():
                if key.startswith("t_wall_"):
                    self.clocks[key[7:]] = self.clocks.get(key[7:], 0.0) + float(value)

    def __getattr__(self, name):
        return getattr(self.fn, name)


def _nlp_of(problem) -> dict:
    """The NLP dict (x, p, f, g) the problem's IPOPT solver was made from."""
    make = problem._nlp.make_solver
    cells = {
        name: cell.cell_contents
        for name, cell in zip(make.__code__.co_freevars, make.__closure__, strict=True)
    }
    return cells["nlp"]


def _warm_solves(problem, caps, anchor):
    """[(wall s, Solution)] of warm ε solves, and the (IPOPT, check) seconds and calls."""
    solver, check = _Timed(problem.__dict__["_solver"]), _Timed(optim._solve.verified)
    problem.__dict__["_solver"], optim._solve.verified = solver, check
    try:
        runs = []
        for cap in caps:
            start = time.perf_counter()
            solution = problem.solve_min_energy(cap, warm_start=anchor)
            runs.append((time.perf_counter() - start, solution))
    finally:
        problem.__dict__["_solver"], optim._solve.verified = solver.fn, check.fn
    return runs, solver, check


def profile(problem, caps, anchor) -> None:
    runs, solver, check = _warm_solves(problem, caps, anchor)
    n, wall = len(runs), sum(w for w, _ in runs)
    print("| part of a warm ε solve | s per solve | share |")
    print("|---|---:|---:|")
    inside = {k: v for k, v in solver.clocks.items() if k.startswith("nlp_")}
    ipopt_own = solver.seconds - sum(inside.values())
    parts = [(f"  IPOPT: CasADi {k[4:]} evaluations", v) for k, v in sorted(inside.items())]
    parts.append(("  IPOPT: its own work (linear solves, steps, interface)", ipopt_own))
    for label, seconds in (("IPOPT (solver calls)", solver.seconds), *parts,
                           ("independent check (_verify.verified)", check.seconds),
                           ("rest (setup, Solution)", wall - solver.seconds - check.seconds),
                           ("total", wall)):  # fmt: skip
        print(f"| {label} | {seconds / n:.4f} | {seconds / wall:.0%} |")
    iterations = np.mean([s.iterations for _, s in runs])
    print(f"\n{solver.calls / n:.1f} solver calls (torque rounds) and {iterations:.1f} IPOPT "
          f"iterations per solve; {solver.seconds / n / max(iterations, 1) * 1e3:.1f} ms "
          "per iteration\n")  # fmt: skip


def fatrop_against_ipopt(problem, caps, anchor, label: str) -> None:
    lbg, ubg = problem.blocks.bounds()
    options = {"structure_detection": "auto", "equality": [bool(v) for v in lbg == ubg],
               "print_time": False, "fatrop.print_level": 0}  # fmt: skip
    try:
        start = time.perf_counter()
        fatrop = ca.nlpsol("fatrop", "fatrop", _nlp_of(problem), options)
        build = time.perf_counter() - start
    except RuntimeError as exc:
        lines = [line for line in str(exc).splitlines() if "Structure is" in line
                 or "Assertion" in line]  # fmt: skip
        print(f"| {label} | Fatrop not made: {' '.join(lines)[:400]} | | | |")
        return
    ipopt_runs, _, _ = _warm_solves(problem, caps, anchor)
    ipopt = problem.__dict__["_solver"]
    problem.__dict__["_solver"] = fatrop
    try:
        fatrop_runs, _, _ = _warm_solves(problem, caps, anchor)
    finally:
        problem.__dict__["_solver"] = ipopt
    same = all(f.success and abs(f.energy_N2m2s / i.energy_N2m2s - 1) < 1e-6
               for (_, i), (_, f) in zip(ipopt_runs, fatrop_runs, strict=True))  # fmt: skip
    mean = [np.mean([w for w, _ in runs]) for runs in (ipopt_runs, fatrop_runs)]
    print(
        f"| {label} | built in {build:.2f} s | {mean[0]:.4f} | {mean[1]:.4f} "
        f"| {'yes' if same else 'no'} |"
    )


#: IPOPT options tried for warm solves (over the problem's own, optim.options)
OPTION_VARIANTS = {
    "default (optim.options)": {},
    "mu_init 1e-6": {"ipopt.mu_init": 1e-6},
    "mu_init 1e-6, monotone μ": {"ipopt.mu_init": 1e-6, "ipopt.mu_strategy": "monotone"},
    "mu_init 1e-6, Mehrotra": {"ipopt.mu_init": 1e-6, "ipopt.mehrotra_algorithm": "yes"},
    "warm-start pushes 1e-9": {f"ipopt.warm_start_{name}": 1e-9 for name in (
        "bound_push", "mult_bound_push", "slack_bound_push", "bound_frac",
        "slack_bound_frac")},
    "no NLP scaling": {"ipopt.nlp_scaling_method": "none"},
    "limited-memory Hessian": {"ipopt.hessian_approximation": "limited-memory"},
    "linear solver SPRAL": {"ipopt.linear_solver": "spral"},
    "MUMPS without scaling": {"ipopt.mumps_permuting_scaling": 0, "ipopt.mumps_scaling": 0},
}  # fmt: skip


def ipopt_options(problem, caps, anchor, rounds: int = 2) -> None:
    """The table of section 3 (see the module)."""
    default = problem.__dict__["_solver"]
    solvers = {label: default if not extra else problem._nlp.make_solver(extra)
               for label, extra in OPTION_VARIANTS.items()}  # fmt: skip
    seconds = {label: [] for label in solvers}
    results = {}
    try:
        for _ in range(rounds):
            for label, solver in solvers.items():
                problem.__dict__["_solver"] = solver
                wall, cpu = time.perf_counter(), time.process_time()
                runs, _, _ = _warm_solves(problem, caps, anchor)
                seconds[label].append(((time.perf_counter() - wall) / len(caps),
                                       (time.process_time() - cpu) / len(caps)))  # fmt: skip
                results[label] = [solution for _, solution in runs]
    finally:
        problem.__dict__["_solver"] = default
    base = np.array([s.energy_N2m2s for s in results["default (optim.options)"]])
    print("| IPOPT options | s/solve (best round) | CPU s/solve | iterations | max rel ΔE "
          "| failed |")  # fmt: skip
    print("|---|---:|---:|---:|---:|---:|")
    for label, solutions in results.items():
        energy = np.array([s.energy_N2m2s for s in solutions])
        wall, cpu = min(seconds[label])
        print(f"| {label} | {wall:.4f} | {cpu:.4f} "
              f"| {np.mean([s.iterations for s in solutions]):.1f} "
              f"| {np.nanmax(np.abs(energy / base - 1)):.1e} "
              f"| {sum(not s.success for s in solutions)} |", flush=True)  # fmt: skip


def _lifted_parts(problem) -> tuple[dict, dict, dict]:
    """(NLP dict, its options, IPOPT's derivative functions) of the lifted 5-3-5 NLP."""
    return problem._nlp.parts()


def _reduced_solver(parts, rows: np.ndarray):
    """IPOPT on the lifted NLP with only ``rows`` of g, its derivatives taken from the
    full ones (``jac_g`` rows, ``hess_lag`` with the multipliers scattered back)."""
    nlp, options, full = parts
    keep, m = rows.tolist(), nlp["g"].shape[0]
    x, p = ca.MX.sym("x", nlp["x"].shape[0]), ca.MX.sym("p", nlp["p"].shape[0])
    g, jac = full["jac_g"](x, p)
    pick = ca.DM(ca.Sparsity.triplet(len(keep), m, list(range(len(keep))), keep), 1.0)
    sigma, lam = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", len(keep))
    derivatives = {
        "grad_f": full["grad_f"],
        "jac_g": ca.Function("jac_g", [x, p], [g[keep], jac[keep, :]], ["x", "p"],
                             ["g", "jac_g_x"]),
        "hess_lag": ca.Function("hess_lag", [x, p, sigma, lam],
                                [full["hess_lag"](x, p, sigma, ca.mtimes(pick.T, lam))],
                                ["x", "p", "lam_f", "lam_g"], ["triu_hess"]),
    }  # fmt: skip
    reduced = {"x": nlp["x"], "p": nlp["p"], "f": nlp["f"], "g": nlp["g"][keep]}
    return ca.nlpsol("reduced", "ipopt", reduced, {**options, **derivatives})


def _screened(parts, call: dict, g_of, margin: float):
    """(result, rows kept, rounds, iterations) of one IPOPT call on screened rows."""
    lbg, ubg = (np.asarray(call[k], dtype=float) for k in ("lbg", "ubg"))
    g0 = np.asarray(g_of(call["x0"], call["p"])).ravel()
    span = np.where(np.isfinite(ubg - lbg) & (ubg > lbg), ubg - lbg, 1.0)
    slack = np.minimum(np.where(np.isfinite(lbg), g0 - lbg, np.inf),
                       np.where(np.isfinite(ubg), ubg - g0, np.inf)) / span  # fmt: skip
    rows = np.flatnonzero((lbg == ubg) | (slack < margin))
    start = {"x0": call["x0"], "lam_x0": call["lam_x0"],
             "lam_g0": np.asarray(call["lam_g0"], dtype=float).ravel()}  # fmt: skip
    rounds = iterations = 0
    while True:
        rounds += 1
        solver = _reduced_solver(parts, rows)
        result = solver(p=call["p"], lbx=call["lbx"], ubx=call["ubx"], lbg=lbg[rows],
                        ubg=ubg[rows], x0=start["x0"], lam_x0=start["lam_x0"],
                        lam_g0=start["lam_g0"][rows])  # fmt: skip
        iterations += int(solver.stats()["iter_count"])
        g = np.asarray(g_of(result["x"], call["p"])).ravel()
        slack_tol = 1e-8 * np.maximum(1.0, np.abs(ubg))
        new = np.setdiff1d(np.flatnonzero((g > ubg + slack_tol) | (g < lbg - slack_tol)), rows)
        if new.size == 0 or rounds == 6:
            return result, rows.size, rounds, iterations
        lam_g = np.zeros(lbg.size)
        lam_g[rows] = np.asarray(result["lam_g"]).ravel()
        start = {"x0": result["x"], "lam_x0": result["lam_x"], "lam_g0": lam_g}
        rows = np.union1d(rows, new)


def screening(problem, caps, anchor, margin: float) -> None:
    """The table of section 4 (see the module)."""
    full, calls = problem.__dict__["_solver"], []

    def spy(**kwargs):
        calls.append(kwargs)
        return full(**kwargs)

    spying = type("Spy", (), {"__call__": staticmethod(spy), "stats": staticmethod(full.stats)})
    problem.__dict__["_solver"] = spying()
    try:
        for cap in caps:
            problem.solve_min_energy(cap, warm_start=anchor)
    finally:
        problem.__dict__["_solver"] = full
    parts = _lifted_parts(problem)  # made once, like the problem's own solver
    nlp = parts[0]
    g_of = ca.Function("g", [nlp["x"], nlp["p"]], [nlp["g"]])
    print(f"| call | rows kept of {nlp['g'].shape[0]} | rounds | iterations screened / full "
          "| rel Δ objective |")  # fmt: skip
    print("|---:|---:|---:|---:|---:|")
    clocks = {"full": [0.0, 0.0], "screened": [0.0, 0.0]}
    for i, call in enumerate(calls):
        args = {k: call[k] for k in ("p", "lbx", "ubx", "lbg", "ubg", "x0", "lam_x0", "lam_g0")}
        wall, cpu = time.perf_counter(), time.process_time()
        reference = full(**args)
        full_iterations = int(full.stats()["iter_count"])
        clocks["full"][0] += time.perf_counter() - wall
        clocks["full"][1] += time.process_time() - cpu
        wall, cpu = time.perf_counter(), time.process_time()
        result, kept, rounds, iterations = _screened(parts, args, g_of, margin)
        clocks["screened"][0] += time.perf_counter() - wall
        clocks["screened"][1] += time.process_time() - cpu
        change = abs(float(result["f"]) / float(reference["f"]) - 1.0)
        print(f"| {i} | {kept} | {rounds} | {iterations} / {full_iterations} | {change:.1e} |")
    for label, (wall, cpu) in clocks.items():
        print(f"\n{label}: {wall / len(calls):.4f} s wall, {cpu / len(calls):.4f} s CPU per "
              "IPOPT call (screened: the reduced solvers' making included)")  # fmt: skip


def main(argv: list[str] | None = None) -> None:
    parser = make_parser("python benchmarks/bench_fatrop.py", __doc__)
    parser.add_argument("--task", type=task_spec, default="pick_and_place", help="task")
    parser.add_argument("--caps", type=int, default=5, help="warm ε solves per measurement")
    parser.add_argument("--options", action="store_true",
                        help="only section 3: IPOPT option variants for warm solves")  # fmt: skip
    parser.add_argument("--screen", action="store_true",
                        help="only section 4: the row-screening prototype")  # fmt: skip
    parser.add_argument("--margin", type=float, default=0.3,
                        help="--screen: keep rows within this fraction of a bound")  # fmt: skip
    args = parser.parse_args(argv)
    print(f"<!-- {uptime()} -->")
    task = load_task(args.task)
    if args.options or args.screen:
        problem = build_problem(task)
        fastest, cheapest = problem.single_objective_optima()
        span = cheapest.total_time_s - fastest.total_time_s
        caps = fastest.total_time_s + span * (np.arange(args.caps) + 0.5) / args.caps
        if args.options:
            print(f"\n### {task.name}: IPOPT options for a warm ε solve\n")
            ipopt_options(problem, caps, fastest)
        if args.screen:
            print(f"\n### {task.name}: row screening, margin {args.margin}\n")
            screening(problem, caps, fastest, args.margin)
        print(f"\n<!-- {uptime()} -->")
        return
    for formulation in ("lifted", "dense"):
        problem = build_problem(task, formulation=formulation)
        fastest, cheapest = problem.single_objective_optima()
        span = cheapest.total_time_s - fastest.total_time_s
        caps = fastest.total_time_s + span * (np.arange(args.caps) + 0.5) / args.caps
        print(f"\n### {task.name}, {formulation} formulation: a warm ε solve\n")
        profile(problem, caps, fastest)
        print("| NLP | Fatrop | IPOPT s/solve | Fatrop s/solve | same optimum |")
        print("|---|---|---:|---:|---|")
        fatrop_against_ipopt(problem, caps, fastest, f"{task.name}, {formulation}")
    print(f"\n<!-- {uptime()} -->")


if __name__ == "__main__":
    main()
