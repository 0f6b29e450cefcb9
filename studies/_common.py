"""Shared pieces of the studies: problem from a task, sampled trajectories, atomic writes."""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

from optim import pareto_front
from studies.tasks import Task

CONTROLLER_PERIOD_S = 0.002  # the paper's interpolation period
_UMASK = os.umask(0)
os.umask(_UMASK)


def saving_or_cost(percent: float) -> str:
    """A saving in %, or, when negative, the cost it is: ``"0.90 % more (a cost)"``."""
    if not np.isfinite(percent):
        return "n/a"
    if percent >= 0.0:
        return f"{percent:.2f} % saved"
    return f"{-percent:.2f} % more (a cost)"


def build_problem(task: Task, **options):
    """The :class:`optim.TimeEnergyProblem` of a task (see :meth:`Task.problem`), its
    solver built too (so that a study's "build" time includes any compiling)."""
    problem = task.problem(**options)
    problem.build_solver()
    return problem


class _Ticking:
    """The problem, ticking a progress bar after each solve of :func:`optim.pareto_front`."""

    def __init__(self, problem, bar) -> None:
        self._problem, self._bar = problem, bar

    def __getattr__(self, name: str):
        return getattr(self._problem, name)

    def solve(self, *args, **kwargs):
        solution = self._problem.solve(*args, **kwargs)
        self._bar.update()
        return solution

    def solve_min_energy(self, *args, **kwargs):
        solution = self._problem.solve_min_energy(*args, **kwargs)
        self._bar.update()
        return solution


def fronts_with_progress(
    problem,
    points: int,
    methods,
    name: str,
    timings: dict | None = None,
    progress: bool = True,
    spacing: str | None = None,
) -> list[pd.DataFrame]:
    """:func:`optim.pareto_front` for each method, with a tqdm bar over the points.

    The wall time of each sweep goes to ``timings[f"sweep_{method}_s"]`` when given;
    ``spacing`` is passed on for the ε method (None: :func:`optim.pareto_front`'s default).
    """
    from tqdm.auto import tqdm

    frames = []
    with tqdm(total=points * len(methods), desc=f"{name} front", unit="pt",
              disable=not progress) as bar:  # fmt: skip
        ticking = _Ticking(problem, bar)
        for method in methods:
            t0 = time.perf_counter()
            options = {"spacing": spacing} if method == "epsilon" and spacing else {}
            frames.append(pareto_front(ticking, points=points, method=method, **options))
            if timings is not None:
                timings[f"sweep_{method}_s"] = time.perf_counter() - t0
    return frames


MAX_SAMPLES = 2_000_000  # 67 min at the 2 ms period; ~0.8 GB as ROS 2 YAML


def sample_times(duration_s: float, period_s: float = CONTROLLER_PERIOD_S) -> np.ndarray:
    """Times 0, period, 2·period, … and the end time itself, s.

    Raises
    ------
    ValueError
        ``duration_s`` or ``period_s`` is not finite and > 0, or the grid would have more
        than :data:`MAX_SAMPLES` samples (checked before anything is allocated; the
        message gives the count).
    """
    duration_s, period_s = float(duration_s), float(period_s)
    for name, value in (("duration", duration_s), ("period", period_s)):
        if not (0.0 < value < np.inf):
            raise ValueError(f"sampling: the {name} must be finite and > 0 s, got {value!r}")
    count = duration_s / period_s + 2.0  # float: no overflow for any finite ratio
    if count > MAX_SAMPLES:
        raise ValueError(
            f"sampling {duration_s:.6g} s every {period_s:.6g} s gives {count:.4g} samples, "
            f"more than the limit of {MAX_SAMPLES:,} (studies._common.MAX_SAMPLES): use a "
            "longer period or a shorter trajectory"
        )
    t = np.arange(0.0, duration_s, period_s)
    return np.append(t, duration_s) if duration_s - t[-1] > 1e-12 else t


def trajectory_frame(trajectory, robot, period_s: float = CONTROLLER_PERIOD_S) -> pd.DataFrame:
    """A trajectory sampled at the controller period, the form a controller would take.

    Columns: ``t_s``, then per joint ``q{j}_rad``, ``qd{j}_rad_s``, ``qdd{j}_rad_s2``,
    ``qddd{j}_rad_s3`` and ``tau{j}_Nm`` (inverse dynamics of the robot model).
    """
    t = sample_times(trajectory.duration, period_s)
    q, qd, qdd, qddd = (trajectory.evaluate(t, k) for k in range(4))
    tau = robot.rne(q, qd, qdd)
    columns = {"t_s": t}
    dof = q.shape[1]
    for name, unit, values in (
        ("q", "rad", q),
        ("qd", "rad_s", qd),
        ("qdd", "rad_s2", qdd),
        ("qddd", "rad_s3", qddd),
        ("tau", "Nm", tau),
    ):
        for j in range(dof):
            columns[f"{name}{j + 1}_{unit}"] = values[:, j]
    return pd.DataFrame(columns)


def write_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` so that readers only ever see the old or the new file.

    The text goes to a temporary file in the same folder (``.<name>.*.tmp``), is
    flushed and fsync'ed, then ``os.replace``'d onto ``path`` (atomic on POSIX and
    Windows). If anything interrupts the write, the temporary file is removed; after a
    hard kill it may remain and is ignored (and cleaned by :func:`remove_stale_temp`).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as handle:
            handle.write(text)
            handle.flush()
            os.fsync(handle.fileno())
        os.chmod(tmp, 0o666 & ~_UMASK)  # mkstemp creates 0600; give the usual mode
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_frame_atomic(frame: pd.DataFrame, path: Path) -> None:
    """CSV of a frame, written atomically (see :func:`write_atomic`)."""
    write_atomic(path, frame.to_csv(index=False, float_format="%.12g"))


def write_long_parquet(frames: dict[str, pd.DataFrame], path: Path) -> None:
    """Frames of the same columns as one parquet file, a ``trajectory`` column first.

    zstd with byte-stream-split floats (lossless; about a third smaller than plain zstd
    on trajectory samples), written to a temporary file and renamed onto ``path``.
    """
    long = pd.concat([f.assign(trajectory=name) for name, f in frames.items()], ignore_index=True)
    long.insert(0, "trajectory", long.pop("trajectory").astype("category"))
    floats = [c for c in long.columns if long[c].dtype.kind == "f"]
    write_parquet_atomic(long, path, compression="zstd", use_byte_stream_split=floats,
                         use_dictionary=["trajectory"])  # fmt: skip


def write_parquet_atomic(frame: pd.DataFrame, path: Path, **options) -> None:
    """``frame.to_parquet(path, index=False, **options)`` by a temporary file in the same
    folder renamed onto ``path``: readers see the old file or the new one, never half."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp")
    frame.to_parquet(tmp, index=False, **options)
    tmp.replace(path)


def remove_stale_temp(folder: Path) -> int:
    """Delete temporary files left by a killed writer; returns how many."""
    count = 0
    for tmp in Path(folder).rglob(".*.tmp"):
        tmp.unlink(missing_ok=True)
        count += 1
    return count
