"""Node-assembled derivatives of the pieces, and the compiled (C) node functions.

``optim._nlp`` assembles every piece's Jacobian, gradient and Hessian from per-node
functions of its dynamics (:class:`optim._nlp._NodeDynamics`) plus the polynomial rest.
The independent reference is CasADi's own AD of the piece's value function (the
outputs the NLP's constraints and objective are made of). ``compiled=True`` must
change speed only: the same bits as CasADi's virtual machine.
"""

from __future__ import annotations

import hashlib
import os
import time

import casadi as ca
import numpy as np
import pytest

from kinematics.energy import gauss_legendre
from optim import _compiled
from optim._nlp import _PieceBuilder
from studies.tasks import load_task


def _builder(problem, slots):
    gl_nodes, gl_weights = gauss_legendre(problem.quadrature_nodes)
    torque = np.linspace(0.0, 1.0, problem.torque_nodes) if problem.torque_limits else None
    rne = problem.robot.rne_casadi(friction=problem.friction)
    return _PieceBuilder(problem, rne, gl_nodes, gl_weights, torque, slots)


def _reference(piece):
    """The Jacobian / gradient / Hessian of the piece's value function, by CasADi's AD."""
    x = ca.SX.sym("x", piece.function.size1_in(0))
    c = ca.SX.sym("c", piece.function.size1_in(1))
    outputs = piece.function(x, c)
    seeds = [ca.SX.sym(f"s{k}", o.shape[0]) for k, o in enumerate(outputs)]
    total = sum(ca.dot(s, o) for s, o in zip(seeds, outputs, strict=True))
    rest = sum(ca.dot(s, o) for s, o in zip(seeds[1:], outputs[1:], strict=True))
    return (
        ca.Function("j", [x, c], [ca.densify(ca.jacobian(o, x)) for o in outputs]),
        ca.Function("g", [x, c, *seeds], [ca.gradient(total, x)]),
        ca.Function("h", [x, c, *seeds[1:]], [ca.densify(ca.hessian(rest, x)[0])]),
        ca.Function("e", [x, c, seeds[0]], [ca.densify(ca.hessian(seeds[0] * outputs[0], x)[0])]),
    )


def _pieces(problem, slots):
    builder = _builder(problem, slots)
    return [builder.cubic(), builder.quintic(True), builder.quintic(False)]


@pytest.mark.parametrize("slots", [0, 2])
def test_node_assembled_derivatives_equal_casadi_ad(slots, rng):
    problem = load_task("pick_and_place").problem(compiled=False)
    for piece in _pieces(problem, slots):
        n_x, n_c = piece.function.size1_in(0), piece.function.size1_in(1)
        x = np.concatenate([[0.4], rng.uniform(-1, 1, n_x - 1)])  # h, then knot rates
        c = rng.uniform(-1, 1, n_c)
        c[n_c - slots :] = rng.uniform(0.05, 0.95, slots)  # extra node fractions
        seeds = [rng.normal(size=piece.function.size1_out(k)) for k in range(piece.n_out)]
        jac, grad, hess, energy = _reference(piece)
        for mine, ref in zip(piece.jacobian(x, c), jac(x, c), strict=True):
            np.testing.assert_allclose(np.array(mine), np.array(ref), rtol=1e-11,
                                       atol=1e-11 * np.abs(np.array(ref)).max())  # fmt: skip
        for mine, ref in (
            (piece.gradient(x, c, *seeds), grad(x, c, *seeds)),
            (piece.hessian(x, c, *seeds[1:]), hess(x, c, *seeds[1:])),
            (piece.energy_hessian(x, c, seeds[0]), energy(x, c, seeds[0])),
        ):
            ref = np.array(ref)
            np.testing.assert_allclose(np.array(mine), ref, rtol=1e-10,
                                       atol=1e-11 * np.abs(ref).max())  # fmt: skip


