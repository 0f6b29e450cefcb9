"""The initial segment durations of :class:`optim.TimeEnergyProblem` and their bounds, s."""

from __future__ import annotations

import numpy as np

from planning import HybridSpline535

from ._validation import check_positive


def initial_durations(waypoints, limits, boundary) -> np.ndarray:
    """Per-segment durations that satisfy the limits, from a uniform time scaling.

    Start from the jerk-limited rest-to-rest time of each segment's largest
    joint move, then scale all durations by the factor that brings the
    exact peak ratios to 0.95 (velocity ∝ 1/c, acceleration ∝ 1/c², jerk ∝ 1/c³
    under uniform time scaling h → c·h).
    """
    dq = np.abs(np.diff(waypoints, axis=0))  # (n, dof)
    h = np.max(
        np.maximum.reduce(
            [
                dq / limits.velocity,
                2 * np.sqrt(dq / limits.acceleration),
                2 * np.cbrt(2 * dq / limits.jerk),
            ]
        ),
        axis=1,
    )
    h = np.maximum(h, 1e-2)
    for _ in range(3):
        traj = HybridSpline535(waypoints, h, **boundary.as_kwargs())
        r_v, r_a, r_j = (
            np.max(traj.peak_abs(k) / lim_k)
            for k, lim_k in ((1, limits.velocity), (2, limits.acceleration), (3, limits.jerk))
        )
        scale = max(r_v, np.sqrt(r_a), np.cbrt(r_j)) / 0.95
        h = h * scale
        if abs(scale - 1.0) < 1e-3:
            break
    return h


def duration_bounds(waypoints, limits, lower, upper, initial):
    """(lower, upper, infeasible reason or None): the per-segment duration bounds.

    A user's own ``min_duration_s >= max_duration_s`` is bad input (ValueError).
    The default lower bound comes from the velocity limits (no segment can be
    faster than its largest move at the peak speed); when that alone exceeds the
    upper bound, the limits are impossible for this task, which is an outcome:
    every solve then returns ``success=False`` with status ``Infeasible_Limits``.
    ``initial()`` gives the initial durations (the default upper bound is 20× them).
    """
    n_segments = waypoints.shape[0] - 1
    dq = np.abs(np.diff(waypoints, axis=0))
    mean_velocity_bound = np.maximum(np.max(dq / limits.velocity, axis=1), 1e-3)
    lo = (
        mean_velocity_bound
        if lower is None
        else np.full(n_segments, check_positive(lower, "min_duration_s"))
    )
    hi = (
        20.0 * initial()
        if upper is None
        else np.full(n_segments, check_positive(upper, "max_duration_s"))
    )
    if lower is not None and upper is not None and lower >= upper:
        raise ValueError(f"min_duration_s {lower} s must be below max_duration_s {upper} s")
    reason = None
    if np.any(mean_velocity_bound > hi):
        i = int(np.argmax(mean_velocity_bound - hi))
        reason = (
            f"segment {i} needs at least {mean_velocity_bound[i]:.6g} s at the velocity "
            f"limits but max_duration_s is {hi[i]:.6g} s"
        )
    lo = np.minimum(lo, hi)
    return lo, hi, reason
