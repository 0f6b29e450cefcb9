"""Shared fixtures. Tests are seeded and fast; matplotlib never opens a window."""

from __future__ import annotations

import os
from pathlib import Path

try:
    import fcntl
except ImportError:  # pragma: no cover - Windows
    fcntl = None

import numpy as np
import pytest
from hypothesis import settings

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
