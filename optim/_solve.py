"""How :class:`optim.TimeEnergyProblem` solves: IPOPT, then torque refinement rounds.

Each round solves with the extra torque nodes found so far (none at first), checks the
result independently (:mod:`optim._verify`), and, if the only violation is torque
between the nodes, adds a node at every violating maximum (up to the problem's
``torque_refinement_nodes`` per piece, NLP parameters, so nothing is rebuilt) and
re-solves from the round's primal-dual point; once a piece's extra nodes are used up,
its nodal bound is tightened instead. Pure: the rounds depend only on the arguments.
"""

from __future__ import annotations

import dataclasses
import logging
import time

import numpy as np

from . import _screen
from ._validation import check_warm_start
from ._verify import failed, verified
from .solution import Solution

_log = logging.getLogger("optim.problem")

# Solves (rounds) at most in one torque refinement: extra nodes first, then tightening.
_MAX_TORQUE_ROUNDS = 12


def solve_rounds(problem, w, t_ref, e_ref, t_cap, warm_start, *, weight=None, max_time_s=None,
                 refinement=None, second_stage=False):  # fmt: skip
    """IPOPT, then torque refinement rounds; every outcome becomes a Solution.

    Each round solves with the extra torque nodes found so far (none at first, or
    ``refinement``: the (fractions, used, bound) a previous solve of the problem ended
    with), checks the result independently, and, if the only
    violation is torque between the nodes, adds a node at every violating maximum and
    re-solves from the round's primal-dual point. Pure: the rounds depend only on the
    arguments. The state the rounds end with is kept as ``problem._refinement``.
    ``second_stage``: a warm round uses :func:`second_stage_solver` (the lexicographic
    stage 2, :mod:`optim._lexicographic`).
    """
    try:
        problem.build_solver()  # once; not part of the solve time
    except Exception as exc:  # e.g. the C compiler failed: a failed point, not a crash
        message = f"building the solver failed: {type(exc).__name__}: {exc}"
        return failed(problem, "Exception", message, weight, max_time_s, time.perf_counter())
    start = time.perf_counter()
    if problem._infeasible_reason is not None:
        return failed(
            problem, "Infeasible_Limits", problem._infeasible_reason, weight, max_time_s, start
        )
    n, slots = problem.family.n_pieces, problem._slots
    fractions, used = np.zeros((n, slots)), np.zeros(n, dtype=int)
    bound = np.ones(n)  # |τ/τ_max| ≤ bound at the nodes of each piece
    if refinement is not None:
        fractions, used, bound = (np.array(a) for a in refinement)
    problem._refinement = (fractions, used, bound)  # the arrays change in place
    point = start_point(problem, warm_start)
    # IPOPT relaxes every bound by bound_relax_factor·max(1, |bound|): a time cap is
    # lowered by that much so that T ≤ cap holds, not T ≤ cap·(1 + 1e-8)
    relax = float({"ipopt.bound_relax_factor": 1e-8, **problem.options.ipopt_options}
                  ["ipopt.bound_relax_factor"])  # fmt: skip
    held_cap = t_cap - relax * max(1.0, t_cap) if np.isfinite(t_cap) else t_cap
    iterations = 0
    refined = np.zeros(n, dtype=bool)  # pieces given extra nodes by this solve
    blocks = problem.blocks
    extra_rows, torque_rows = blocks.slice("extra_torque"), blocks.slice("torque")
    try:
        for _ in range(_MAX_TORQUE_ROUNDS):
            lbg, ubg = blocks.bounds()
            ubg[blocks.slice("total_time")] = held_cap
            if "extra_torque" in blocks:
                active = np.repeat((np.arange(slots)[None, :] < used[:, None]).ravel(),
                                   problem.dof)  # fmt: skip
                lbg[extra_rows] = np.where(active, -1.0, -np.inf)
                ubg[extra_rows] = np.where(active, 1.0, np.inf)
            for name, rows in (("torque", torque_rows), ("extra_torque", extra_rows)):
                if name in blocks:
                    row_bound = bound[blocks[name].segment]
                    lbg[rows] *= row_bound
                    ubg[rows] *= row_bound
            problem._round_bounds = (lbg, ubg)  # the last round's (optim._active_set)
            warm = "lam_g0" in point
            if not warm:
                solver = cold_solver(problem)
            else:
                solver = second_stage_solver(problem) if second_stage else problem._solver
            args = {"p": np.concatenate([[w, t_ref, e_ref], fractions.ravel()]),
                    "lbx": problem._z_lower, "ubx": problem._z_upper, "lbg": lbg, "ubg": ubg,
                    **point}  # fmt: skip
            # a warm point under a time cap (a front's ε point; the lexicographic stage 2 of
            # a long path) or at 0 < w < 1: IPOPT on the rows near a bound, checked on all
            # (optim._screen); the anchors' other solves use all rows
            screen = (_screen.screening(problem) if warm and _screen.ENABLED
                      and (np.isfinite(t_cap) or 0.0 < w < 1.0)
                      and (not second_stage or problem.blocks.size >= _screen.STAGE_TWO_ROWS)
                      else None)  # fmt: skip
            if screen is None:
                result = solver(**args)
                stats = solver.stats()
            else:
                extra = second_stage_options(problem) if second_stage else {}
                result, stats = screen.solve(solver, args, extra)
            z = np.asarray(result["x"]).ravel()
            x = problem._x_of_z(z)
            status = str(stats.get("return_status", "unknown"))
            converged = bool(stats.get("success", False)) and np.all(np.isfinite(x))
            iterations += int(stats.get("iter_count", 0))
            if converged:
                point = {
                    "x0": z,
                    "lam_x0": np.asarray(result["lam_x"]).ravel(),
                    "lam_g0": np.asarray(result["lam_g"]).ravel(),
                }
                problem._warm = point
            solution, violations = verified(
                problem, x, converged, status, iterations, weight, max_time_s, t_cap, start,
                int(used.sum()), float(bound.min()),
            )  # fmt: skip
            if violations is None:
                return solution
            refine_torque(violations, problem.family.piece_durations(x), fractions, used,
                          bound, slots, again=refined if second_stage else None)  # fmt: skip
        return dataclasses.replace(
            solution,
            message=solution.message
            + f"; still violated after {_MAX_TORQUE_ROUNDS} rounds, {int(used.sum())} extra"
            f" torque nodes and the nodal bound tightened to {bound.min():.9f}",
        )
    except Exception as exc:  # a failed point is data, never a crash of the sweep
        return failed(
            problem, "Exception", f"{type(exc).__name__}: {exc}", weight, max_time_s, start
        )


