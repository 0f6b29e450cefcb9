"""Long sweeps over many tasks × Pareto points that lose nothing, in parallel or on Dask.

Run::

    python -m studies.sweep --tasks studies/tasks/*.toml [--points 21]
        [--method weighted|epsilon|both] [--workers N] [--scheduler tcp://host:port]
        [--out DIR] [--retry-failed] [--robot ARM]

Storage (one file per point, write-then-rename)
-----------------------------------------------
Every finished point is written at once to
``DIR/<task>/points-<fingerprint>/<method>_<parameter>.json``
through a temporary file in the same folder that is fsync'ed and ``os.replace``'d onto
the final name: a reader (or a rerun) sees either no file or the complete file, never a
half-written one, whatever kills the process (Ctrl-C, SIGKILL, power loss after the
fsync). A temporary file left by a hard kill is ignored and deleted by the next run.
After the sweep, ``DIR/<task>/front.csv`` collects the task's points (also written
atomically) with the ``dominated``/``on_front`` flags of :func:`optim.pareto.flag_dominated`.

Resume: a point is identified by (task name, inputs fingerprint, method, parameter).
The parameter is the weight w (weighted) or the fraction f of the ε range (epsilon:
T_max = T_min + f (T_Emin − T_min)); the fingerprint hashes the task file, the robot
model it runs on (as loaded: a URDF's sidecar and ``--robot`` count) and the problem
factory (:attr:`studies.tasks.Task.fingerprint`), so editing a task or its robot starts
a fresh folder instead of reusing stale results. With ``--robot ARM`` every task runs
on that arm and is named ``<task>@<ARM file stem>``.
The fingerprint also holds the number of points per front and the chain rule
(below), since a point warm-starts from its chain neighbour. A rerun of the same
command skips every point whose file exists — including failed points, which are
recorded with their status and message (``--retry-failed`` recomputes those) — and
the returned table and ``front.csv`` hold exactly the points of the current plan.

Only what is a property of a point is recorded as its failure. A failure of the
machine or its settings — a bad ``$TIME_ENERGY_COMPILE``/``$TIME_ENERGY_COMPILE_LEVEL``
(checked before the sweep starts), a C compiler that is missing or fails, an import
error, memory exhaustion — stops the sweep with :class:`SweepEnvironmentError` and
saves nothing for the points it hit, so that a rerun once it is fixed computes them
without ``--retry-failed``.

Chains: each front is solved as the two chains of :func:`optim.pareto.front_chains`
(from each single-objective optimum toward the middle; the rule depends only on the
method and the number of points). Each point warm-starts from the primal-dual point
of the last converged point before it in its chain (:func:`optim.pareto.solve_link`),
which is stored in the point's file (``chain_warm_start``: ``x0``, ``lam_x0``,
``lam_g0`` as lists; JSON floats round-trip exactly). A resumed chain restarts after
its last stored point from that state, so the resumed rows equal the uninterrupted
ones bit for bit; a chain's points after a missing, wrong or retried one are
recomputed with it, since they depend on it.

Parallel: local worker processes (``--workers``, default 2) or, with ``--scheduler``,
a Dask distributed cluster (:class:`dask.distributed.Client`); the same command runs
on a laptop or a cluster. Per task, one worker first solves the two single-objective
optima (the anchors, which also give the normalisers); then every chain advances one
point at a time: the driver hands the next point, with its predecessor's primal-dual
point, to whichever worker is free, and saves each finished point at once. Each
worker builds a task's problem once and caches it. The chains, not the workers,
decide every warm start, so the serial, parallel and Dask rows are identical to each
other and to :func:`optim.pareto_front` with ``spacing="even"``: the sweep solves the
even grid of ε caps, planned before any point is solved (``pareto_front``'s default ε
placement depends on the points solved first, so it is not split into chains).
"""

from __future__ import annotations

import hashlib
import json
import re
import sys
import threading
import time
import warnings
from collections.abc import Callable, Iterable
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field, is_dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from optim._compiled import CompileError, EnvironmentSettingError, check_environment
from optim.pareto import (
    epsilon_anchors,
    flag_dominated,
    front_chains,
    solve_link,
    sweep_parameters,
)
from studies._cli import (
    DEFAULT_WORKERS,
    add_robot_option,
    connect_scheduler,
    front_points,
    int_at_least,
    load_task_or_exit,
    make_parser,
    output_dir,
    positive_float,
    run_tag,
    task_spec,
)
from studies._common import build_problem, remove_stale_temp, write_atomic, write_frame_atomic
from studies.tasks import TaskRef

