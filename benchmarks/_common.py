"""Helpers shared by the benchmark scripts (run as ``python benchmarks/<name>.py``).

* :func:`checkout`: a git revision of this repository as a temporary worktree;
* :func:`run_worker`: call a worker function of a benchmark script in a fresh process
  that imports the packages (``kinematics``, ``optim``, …) of a given tree, and collect
  the rows it yields (JSON);
* :func:`dense_worst_ratio`, :func:`uptime`: measurement helpers.
"""

from __future__ import annotations

import contextlib
import importlib.util
import json
import os
import subprocess
import sys
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
#: prefix of the stdout lines that carry a worker's rows (anything else is passed on)
_ROW = "@@row "


@contextlib.contextmanager
def checkout(rev: str) -> Iterator[Path]:
    """Check ``rev`` out into a temporary ``git worktree --detach``; yield its path.

    The worktree (and its git metadata) is removed at exit, also after an error.
    """
    git = ["git", "-C", str(ROOT)]
    with tempfile.TemporaryDirectory(prefix=f"bench_{rev}_") as tmp:
        tree = Path(tmp) / "tree"
        subprocess.run([*git, "worktree", "add", "--detach", "-q", str(tree), rev], check=True)
        try:
            yield tree
        finally:
            subprocess.run([*git, "worktree", "remove", "--force", str(tree)], check=False)


def run_worker(
    tree: Path,
    worker: Callable[..., Iterator[dict]],
    /,
    *,
    env: dict[str, str] | None = None,
    on_row: Callable[[dict], None] | None = None,
    **kwargs,
) -> list[dict]:
    """Rows of ``worker(**kwargs)`` run in a new Python process on the code of ``tree``.

    The child runs with ``PYTHONPATH=<tree>`` and ``cwd=<tree>`` (plus ``env``), loads the
    module that defines ``worker`` (a benchmark script of *this* checkout) from its file,
    and calls it; the worker yields JSON-serialisable dicts, each sent back as one line
    (``on_row`` is called on each as it arrives, e.g. for progress). Before exiting, the
    child checks that every imported package which ``tree`` also has came from ``tree``.

    Raises
    ------
    RuntimeError
        When the worker exits with a non-zero status.
    """
    script = Path(sys.modules[worker.__module__].__file__).resolve()
    command = [sys.executable, str(Path(__file__).resolve()), str(script), worker.__name__,
               json.dumps(kwargs)]  # fmt: skip
    child_env = os.environ | {"PYTHONPATH": str(tree)} | (env or {})
    rows = []
    with subprocess.Popen(command, stdout=subprocess.PIPE, text=True, cwd=tree,
                          env=child_env) as proc:  # fmt: skip
        for line in proc.stdout:
            if not line.startswith(_ROW):
                print(line, end="", file=sys.stderr)
                continue
            row = json.loads(line[len(_ROW) :])
            rows.append(row)
            if on_row is not None:
                on_row(row)
    if proc.returncode:
        raise RuntimeError(f"{worker.__name__} on {tree} failed with exit status "
                           f"{proc.returncode}")  # fmt: skip
    return rows


def _child(script: str, name: str, kwargs: str) -> None:
    """Entry point of :func:`run_worker`'s process."""
    sys.path.insert(0, str(Path(script).parent))  # the script's own imports (_common)
    spec = importlib.util.spec_from_file_location("_bench_worker", script)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    for row in getattr(module, name)(**json.loads(kwargs)):
        print(_ROW + json.dumps(row), flush=True)
    tree = Path.cwd().resolve()
    for package, mod in list(sys.modules.items()):
        if "." not in package and (tree / package / "__init__.py").exists():
            origin = Path(mod.__file__).resolve()
            if tree not in origin.parents:
                raise RuntimeError(f"{package} was imported from {origin}, not from {tree}")


def dense_worst_ratio(trajectory, limits, period_s: float = 2e-3) -> float:
    """Largest |q^(k)| / limit (k = 1, 2, 3) on a ``period_s`` grid plus the breakpoints."""
    t = np.union1d(np.arange(0.0, trajectory.duration, period_s), trajectory.breakpoints)
    return max(
        float(np.max(np.abs(trajectory.evaluate(t, k)) / lim))
        for k, lim in ((1, limits.velocity), (2, limits.acceleration), (3, limits.jerk))
    )


def uptime() -> str:
    """The machine load (``uptime``, else ``/proc/loadavg``), for the benchmark's record."""
    try:
        return subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    except OSError:
        return "load " + Path("/proc/loadavg").read_text().strip()


if __name__ == "__main__":
    _child(*sys.argv[1:])
