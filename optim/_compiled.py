"""CasADi functions compiled to C once and cached on disk, keyed by their expression graph.

Why
---
IPOPT spends most of a solve in the exact derivatives of the dynamics at the nodes of
every piece. CasADi's virtual machine evaluates an SX function at about 3–5 ns per
instruction; the same function compiled by a C compiler runs 6–12× faster (the
break-even is measured by ``benchmarks/bench_optim.py``). Compiling takes seconds, so
each shared library is built once per generated source and kept in :func:`cache_dir`.
The node functions of :mod:`optim._nlp` do not depend on waypoints, limits or
durations: the joint-space dynamics only on the robot model, the friction flag and
the energy model (at -O1 about 4 s per robot), the chain rule only on the kind of
piece (about 1 s each, 4 s for the septic's), so every task of a robot reuses them.

Same bits
---------
The generated C evaluates the same operations in the same order as the virtual
machine; with ``-ffp-contract=off`` (no fused multiply–add) and without fast-math the
results are bit-identical, so ``compiled=True`` changes speed only (tested in
``tests/test_compiled.py``).

Cache
-----
``$TIME_ENERGY_CACHE_DIR`` if set, else ``$XDG_CACHE_HOME/time-energy-opt`` (default
``~/.cache/time-energy-opt``). A library is built in a temporary folder
(``<library>.build-XXXX``) and renamed into place, so concurrent processes never load a
half-written file; deleting the folder is always safe. The compiler is ``$CC`` (default
``cc``).

Each library ``L.so`` has a sidecar ``L.so.sha256`` (written atomically at build):
its size in bytes and SHA-256. Before a library is loaded (``dlopen``) its size and hash
are checked against the sidecar; a library that does not match (truncated by a full
disk, overwritten, or without sidecar) is rebuilt under the lock, with one log line,
instead of crashing the process (a truncated ``.so`` mapped by ``dlopen`` dies with
SIGBUS) or falling back to the virtual machine for ever. A build folder left by a
killed compile is removed by the next build once its lock is free.
"""

from __future__ import annotations

import contextlib
import hashlib
import logging
import os
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import casadi as ca

__all__ = [
    "CompileError",
    "EnvironmentSettingError",
    "cache_dir",
    "check_environment",
    "compiled",
    "compiled_all",
    "use_compiled",
]

CACHE_ENV = "TIME_ENERGY_CACHE_DIR"
SWITCH_ENV = "TIME_ENERGY_COMPILE"  # "0" / "1": the default of compiled=None
LEVEL_ENV = "TIME_ENERGY_COMPILE_LEVEL"  # the optimisation flag, default -O1
# -O1: 12x the VM's speed on the joint-space Hessian (RB08A3) for a 4 s compile; -O0:
# 6x for 0.8 s; -O2 compiles 3x longer than -O1 for no gain. No FMA contraction: same bits.
_LEVELS = ("-O0", "-O1", "-O2")
_FLAGS = ("-ffp-contract=off", "-fPIC", "-shared")

_STALE_BUILD_S = 300.0  # an unlocked build folder this old is a killed compile's leftover
_LOADED: dict[Path, ca.Function] = {}
# How much longer a level compiles than -O1 (-O0: 3x faster; -O2: 3x longer), for the
# announced estimate only
_LEVEL_COST = {"-O0": 1.0 / 3.0, "-O1": 1.0, "-O2": 3.0}
_log = logging.getLogger(__name__)


class EnvironmentSettingError(ValueError):
    """An environment variable of the compiled cache has a value it does not accept.

    A property of the environment, not of any problem: a sweep stops on it instead of
    recording failed points (see :mod:`studies.sweep`).
    """


class CompileError(RuntimeError):
    """The C compiler is missing or failed: a property of the machine, not of a problem."""


def check_environment() -> None:
    """Check ``$TIME_ENERGY_COMPILE`` and ``$TIME_ENERGY_COMPILE_LEVEL`` now.

    Raises
    ------
    EnvironmentSettingError
        Naming the variable, its value and the accepted values.
    CompileError
        ``$TIME_ENERGY_COMPILE=1`` but no C compiler is found.
    """
    if use_compiled(None) and os.environ.get(SWITCH_ENV) == "1":
        _compiler()
    compiler_flags()


def cache_dir() -> Path:
    """The folder of the compiled libraries (created on first use)."""
    if os.environ.get(CACHE_ENV):
        return Path(os.environ[CACHE_ENV])
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "time-energy-opt"