__all__ = [
    "PointKey",
    "SweepEnvironmentError",
    "SweepFileWarning",
    "collect",
    "main",
    "point_path",
    "row_problem",
    "run_sweep",
]

DEFAULT_OUT = Path("results/sweep")
# part of the fingerprint: see front_chains; v2: the ends are the anchors themselves
CHAIN_RULE = "two-chains-from-the-anchors-v2"
_STATE = "chain_warm_start"  # the chain's primal-dual point after a point, in its file
#: The most local worker processes ``--workers`` takes: each holds about 8 file
#: descriptors open in the driver (its pool's pipes), so 100 stay well within the
#: common limit of 1024 open files (100 000 failed with "Too many open files"); more
#: processes than that are a cluster's job (``--scheduler``).
MAX_LOCAL_WORKERS = 100


class SweepFileWarning(UserWarning):
    """A stored point file parses but cannot be used; the point is recomputed."""


class SweepEnvironmentError(RuntimeError):
    """A failure of the machine or its settings, not of a point: nothing saved for it."""


# Failures that no point causes (the same on every point of this machine): never saved.
_NOT_OF_THE_POINT = (EnvironmentSettingError, CompileError, ImportError, MemoryError)
_ENVIRONMENT = "EnvironmentError"  # the status that marks such a failure on its way back


def _status_of(exc: BaseException) -> str:
    """``"Exception"`` for a failure of the point, :data:`_ENVIRONMENT` for one of the machine."""
    return _ENVIRONMENT if isinstance(exc, _NOT_OF_THE_POINT) else "Exception"


@dataclass(frozen=True)
class PointKey:
    """Identity of one sweep point: task name + inputs fingerprint + method + parameter."""

    task: str
    method: str
    parameter: float
    spec: TaskRef = field(compare=False)  # how to load the task (name or path, robot)
    fingerprint: str = ""  # task file + robot model + factory, see Task.fingerprint

    @property
    def label(self) -> str:
        return f"{self.method}_{self.parameter:.10f}"


def point_path(out: Path, key: PointKey) -> Path:
    """File of a point: ``out/<task>/points-<fingerprint>/<method>_<parameter>.json``."""
    return Path(out) / key.task / f"points-{key.fingerprint}" / f"{key.label}.json"


# --- worker side --------------------------------------------------------------------

_CACHE: dict[tuple, tuple[Any, Any]] = {}


def _file_stamp(text: str | None) -> tuple[int, int] | None:
    path = Path(text) if text is not None else None
    if path is None or not path.is_file():
        return None
    stat = path.stat()
    return (stat.st_mtime_ns, stat.st_size)


def _cache_key(spec: TaskRef, factory: Callable) -> tuple:
    """Per worker thread, task and factory, and the state of the task's (and the robot
    override's) file: an edited file (another size or modification time) is a new task,
    its problem and anchors anew."""
    stamps = (_file_stamp(spec.task), _file_stamp(spec.robot))
    return (threading.get_ident(), spec, id(factory), stamps)


def _prepared(spec: TaskRef, factory: Callable):
    """(task, problem) cached per :func:`_cache_key`."""
    key = _cache_key(spec, factory)
    if key not in _CACHE:
        task = spec.load()
        _CACHE[key] = (task, factory(task))
    return _CACHE[key]


@dataclass(frozen=True)
class _Anchors:
    """A task's anchors as a worker solved them, shipped with each of its chain points."""

    solutions: tuple[Any, Any] | None  # (min-time, min-energy), trajectories dropped
    references: tuple[float, float] | None  # the problem's (T_ref, E_ref), when known
    error: str | None = None  # the problem could not be built / the anchors raised
    status: str = "Exception"  # of the error: "WorkerError" when the worker crashed


def _light(solution):
    """The solution without its trajectory (not needed to warm-start; smaller to ship)."""
    return replace(solution, trajectory=None) if is_dataclass(solution) else solution


_ANCHORS: dict[tuple, _Anchors] = {}


def _prepared_only(spec: TaskRef, factory: Callable) -> None:
    """Build (and cache) a task's problem in a worker that will soon solve its points.

    A failure is not reported here (the result is not read): the anchors' call says it.
    """
    _prepared(spec, factory)


