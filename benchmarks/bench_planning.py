"""S-curve planning speed vs Ruckig, and before/after a code change, in one run.

Run: ``python benchmarks/bench_planning.py [--quick] [--cases N] [--before REF]``.

For each code version (``--before REF``, default the last commit that solved the peak
speed by a 64-step bisection, checked out into a temporary ``git worktree``; and this
checkout) a worker process measures, on the same random feasible cases:

* profiles/s of ``planning.scurve_durations`` (vectorised over all cases);
* µs per ``planning.SCurve`` object (one object per case, over the first cases);
* profiles/s of Ruckig's 1-DoF position interface (target velocity, zero target
  acceleration) in the same process, hence the ratio ours / Ruckig;
* ``planning.blended_path`` through a random walk (``--waypoints``): build time, and
  ``position`` + ``sample`` at the 2 ms controller period.

The versions are measured alternately (``--rounds``) and the best of each kept, so a
change of machine load hits both. Durations of the two versions and of Ruckig are
compared. Wall times are what the shared machine gave; the CPU time of one ``SCurve``
(time.process_time, this process only) is less sensitive to other jobs. Progress goes
to stderr; the markdown table, the machine load (``uptime``)
before and after, and the wall time go to stdout. A full run took 33 s on 2 shared
cores (load 4), ``--quick`` 13 s.
"""

from __future__ import annotations

import argparse
import contextlib
import sys
import time

import numpy as np
from _common import ROOT, checkout, run_worker, uptime

# last commit whose planning/scurve.py bisected the peak speed (64 steps)
BEFORE = "bff5900"


def random_feasible_cases(n: int, seed: int = 0):
    """Half rest-to-rest, half with non-zero boundary speeds, all feasible without backing up.

    Feasibility is decided by the closed-form ``max_reachable_speed`` of the planning
    version given (the same in every version benchmarked).
    """
    from planning import max_reachable_speed

    rng = np.random.default_rng(seed)
    out = []
    while sum(len(c[0]) for c in out) < n:
        m = 2 * n
        L = 10 ** rng.uniform(-3, 0.5, m)
        vm = 10 ** rng.uniform(-1.5, 0.5, m)
        a = 10 ** rng.uniform(-1, 1, m)
        j = 10 ** rng.uniform(-0.5, 2, m)
        moving = rng.random(m) < 0.5
        v0 = rng.uniform(0, 1, m) * vm * moving
        v1 = rng.uniform(0, 1, m) * np.minimum(vm, max_reachable_speed(L, v0, vm, a, j)) * moving
        ok = v0 <= max_reachable_speed(L, v1, vm, a, j)
        out.append(tuple(x[ok] for x in (L, vm, a, j, v0, v1)))
    return tuple(np.concatenate([c[k] for c in out])[:n] for k in range(6))


def ruckig_durations(cases):
    import ruckig

    otg, inp, traj = ruckig.Ruckig(1), ruckig.InputParameter(1), ruckig.Trajectory(1)
    out = np.empty(len(cases[0]))
    for k, (L, vm, a, j, v0, v1) in enumerate(zip(*cases, strict=True)):
        inp.current_position, inp.current_velocity, inp.current_acceleration = [0.0], [v0], [0.0]
        inp.target_position, inp.target_velocity, inp.target_acceleration = [L], [v1], [0.0]
        inp.max_velocity, inp.max_acceleration, inp.max_jerk = [vm], [a], [j]
        otg.calculate(inp, traj)
        out[k] = traj.duration
    return out


def _best_time(fn, repeat):
    """Best wall time and best CPU time of this process (s) over ``repeat`` calls."""
    wall, cpu, result = np.inf, np.inf, None
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        result = fn()
        wall = min(wall, time.perf_counter() - t0)
        cpu = min(cpu, time.process_time() - c0)
    return wall, cpu, result


