"""Shared command-line behaviour of the studies and benchmarks.

Every ``python -m studies.<name>`` builds its parser with :func:`make_parser`, so that

* the usage line reads ``python -m studies.<name>``;
* every option's help shows its default (:class:`HelpFormatter`);
* bad arguments give a one-line argparse error (exit status 2), not a traceback: the
  ``type=`` checkers below raise :class:`argparse.ArgumentTypeError`, and
  :func:`connect_scheduler` calls ``parser.error``;
* a bad value of an environment variable of the optimiser (``$TIME_ENERGY_COMPILE``,
  ``$TIME_ENERGY_COMPILE_LEVEL``, see :mod:`optim._compiled`) is the same one-line error
  once the arguments are parsed, before any work starts.
"""

from __future__ import annotations

import argparse
import logging
import os
import sys
from pathlib import Path

from optim._compiled import CompileError, EnvironmentSettingError, check_environment
from optim.pareto import MAX_FRONT_POINTS
from studies.tasks import load_task

__all__ = [
    "HelpFormatter",
    "add_robot_option",
    "connect_scheduler",
    "int_at_least",
    "load_task_or_exit",
    "make_parser",
    "output_dir",
    "positive_float",
    "positive_int",
    "print_optimiser_messages",
    "run_tag",
    "task_spec",
]


class HelpFormatter(argparse.ArgumentDefaultsHelpFormatter, argparse.RawDescriptionHelpFormatter):
    """Shows ``(default: …)`` after every option's help and keeps the description's layout.

    Required options and options whose default is ``None`` get no suffix: their help
    text says what happens when they are not given.
    """

    def _get_help_string(self, action: argparse.Action) -> str:
        if action.required or action.default is None:
            return action.help or ""
        return super()._get_help_string(action)


_MESSAGES = "optim"  # the optimiser's INFO messages: a first compile and its wall time


def print_optimiser_messages() -> None:
    """Print the optimiser's INFO log lines (``optim.*``: "compiling derivatives for …
    once, about N s; cached in …") to stdout, once per process; every study's
    :func:`make_parser` calls it, so a first compile is never silent."""
    logger = logging.getLogger(_MESSAGES)
    if not any(isinstance(h, _Stdout) for h in logger.handlers):
        logger.addHandler(_Stdout())
    logger.setLevel(logging.INFO)


class _Stdout(logging.Handler):
    """Prints a record's message to the current ``sys.stdout`` (flushed at once)."""

    def emit(self, record: logging.LogRecord) -> None:
        print(record.getMessage(), file=sys.stdout, flush=True)


class _Parser(argparse.ArgumentParser):
    """Checks the optimiser's environment variables once the arguments are parsed."""

    def parse_args(self, args=None, namespace=None):
        parsed = super().parse_args(args, namespace)
        try:
            check_environment()
        except (EnvironmentSettingError, CompileError) as exc:
            self.error(" ".join(str(exc).split()))
        return parsed


def make_parser(prog: str, doc: str | None, solves: bool = True) -> argparse.ArgumentParser:
    """An :class:`argparse.ArgumentParser` with ``prog`` and the module docstring.

    Parameters
    ----------
    prog : str
        The usage name, e.g. ``"python -m studies.pareto"``.
    doc : str
        The module docstring; its first paragraph becomes the description.
    solves : bool
        The command runs the optimiser: ``parse_args`` also checks its environment
        variables (``optim._compiled.check_environment``), exit 2 naming the variable.
    """
    description = (doc or "").strip().split("\n\n")[0]
    print_optimiser_messages()
    kind = _Parser if solves else argparse.ArgumentParser
    return kind(prog=prog, description=description, formatter_class=HelpFormatter)