def _run_anchors(spec: TaskRef, factory: Callable) -> _Anchors:
    """A task's two single-objective optima (in a worker, cached like the problem)."""
    key = _cache_key(spec, factory)
    if key not in _ANCHORS:
        _ANCHORS[key] = _solve_anchors(spec, factory)
    return _ANCHORS[key]


def _solve_anchors(spec: TaskRef, factory: Callable) -> _Anchors:
    try:
        _, problem = _prepared(spec, factory)
        fastest, cheapest = epsilon_anchors(problem)
    except Exception as exc:  # e.g. the problem could not be built
        return _Anchors(None, None, f"{type(exc).__name__}: {exc}", _status_of(exc))
    try:
        references = tuple(float(v) for v in problem.references)
    except Exception:  # failed optima: every weighted point says so itself
        references = None
    return _Anchors((_light(fastest), _light(cheapest)), references)


def _run_link(key: PointKey, factory: Callable, anchors: _Anchors, anchor: int, state):
    """Solve one chain point (in a worker): (row, chain state); never raises."""
    start = time.perf_counter()
    try:
        _, problem = _prepared(key.spec, factory)
        if anchors.references is not None and hasattr(problem, "set_references"):
            problem.set_references(*anchors.references)  # the same values: no re-solve
        row, state = solve_link(
            problem, key.method, key.parameter, anchors.solutions, anchor, state
        )
    except Exception as exc:
        row = _failed_worker_row(key, exc, _status_of(exc))
        row["wall_time_s"] = time.perf_counter() - start
    row["task"] = key.task
    return row, state


# --- driver side ----------------------------------------------------------------------


def _json_default(value):
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    return str(value)


def _save(out: Path, key: PointKey, row: dict[str, Any]) -> None:
    write_atomic(point_path(out, key), json.dumps(row, default=_json_default, indent=1))


def _load(path: Path) -> dict[str, Any] | None:
    """The row stored at ``path``, or None when there is none (missing or unreadable)."""
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


# Numeric fields of a stored row; NaN is allowed only in failed rows (and in the
# parameter columns that do not apply to the point's method).
_NUMERIC_FIELDS = (
    "total_time_s",
    "energy_N2m2s",
    "mechanical_work_J",
    "worst_limit_ratio",
    "peak_velocity_ratio",
    "peak_acceleration_ratio",
    "peak_jerk_ratio",
    "peak_torque_ratio",
    "iterations",
    "solve_time_s",
)
_MAYBE_NAN = ("weight", "max_time_s")
_NUMERIC_PATTERN = re.compile(r"peak_\w+_ratio(_j\d+)?|duration_\d+_s|wall_time_s")


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def row_problem(row: Any, key: PointKey) -> str | None:
    """Why a stored row cannot be used for ``key`` (None when it can).

    A file that parses can still be wrong (hand-edited, another version, a bug):
    not an object, another point's identity, strings for numbers, a missing column,
    or a non-finite value in a successful row. Such a row is recomputed, never used.
    """
    if not isinstance(row, dict):
        return f"not a JSON object but {type(row).__name__}"
    for name, kind in (("success", bool), ("status", str), ("message", str), ("method", str)):
        if not isinstance(row.get(name), kind):
            return f"'{name}' is {row.get(name)!r}, not {kind.__name__}"
    if row["method"] != key.method:
        return f"'method' is {row['method']!r}, expected {key.method!r}"
    parameter = row.get("parameter")
    if not _is_number(parameter) or abs(parameter - key.parameter) > 1e-12:
        return f"'parameter' is {parameter!r}, expected {key.parameter!r}"
    numeric = [f for f in row if f in _NUMERIC_FIELDS or _NUMERIC_PATTERN.fullmatch(f)]
    for name in (*numeric, *(f for f in _MAYBE_NAN if f in row)):
        if not _is_number(row[name]):
            return f"'{name}' is {row[name]!r}, not a number"
    if not row["success"]:
        return None
    missing = [f for f in _NUMERIC_FIELDS if f not in row]
    durations = sorted(f for f in row if re.fullmatch(r"duration_\d+_s", f))
    if missing or not durations:
        return f"successful row lacks {', '.join(missing) or 'the duration_i_s columns'}"
    bad = [f for f in numeric if not np.isfinite(row[f])]
    if bad:
        return f"successful row has non-finite {bad[0]} = {row[bad[0]]!r}"
    total = sum(row[f] for f in durations)
    if not np.isclose(total, row["total_time_s"], rtol=1e-9, atol=0.0):
        return f"durations sum to {total!r} s but total_time_s is {row['total_time_s']!r}"
    return None