def test_compiled_solves_are_bit_identical():
    # the session's cache (conftest: -O0), shared with every other test of this robot;
    # a cold min-time solve and a warm ε solve with its energy objective
    task = load_task("paper_joints123")
    plain, fast = task.problem(compiled=False), task.problem(compiled=True)
    assert fast.formulation == plain.formulation == "lifted"
    a, b = plain.solve_min_time(), fast.solve_min_time()
    assert a.success and b.success
    assert (a.total_time_s, a.energy_N2m2s, a.iterations) == (
        b.total_time_s, b.energy_N2m2s, b.iterations)  # fmt: skip
    assert np.array_equal(a.durations_s, b.durations_s)
    cap = 1.05 * a.total_time_s
    c, d = plain.solve_min_energy(cap, warm_start=a), fast.solve_min_energy(cap, warm_start=b)
    assert c.success and d.success and c.iterations == d.iterations
    assert c.energy_N2m2s == d.energy_N2m2s and np.array_equal(c.durations_s, d.durations_s)


def _small_function(scale: float) -> ca.Function:
    x = ca.SX.sym("x", 3)
    return ca.Function("small", [x], [scale * ca.sin(x) * ca.dot(x, x)])


def test_the_cache_compiles_once_and_reloads(monkeypatch, tmp_path):
    monkeypatch.setenv(_compiled.CACHE_ENV, str(tmp_path))
    fn = _small_function(2.0)
    fast = _compiled.compiled(fn)
    x = np.array([0.3, -1.2, 2.5])
    assert np.array_equal(np.array(fast(x)), np.array(fn(x)))  # the same bits
    (library,) = tmp_path.glob("small_*.so")
    stamp = library.stat().st_mtime_ns
    _compiled._LOADED.clear()  # as a new process would
    _compiled.compiled(_small_function(2.0))
    assert [p.stat().st_mtime_ns for p in tmp_path.glob("*.so")] == [stamp]
    _compiled.compiled(_small_function(3.0))  # another source: another library
    assert len(list(tmp_path.glob("*.so"))) == 2
    assert not [p for p in tmp_path.iterdir() if p.is_dir()]  # no build folder left


def test_nothing_is_compiled_before_the_solver_is_made(monkeypatch):
    asked = []
    monkeypatch.setattr(_compiled, "compiled", lambda fn: asked.append(fn.name()) or fn)
    problem = load_task("paper_joints123").problem(compiled=True)
    problem.evaluate(problem.bounds[1])
    assert asked == []  # built and evaluated: nothing compiled
    assert problem.build_solver() > 0.0 and problem.build_solver() == 0.0
    # the joint-space dynamics (shared by the three kinds) and each kind's chain rule
    kinds = ("cubic_piece", "quintic_first", "quintic_last")
    chain = {f"{k}_{f}" for k in kinds for f in ("state", "jac_x", "grad_x", "hess_x")}
    assert set(asked) == {"node_first", "node_vjp", "node_second"} | chain


def test_compiler_level_is_checked(monkeypatch):
    monkeypatch.setenv(_compiled.LEVEL_ENV, "-O3")
    with pytest.raises(ValueError, match="TIME_ENERGY_COMPILE_LEVEL must be one of -O0, -O1"):
        _compiled.compiler_flags()


def test_missing_compiler_is_a_clear_error(monkeypatch, tmp_path):
    monkeypatch.setenv(_compiled.CACHE_ENV, str(tmp_path))
    monkeypatch.setenv("CC", "no-such-compiler-xyz")
    with pytest.raises(RuntimeError, match="'no-such-compiler-xyz' was not found"):
        load_task("paper_joints123").problem(compiled=True)


def test_an_automatic_compile_that_fails_falls_back_to_the_vm(monkeypatch, tmp_path, caplog):
    monkeypatch.setenv(_compiled.CACHE_ENV, str(tmp_path))
    monkeypatch.delenv(_compiled.SWITCH_ENV, raising=False)
    monkeypatch.setenv("CC", "false")  # found, but every compile fails
    problem = load_task("paper_joints123").problem()  # compiled=None: automatic
    assert problem.compiled
    solution = problem.solve_min_time()
    assert solution.success and not problem.compiled
    assert "using CasADi's virtual machine instead" in caplog.text
    reference = load_task("paper_joints123").problem(compiled=False).solve_min_time()
    assert solution.total_time_s == reference.total_time_s


def test_a_failing_compile_is_a_failed_solve_not_a_crash(monkeypatch, tmp_path):
    monkeypatch.setenv(_compiled.CACHE_ENV, str(tmp_path))
    problem = load_task("paper_joints123").problem(compiled=True)
    monkeypatch.setenv("CC", "false")  # found, but exits 1
    solution = problem.solve_min_time()
    assert not solution.success and solution.status == "Exception"
    assert "building the solver failed: CompileError: compiling" in solution.message
    with pytest.raises(TypeError, match="compiled must be True, False or None, got str 'yes'"):
        load_task("paper_joints123").problem(compiled="yes")


