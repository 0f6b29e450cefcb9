"""Every front point is a pure function of its inputs (issue: reproducible sweeps).

A point's row must not depend on what the process solved before, on the order of the
points, on the number of workers, on an interruption, or on which methods ran beside
it. Compared bit for bit (every column except the wall-clock timings).
"""

from __future__ import annotations

import json
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from optim._parallel import can_fork
from optim.pareto import front_chains, pareto_front, solve_point
from studies import sweep
from studies.sweep import run_sweep
from studies.tasks import load_task

#: 4 of paper_joints123's waypoints (tests/data): bit-for-bit identity holds or fails
#: whatever the task's size, and its solves cost about half the 7 waypoints'.
TASK = str(Path(__file__).resolve().parent / "data" / "paper_joints123_first4.toml")
NAME = "paper_joints123_first4"  # the task's name, which names its output folder
CLOCKS = ["wall_time_s", "solve_time_s"]


def _same_rows(a: dict | pd.DataFrame, b: dict | pd.DataFrame) -> None:
    a = pd.DataFrame([a]) if isinstance(a, dict) else a.reset_index(drop=True)
    b = pd.DataFrame([b]) if isinstance(b, dict) else b.reset_index(drop=True)
    columns = [c for c in a.columns if c in b.columns and c not in CLOCKS]
    assert len(columns) > 30
    pd.testing.assert_frame_equal(a[columns], b[columns], check_exact=True)


def test_a_point_does_not_depend_on_what_was_solved_before():
    task = load_task(TASK)
    fresh, used = task.problem(), task.problem()
    # `used` solves other things first, warm-starting from its own history
    used.solve(0.3)
    used.solve(0.9, warm_start=True)
    used.solve_min_energy(1.01 * used.references[0], warm_start=True)
    for method, parameter in (("epsilon", 0.25), ("weighted", 0.7), ("epsilon", 0.75)):
        a = solve_point(fresh, method, parameter)
        b = solve_point(used, method, parameter)
        assert a["success"], a["message"]
        _same_rows(a, b)
    # the direct API too: default warm starts are the same deterministic rule
    cap = fresh.single_objective_optima()[0].total_time_s * 1.02
    x, y = fresh.solve_min_energy(cap), used.solve_min_energy(cap)
    assert x.iterations == y.iterations
    np.testing.assert_array_equal(x.durations_s, y.durations_s)
    assert x.energy_N2m2s == y.energy_N2m2s


@pytest.mark.skipif(not can_fork(), reason="no fork here: workers > 1 runs serially")
def test_pareto_front_chains_on_two_forked_workers_are_the_same_bits():
    # the weighted sweep's two chains, one per forked process, against a serial front of
    # a fresh problem (tests/test_path_screen.py holds the adaptive ε placement's)
    task = load_task(TASK)
    parallel = pareto_front(task.problem(), 4, "weighted", workers=2)
    assert parallel["success"].all()
    _same_rows(parallel, pareto_front(task.problem(), 4, "weighted"))


@pytest.mark.skipif(not can_fork(), reason="no fork here: workers > 1 runs serially")
def test_the_minimum_energy_starts_on_two_workers_are_the_same_bits():
    # the default starts (the minimum time, the initial guess, stretched, stop-and-go) on
    # two forked processes, against a fresh problem solving them here
    task = load_task(TASK)
    serial = task.problem().single_objective_optima()
    parallel = task.problem().single_objective_optima(workers=2)
    assert serial[1].success and serial[1].energy_spread >= 0
    _same_rows(pd.DataFrame([s.to_dict() for s in serial]),
               pd.DataFrame([s.to_dict() for s in parallel]))  # fmt: skip
    for a, b in zip(serial, parallel, strict=True):
        for name, value in a.warm_start.items():
            np.testing.assert_array_equal(value, b.warm_start[name], err_msg=name)