def _state_problem(row: dict[str, Any]) -> str | None:
    """Why the chain state stored in a row cannot resume its chain (None when it can)."""
    if _STATE not in row:
        return f"no '{_STATE}' (the chain cannot resume from it)"
    state = row[_STATE]
    if state is None:
        return None
    if not isinstance(state, dict) or not state:
        return f"'{_STATE}' is {type(state).__name__}, not an object of number lists"
    for name, values in state.items():
        if not isinstance(values, list) or not all(_is_number(v) for v in values):
            return f"'{_STATE}.{name}' is not a list of numbers"
    return None


def _stored_row(out: Path, key: PointKey) -> dict[str, Any] | None:
    """The usable stored row of ``key``; a wrong file is reported (warning) and ignored."""
    path = point_path(out, key)
    row = _load(path)
    if row is None and path.is_file():
        reason = "not valid JSON"
    elif row is None:
        return None
    else:
        reason = row_problem(row, key) or _state_problem(row)
        if reason is None:
            return row
    warnings.warn(f"{path}: {reason}; the point is recomputed", SweepFileWarning, stacklevel=3)
    return None


def plan_points(
    specs: Iterable[str],
    points: int,
    methods: Iterable[str],
    factory: Callable = build_problem,
    robot: str | None = None,
) -> list[PointKey]:
    """All point keys of a sweep, in a stable order (task, method, sweep order).

    The fingerprint of a task's keys hashes its file, its robot model, the factory,
    the chain rule and ``points`` (a point's warm start comes from its chain
    neighbours). With ``robot`` every task runs on that arm and is named
    ``<task>@<robot file stem>``, as :mod:`studies.pareto` names its folder.
    """
    keys = []
    plan = f"{factory.__module__}.{factory.__qualname__}|{CHAIN_RULE}|{int(points)}".encode()
    seen: dict[str, tuple[str, str]] = {}  # task name -> (fingerprint, spec)
    for spec in (TaskRef(str(s), robot) for s in specs):
        task = spec.load()
        name = run_tag(task, robot)
        fingerprint = hashlib.sha256(task.fingerprint.encode() + plan).hexdigest()[:12]
        if name in seen:
            first_fingerprint, first_spec = seen[name]
            if first_fingerprint != fingerprint:
                raise ValueError(
                    f"two different task files define the task name {name!r}: "
                    f"{first_spec!r} and {str(spec)!r}"
                )
            continue  # the same task given twice (same files): planned, and run, once
        seen[name] = (fingerprint, str(spec))
        for method in methods:
            for parameter in sweep_parameters(method, points):
                keys.append(PointKey(name, method, float(parameter), spec, fingerprint))
    return keys


def run_sweep(
    specs: Iterable[str],
    *,
    points: int = 21,
    methods: Iterable[str] = ("weighted", "epsilon"),
    out: Path = DEFAULT_OUT,
    workers: int = 1,
    client=None,
    factory: Callable = build_problem,
    retry_failed: bool = False,
    progress: bool = True,
    robot: str | None = None,
) -> pd.DataFrame:
    """Run (or resume) a sweep; every point is saved as soon as it finishes.

    Parameters
    ----------
    specs : iterable of str
        Task names or task-file paths.
    robot : str, optional
        Run every task on this arm (built-in name, TOML or URDF path) instead of its own;
        the tasks are then named ``<task>@<robot file stem>``.
    points : int
        Points per task and method.
    methods : iterable of {"weighted", "epsilon"}
    out : Path
        Output folder (see the module docstring for the layout).
    workers : int
        Local worker processes, at most one per point still to solve; 1 runs serially
        in this process.
    client : dask.distributed.Client, optional
        Run the points on this Dask cluster instead of local processes.
    factory : callable
        ``factory(task) -> problem`` (default: :func:`studies._common.build_problem`);
        must be picklable for process/Dask workers.
    retry_failed : bool
        Recompute points recorded as failed.
    progress : bool
        Show a tqdm progress bar.

    Returns
    -------
    pandas.DataFrame
        All points of the sweep (from their files), see :func:`collect`.
    """
    check_environment()  # a bad setting is refused before anything is planned or written
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    remove_stale_temp(out)
    keys = plan_points(specs, points, tuple(methods), factory, robot)
    runs = []
    for chain in _plan_chains(keys, points):
        rows = [_stored_row(out, key) for key in chain.keys]  # warns about every bad file
        for row in rows:
            if row is None or (retry_failed and not row["success"]):
                break
            chain.state = row[_STATE]
            chain.position += 1
        if chain.position < len(chain.keys):
            runs.append(chain)
    from tqdm.auto import tqdm

    done = len(keys) - sum(len(chain.keys) - chain.position for chain in runs)
    bar = tqdm(total=len(keys), initial=done, disable=not progress, desc="sweep", unit="pt")
    # no more processes than points to solve (each chain runs one point at a time)
    slots = _Slots(min(workers, max(len(keys) - done, 1)), client)
    completed = False
    try:
        _drive(slots, runs, factory, out, bar)
        completed = True
    finally:
        slots.close(cancel=not completed)
        bar.close()
    return collect(out, keys)