def use_compiled(requested: bool | None) -> bool:
    """Whether to compile: ``requested`` if given, else ``$TIME_ENERGY_COMPILE`` ("0" or
    "1") if set, else whether a C compiler is found. Speed only: the bits are the same.
    """
    if requested is not None:
        if not isinstance(requested, bool):
            raise TypeError(f"compiled must be True, False or None, got "
                            f"{type(requested).__name__} {requested!r}")  # fmt: skip
        if requested:
            _compiler()  # raises now, naming the compiler, rather than at the first solve
        return requested
    switch = os.environ.get(SWITCH_ENV)
    if switch is not None:
        if switch not in ("0", "1"):
            raise EnvironmentSettingError(f"${SWITCH_ENV} must be '0' or '1', got {switch!r}")
        return switch == "1"
    return shutil.which(os.environ.get("CC", "cc")) is not None


def compiler_flags() -> tuple[str, ...]:
    """The C compiler's flags: ``$TIME_ENERGY_COMPILE_LEVEL`` (default ``-O1``) and the
    ones that keep the bits (no contraction into fused multiply–adds)."""
    level = os.environ.get(LEVEL_ENV, "-O1")
    if level not in _LEVELS:
        raise EnvironmentSettingError(
            f"${LEVEL_ENV} must be one of {', '.join(_LEVELS)}, got {level!r}"
        )
    return (level, *_FLAGS)


def _compiler() -> str:
    cc = os.environ.get("CC", "cc")
    if shutil.which(cc) is None:
        raise CompileError(
            f"compiled=True needs a C compiler, but {cc!r} was not found (set $CC, or "
            "use compiled=False: the same results, evaluated by CasADi's virtual machine)"
        )
    return cc


def _library(function: ca.Function) -> tuple[Path, str, tuple[str, ...]]:
    """The cached library of ``function`` (existing or not), the compiler and its flags.

    The key is the function's serialisation (its whole expression graph, 3× cheaper to
    make than its C source, which is generated only to compile), the compiler, its flags
    and CasADi's version.
    """
    cc, flags = _compiler(), compiler_flags()
    text = "\0".join([function.serialize(), cc, *flags, ca.__version__])
    key = hashlib.sha256(text.encode()).hexdigest()
    return cache_dir() / f"{function.name()}_{key[:20]}.so", cc, flags


_KNOWN: dict[int, tuple[Path, str, tuple[str, ...]]] = {}  # id(function) → _library(function)


def compiled(function: ca.Function) -> ca.Function:
    """``function`` as a compiled external of the same name and signature.

    The first call for a given function compiles it (seconds) into :func:`cache_dir`;
    later calls, in this or any process, load the library (:func:`_library` gives its
    key). A library whose size or SHA-256 differs from its build's record is rebuilt.
    """
    name = function.name()
    library, cc, flags = _KNOWN.pop(id(function), None) or _library(function)
    folder = library.parent
    if library in _LOADED:
        return _LOADED[library]
    if _problem(library) is not None:
        folder.mkdir(parents=True, exist_ok=True)
        with _locked(_lock_path(library)):
            reason = _problem(library)  # another process may have built it meanwhile
            if reason is not None:
                _remove_stale_builds(folder, library)
                if library.exists() or _sidecar(library).exists():
                    _log.warning("rebuilding %s: %s", library.name, reason)
                else:
                    _log.debug("compiling %s into %s (once per robot or kind of piece)",
                              name, folder)  # fmt: skip
                generator = ca.CodeGenerator(f"{name}.c", {"with_header": False})
                generator.add(function)
                _build(generator.dump(), name, cc, flags, folder, library)
    external = ca.external(name, str(library))
    _LOADED[library] = external
    return external


def _sidecar(library: Path) -> Path:
    """The file of a library's size and SHA-256: ``<library>.sha256``."""
    return library.with_name(library.name + ".sha256")


def _lock_path(library: Path) -> Path:
    return library.with_suffix(".lock")


def _fingerprint(path: Path) -> str:
    """``"<size> <sha256>"`` of a file, the sidecar's content."""
    data = path.read_bytes()
    return f"{len(data)} {hashlib.sha256(data).hexdigest()}"


def _problem(library: Path) -> str | None:
    """Why ``library`` must not be loaded (None when it matches its sidecar)."""
    try:
        recorded = _sidecar(library).read_text(encoding="ascii").strip()
    except (OSError, UnicodeDecodeError):
        recorded = None
    if not library.is_file():
        return "missing"
    if recorded is None:
        return f"no readable {_sidecar(library).name} (size and SHA-256 of the build)"
    size = library.stat().st_size
    if recorded.split(" ")[0] != str(size):
        return f"{size} bytes, but {recorded.split(' ')[0]} were built (truncated or replaced)"
    if _fingerprint(library) != recorded:
        return "its SHA-256 differs from the build's (corrupt or replaced)"
    return None


