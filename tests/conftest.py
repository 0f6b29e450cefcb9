"""Shared fixtures. Tests are seeded and fast; matplotlib never opens a window."""

from __future__ import annotations

import os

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