@dataclass
class _ChainRun:
    """Driver-side progress of one chain (mutable bookkeeping, never returned)."""

    keys: tuple[PointKey, ...]
    anchor: int
    position: int = 0  # index of the next point to solve
    state: Any = None  # primal-dual point after the last solved point (None: the anchor)
    anchors: _Anchors | None = None


def _plan_chains(keys: list[PointKey], points: int) -> list[_ChainRun]:
    """The keys of each (task, method) as the chains of :func:`optim.pareto.front_chains`."""
    groups: dict[tuple[str, str], dict[float, PointKey]] = {}
    for key in keys:
        groups.setdefault((key.task, key.method), {})[key.parameter] = key
    return [
        _ChainRun(tuple(by_parameter[p] for p in chain.parameters), chain.anchor)
        for (_, method), by_parameter in groups.items()
        for chain in front_chains(method, points)
    ]


class _Slots:
    """Where the driver's calls run: one slot per worker, each taking one call at a time.

    ``workers`` = 1: this process (a call runs when submitted); more: one
    single-process pool per slot, so the driver chooses the worker of each call and
    keeps a task's points on the workers that have built its problem. With a Dask
    ``client``, calls go to the cluster, which schedules them itself.
    """

    def __init__(self, workers: int = 1, client=None) -> None:
        self.client = client.get_executor(pure=False) if client is not None else None
        local = client is None and workers > 1
        self.pools = [ProcessPoolExecutor(max_workers=1) if local else None
                      for _ in range(workers if local else 1)]  # fmt: skip
        self.built: list[set[TaskRef]] = [set() for _ in self.pools]  # task specs per slot
        self.idle = list(range(len(self.pools)))

    def submit(self, slot: int, fn, *args) -> Future:
        """Run ``fn(*args)`` on ``slot``; a call that cannot start gives a failed future."""
        future: Future = Future()
        try:
            if self.client is not None:
                return self.client.submit(fn, *args)
            if self.pools[slot] is not None:
                return self.pools[slot].submit(fn, *args)
            future.set_result(fn(*args))
        except Exception as exc:  # e.g. BrokenProcessPool after a worker died
            future.set_exception(exc)
        return future

    def restart(self, slot: int) -> None:
        """A fresh process for a slot whose worker died (its pool is broken for good)."""
        self.pools[slot].shutdown(wait=False, cancel_futures=True)
        self.pools[slot] = ProcessPoolExecutor(max_workers=1)
        self.built[slot] = set()

    def close(self, cancel: bool) -> None:
        for pool in self.pools:
            if pool is not None:
                pool.shutdown(wait=True, cancel_futures=cancel)


def _pick(jobs: list, built: set[TaskRef], in_flight: set[TaskRef]):
    """The job an idle slot takes (index into ``jobs``), or a spec to build meanwhile.

    First the next point of a chain whose problem the slot has built (the chain it
    just advanced comes first in ``jobs``), then a task's anchors, then any point
    (the slot builds its problem: load balance); with nothing ready, the slot builds
    a problem whose anchors are being solved elsewhere, to be ready for its points.
    """
    preferences = (
        lambda kind, spec: kind == "point" and spec in built,
        lambda kind, spec: kind == "anchors",
        lambda kind, spec: kind == "point",
    )
    for wanted in preferences:
        for index, (kind, _, spec) in enumerate(jobs):
            if wanted(kind, spec):
                return index
    missing = sorted(in_flight - built, key=str)
    return missing[0] if missing else None