def _remove_stale_builds(folder: Path, library: Path) -> None:
    """Delete build folders of killed compiles (called holding ``library``'s lock).

    ``<lib>.build-*`` of this library (its lock is ours: nobody else is building it),
    or of another whose lock is free and older than :data:`_STALE_BUILD_S`; also
    ``tmp*`` folders of that age left by versions before the named build folders.
    """
    now = time.time()
    for path in folder.iterdir():
        if not path.is_dir():
            continue
        stem, sep, _ = path.name.partition(".build-")
        try:
            old = now - path.stat().st_mtime > _STALE_BUILD_S
        except OSError:
            continue
        if sep and stem == library.stem:
            stale = True
        elif sep:
            stale = old and _lock_is_free(folder / f"{stem}.lock")
        else:
            stale = old and path.name.startswith("tmp")
        if stale:
            shutil.rmtree(path, ignore_errors=True)


def _lock_is_free(path: Path) -> bool:
    """Whether no process holds the ``flock`` on ``path`` (True if there is no such file)."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX
        return True
    try:
        with open(path) as handle:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
            fcntl.flock(handle, fcntl.LOCK_UN)
    except FileNotFoundError:
        return True
    except OSError:
        return False
    return True


def _load_factor() -> float:
    """How much slower than idle a compile runs now: load average per core, at least 1."""
    try:
        return max(1.0, os.getloadavg()[0] / (os.cpu_count() or 1))
    except OSError:  # pragma: no cover - no load average on this platform
        return 1.0


def compiled_all(functions, what: str, seconds_each_O1: float) -> list[ca.Function]:
    """:func:`compiled` of every function, announcing a compile before it starts.

    When any library is missing from the cache (or must be rebuilt), logs (logger
    ``optim._compiled``, level INFO; the studies print it) one line first,
    ``"compiling derivatives for <what> once, about N s; cached in <dir>"``, with N
    estimated from ``seconds_each_O1`` (a function's measured compile time at -O1) and
    the level, and one line with the wall
    time when done. Nothing is logged when every library is cached.
    """
    functions = list(functions)
    where = [_library(fn) for fn in functions]
    missing = sum(_problem(library) is not None for library, _, _ in where)
    _KNOWN.update({id(fn): w for fn, w in zip(functions, where, strict=True)})
    if missing:
        estimate = missing * seconds_each_O1 * _LEVEL_COST.get(compiler_flags()[0], 1.0)
        estimate *= _load_factor()
        _log.info("compiling derivatives for %s once, about %.0f s; cached in %s",
                  what, max(estimate, 1.0), cache_dir())  # fmt: skip
        start = time.perf_counter()
    try:
        out = [compiled(fn) for fn in functions]  # by name: tests may replace it
    finally:
        for fn in functions:
            _KNOWN.pop(id(fn), None)
    if missing:
        _log.info("compiled %d %s in %.1f s (%s)", missing,
                  "library" if missing == 1 else "libraries", time.perf_counter() - start,
                  what)  # fmt: skip
    return out


@contextlib.contextmanager
def _locked(path: Path):
    """An exclusive lock on ``path`` (POSIX ``flock``; none elsewhere): processes that
    need the same library wait for the one compiling it instead of compiling it too."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX
        yield
        return
    with open(path, "w") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def _build(source: str, name: str, cc: str, flags, folder: Path, library: Path) -> None:
    """Compile ``source`` into ``library`` and write its sidecar, both renamed into place.

    The library goes first; a reader that sees it before its new sidecar finds a
    mismatch, waits for the lock (held here) and then finds both.
    """
    with tempfile.TemporaryDirectory(prefix=f"{library.stem}.build-", dir=folder) as tmp:
        c_file = Path(tmp) / f"{name}.c"
        c_file.write_text(source)
        built = Path(tmp) / f"{name}.so"
        result = subprocess.run(
            [cc, *flags, str(c_file), "-o", str(built), "-lm"],
            capture_output=True,
            text=True,
            check=False,
        )
        if result.returncode != 0:
            raise CompileError(
                f"compiling {name} with {cc} failed (exit {result.returncode}): "
                f"{result.stderr.strip()[-2000:]}"
            )
        sidecar = Path(tmp) / "sidecar"
        sidecar.write_text(_fingerprint(built) + "\n", encoding="ascii")
        os.replace(built, library)  # atomic: other processes see all or nothing
        os.replace(sidecar, _sidecar(library))