def int_at_least(minimum: int, maximum: int | None = None):
    """An argparse ``type``: an integer ≥ ``minimum`` (and ≤ ``maximum`` when given)."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be an integer, got {text!r}") from None
        if value < minimum or (maximum is not None and value > maximum):
            most = "" if maximum is None else f" and <= {maximum}"
            raise argparse.ArgumentTypeError(f"must be an integer >= {minimum}{most}, got {value}")
        return value

    parse.__name__ = f"int>={minimum}"
    return parse


positive_int = int_at_least(1)
#: a front's ``--points``: 2 to :data:`optim.MAX_FRONT_POINTS`
front_points = int_at_least(2, MAX_FRONT_POINTS)

#: The default ``--workers`` of the studies that solve on local processes: two, or one
#: on a one-core machine
DEFAULT_WORKERS = min(2, os.cpu_count() or 1)


def positive_float(text: str) -> float:
    """An argparse ``type``: a finite number > 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number, got {text!r}") from None
    if not (value > 0 and value < float("inf")):
        raise argparse.ArgumentTypeError(f"must be finite and > 0, got {text}")
    return value


def task_spec(text: str) -> str:
    """An argparse ``type``: a task name or file that loads; returns the text unchanged.

    The task is loaded once here, so that a missing or invalid task is an argparse
    error naming the task (and, for a bad file, the key) before any work starts.
    """
    try:
        load_task(text)
    except (ValueError, OSError) as exc:
        raise argparse.ArgumentTypeError(" ".join(str(exc).split())) from None
    return text


def add_robot_option(parser: argparse.ArgumentParser) -> None:
    """``--robot``: run the task on another arm (a built-in name, a TOML or a URDF path)."""
    parser.add_argument(
        "--robot",
        help="run the task on this arm (built-in name, TOML or URDF path; default: the task's)",
    )


def load_task_or_exit(parser: argparse.ArgumentParser, spec: str, robot: str | None = None):
    """The task ``spec`` on ``robot`` (default: the task's own), or ``parser.error`` (exit 2).

    Loading on another arm can fail where the task file alone loads (waypoints outside
    that arm's limits, a model without dynamics, a URDF that does not parse): the one-line
    message names the cause.
    """
    try:
        task = load_task(spec, robot=robot)
    except (ValueError, OSError) as exc:
        where = "" if robot is None else f" (on robot {robot!r})"
        parser.error(f"task {spec!r}{where}: " + " ".join(str(exc).split()))
    if task.written_for:  # the task's limit scale now applies to another arm: say so
        print(f"note: task {task.name} was written for {task.written_for}; running it on "
              f"{task.robot.name} with {task.limits_note}")  # fmt: skip
    return task


def run_tag(task, robot: str | None) -> str:
    """The output folder name of a task run: ``<task>`` or ``<task>@<robot file stem>``."""
    return task.name if robot is None else f"{task.name}@{Path(robot).stem}"


def output_dir(text: str) -> Path:
    """An argparse ``type``: a folder to write into (missing is fine, a file is not, nor a
    file on the way to it: the folders are made after the solves). An empty or blank
    ``text`` is refused: ``Path("")`` is ``.``, and a study would write into the current
    folder, mixing its files with whatever is there."""
    if not text.strip():
        raise argparse.ArgumentTypeError(f"must name a folder, got {text!r}")
    path = Path(text)
    for part in (path, *path.parents):
        if part.exists():
            if part.is_dir():
                break
            if part == path:
                raise argparse.ArgumentTypeError(f"{text!r} exists and is not a folder")
            raise argparse.ArgumentTypeError(f"{text!r} cannot be made: {str(part)!r} is a file")
    return path


def connect_scheduler(parser: argparse.ArgumentParser, address: str, timeout_s: float):
    """A :class:`dask.distributed.Client` on ``address``, or ``parser.error`` (exit 2).

    Fails within about ``timeout_s`` seconds when nothing answers at ``address``.
    """
    try:
        from dask.distributed import Client
    except ImportError:
        parser.error(
            "argument --scheduler: needs dask.distributed (pip install 'dask[distributed]')"
        )
    try:
        return Client(address, timeout=f"{timeout_s}s")
    except (OSError, TimeoutError, ValueError, TypeError) as exc:
        reason = " ".join(str(exc).split()) or type(exc).__name__
        parser.error(
            f"argument --scheduler: cannot connect to {address!r} within {timeout_s:g} s ({reason})"
        )