def _drive(slots: _Slots, runs: list[_ChainRun], factory, out: Path, bar) -> None:
    """Advance every chain one point at a time on ``slots``, saving each point.

    Per task, the anchors are solved first (one call); then each chain's next point
    is submitted as soon as its previous one is saved, with that point's state.
    """
    tasks: dict[str, list[_ChainRun]] = {}
    for chain in runs:
        tasks.setdefault(chain.keys[0].spec, []).append(chain)
    jobs: list[tuple[str, Any, str]] = [("anchors", c, spec) for spec, c in tasks.items()]
    pending: dict[Future, tuple[str, Any, int]] = {}
    solving_anchors: set[str] = set()

    def dispatch() -> None:
        while jobs and slots.client is not None:  # Dask: everything ready, now
            kind, item, spec = jobs.pop(0)
            fn, args = _call(kind, item, spec)
            pending[slots.submit(0, fn, *args)] = (kind, item, 0)
        while slots.idle and slots.client is None:
            slot = slots.idle[0]
            choice = _pick(jobs, slots.built[slot], solving_anchors)
            if choice is None:
                return
            slots.idle.pop(0)
            if isinstance(choice, TaskRef):  # build ahead: nothing to solve yet
                kind, item, spec = "build", None, choice
            else:
                kind, item, spec = jobs.pop(choice)
            if kind == "anchors":
                solving_anchors.add(spec)
            slots.built[slot].add(spec)
            fn, args = _call(kind, item, spec)
            pending[slots.submit(slot, fn, *args)] = (kind, item, slot)

    def _call(kind, item, spec):
        if kind == "anchors":
            return _run_anchors, (spec, factory)
        if kind == "build":
            return _prepared_only, (spec, factory)
        key = item.keys[item.position]
        return _run_link, (key, factory, item.anchors, item.anchor, item.state)

    def finish(chain: _ChainRun, row: dict[str, Any], state) -> None:
        if row["status"] == _ENVIRONMENT:
            raise SweepEnvironmentError(
                f"{row['task']}: {row['message']} (not a property of the point: nothing saved "
                "for it; fix the environment and rerun the same command)"
            )
        _save(out, chain.keys[chain.position], {**row, _STATE: state})
        bar.update()
        chain.position += 1
        chain.state = state

    try:
        dispatch()
        while pending:
            finished = [f for f in pending if f.done()] or wait(
                pending, return_when=FIRST_COMPLETED)[0]  # fmt: skip
            for future in finished:
                kind, item, slot = pending.pop(future)
                slots.idle.append(slot)
                if kind == "build":
                    continue
                if kind == "anchors":
                    solving_anchors.discard(item[0].keys[0].spec)
                    try:
                        anchors = future.result()
                    except Exception as exc:  # a crashed worker
                        message = f"{type(exc).__name__}: {exc}"
                        anchors = _Anchors(None, None, message, "WorkerError")
                        if isinstance(exc, BrokenProcessPool):
                            slots.restart(slot)
                    ready = []
                    for chain in item:
                        chain.anchors = anchors
                        if anchors.error is None:
                            ready.append(("point", chain, chain.keys[0].spec))
                            continue
                        while chain.position < len(chain.keys):  # nothing can be solved
                            key = chain.keys[chain.position]
                            row = _failed_worker_row(key, anchors.error, anchors.status)
                            finish(chain, row, None)
                    jobs[:0] = ready
                    continue
                chain = item
                try:
                    row, state = future.result()
                except Exception as exc:  # a crashed worker is a failed point
                    row, state = _failed_worker_row(chain.keys[chain.position], exc), chain.state
                    if isinstance(exc, BrokenProcessPool):
                        slots.restart(slot)
                finish(chain, row, state)
                if chain.position < len(chain.keys):
                    jobs.insert(0, ("point", chain, chain.keys[0].spec))  # continue it first
            dispatch()
    except BaseException:
        for future in pending:
            future.cancel()
        raise


def _failed_worker_row(key: PointKey, exc, status: str = "WorkerError") -> dict[str, Any]:
    message = exc if isinstance(exc, str) else f"{type(exc).__name__}: {exc}"
    return {
        "success": False,
        "status": status,
        "message": message,
        "method": key.method,
        "parameter": key.parameter,
        "task": key.task,
    }


