"""Sweeps: resume without recomputing, atomic point files, failures as data, Dask = serial."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import studies._common as common
import studies.sweep as sweep
from optim.solution import Solution
from studies.sweep import PointKey, collect, point_path, run_sweep
from studies.tasks import load_task

TASK = "paper_joints123"
#: For the tests with the real optimiser: 4 of paper_joints123's waypoints (tests/data);
#: Dask equals serial bit for bit whatever the task's size, at half the 7 waypoints' cost.
SMALL_TASK = str(Path(__file__).resolve().parent / "data" / "paper_joints123_first4.toml")


class CountingProblem:
    """Cheap stand-in: T = Σh, E = Σ 1/h + Σh with h = (1 − w) + 0.1 (weighted) or caps."""

    calls = 0  # per process

    def __init__(self, task):
        self.n = task.waypoints_rad.shape[0] - 1
        self.references = (1.0, 1.0)

    def _solution(self, h, weight=None, max_time_s=None):
        type(self).calls += 1
        h = np.full(self.n, h)
        z = np.zeros(6)
        return Solution(
            True, "Solve_Succeeded", "", weight, max_time_s, h, float(h.sum()),
            float(np.sum(1 / h) + h.sum()), 0.0, z, z, z, z, 1, 0.0,
        )  # fmt: skip

    def solve(self, weight, warm_start=True):
        if weight == 0.5:
            raise RuntimeError("boom at w=0.5")
        return self._solution(1.1 - weight, weight=weight)

    def solve_min_time(self, warm_start=True):
        return self._solution(0.1, weight=1.0)

    def solve_min_energy(self, max_time_s=None, warm_start=True):
        h = 1.0 if max_time_s is None else min(1.0, max_time_s / self.n)
        return self._solution(h, max_time_s=max_time_s)

    def single_objective_optima(self, *, workers=1):
        return self.solve_min_time(), self.solve_min_energy(None)


def counting_factory(task):
    return CountingProblem(task)


class DyingProblem(CountingProblem):
    """Its worker process dies (no exception, no row) when asked for w = 0.75."""

    def solve(self, weight, warm_start=True):
        if weight == 0.75:
            os._exit(3)
        return super().solve(weight, warm_start)


def dying_factory(task):
    return DyingProblem(task)


def broken_factory(task):
    raise ValueError(f"cannot build {task.name}")


def point_files(out: Path) -> list[Path]:
    return sorted(out.rglob("*.json"))


def test_serial_sweep_saves_every_point_and_resumes_without_recomputing(tmp_path):
    CountingProblem.calls = 0
    frame = run_sweep([TASK], points=5, out=tmp_path, factory=counting_factory, progress=False)
    assert len(frame) == 10 and len(point_files(tmp_path)) == 10
    first_calls = CountingProblem.calls
    assert first_calls > 0
    failed = frame[~frame["success"].astype(bool)]
    assert len(failed) == 1 and failed.iloc[0]["parameter"] == 0.5
    assert "boom at w=0.5" in failed.iloc[0]["message"]
    mtimes = {p: p.stat().st_mtime_ns for p in point_files(tmp_path)}

    again = run_sweep([TASK], points=5, out=tmp_path, factory=counting_factory, progress=False)
    assert CountingProblem.calls == first_calls  # nothing recomputed
    assert {p: p.stat().st_mtime_ns for p in point_files(tmp_path)} == mtimes
    pd.testing.assert_frame_equal(frame, again)
    front = pd.read_csv(tmp_path / TASK / "front.csv")
    assert len(front) == 10 and set(front["method"]) == {"weighted", "epsilon"}

    # --retry-failed recomputes only the failed point
    run_sweep(
        [TASK], points=5, out=tmp_path, factory=counting_factory, progress=False, retry_failed=True
    )
    assert CountingProblem.calls == first_calls  # w=0.5 raises before solving again
    changed = [p for p in point_files(tmp_path) if p.stat().st_mtime_ns != mtimes[p]]
    assert [p.name for p in changed] == [f"weighted_{0.5:.10f}.json"]


def test_interrupted_write_leaves_no_partial_file_and_resume_completes(tmp_path, monkeypatch):
    real_replace = os.replace
    count = {"n": 0}

    def interrupted_replace(src, dst):
        count["n"] += 1
        if count["n"] == 3:  # Ctrl-C exactly between writing and renaming point 3
            raise KeyboardInterrupt
        return real_replace(src, dst)

    monkeypatch.setattr(common.os, "replace", interrupted_replace)
    with pytest.raises(KeyboardInterrupt):
        run_sweep([TASK], points=4, out=tmp_path, factory=counting_factory, progress=False)
    monkeypatch.setattr(common.os, "replace", real_replace)
    files = point_files(tmp_path)
    assert len(files) == 2
    for path in files:
        json.loads(path.read_text())  # complete, parseable
    assert not list(tmp_path.rglob("*.tmp"))

    CountingProblem.calls = 0
    frame = run_sweep([TASK], points=4, out=tmp_path, factory=counting_factory, progress=False)
    assert len(frame) == 8 and len(point_files(tmp_path)) == 8
    # the 6 missing points were computed: each interior point is one solve, the ends
    # (w = 1, 0; f = 0, 1) are the anchors themselves (+ the anchors' solves)
    assert 3 <= CountingProblem.calls <= 6 + 2


def test_stale_temp_file_from_hard_kill_is_ignored_and_removed(tmp_path):
    folder = tmp_path / TASK / "points"
    folder.mkdir(parents=True)
    stale = folder / ".weighted_1.0000000000.json.x1y2.tmp"
    stale.write_text('{"success": tr')  # half-written by a killed process
    frame = run_sweep(
        [TASK], points=2, methods=["weighted"], out=tmp_path, factory=counting_factory,
        progress=False,
    )  # fmt: skip
    assert not stale.exists() and len(frame) == 2 and frame["success"].all()


def test_failed_problem_build_is_recorded_and_the_sweep_goes_on(tmp_path):
    frame = run_sweep(
        [TASK, "pick_and_place"], points=2, methods=["weighted"], out=tmp_path,
        factory=broken_factory, progress=False,
    )  # fmt: skip
    assert len(frame) == 4 and not frame["success"].any()
    assert set(frame["status"]) == {"Exception"}
    assert frame["message"].str.contains("cannot build").all()
    assert set(frame["task"]) == {TASK, "pick_and_place"}


def test_process_pool_equals_serial(tmp_path):
    serial = run_sweep(
        [TASK], points=5, out=tmp_path / "s", factory=counting_factory, progress=False
    )
    parallel = run_sweep(
        [TASK], points=5, out=tmp_path / "p", factory=counting_factory, workers=2, progress=False
    )
    drop = ["wall_time_s", "solve_time_s"]
    pd.testing.assert_frame_equal(serial.drop(columns=drop), parallel.drop(columns=drop))


def test_workers_beyond_the_points_start_one_process_per_point(tmp_path, monkeypatch):
    # --workers 100000 for 4 points opened 100000 pools: OSError "Too many open files"
    sizes = []
    original = sweep._Slots.__init__

    def spy(self, workers=1, client=None):
        original(self, workers, client)
        sizes.append(len(self.pools))

    monkeypatch.setattr(sweep._Slots, "__init__", spy)
    frame = run_sweep([TASK], points=2, out=tmp_path, factory=counting_factory,
                      workers=100_000, progress=False)  # fmt: skip
    assert sizes == [4] and len(frame) == 4 and frame["success"].all()  # 2 methods × 2


def test_a_dead_worker_is_a_failed_point_and_the_sweep_goes_on(tmp_path):
    frame = run_sweep([TASK], points=5, methods=["weighted"], out=tmp_path,
                      factory=dying_factory, workers=2, progress=False)  # fmt: skip
    by_weight = frame.set_index("parameter")
    assert by_weight.loc[0.75, "status"] == "WorkerError"
    assert "terminated abruptly" in by_weight.loc[0.75, "message"]
    # its chain goes on (w = 0.5 comes after it) on a fresh worker; w = 0.5 raises by design
    assert "boom at w=0.5" in by_weight.loc[0.5, "message"]
    assert by_weight.loc[[1.0, 0.25, 0.0], "success"].all()


def test_point_keys_and_paths():
    key = PointKey("t", "epsilon", 0.25, "t.toml", "abc123")
    assert point_path(Path("out"), key) == Path("out/t/points-abc123/epsilon_0.2500000000.json")
    assert key == PointKey("t", "epsilon", 0.25, "elsewhere/t.toml", "abc123")  # spec: not identity
    assert key != PointKey("t", "epsilon", 0.25, "t.toml", "def456")
    assert collect(Path("/nonexistent-but-empty"), keys=[]).empty


def test_dask_in_process_cluster_equals_serial_with_the_real_optimiser(tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    serial = run_sweep([SMALL_TASK], points=3, out=tmp_path / "serial", progress=False)
    assert serial["success"].all() and len(serial) == 6
    with distributed.Client(processes=False, n_workers=1, threads_per_worker=2) as client:
        dask = run_sweep([SMALL_TASK], points=3, out=tmp_path / "dask", client=client,
                         progress=False)  # fmt: skip
    columns = [c for c in serial.columns if c not in ("wall_time_s", "solve_time_s")]
    pd.testing.assert_frame_equal(serial[columns], dask[columns])


# A real `python -m studies.sweep` SIGKILLed after its first points and rerun (loses
# nothing, recomputes no finished point, the same rows): one pair of subprocesses in
# tests/test_determinism.py::test_sweep_rows_identical_serial_parallel_methods_and_killed.


def test_editing_the_task_file_recomputes_and_results_follow_the_current_plan(tmp_path):
    source = Path(load_task(TASK).source).read_text()
    task_file = tmp_path / "mytask.toml"
    task_file.write_text(source)
    out = tmp_path / "out"
    CountingProblem.calls = 0
    first = run_sweep([str(task_file)], points=3, methods=["weighted"], out=out,
                      factory=counting_factory, progress=False)  # fmt: skip
    assert len(first) == 3 and CountingProblem.calls > 0

    # fewer points: another chain plan (a point warm-starts from its chain neighbour),
    # so its own folder; only the planned points come back
    calls = CountingProblem.calls
    fewer = run_sweep([str(task_file)], points=2, methods=["weighted"], out=out,
                      factory=counting_factory, progress=False)  # fmt: skip
    # both points are the anchors themselves (cached by the worker): nothing solved again
    assert sorted(fewer["parameter"]) == [0.0, 1.0] and CountingProblem.calls == calls
    assert fewer["fingerprint"].iloc[0] != first["fingerprint"].iloc[0]
    again = run_sweep([str(task_file)], points=3, methods=["weighted"], out=out,
                      factory=counting_factory, progress=False)  # fmt: skip
    assert CountingProblem.calls == calls  # the 3-point plan is still stored
    pd.testing.assert_frame_equal(again, first)
    calls = CountingProblem.calls

    task_file.write_text(source.replace('robot = "rb08a3"', 'robot = "rb08a3"\nlimit_scale = 2.0'))
    edited = run_sweep([str(task_file)], points=3, methods=["weighted"], out=out,
                       factory=counting_factory, progress=False)  # fmt: skip
    assert len(edited) == 3 and CountingProblem.calls > calls  # recomputed, not reused
    assert edited["fingerprint"].nunique() == 1
    assert edited["fingerprint"].iloc[0] != first["fingerprint"].iloc[0]


_BLAS_THREADS = """
import ctypes, glob, os, sys
import studies  # first, as `python -m studies.<name>` does
import numpy
libs = glob.glob(os.path.join(os.path.dirname(numpy.__file__), os.pardir, "numpy.libs",
                              "*openblas*"))
