"""The :class:`optim.Solution` of one :class:`optim.PathProblem` NLP result: its time law
checked densely against every enforced limit, with the exact energies."""

from __future__ import annotations

import time

import numpy as np

from kinematics.energy_models import energy_metrics_and_values
from planning import TimedJointPath

from ._verify import LIMIT_TOLERANCE, _energy_value_dict, below_minimum, failed
from .solution import Solution

T_CAP_NONE = 1e6  # s: no time cap


def path_solution(p, x, converged, status, iterations, weight, max_time_s, cap, start, warm,
                  exact=True, dense=None, trajectory=None) -> Solution:  # fmt: skip
    """The Solution of the NLP result ``x`` of ``p``, checked densely
    (:meth:`optim.PathProblem.check`) and with the exact energies
    (:func:`kinematics.energy_metrics_and_values`; NaN unless ``exact``: the first stage of
    :meth:`optim.PathProblem.solve_min_time` compares NLP energies only). ``dense`` and
    ``trajectory``: those of ``x`` from the last refinement round, if checked."""
    nan = np.full(p.dof, np.nan)
    if not np.all(np.isfinite(x)) or np.any(p._split(x)[2] <= 0):
        return failed(p, status, "the solver returned no usable time law", weight, max_time_s,
                      start, iterations)  # fmt: skip
    trajectory = p.trajectory(x) if trajectory is None else trajectory
    dense = p.check(trajectory) if dense is None else dense  # that of the last round
    metrics, values = None, None
    if exact:  # on the interpolant of the exact fine samples (planning.DenseJointPath)
        metrics, values = energy_metrics_and_values(
            TimedJointPath(p._interp, trajectory.law), p.robot,
            models=p.energy_models, friction=p.options.friction,
            torque_limits_Nm=None,  # the dense check holds the torque samples (rne, 0.5 ms)
        )  # fmt: skip
    peaks = {k: np.max(r, axis=0) for k, (_, r) in dense.items()}
    peaks.setdefault("torque", nan)
    total = float(trajectory.duration)
    cap_ratio = total / cap if cap < T_CAP_NONE else float("nan")
    enforced = p._enforced()
    worst_name = max(enforced, key=lambda k: float(np.max(peaks[k])))
    worst = float(np.max(peaks[worst_name]))
    s_dot_min = -float(np.max(dense["s_dot"][1]))
    success = converged
    message = (f"converged; {'/'.join(enforced)} held at every "
               f"{p.check_period_s * 1e3:g} ms "
               f"sample and both sides of every knot (chain rule, rne)")  # fmt: skip
    if not converged:
        fastest = p._min_time if p._optima is None else p._optima[0]
        message = f"IPOPT did not converge ({status}){below_minimum(cap, fastest)}"
    elif worst > 1.0 + LIMIT_TOLERANCE:
        success, status = False, "Limit_Violation"
        message = (f"independent dense check: peak/limit ratio {worst:.9f} > 1 ({worst_name}) "
                   f"after {p.refinement_rounds} refinement rounds")  # fmt: skip
    elif s_dot_min < -1e-9:
        success, status = False, "Limit_Violation"
        message = f"the path speed turns negative ({s_dot_min:.3g} m/s) inside a piece"
    elif np.isfinite(cap_ratio) and cap_ratio > 1.0 + LIMIT_TOLERANCE:
        success, status = False, "Limit_Violation"
        message = f"T = {total:.12g} s exceeds the time cap {cap:.12g} s"
    E_nlp = float(p._eval(x)[1])
    ratios = {k: peaks[k] for k in ("position", "velocity", "acceleration", "jerk")}
    if p.tool_speed_m_s is not None:
        ratios["tool_speed"] = peaks["tool_speed"]
    return Solution(
        success=success, status=status, message=message, weight=weight, max_time_s=max_time_s,
        durations_s=trajectory.durations.copy(), total_time_s=total,
        energy_N2m2s=float(metrics.torque_squared_N2m2s) if exact else np.nan,
        mechanical_work_J=float(metrics.mechanical_work_J) if exact else np.nan,
        peak_velocity_ratio=peaks["velocity"], peak_acceleration_ratio=peaks["acceleration"],
        peak_jerk_ratio=peaks["jerk"], peak_torque_ratio=peaks["torque"],
        peak_position_ratio=peaks["position"], iterations=iterations,
        solve_time_s=time.perf_counter() - start, trajectory=trajectory,
        warm_start=warm if converged else None, torque_limits_enforced=p.torque_limits,
        nlp_energy_N2m2s=E_nlp if p.energy_model == "torque_squared" else np.nan,
        family=p.family_name, lower_bound_s=np.nan, energy_model=p.energy_model,
        energy_values=_energy_value_dict(values) if exact else None, nlp_objective_energy=E_nlp,
        limit_ratios=ratios, time_cap_ratio=cap_ratio,
    )  # fmt: skip