def collect(out: Path, keys: Iterable[PointKey]) -> pd.DataFrame:
    """Gather the saved points of a plan into one frame and write ``<task>/front.csv``.

    Only the files of ``keys`` are read (points of other plans or of older task
    files in the same folder are ignored); missing points, and stored files that are
    wrong (:func:`row_problem`; a :class:`SweepFileWarning` names each), are skipped.
    Rows are sorted by task, method and sweep order; ``dominated``/``on_front`` are
    computed per task and method.
    """
    out = Path(out)
    by_task: dict[str, list[dict[str, Any]]] = {}
    for key in keys:
        row = _stored_row(out, key)
        if row is not None:
            row = {name: value for name, value in row.items() if name != _STATE}
            by_task.setdefault(key.task, []).append({**row, "fingerprint": key.fingerprint})
    frames = []
    for name in sorted(by_task):
        frame = pd.DataFrame(by_task[name])
        frame["task"] = name
        parts = []
        for method, part in frame.groupby("method", sort=True):
            ascending = method != "weighted"
            part = part.sort_values("parameter", ascending=ascending, ignore_index=True)
            parts.append(flag_dominated(part))
        frame = pd.concat(parts, ignore_index=True)
        write_frame_atomic(frame, out / name / "front.csv")
        frames.append(frame)
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()


def main(argv: list[str] | None = None) -> int:
    parser = make_parser("python -m studies.sweep", __doc__)
    parser.add_argument(
        "--tasks", nargs="+", required=True, type=task_spec, help="task names or TOML files"
    )
    parser.add_argument(
        "--points", type=front_points, default=21, help="points per task and method"
    )
    parser.add_argument(
        "--method", choices=["weighted", "epsilon", "both"], default="both", help="sweep(s) to run"
    )
    parser.add_argument(
        "--workers",
        type=int_at_least(1, MAX_LOCAL_WORKERS),
        default=DEFAULT_WORKERS,
        help="local worker processes (1: serial; at most one per point to solve); "
        "ignored with --scheduler",
    )
    parser.add_argument(
        "--scheduler",
        help="Dask scheduler address, e.g. tcp://host:8786 (default: none, local workers)",
    )
    parser.add_argument(
        "--connect-timeout",
        type=positive_float,
        default=5.0,
        help="seconds to wait for the --scheduler before giving up",
    )
    parser.add_argument("--out", type=output_dir, default=DEFAULT_OUT, help="output folder")
    parser.add_argument(
        "--retry-failed", action="store_true", help="recompute points recorded as failed"
    )
    add_robot_option(parser)
    args = parser.parse_args(argv)
    for spec in args.tasks if args.robot is not None else ():
        load_task_or_exit(parser, spec, args.robot)  # one line now, not a failed sweep
    methods = ("weighted", "epsilon") if args.method == "both" else (args.method,)
    client = None
    if args.scheduler:
        client = connect_scheduler(parser, args.scheduler, args.connect_timeout)
    where = f"Dask scheduler {args.scheduler}" if client else f"{args.workers} local worker(s)"
    print(f"sweep of {len(args.tasks)} task(s) on {where}, writing to {args.out}/", flush=True)
    start = time.perf_counter()
    try:
        frame = run_sweep(
            args.tasks,
            points=args.points,
            methods=methods,
            out=args.out,
            workers=args.workers,
            client=client,
            retry_failed=args.retry_failed,
            robot=args.robot,
        )
    except (SweepEnvironmentError, EnvironmentSettingError, CompileError) as exc:
        parser.error(" ".join(str(exc).split()))
    except KeyboardInterrupt:
        message = "interrupted: finished points are saved; rerun the same command to resume"
        print(f"\n{message}", file=sys.stderr)
        return 130
    finally:
        if client is not None:
            client.close()
    wall = time.perf_counter() - start
    ok = int(frame["success"].sum()) if len(frame) else 0
    print(f"{len(frame)} points ({ok} successful) in {args.out} — {wall:.1f} s")
    for name, part in frame.groupby("task"):
        failed = part[~part["success"].astype(bool)]
        print(
            f"  {name}: {len(part)} points, {len(failed)} failed -> {args.out / name / 'front.csv'}"
        )
        for _, row in failed.iterrows():
            print(f"    {row['method']} {row['parameter']:.4f}: {row['status']}: {row['message']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