def refine_torque(violations, durations, fractions, used, bound, slots: int, again=None) -> None:
    """Answer torque violations between the nodes, in place.

    A piece with a free extra node gets one at each of its violating maxima
    (worst first); a piece whose extra nodes are all used has its nodal bound
    tightened by its worst ratio r (bound ← bound / r): on an arc where the torque
    rides its limit the bulge between nodes shrinks only as the square of their
    spacing, so more nodes alone would converge slowly. ``violations``: (times s,
    ratios) from :func:`optim._verify.verified`; ``durations``: of the pieces.
    ``again``: (n,) bool, the pieces this solve already gave nodes (updated in place);
    such a piece violated again gets a node *and* its bound tightened by r: the
    lexicographic stage 2 pushes the torque onto an arc, where each round shrank the
    bulge only 4× (pick_and_place septic: 4.2e-4, 1.1e-4, 2.6e-5, 6.5e-6, then the
    tightening; 130 stage-2 iterations in 5 rounds, 76 in 3 with this, E +3e-5).
    None: nodes until a piece is full, as every other solve.
    """
    times, ratios = violations
    n = durations.size
    b = np.concatenate([[0.0], np.cumsum(durations)])
    segment = np.clip(np.searchsorted(b, times, side="right") - 1, 0, n - 1)
    full = used >= slots
    tighten = full if again is None else full | again
    for i in np.unique(segment[tighten[segment]]):
        bound[i] /= float(np.max(ratios[segment == i])) * (1.0 + 1e-8)
    for k in np.argsort(-ratios, kind="stable"):
        i = segment[k]
        fraction = float(np.clip((times[k] - b[i]) / durations[i], 0.0, 1.0))
        if not full[i] and used[i] < slots and fraction not in fractions[i, : used[i]]:
            fractions[i, used[i]] = fraction
            used[i] += 1
            if again is not None:
                again[i] = True


def start_point(problem, warm_start) -> dict:
    """x0 (and multipliers) to start from; extra torque nodes start inactive.

    ``warm_start``: a bool, a :class:`Solution` (of this problem: its primal-dual
    point; of another family through the same waypoints: its trajectory mapped into
    this family, :meth:`decision_vector`) or a decision vector.
    """
    point = None
    if isinstance(warm_start, Solution):
        point = warm_start.warm_start
        if point is not None and (
            point["lam_g0"].shape != (problem.blocks.size,)
            or point["x0"].shape != (problem._n_nlp,)
            or warm_start.family != problem.family.name
        ):
            if warm_start.trajectory is None:
                raise ValueError("warm_start Solution comes from a different problem")
            # another family or other limits through the same waypoints: its path
            # (raises for other waypoints)
            return {
                "x0": problem._lift(np.clip(problem.decision_vector(warm_start), *problem.bounds))
            }
    elif isinstance(warm_start, np.ndarray):  # checked: n_var finite values
        check_warm_start(warm_start, problem.n_var)
        return {"x0": problem._lift(np.clip(np.asarray(warm_start, dtype=float), *problem.bounds))}
    elif warm_start:
        point = problem._warm
    if point is None:  # cold, or a failed solve: no usable primal-dual point
        return {"x0": problem._z_init}
    point = {key: np.array(value, dtype=float) for key, value in point.items()}
    point["lam_g0"][problem.blocks.slice("extra_torque")] = 0.0
    return point