def test_sweep_rows_identical_serial_parallel_methods_and_killed(tmp_path):
    epsilon = run_sweep([TASK], points=4, methods=("epsilon",), out=tmp_path / "e", progress=False)
    both = run_sweep([TASK], points=4, out=tmp_path / "b", progress=False)
    parallel = run_sweep([TASK], points=4, out=tmp_path / "p", workers=2, progress=False)
    assert epsilon["success"].all() and both["success"].all() and len(both) == 8
    _same_rows(both, parallel)
    _same_rows(epsilon, both[both["method"] == "epsilon"])

    # a sweep resumed after each chain's first point (from the primal-dual point stored
    # in that point's file) recomputes only the rest, and gives the same rows
    out = tmp_path / "resumed"
    shutil.copytree(tmp_path / "b", out)
    later = [f"{c.method}_{p:.10f}.json" for m in ("weighted", "epsilon")
             for c in front_chains(m, 4) for p in c.parameters[1:]]  # fmt: skip
    files = {path.name: path for path in out.rglob("*_*.json")}
    assert len(files) == 8 and set(later) < set(files)
    for name in later:
        files[name].unlink()
    heads = {name: path.stat().st_mtime_ns for name, path in files.items() if name not in later}
    resumed = run_sweep([TASK], points=4, out=out, progress=False)
    _same_rows(both, resumed)
    assert {name: files[name].stat().st_mtime_ns for name in heads} == heads
    # each chain's first point is its anchor itself (both methods share the ends), so with
    # 4 points the second point starts from the anchor: the same row as solved alone
    problem = load_task(TASK).problem()
    anchors = problem.single_objective_optima()
    for method in ("weighted", "epsilon"):
        rows = both[both["method"] == method].set_index("parameter")
        for c in front_chains(method, 4):
            end = rows.loc[c.parameters[0]]
            anchor = anchors[c.anchor]
            assert (end["total_time_s"], end["energy_N2m2s"]) == (
                anchor.total_time_s, anchor.energy_N2m2s)  # fmt: skip
            alone = solve_point(problem, method, c.parameters[1])
            assert alone["energy_N2m2s"] == rows.loc[c.parameters[1], "energy_N2m2s"]

    # a real `python -m studies.sweep` SIGKILLed after its first points and rerun: it
    # loses nothing, recomputes no finished point, and gives the same rows (this also
    # holds what tests/test_sweep.py checked with a second pair of subprocesses)
    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "studies.sweep", "--tasks", TASK, "--points", "4",
           "--method", "epsilon", "--workers", "1", "--out", str(out)]  # fmt: skip
    process = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 90
    while process.poll() is None and time.monotonic() < deadline:
        if len(list(Path(out).rglob("epsilon_*.json"))) >= 2:
            break
        time.sleep(0.02)
    process.send_signal(signal.SIGKILL)
    process.wait()
    before = {p: p.stat().st_mtime_ns for p in Path(out).rglob("epsilon_*.json")}
    assert 2 <= len(before) <= 4
    for path in before:
        assert json.loads(path.read_text())["task"] == NAME
    # the rerun: the same command line through its entry point, in this process (which has
    # solved other things before: its rows must still be the stored ones, bit for bit)
    assert sweep.main(cmd[3:]) == 0
    after = {p: p.stat().st_mtime_ns for p in Path(out).rglob("epsilon_*.json")}
    assert len(after) == 4
    assert all(after[p] == t for p, t in before.items())  # finished points not recomputed
    assert not list(out.rglob("*.tmp"))
    resumed = pd.read_csv(out / NAME / "front.csv")
    assert len(resumed) == 4 and resumed["success"].all()
    stored = pd.read_csv(tmp_path / "e" / NAME / "front.csv")
    _same_rows(stored, resumed)

    # and optim.pareto_front, in this process, computes the very same rows (the sweep
    # solves the even grid of ε caps: pareto_front's spacing="even"), on the problem that
    # solved the anchors and two points above (its optima are not solved again)
    front = pareto_front(problem, points=4, method="both", spacing="even")
    columns = [c for c in front.columns if c in both.columns and c not in CLOCKS]
    ordered = both.sort_values(["method", "parameter"]).reset_index(drop=True)
    mine = front.sort_values(["method", "parameter"]).reset_index(drop=True)
    pd.testing.assert_frame_equal(
        mine[columns], ordered[columns], check_exact=True, check_dtype=False
    )


@pytest.mark.parametrize("method", ["weighted", "epsilon"])
def test_failed_references_are_said_per_point_not_replaced(method):
    task = load_task("pick_and_place")
    problem = task.problem(ipopt_options={"max_iter": 2})  # the optima cannot converge
    row = solve_point(problem, method, 0.5)
    assert not row["success"]
    assert row["status"] in ("Reference_Failed", "Maximum_Iterations_Exceeded")
    assert "min" in row["message"]
    from optim.problem import ReferenceSolveError

    with pytest.raises(ReferenceSolveError, match="minimum-time optimum failed"):
        _ = problem.references