def test_default_follows_the_switch_then_the_compiler(monkeypatch):
    monkeypatch.setenv(_compiled.SWITCH_ENV, "1")
    assert _compiled.use_compiled(None) and not _compiled.use_compiled(False)
    monkeypatch.setenv(_compiled.SWITCH_ENV, "yes")
    with pytest.raises(ValueError, match="TIME_ENERGY_COMPILE must be '0' or '1', got 'yes'"):
        _compiled.use_compiled(None)
    monkeypatch.delenv(_compiled.SWITCH_ENV)
    monkeypatch.setenv("CC", "no-such-compiler-xyz")
    assert not _compiled.use_compiled(None)


def _replace_bytes(path, data: bytes) -> None:
    """New content under the same name (a new inode: this process's mapping is kept)."""
    tmp = path.with_name(path.name + ".new")
    tmp.write_bytes(data)
    tmp.replace(path)


@pytest.mark.parametrize(
    "damage",
    ["truncated", "random bytes of the same size", "empty", "no sidecar", "garbled sidecar"],
)
def test_a_damaged_library_is_rebuilt_before_it_is_loaded(monkeypatch, tmp_path, caplog, damage):
    # a truncated .so mapped by dlopen dies with SIGBUS; a corrupt one was never rebuilt
    monkeypatch.setenv(_compiled.CACHE_ENV, str(tmp_path))
    fn = _small_function(2.0)
    _compiled.compiled(fn)
    (library,) = tmp_path.glob("small_*.so")
    good = library.read_bytes()
    sidecar = library.with_name(library.name + ".sha256")
    if damage == "truncated":
        _replace_bytes(library, good[: len(good) // 2])
    elif damage == "random bytes of the same size":
        _replace_bytes(library, np.random.default_rng(0).bytes(len(good)))
    elif damage == "empty":
        _replace_bytes(library, b"")
    elif damage == "no sidecar":
        sidecar.unlink()
    else:
        sidecar.write_text("not a size and a hash")
    _compiled._LOADED.clear()  # as a new process would
    caplog.set_level("INFO", logger=_compiled.__name__)
    fast = _compiled.compiled(_small_function(2.0))
    x = np.array([0.3, -1.2, 2.5])
    assert np.array_equal(np.array(fast(x)), np.array(fn(x)))  # rebuilt: the same bits
    assert library.read_bytes() == good  # the same build, byte for byte
    (record,) = caplog.records
    assert record.getMessage().startswith(f"rebuilding {library.name}: ")
    assert "\n" not in record.getMessage()
    assert sidecar.read_text().split() == [str(len(good)), hashlib.sha256(good).hexdigest()]


def test_build_folders_left_by_killed_compiles_are_removed(monkeypatch, tmp_path):
    monkeypatch.setenv(_compiled.CACHE_ENV, str(tmp_path))
    fn = _small_function(5.0)
    _compiled.compiled(fn)
    (library,) = tmp_path.glob("small_*.so")
    for path in (library, library.with_name(library.name + ".sha256")):
        path.unlink()
    old = time.time() - 3600
    leftovers = {
        "own": tmp_path / f"{library.stem}.build-kill1",  # this library's: its lock is ours
        "other": tmp_path / "other_0123.build-kill2",  # another's, its lock free, old
        "legacy": tmp_path / "tmpab12cd",  # tempfile's default name, before named folders
        "young": tmp_path / "tmpyoung1",  # could be a compile just starting: kept
        "busy": tmp_path / "busy_4567.build-live",  # old, but its lock is held: kept
    }
    for name, folder in leftovers.items():
        folder.mkdir()
        (folder / "small.c").write_text("/* half */")
        if name != "young":
            os.utime(folder, (old, old))
    import fcntl

    with open(tmp_path / "busy_4567.lock", "w") as held:
        fcntl.flock(held, fcntl.LOCK_EX)
        _compiled._LOADED.clear()
        _compiled.compiled(_small_function(5.0))
    assert sorted(p.name for p in tmp_path.iterdir() if p.is_dir()) == ["busy_4567.build-live",
                                                                       "tmpyoung1"]  # fmt: skip