get = getattr(ctypes.CDLL(libs[0]), "scipy_openblas_get_num_threads64_", None) if libs else None
print(*(os.environ[name] for name in studies.BLAS_THREAD_VARIABLES), get() if get else "n/a")
"""


@pytest.mark.parametrize("told", [None, "3"])
def test_studies_run_one_blas_thread_per_process_unless_told_otherwise(told):
    """studies/__init__.py: one BLAS/OpenMP thread per process (the sweep's workers are the
    parallelism; an idle OpenBLAS pool spins in sched_yield), unless the environment
    already says how many; numpy's own OpenBLAS, where it says, runs that many."""
    import subprocess
    import sys

    from studies import BLAS_THREAD_VARIABLES

    env = {k: v for k, v in os.environ.items() if k not in BLAS_THREAD_VARIABLES}
    if told is not None:
        env["OPENBLAS_NUM_THREADS"] = told
    root = Path(__file__).resolve().parents[1]
    said = subprocess.run([sys.executable, "-c", _BLAS_THREADS], env=env, cwd=root,
                          capture_output=True, text=True, check=True).stdout.split()  # fmt: skip
    expected = told or "1"
    assert said[:3] == [expected, "1", "1"]
    assert said[3] in (str(min(int(expected), os.cpu_count())), "n/a")  # at most one per core
