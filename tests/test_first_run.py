"""The first run says what it does: a line at once, a compile announced, steps, wall time."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from optim import _compiled
from studies import pareto

ROOT = Path(__file__).resolve().parents[1]
#: 4 of paper_joints123's waypoints: the same robot and energy model, so the same
#: derivatives to compile and announce, at about half the solves of the 7 waypoints
SMALL = str(ROOT / "tests" / "data" / "paper_joints123_first4.toml")


def test_the_main_job_says_something_within_a_second(tmp_path):
    env = dict(os.environ, TIME_ENERGY_CACHE_DIR=str(tmp_path / "cache"), PYTHONPATH=str(ROOT))
    command = [sys.executable, "-u", "-m", "studies.pareto", "--task", "paper_joints123",
               "--points", "2", "--out", str(tmp_path / "out")]  # fmt: skip
    start = time.perf_counter()
    process = subprocess.Popen(command, cwd=ROOT, env=env, stdout=subprocess.PIPE, text=True)
    try:
        first = process.stdout.readline()
        elapsed = time.perf_counter() - start
    finally:
        process.kill()  # only its first line is under test
        process.wait()
    assert first.startswith("studies.pareto: loading"), first
    assert elapsed < 1.0, f"first line after {elapsed:.2f} s"


@pytest.fixture
def instant_compile(monkeypatch, tmp_path):
    """``compiled`` made instant: it marks the library as built and returns the VM
    function (same bits), so the announcement logic runs without a C compiler's time;
    the figures (tests/test_figures.py) are skipped."""
    monkeypatch.setenv("TIME_ENERGY_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setenv("TIME_ENERGY_COMPILE", "1")
    monkeypatch.setattr(_compiled, "_compiler", lambda: "cc")

    def compiled(function):
        library = _compiled._library(function)[0]
        library.parent.mkdir(parents=True, exist_ok=True)
        library.touch()  # cached as a real build records it: its size and SHA-256
        _compiled._sidecar(library).write_text(_compiled._fingerprint(library))
        return function

    monkeypatch.setattr(_compiled, "compiled", compiled)
    for name in ("plot_front", "plot_profiles", "plot_normalised_profiles", "plot_robot"):
        monkeypatch.setattr(pareto._figures, name, lambda *a, **k: None)  # tested elsewhere


def test_a_first_compile_is_announced_before_it_starts_and_then_timed(
    instant_compile, tmp_path, capsys
):
    argv = ["--task", SMALL, "--points", "2", "--out", str(tmp_path / "a")]
    assert pareto.main(argv) == 0
    lines = capsys.readouterr().out.splitlines()
    announce = [i for i, line in enumerate(lines) if line.startswith("compiling derivatives")]
    assert announce, "no compile announcement"
    first = lines[announce[0]]
    cache = str(tmp_path / "cache")
    assert first.startswith("compiling derivatives for GSK RB08A3 (torque_squared energy) once")
    assert first.endswith(f"; cached in {cache}") and " s; cached" in first
    assert "about " in first
    done = [i for i, line in enumerate(lines) if line.startswith("compiled ")]
    assert len(done) == len(announce) and all(d > a for a, d in zip(announce, done, strict=True))
    steps = [line for line in lines if line.startswith("[")]
    for what in ("building the problem", "writing front.csv", "drawing pareto_front.png",
                 "drawing profiles.png", "drawing robot.png", "done: wall time"):  # fmt: skip
        assert any(what in line for line in steps), what
    # the announcement comes after "building" and before the front is written
    build = next(i for i, line in enumerate(lines) if "building the problem" in line)
    write = next(i for i, line in enumerate(lines) if "writing front.csv" in line)
    assert build < announce[0] < write
    assert lines[-1].startswith("wall time ") and lines[-1].endswith(
        "s, from start to the last file"
    )

    # a second run finds everything cached and says nothing about compiling
    assert pareto.main(["--task", SMALL, "--points", "2", "--out", str(tmp_path / "b")]) == 0
    assert "compiling derivatives" not in capsys.readouterr().out
