"""The independent check of every IPOPT result of :class:`optim.TimeEnergyProblem`.

A result becomes a :class:`optim.Solution` here, and is a success only when IPOPT
converged *and* every limit of the problem holds on the numeric trajectory to
``LIMIT_TOLERANCE`` (1e-6) relative: each limit part's own exact ``ratio``
(:mod:`optim.constraints`, whatever its name), the torque densely (one pass that also
gives the exact value of every energy model, :func:`kinematics.energy_values`), and the
ε-constraint's time cap T ≤ cap.

IPOPT relaxes every bound by its bound_relax_factor (T = cap·(1 + 1.1e-8) was seen for a
cap of T_min·(1 + 1e-9)), so :func:`optim._solve.solve_rounds` hands it the cap lowered by
that relaxation; like every other limit the cap is reported as met when
T ≤ cap·(1 + 1e-6), with ``Solution.time_cap_ratio`` = T / cap, and as a
``Limit_Violation`` beyond.
"""

from __future__ import annotations

import time

import numpy as np

from kinematics.energy_models import energy_metrics_and_values

from .solution import Solution

LIMIT_TOLERANCE = 1e-6  # relative: a success must satisfy every limit to this

# the Solution fields of the robot's own limits (the report's columns)
_NAMED_FIELDS = ("position", "velocity", "acceleration", "jerk")


def below_minimum(t_cap: float, fastest) -> str:
    """Why a capped solve failed, when it is known: ": time cap … s is below the minimum
    time … s" if ``fastest`` (a minimum-time Solution of the problem, or None) succeeded
    and is slower than the cap, else ""."""
    if fastest and fastest.success and np.isfinite(t_cap) and t_cap < fastest.total_time_s:
        return f": time cap {t_cap:.6g} s is below the minimum time {fastest.total_time_s:.6g} s"
    return ""


def verified(problem, x, converged, status, iterations, weight, max_time_s, t_cap, start,
             extra_nodes, nodal_bound=1.0):  # fmt: skip
    """Check an IPOPT result independently of the NLP; (Solution, torque violations).

    The violations are (times s, ratios) of the torque maxima above their limits
    when torque is the only limit broken (so that more torque nodes can help),
    else None.
    """
    if not np.all(np.isfinite(x)):
        message = "IPOPT returned non-finite durations"
        return failed(problem, status, message, weight, max_time_s, start, iterations), None
    trajectory = problem.trajectory(x)
    torque_part = problem.torque_constraint
    torque_limits = problem.limits.torque if torque_part is None else torque_part.limit_Nm
    # every limit's own exact check (optim.constraints): position range, rates, parts
    ratios = {k.name: np.atleast_1d(np.asarray(k.ratio(trajectory), float))
              for k in problem.constraints}  # fmt: skip
    # one pass: the dense torque check and the exact value of every energy model
    metrics, exact = energy_metrics_and_values(
        trajectory, problem.robot, friction=problem.friction, torque_limits_Nm=torque_limits
    )
    torque_ratio = np.asarray(metrics.peak_torque_ratio, dtype=float)
    total_time = float(np.sum(problem.family.piece_durations(x)))
    cap_ratio = total_time / t_cap if np.isfinite(t_cap) else float("nan")
    worst_name = max(ratios, key=lambda k: float(np.max(ratios[k])))
    worst = float(np.max(ratios[worst_name]))
    message = f"converged; {'/'.join(ratios)} limits verified exactly"
    if torque_part is not None:
        message += ", torque densely (2 ms grid, maxima refined)"
    if np.isfinite(t_cap):
        message += (f", T ≤ cap to {LIMIT_TOLERANCE:g} relative "
                    f"(T/cap − 1 = {cap_ratio - 1:.2g})")  # fmt: skip
    if extra_nodes:
        message += f" after adding {extra_nodes} torque nodes where it was exceeded"
    if nodal_bound < 1.0:
        message += f" and tightening the nodal torque bound to {nodal_bound:.9f}"
    success, violations = converged, None
    if not converged:
        optima = problem._optima
        message = f"IPOPT did not converge ({status}){below_minimum(t_cap, optima and optima[0])}"
    elif worst > 1.0 + LIMIT_TOLERANCE:
        success, status = False, "Limit_Violation"
        message = f"independent check: peak/limit ratio {worst:.9f} > 1 ({worst_name})"
    elif torque_part is not None and np.max(torque_ratio) > 1.0 + LIMIT_TOLERANCE:
        success, status = False, "Limit_Violation"
        j = int(np.argmax(torque_ratio))
        message = (
            f"independent dense check: peak torque ratio {torque_ratio[j]:.9f} > 1 on "
            f"joint {j + 1} between the NLP's torque nodes"
        )
        violations = torque_part.violations(metrics, LIMIT_TOLERANCE)
    elif cap_ratio > 1.0 + LIMIT_TOLERANCE:
        success, status = False, "Limit_Violation"
        message = (
            f"independent check: T = {total_time:.12g} s exceeds the time cap {t_cap:.12g} s "
            f"(T/cap − 1 = {cap_ratio - 1:.3g} > {LIMIT_TOLERANCE:g})"
        )
    nlp_energy = float(problem._eval_fn(x)[1])
    objective = problem.energy_objective
    solution = Solution(
        success=success,
        status=status,
        message=message,
        weight=weight,
        max_time_s=max_time_s,
        durations_s=problem.family.segment_durations(x).copy(),
        total_time_s=total_time,
        energy_N2m2s=float(metrics.torque_squared_N2m2s),
        mechanical_work_J=float(metrics.mechanical_work_J),
        **{f"peak_{name}_ratio": ratios[name] for name in _NAMED_FIELDS},
        peak_torque_ratio=torque_ratio,
        iterations=iterations,
        solve_time_s=time.perf_counter() - start,
        trajectory=trajectory,
        warm_start=problem._warm if converged else None,
        torque_limits_enforced=torque_part is not None,
        extra_torque_nodes=extra_nodes,
        nlp_energy_N2m2s=nlp_energy if objective.model == "torque_squared" else np.nan,
        family=problem.family_name,
        peak_snap_ratio=ratios.get("snap"),
        lower_bound_s=problem.lower_bound_s,
        energy_model=objective.model,
        nlp_objective_energy=nlp_energy,
        energy_values=_energy_value_dict(exact),
        limit_ratios=ratios,
        time_cap_ratio=cap_ratio,
    )
    return solution, violations


def failed(problem, status, message, weight, max_time_s, start, iterations=0) -> Solution:
    """A failed Solution of ``problem`` (no trajectory, NaN values) that says why."""
    nan = np.full(problem.dof, np.nan)
    return Solution(
        success=False,
        status=status,
        message=message,
        weight=weight,
        max_time_s=max_time_s,
        durations_s=np.full(problem.n_segments, np.nan),
        total_time_s=np.nan,
        energy_N2m2s=np.nan,
        mechanical_work_J=np.nan,
        peak_velocity_ratio=nan,
        peak_acceleration_ratio=nan,
        peak_jerk_ratio=nan,
        peak_torque_ratio=nan,
        peak_position_ratio=nan,
        iterations=iterations,
        solve_time_s=time.perf_counter() - start,
        trajectory=None,
        torque_limits_enforced=problem.torque_limits,
        family=problem.family_name,
        lower_bound_s=problem.lower_bound_s,
        energy_model=problem.energy_model,
    )


def _energy_value_dict(values) -> dict[str, float]:
    """``Solution.energy_values`` from an :class:`kinematics.EnergyValues`."""
    return {f"energy_{k}": v for k, v in values.to_dict().items() if k != "duration_s"}
