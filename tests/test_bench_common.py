"""benchmarks/_common.py: a worker runs on the code of the tree it is given."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"
sys.path.insert(0, str(BENCHMARKS))
import _common  # noqa: E402


def _marked_rows(count: int):
    """Worker: the marker of the ``kinematics`` package it imports, ``count`` times."""
    import kinematics

    for i in range(count):
        yield {"i": i, "mark": getattr(kinematics, "MARK", "installed"), "nan": float("nan")}


def _failing():
    yield {"i": 0}
    raise ValueError("worker failed on purpose")


def _fake_tree(tmp_path: Path, body: str) -> Path:
    package = tmp_path / "kinematics"
    package.mkdir()
    (package / "__init__.py").write_text(body)
    return tmp_path


def test_run_worker_imports_the_given_tree_and_returns_every_row(tmp_path):
    tree = _fake_tree(tmp_path, 'MARK = "fake tree"\n')
    seen = []
    rows = _common.run_worker(tree, _marked_rows, on_row=seen.append, count=3)
    assert [r["i"] for r in rows] == [0, 1, 2]
    assert {r["mark"] for r in rows} == {"fake tree"}  # not the installed package
    assert all(r["nan"] != r["nan"] for r in rows)  # NaN survives the JSON round trip
    assert seen == rows


def test_run_worker_raises_when_the_worker_fails(tmp_path):
    tree = _fake_tree(tmp_path, "")
    with pytest.raises(RuntimeError, match=r"_failing on .* failed with exit status 1"):
        _common.run_worker(tree, _failing)
