"""CPU time of the study figures (``studies._figures``), before vs after.

Run:  PYTHONPATH=. python benchmarks/bench_figures.py [--before REV] [--repeats 3]

The previous version (``--before``, default ``main``) is checked out into a temporary
worktree and run in its own process (:func:`_common.run_worker`), as is this tree; the
two alternate ``--repeats`` times (each drawing every figure twice: the first draw of a
process also loads fonts) and the best CPU time (``time.process_time``, so the
machine load distorts it less than wall time) of each figure is printed:

* ``plot_profiles`` and ``plot_normalised_profiles`` of three 5-3-5 trajectories of the
  task ``pick_and_place`` (GSK RB08A3, 6 joints, 2 ms samples, T ≈ 3.9–4.6 s), the two
  figures of ``studies.pareto`` that dominated a small run;
* ``plot_front`` of a synthetic 42-point front with two baselines.

The PNG size of each figure is printed beside its time (a figure that lost its content
would shrink). The machine load (``uptime``) is printed before and after.
"""

from __future__ import annotations

import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from types import SimpleNamespace

from _common import ROOT, checkout, run_worker, uptime

from studies._cli import int_at_least, make_parser


def _inputs():
    """Task, three trajectories, their front rows and picks; a synthetic front, bases."""
    import numpy as np
    import pandas as pd

    import planning
    from studies.tasks import load_task

    task = load_task("pick_and_place")
    rows, trajectories, picks = [], {}, {}
    for k, label in enumerate(("time_optimal", "knee", "energy_optimal")):
        durations = np.full(task.n_segments, 0.55 + 0.05 * k)
        trajectories[label] = planning.HybridSpline535(task.waypoints_rad, durations)
        row = {"total_time_s": float(durations.sum()), "energy_N2m2s": 6e5 + 1e4 * k,
               "peak_torque_ratio": 0.9 - 0.1 * k}  # fmt: skip
        row.update({f"duration_{i}_s": d for i, d in enumerate(durations)})
        rows.append(row)
        picks[label] = k
    front_rows = []
    for method in ("weighted", "epsilon"):
        for t in np.linspace(3.0, 3.5, 21):
            energy = 6e5 + 2e4 / (t - 2.5)
            front_rows.append({"method": method, "success": True, "on_front": True,
                               "total_time_s": t, "energy_N2m2s": energy})  # fmt: skip

    def base(name, total_time_s, energy_N2m2s, worst_limit_ratio):  # what plot_front reads
        return SimpleNamespace(name=name, total_time_s=total_time_s, energy_N2m2s=energy_N2m2s,
                               worst_limit_ratio=worst_limit_ratio)  # fmt: skip

    bases = {"cubic": base("classical cubic B-spline", 3.0, 6.2e5, 1.0634),
             "stop_and_go": base("stop at every waypoint", 4.6, 9.0e5, 1.0)}  # fmt: skip
    return task, trajectories, pd.DataFrame(rows), picks, pd.DataFrame(front_rows), bases


def worker() -> Iterator[dict]:
    """One CPU time (s) and PNG size (bytes) per figure, on the code of the current tree."""
    from studies import _figures

    task, trajectories, front, picks, synthetic, bases = _inputs()
    title = f"{task.name} ({task.robot.name}, limits ×1)\nsecond title line"
    with tempfile.TemporaryDirectory() as tmp:
        calls = {
            "plot_profiles": lambda p: _figures.plot_profiles(
                task, trajectories, front, picks, title, p
            ),
            "plot_normalised_profiles": lambda p: _figures.plot_normalised_profiles(
                task, trajectories, front, picks, title, p
            ),
            "plot_front": lambda p: _figures.plot_front(
                synthetic, {"knee": 10}, bases, title, p, lower_bound_s=1.9
            ),
        }
        for name, call in calls.items():
            path = Path(tmp) / f"{name}.png"
            cpu = []
            for _ in range(2):  # the first draw of a process also loads fonts
                start = time.process_time()
                call(path)
                cpu.append(time.process_time() - start)
            yield {"figure": name, "cpu_s": min(cpu), "png_bytes": path.stat().st_size}


def main(argv: list[str] | None = None) -> None:
    parser = make_parser("python benchmarks/bench_figures.py", __doc__)
    parser.add_argument("--before", default="main", help="git revision to compare with")
    parser.add_argument("--repeats", type=int_at_least(1), default=3, help="runs of each tree")
    args = parser.parse_args(argv)
    print(f"load before: {uptime()}")
    best: dict[tuple[str, str], dict] = {}
    with checkout(args.before) as before:
        for _ in range(args.repeats):
            for version, tree in ((args.before, before), ("this tree", ROOT)):
                for row in run_worker(tree, worker):
                    key = (version, row["figure"])
                    if key not in best or row["cpu_s"] < best[key]["cpu_s"]:
                        best[key] = row
    print(f"\nbest of {args.repeats} runs, CPU s (PNG kB)")
    print(f"| figure | {args.before} | this tree | after/before |\n|---|---:|---:|---:|")
    for name in ("plot_profiles", "plot_normalised_profiles", "plot_front"):
        b, a = best[(args.before, name)], best[("this tree", name)]
        cells = [f"{r['cpu_s']:.2f} ({r['png_bytes'] / 1e3:.0f})" for r in (b, a)]
        print(f"| {name} | {' | '.join(cells)} | {a['cpu_s'] / b['cpu_s']:.2f} |")
    print(f"\nload after: {uptime()}")


if __name__ == "__main__":
    main()
