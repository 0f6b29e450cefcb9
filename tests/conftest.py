"""Shared fixtures. Tests are seeded and fast; matplotlib never opens a window."""

from __future__ import annotations

import os
from pathlib import Path

try:
    import fcntl
except ImportError:  # pragma: no cover - Windows
    fcntl = None

from studies import BLAS_THREAD_VARIABLES  # first, before numpy: one BLAS thread per process

# (studies/__init__.py): the pytest-xdist workers are the parallelism; a BLAS pool per
# worker would oversubscribe the cores with threads spinning in sched_yield. Subprocesses
# (studies.sweep's workers, the notebook's kernel) inherit it.
assert all(os.environ.get(name) for name in BLAS_THREAD_VARIABLES)

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from hypothesis import settings  # noqa: E402

os.environ.setdefault("MPLBACKEND", "Agg")
# Compiled node derivatives (the default where a C compiler is found) at -O0: on a fresh
# machine 2.8 s of compiling for the first robot and 1.3 s for each other, against 8.3 s
# and 4.4 s at -O1; the same bits (tests/test_compiled.py). Subprocesses inherit it.
os.environ.setdefault("TIME_ENERGY_COMPILE_LEVEL", "-O0")

# CI runs reproducible property tests (same examples every run, failing input
# printed); locally hypothesis keeps exploring new examples.
settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")

import kinematics  # noqa: E402 - after the backend and profile are set

#: Test files by their CPU time, longest first (``--durations=0`` of the whole suite,
#: 2026-12-17): the workers take the groups below in this order, so the long files start
#: at once and the short ones fill the end, instead of one long file running alone on one
#: core at the end. A file not listed keeps its place after these; a stale entry costs
#: balance, never a result.
_LONGEST_FILES = (
    "test_robot_sources_end_to_end.py", "test_guide.py", "test_determinism.py",
    "test_optim.py", "test_torque_and_golden.py", "test_figures.py", "test_optim_lifted.py",
    "test_energy_objective.py", "test_studies_smoke.py", "test_compiled.py",
    "test_via_points.py", "test_first_run.py", "test_families.py", "test_lower_bound.py",
    "test_families_study.py", "test_custom_limit.py", "test_corners.py", "test_sweep.py",
    "test_docs.py", "test_path_problem.py", "test_readme.py", "test_notebook.py",
)  # fmt: skip


def _group(item: pytest.Item) -> str | None:
    """The pytest-xdist group (``--dist loadgroup``, pyproject.toml) of a test, or None.

    A test of one shipped task through ``shipped_problem`` (parametrised by ``task`` or
    ``name``) goes with every other such test of that task, so the task's problem and its
    single-objective optima are solved once per run, not once per worker that meets one
    (tests/test_optim.py and tests/test_torque_and_golden.py both read long_path's). A
    test that uses a module- or class-scoped fixture of its own file goes with its file,
    so that fixture is computed once, not by both workers (so does one that takes
    ``request``: it may ask for such a fixture by name). Every other test is sent alone.
    """
    params = getattr(getattr(item, "callspec", None), "params", {})
    task = params.get("task", params.get("name"))
    if "shipped_problem" in item.fixturenames and isinstance(task, str):
        return f"shipped_{task}"
    if "request" in item._fixtureinfo.argnames:
        return item.path.name
    module = item.nodeid.split("::", 1)[0]
    for definitions in item._fixtureinfo.name2fixturedefs.values():
        for definition in definitions:
            if definition.scope in ("module", "class") and definition.baseid.startswith(module):
                return item.path.name
    return None


def pytest_collection_modifyitems(config, items) -> None:
    """Group the tests (:func:`_group`, unless marked ``xdist_group`` already) and put the
    longest files first (a stable sort: the order within a file is kept)."""
    rank = {name: i for i, name in enumerate(_LONGEST_FILES)}
    for item in items:
        group = None if any(item.iter_markers("xdist_group")) else _group(item)
        if group is not None:
            item.add_marker(pytest.mark.xdist_group(group))
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))


@pytest.fixture(scope="session")
def rb08a3() -> kinematics.Robot:
    return kinematics.load_robot("rb08a3")


@pytest.fixture(scope="session")
def puma560() -> kinematics.Robot:
    return kinematics.load_robot("puma560")


@pytest.fixture(params=["rb08a3", "puma560"], scope="session")
def robot(request) -> kinematics.Robot:
    return kinematics.load_robot(request.param)


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20261213)


@pytest.fixture(scope="session")
def shipped_problem():
    """``shipped_problem(name)``: the task's default problem, built once per test session.

    Safe to share: with the default (deterministic) warm starts a solve's result does not
    depend on what the problem solved before (tests/test_determinism.py).
    """
    from studies.tasks import load_task

    cache: dict = {}

    def get(name: str):
        if name not in cache:
            cache[name] = load_task(name).problem()
        return cache[name]

    return get


@pytest.fixture
def rne_calls(monkeypatch) -> list[int]:
    """Sample counts of every ``rne`` call that ``kinematics.energy`` makes."""
    import kinematics.energy as energy_module
    from kinematics.dynamics import rne

    sizes: list[int] = []

    def counted(robot, q, *args, **kwargs):
        sizes.append(int(np.shape(q)[0]))
        return rne(robot, q, *args, **kwargs)

    monkeypatch.setattr(energy_module, "rne", counted)
    return sizes


#: The main job on paper_joints123 with 3 points (both methods): the folder the tests of
#: ``studies.pareto``'s outputs and of the README's export command read.
SMALL_PARETO_ARGV = ["--task", "paper_joints123", "--points", "3"]


@pytest.fixture(scope="session")
def small_pareto_study(tmp_path_factory) -> Path:
    """``python -m studies.pareto --task paper_joints123 --points 3``'s folder, computed once
    per test run: the pytest-xdist workers share it through a lock file (pytest-xdist's
    recipe for a session fixture run once), so its 6 solves, figures and trajectory files
    are paid once, not by every worker that reads them. Read it, never write into it (copy
    it first). Without ``fcntl`` (Windows) every worker computes its own."""
    from studies import pareto

    root = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER") and fcntl is not None:
        root = root.parent  # this run's folder, above every worker's own
    out, done = root / "small_pareto_study", root / "small_pareto_study.done"
    with open(root / "small_pareto_study.lock", "w") as lock:
        if fcntl is not None:
            fcntl.flock(lock, fcntl.LOCK_EX)  # released when the file is closed
        if not done.is_file():
            assert pareto.main([*SMALL_PARETO_ARGV, "--out", str(out)]) == 0
            done.touch()
    return out
