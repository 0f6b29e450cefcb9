"""Cost of the independent verification of a solution, before vs after (issue 13, item 1).

Run:  PYTHONPATH=. python benchmarks/bench_verify.py [--before REV ...] [--repeats 7] [--points 5]

Each previous version is checked out from git (``--before``; default ``2be4e7b``, main
before the single pass, where ``energy_metrics`` and ``energy_values`` each did their own
dense grid, roots and quadrature; earlier: ``062210c``, main before issue 13) into a
temporary worktree and imported as its own package (``kinematics_before_0``, …: its
``energy.py``, ``energy_models.py`` *and* ``dynamics.py``), for timing only; the
worktrees are removed at the end. Three cases:

* ``pick_and_place`` (GSK RB08A3, no Coulomb friction), the weighted solution at w = 0.5;
* the task ``puma560_pick_and_place`` (Coulomb friction), w = 0.5;
* a Puma 560 cycle through 6 seeded random waypoints, Coulomb + viscous friction on (many
  velocity reversals), w = 0.5.

For each case and previous version it prints before | after | after/before, best of
``--repeats`` interleaved runs (all versions in turn):

* ``energy_metrics`` + ``energy_values`` of the solution's trajectory (before: the two
  calls; after: ``energy_metrics_and_values``, one pass);
* the work of ``optim._verify.verified`` (before: and ``_with_energy_values``)
  through the public API: exact extrema of q, q̇, q̈, q⃛ (``peak_abs``,
  ``value_range``), the energy metrics with the torque limits, the exact value of
  every energy model, and ``problem.evaluate`` (the NLP's own T and E);
* the warm solve per point (IPOPT + verification; ``solve(w)`` starts from the nearer
  single-objective optimum, so every run does the same iterations) over ``--points``
  weights, median, with ``optim._verify.energy_metrics_and_values`` swapped for the
  previous two functions;

and the largest relative difference of every result (E, W, peak torques and ratios,
refined peaks, every energy model; the durations, energies, work, torque ratios and
energy values of the warm solves) between the versions. The machine load (``uptime``)
is printed before and after.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import contextlib  # noqa: E402
import importlib.util  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
from _common import checkout, uptime  # noqa: E402

import kinematics  # noqa: E402
import optim._verify  # noqa: E402
from kinematics.energy_models import energy_metrics_and_values  # noqa: E402
from optim import TimeEnergyProblem  # noqa: E402
from studies._cli import int_at_least, make_parser  # noqa: E402
from studies.tasks import load_task  # noqa: E402

#: main before the single pass of energy_metrics and energy_values
BEFORE = ("2be4e7b",)


@contextlib.contextmanager
def previous_kinematics(revs):
    """Import ``kinematics`` of each git revision as ``kinematics_before_<i>``; yield them."""
    with contextlib.ExitStack() as stack:
        modules = []
        for i, rev in enumerate(revs):
            tree = stack.enter_context(checkout(rev))
            name = f"kinematics_before_{i}"
            root = tree / "kinematics"
            spec = importlib.util.spec_from_file_location(
                name, root / "__init__.py", submodule_search_locations=[str(root)]
            )
            module = importlib.util.module_from_spec(spec)
            sys.modules[name] = module
            stack.callback(sys.modules.pop, name, None)
            spec.loader.exec_module(module)
            modules.append(module)
        yield modules


def puma_problem() -> TimeEnergyProblem:
    robot = kinematics.load_robot("puma560")
    lo, hi = robot.limits.position.T
    rng = np.random.default_rng(3)
    waypoints = (lo + hi) / 2 + 0.5 * (hi - lo) / 2 * rng.uniform(-1.0, 1.0, (6, 6))
    return TimeEnergyProblem(robot, waypoints, friction=True)


def separate_calls(module):
    """``energy_metrics_and_values`` of a previous version: its two functions in turn."""

    def both(trajectory, robot, *, friction=True, torque_limits_Nm=None):
        metrics = module.energy.energy_metrics(
            trajectory, robot, friction=friction, torque_limits_Nm=torque_limits_Nm
        )
        return metrics, module.energy_models.energy_values(trajectory, robot, friction=friction)

    return both


def verification(problem, x, energy_fn) -> None:
    """What ``_verified`` computes for one solution (before: with ``_with_energy_values``)."""
    trajectory = problem.trajectory(x)
    for order in (1, 2, 3):
        trajectory.peak_abs(order)
    trajectory.value_range(0)
    energy_fn(trajectory, problem.robot, friction=problem.friction,
              torque_limits_Nm=problem.limits.torque)  # fmt: skip
    problem.evaluate(x)


def best_of(repeats: int, *fns) -> list[float]:
    """Best wall time (s) of each function, over ``repeats`` interleaved runs."""
    best = [np.inf] * len(fns)
    for _ in range(repeats):
        for i, fn in enumerate(fns):
            start = time.perf_counter()
            fn()
            best[i] = min(best[i], time.perf_counter() - start)
    return best


def rel(a, b) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    both_nan = np.isnan(a) & np.isnan(b)
    scale = np.where(np.abs(a) > 0, np.abs(a), 1.0)
    return float(np.max(np.where(both_nan, 0.0, np.abs(a - b) / scale), initial=0.0))


def metrics_difference(old_pair, new_pair) -> float:
    (old, old_values), (new, new_values) = old_pair, new_pair
    a, b = old_values.to_dict(), new_values.to_dict()
    if set(a) != set(b):
        return np.inf
    diffs = [rel(a[k], b[k]) for k in a] + [
        rel(getattr(old, f), getattr(new, f))
        for f in ("torque_squared_N2m2s", "mechanical_work_J", "peak_torque_Nm",
                  "peak_torque_ratio", "duration_s")
    ]  # fmt: skip
    po, pn = old.torque_peaks, new.torque_peaks
    if not np.array_equal(po.joint, pn.joint):
        return np.inf
    return max([*diffs, rel(po.abs_torque_Nm, pn.abs_torque_Nm)])


@contextlib.contextmanager
def optimiser_energy_pass(fn):
    """Let ``optim._verify.verified`` call ``fn`` instead of the single pass."""
    name = "energy_metrics_and_values"
    if getattr(optim._verify, name, None) is not energy_metrics_and_values:
        raise RuntimeError(f"optim._verify no longer calls kinematics.{name}")
    setattr(optim._verify, name, fn)
    try:
        yield
    finally:
        setattr(optim._verify, name, energy_metrics_and_values)


def bench_case(name, problem, olds, repeats, points) -> list[dict]:
    """One row per previous version (``olds``: its metrics-and-values functions)."""
    print(f"{name}: solving w = 0.5 ...", flush=True)
    solution = problem.solve(0.5)
    if not solution.success:
        raise RuntimeError(f"{name}: the w = 0.5 solve failed: {solution.message}")
    x, trajectory, robot = solution.durations_s, solution.trajectory, problem.robot
    new_result = energy_metrics_and_values(trajectory, robot)
    diff = [metrics_difference(old(trajectory, robot), new_result) for old in olds]
    versions = [*olds, energy_metrics_and_values]

    print(f"{name}: timing the energy pass and the verification ({repeats} runs) ...",
          flush=True)  # fmt: skip
    em = best_of(repeats, *(lambda f=f: f(trajectory, robot) for f in versions))
    ver = best_of(repeats, *(lambda f=f: verification(problem, x, f) for f in versions))

    print(f"{name}: warm solves at {points} weights, each version ...", flush=True)
    problem.single_objective_optima()
    solve_s: list[list[float]] = [[] for _ in versions]
    fields = ("durations_s", "energy_N2m2s", "mechanical_work_J", "peak_torque_ratio")

    def values(solution):
        return np.array([solution.energy_values[k] for k in sorted(solution.energy_values)])

    for w in np.linspace(0.9, 0.1, points):
        solutions = []
        for fn in olds:
            with optimiser_energy_pass(fn):
                solutions.append(problem.solve(w))
        solutions.append(problem.solve(w))
        new = solutions[-1]
        for i, old in enumerate(solutions):
            solve_s[i].append(old.solve_time_s)
            if old.success != new.success or old.iterations != new.iterations:
                raise RuntimeError(f"{name} w={w}: runs differ ({old.status}, {new.status})")
            if i < len(olds):
                diff[i] = max(diff[i], *(rel(getattr(old, f), getattr(new, f)) for f in fields),
                              rel(values(old), values(new)))  # fmt: skip
    solve = [float(np.median(v)) for v in solve_s]
    return [
        {"case": name, "em": (em[i], em[-1]), "ver": (ver[i], ver[-1]),
         "solve": (solve[i], solve[-1]), "diff": diff[i]}
        for i in range(len(olds))
    ]  # fmt: skip


def main(argv: list[str] | None = None) -> None:
    parser = make_parser("python benchmarks/bench_verify.py", __doc__)
    parser.add_argument("--before", nargs="+", default=list(BEFORE),
                        help="git revisions of the previous versions")  # fmt: skip
    parser.add_argument("--repeats", type=int_at_least(1), default=7, help="timed runs each")
    parser.add_argument("--points", type=int_at_least(1), default=5, help="warm-solve weights")
    args = parser.parse_args(argv)
    start = time.perf_counter()
    load = uptime()
    print(f"load before: {load}", flush=True)
    with previous_kinematics(args.before) as befores:
        olds = [separate_calls(module) for module in befores]
        print("building pick_and_place and the Puma 560 problem ...", flush=True)
        cases = [("pick_and_place (RB08A3)", load_task("pick_and_place").problem()),
                 ("puma560_pick_and_place", load_task("puma560_pick_and_place").problem()),
                 ("Puma 560, friction", puma_problem())]  # fmt: skip
        rows = [row for name, problem in cases
                for row in bench_case(name, problem, olds, args.repeats, args.points)]  # fmt: skip
    load_after = uptime()

    print("\nbefore = the revision's kinematics (energy, energy_models, dynamics), "
          "after = this tree")  # fmt: skip
    print("| case | before | energy metrics + values ms before / after (×) "
          "| verification ms before / after (×) | warm solve per point s before / after (×) "
          "| max rel. difference |")  # fmt: skip
    print("|---|---|---|---|---|---|")
    revs = args.before * len(cases)
    for rev, r in zip(revs, rows, strict=True):
        cells = [f"{1e3 * r[k][0]:.1f} / {1e3 * r[k][1]:.1f} ({r[k][1] / r[k][0]:.2f})"
                 for k in ("em", "ver")]  # fmt: skip
        s = r["solve"]
        cells.append(f"{s[0]:.3f} / {s[1]:.3f} ({s[1] / s[0]:.2f})")
        print(f"| {r['case']} | {rev} | " + " | ".join(cells) + f" | {r['diff']:.1e} |")
    print(f"\nload before: {load}\nload after:  {load_after}")
    print(f"benchmark took {time.perf_counter() - start:.0f} s")


if __name__ == "__main__":
    main()