def make_solver(problem) -> float:
    """Create ``problem``'s IPOPT solver (once); its seconds (0.0 if it existed).

    When automatic compiling fails (e.g. a read-only cache) the solver is made with
    CasADi's virtual machine instead: the same bits, slower, with a warning.
    """
    if "_solver" in problem.__dict__:
        return 0.0
    start = time.perf_counter()
    try:
        solver = problem._nlp.make_solver()
    except Exception as exc:
        if not (problem.compiled and problem._compile_requested is None):
            raise
        # automatic compiling failed (e.g. a read-only cache): the VM gives the same bits
        _log.warning("compiling the NLP's node derivatives failed (%s: %s); using CasADi's "
                     "virtual machine instead (same results, slower)",
                     type(exc).__name__, exc)  # fmt: skip
        problem.compiled = False
        solver = problem._nlp.make_solver()
    problem.__dict__["_solver"] = solver
    problem.solver_build_time_s = time.perf_counter() - start
    return problem.solver_build_time_s


# A start without multipliers (the initial guess, or another family's trajectory) is
# solved by a second solver that lets IPOPT initialise its own multipliers and push the
# point into the interior (warm_start_init_point "no"): zero multipliers and 1e-6 pushes
# took 121 iterations to pick_and_place's 5-3-5 minimum time without torque limits, 11
# with IPOPT's own start; 9-13 instead of 13-121 on the five cold starts measured.
_COLD = {"ipopt.warm_start_init_point": "no"}


# The lexicographic stage 2 (least energy at T ≤ T₁·(1 + δ)) is degenerate: its feasible
# set is a sliver of relative width δ = 1e-9 in T, the time cap and the limits that fix T₁
# are nearly dependent and the cap's multiplier is ill-determined, so once the energy has
# converged IPOPT's dual infeasibility jumps between 2e-9 and 1e2 ("slack too small") at
# an unchanged objective, short of tol = 1e-9: random_1's septic spent 72 of its 117
# stage-2 iterations there (E equal to 2e-9; an ε solve from the result at the same cap
# changes E by 1.9e-9). Stage 2 stops at 1e-8 instead (every limit is still verified).
_SECOND_STAGE = {"ipopt.tol": 1e-8}


def cold_solver(problem):
    """``problem``'s solver for starts without multipliers (made once, like the other)."""
    return _extra_solver(problem, "_cold_solver", _COLD)


def second_stage_solver(problem):
    """``problem``'s solver for the lexicographic stage 2 (``_SECOND_STAGE`` unless the
    problem's ``ipopt_options`` set the tolerance; made once)."""
    return _extra_solver(problem, "_second_stage_solver", second_stage_options(problem))


def second_stage_options(problem) -> dict:
    """The options of the stage-2 solver over the problem's (``_SECOND_STAGE`` unless the
    problem's ``ipopt_options`` set the tolerance)."""
    own = problem.options.ipopt_options or {}
    return {} if "ipopt.tol" in own else dict(_SECOND_STAGE)


def _extra_solver(problem, key: str, options: dict):
    """``problem``'s solver with ``options`` over its own, cached under ``key``."""
    if key not in problem.__dict__:
        start = time.perf_counter()
        problem.__dict__[key] = problem._nlp.make_solver(options)
        problem.solver_build_time_s = (getattr(problem, "solver_build_time_s", 0.0)
                                       + time.perf_counter() - start)  # fmt: skip
    return problem.__dict__[key]


def decision_vector(problem, solution: Solution):
    """``solution``'s decision vector in ``problem``'s family (see the method of the problem)."""
    if solution.family == problem.family.name and solution.warm_start is not None:
        z = np.asarray(solution.warm_start["x0"], dtype=float)
        if z.shape == (problem._n_nlp,):
            return problem._x_of_z(z)
    if solution.trajectory is None or not np.all(np.isfinite(solution.durations_s)):
        raise ValueError("the solution has no trajectory (a failed solve) to start from")
    if len(solution.durations_s) != problem.n_segments:
        raise ValueError("the solution comes from a different problem (other waypoints)")
    knots = np.concatenate([[0.0], np.cumsum(solution.durations_s)])
    at_knots = solution.trajectory.evaluate(np.clip(knots, 0, solution.trajectory.duration))
    if not np.allclose(at_knots, problem.waypoints, rtol=0.0, atol=1e-8):
        raise ValueError("the solution comes from a different problem (other waypoints)")
    return problem.family.x_from_trajectory(solution.trajectory, solution.durations_s)
