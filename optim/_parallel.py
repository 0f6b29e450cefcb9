"""Independent solves of one built problem on forked worker processes.

A front's independent parts (its two chains; the second pass of the adaptive ε
placement, each point warm from a first-pass point) are solved by :func:`map_forked`,
and the bisection's points, whose inputs appear one step at a time, are submitted one by
one to a :func:`forked_pool`: ``workers`` processes forked from this one, so each
inherits the built problem (its CasADi solvers, caches and anchors; building
``PathProblem``'s NLP again takes seconds) and nothing but the items (each with its own
warm start) and the returned rows cross a pipe.

Pure: each item's result is a function of the problem and the item alone (the solvers
a worker builds, e.g. the row screening's, are functions of their inputs), so the rows
are bit-identical for every ``workers``. Where ``fork`` is not available (Windows;
macOS, where forking a process that has loaded system frameworks is unsafe) the items
are solved here, one after another.
"""

from __future__ import annotations

import multiprocessing
import sys
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Future, ProcessPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

#: the function of the running :func:`forked_pool`: what the forked workers call
_JOB: Callable[[Any], Any] | None = None


def can_fork() -> bool:
    """Whether :func:`forked_pool` (and so :func:`map_forked`) solves on forked processes
    here."""
    return sys.platform.startswith("linux") and "fork" in multiprocessing.get_all_start_methods()


def check_workers(workers) -> int:
    """``workers`` as a positive int, or a clear error naming it."""
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers must be a positive integer, got {workers!r}")
    return workers


def map_forked(function: Callable[[Any], Any], items: Sequence[Any], workers: int) -> list:
    """``[function(item) for item in items]``, on up to ``workers`` processes of a
    :func:`forked_pool` (``function`` must not raise: a front's solves turn failures into
    rows; it is never pickled, the items and results are)."""
    with forked_pool(function, min(check_workers(workers), max(len(items), 1))) as pool:
        futures = [pool.submit(item) for item in items]
        return [future.result() for future in futures]


def _call(item: Any) -> Any:
    return _JOB(item)


@dataclass(frozen=True)
class ForkedPool:
    """:func:`forked_pool`'s handle: ``submit(item)`` → a Future of ``function(item)``."""

    submit: Callable[[Any], Future]
    workers: int  # 1: solved here, at once


@contextmanager
def forked_pool(function: Callable[[Any], Any], workers: int) -> Iterator[ForkedPool]:
    """A pool of ``workers`` processes forked from this one when they start, each
    inheriting its state then (what changes later must travel in the items, which are
    pickled, as the results are; ``function`` never is). With one worker, or where it
    cannot fork (:func:`can_fork`), each item is solved at once, here. Leaving the
    block waits for the items still running. ``function`` must not raise."""
    global _JOB
    if check_workers(workers) <= 1 or not can_fork():

        def submit(item: Any) -> Future:
            done: Future = Future()
            done.set_result(function(item))
            return done

        yield ForkedPool(submit, 1)
        return
    _JOB = function
    try:
        context = multiprocessing.get_context("fork")
        with ProcessPoolExecutor(max_workers=workers, mp_context=context) as pool:
            yield ForkedPool(lambda item: pool.submit(_call, item), workers)
    finally:
        _JOB = None