def _worker(cases: int, objects: int, repeat: int, waypoints: int):
    """Worker (:func:`_common.run_worker`): measure the planning package of its tree."""
    import planning
    from planning import SCurve, scurve_durations

    cases = random_feasible_cases(cases)
    n = len(cases[0])
    t_batch, _, ours = _best_time(lambda: scurve_durations(*cases), repeat)
    first = zip(*(c[:objects] for c in cases), strict=True)
    sub = [tuple(float(x) for x in c) for c in first]
    t_obj, cpu_obj, _ = _best_time(lambda: [SCurve(*c).duration for c in sub], repeat)
    out = {
        "planning": planning.__file__,
        "cases": n,
        "rest_to_rest": int(np.sum((cases[4] == 0) & (cases[5] == 0))),
        "batch_rate": n / t_batch,
        "object_us": 1e6 * t_obj / len(sub),
        "object_cpu_us": 1e6 * cpu_obj / len(sub),
    }
    try:
        t_rk, _, theirs = _best_time(lambda: ruckig_durations(cases), repeat)
    except ImportError:
        pass
    else:
        out["ruckig_rate"] = n / t_rk
        out["max_rel_vs_ruckig"] = float(np.max(np.abs(ours - theirs) / theirs))
    # blended Cartesian path through a seeded random walk: build, then 2 ms samples
    walk = np.cumsum(np.random.default_rng(1).uniform(-0.2, 0.2, (waypoints, 3)), axis=0)
    t_build, _, path = _best_time(lambda: planning.blended_path(walk, 0.05, 0.3, 0.5, 2.0), repeat)
    t = np.arange(0.0, path.duration, 0.002)
    t_eval, _, _ = _best_time(lambda: (path.position(t), path.sample(t)), repeat)
    out |= {"blend_build_ms": 1e3 * t_build, "blend_eval_ms": 1e3 * t_eval, "samples": t.size}
    yield out | {"durations": ours.tolist()}  # JSON floats round-trip exactly


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(
        prog="python benchmarks/bench_planning.py",
        description=__doc__.splitlines()[0],
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    parser.add_argument("--quick", action="store_true", help="2000 cases, 2 rounds")
    parser.add_argument("--cases", type=int, default=None, help="default 10000 (quick 2000)")
    parser.add_argument("--objects", type=int, default=None, help="SCurve objects timed")
    parser.add_argument("--rounds", type=int, default=None, help="alternations, default 3")
    parser.add_argument("--repeat", type=int, default=3, help="best of, within a worker")
    parser.add_argument("--waypoints", type=int, default=None, help="blended path, default 200")
    parser.add_argument("--before", default=BEFORE, help="git ref, or 'none' to skip")
    args = parser.parse_args(argv)
    args.cases = args.cases or (2000 if args.quick else 10_000)
    args.objects = args.objects or (300 if args.quick else 1000)
    args.rounds = args.rounds or (2 if args.quick else 3)
    args.waypoints = args.waypoints or (50 if args.quick else 200)

    t_start = time.perf_counter()
    load_before = uptime()

    def progress(msg):
        print(f"[{time.perf_counter() - t_start:6.1f} s] {msg}", file=sys.stderr, flush=True)

    sizes = {"cases": args.cases, "objects": args.objects, "repeat": args.repeat,
             "waypoints": args.waypoints}  # fmt: skip
    with contextlib.ExitStack() as stack:
        versions = {"after (this checkout)": ROOT}
        if args.before != "none":
            progress(f"git worktree add {args.before}")
            before_dir = stack.enter_context(checkout(args.before))
            versions = {f"before ({args.before})": before_dir} | versions
        best: dict[str, dict] = {}
        for r in range(args.rounds):
            for name, root in versions.items():
                progress(f"round {r + 1}/{args.rounds}: {name}, {args.cases} cases")
                (res,) = run_worker(root, _worker, **sizes)
                res["durations"] = np.array(res["durations"])
                old = best.get(name)
                if old is None:
                    best[name] = res
                else:
                    for key in ("batch_rate", "ruckig_rate"):
                        if key in res:
                            old[key] = max(old[key], res[key])
                    for key in ("object_us", "object_cpu_us", "blend_build_ms", "blend_eval_ms"):
                        old[key] = min(old[key], res[key])

    first = next(iter(best.values()))
    n, rest = first["cases"], first["rest_to_rest"]
    print(f"{n} random feasible cases ({rest} rest-to-rest, {n - rest} with v != 0); "
          f"SCurve timed on the first {min(args.objects, n)}; best of {args.rounds} rounds "
          f"× {args.repeat} repeats\n")  # fmt: skip
    print("| version | scurve_durations [profiles/s] | ruckig [profiles/s] | ours / ruckig "
          "| one SCurve, wall [µs] | one SCurve, CPU [µs] | max rel. diff vs ruckig |")  # fmt: skip
    print("|---|---:|---:|---:|---:|---:|---:|")
    for name, res in best.items():
        rk, rel_rk = res.get("ruckig_rate", np.nan), res.get("max_rel_vs_ruckig", np.nan)
        rate, us, cpu = res["batch_rate"], res["object_us"], res["object_cpu_us"]
        print(f"| {name} | {rate:,.0f} | {rk:,.0f} | {rate / rk:.2f} | {us:.1f} | {cpu:.1f} "
              f"| {rel_rk:.1e} |")  # fmt: skip
    if len(best) == 2:
        b, a = best.values()
        rel = np.max(np.abs(a["durations"] - b["durations"]) / b["durations"])
        print(f"\nafter / before: scurve_durations {a['batch_rate'] / b['batch_rate']:.2f}× the "
              f"rate, one SCurve {b['object_us'] / a['object_us']:.0f}× faster (CPU "
              f"{b['object_cpu_us'] / a['object_cpu_us']:.0f}×); largest "
              f"relative duration difference after vs before {rel:.1e}")  # fmt: skip
    print(f"\n`blended_path`, {args.waypoints}-waypoint random walk (radius 0.05 m), then "
          f"`position` + `sample` at {first['samples']} times 2 ms apart:\n")  # fmt: skip
    print("| version | build [ms] | evaluate [ms] |\n|---|---:|---:|")
    for name, res in best.items():
        print(f"| {name} | {res['blend_build_ms']:.1f} | {res['blend_eval_ms']:.1f} |")
    print(f"\nplanning imported from: {', '.join(r['planning'] for r in best.values())}")
    print(f"load before: {load_before}\nload after:  {uptime()}")
    print(f"wall time: {time.perf_counter() - t_start:.1f} s")


if __name__ == "__main__":
    main()
