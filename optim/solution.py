"""Result values of the time-energy optimiser (small, immutable, SI units)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .objective import energy_key

__all__ = ["Evaluation", "Solution", "energy_column"]


def energy_column(source) -> str:
    """The column of the energy a front minimised (its :attr:`Solution.objective_energy`
    in ``to_dict`` rows): ``energy_N2m2s`` ((N·m)²·s) for ``torque_squared``, else
    ``energy_<model>_J`` (:func:`optim.objective.energy_key`), so that a front is judged
    on the energy its problem minimised, not on ∫Στ² dt. ``source``: a model name, a
    problem or Solution (its ``energy_model``), a row or a front (its ``energy_model``
    column; none, or failed rows only: ``torque_squared``). A front of several models
    has no one energy: ValueError naming them."""
    if hasattr(source, "columns"):  # a DataFrame of rows
        column = source["energy_model"] if "energy_model" in source.columns else ()
        models = sorted({m for m in column if isinstance(m, str)}) or ["torque_squared"]
        if len(models) > 1:
            raise ValueError(f"the front mixes energy models {models}: judge each on its own")
        model = models[0]
    elif isinstance(source, dict):  # a row
        model = source.get("energy_model")
    else:  # a model name, a problem, a Solution, a row as a pandas.Series
        model = source if isinstance(source, str) else getattr(source, "energy_model", None)
    model = model if isinstance(model, str) else "torque_squared"  # a failed row has none
    return "energy_N2m2s" if model == "torque_squared" else energy_key(model)


@dataclass(frozen=True)
class Solution:
    """Outcome of one solve of :class:`optim.TimeEnergyProblem`.

    A failed solve is a value too: ``success`` is False and ``status`` and
    ``message`` say why. ``success`` is True only when IPOPT converged *and* the
    independent check found every position, velocity, acceleration and jerk limit satisfied
    everywhere (exact extrema of the polynomial pieces) to 1e-6 relative, likewise every
    limit part given to the problem (:attr:`limit_ratios`) and an ε-constraint's time cap
    (:attr:`time_cap_ratio`); and, when torque limits are enforced
    (``torque_limits_enforced``), the torque limit at its maxima: a ≤ 2 ms grid plus
    the quadrature nodes and breakpoints, every local maximum refined between the
    samples (torque is not polynomial). The torque ratio
    is reported, and counted in :attr:`worst_limit_ratio`, whether enforced or not.

    Attributes
    ----------
    durations_s : ndarray, shape (n,)
        Segment durations h₀…hₙ₋₁, s.
    energy_N2m2s : float
        Torque-squared proxy E = ∫₀ᵀ Σⱼ τⱼ² dt, (N·m)²·s, of the exact model (Coulomb
        friction as sign(q̇)), from a Gauss–Legendre quadrature of the robot's inverse
        dynamics split at every breakpoint and velocity reversal (converged to
        round-off, :func:`kinematics.energy.energy_metrics`).
    mechanical_work_J : float
        ∫₀ᵀ Σⱼ |τⱼ q̇ⱼ| dt, J.
    peak_*_ratio : ndarray, shape (dof,)
        Peak |q̇ⱼ|, |q̈ⱼ|, |q⃛ⱼ|, |τⱼ| over the whole trajectory divided by the limit.
    """

    success: bool
    status: str
    message: str
    weight: float | None
    max_time_s: float | None
    durations_s: np.ndarray
    total_time_s: float
    energy_N2m2s: float
    mechanical_work_J: float
    peak_velocity_ratio: np.ndarray
    peak_acceleration_ratio: np.ndarray
    peak_jerk_ratio: np.ndarray
    peak_torque_ratio: np.ndarray
    iterations: int
    solve_time_s: float
    trajectory: Any = field(default=None, repr=False)
    peak_position_ratio: np.ndarray | None = None
    """(dof,) max |qⱼ − mid-range| / half-range over the trajectory (1 = at a position
    limit), from the exact extrema of the pieces; None for hand-made Solutions."""
    warm_start: dict | None = field(default=None, repr=False, compare=False)
    """IPOPT's primal-dual point (x0, lam_x0, lam_g0) when it converged: pass the
    Solution as ``warm_start=`` to start another solve of the same problem there."""
    torque_limits_enforced: bool = False
    """Whether the NLP bounded |τⱼ| ≤ τⱼ,max (and success required it)."""
    extra_torque_nodes: int = 0
    """Torque nodes the solve added where the dense check found the limit exceeded."""
    nlp_energy_N2m2s: float = float("nan")
    """E as the NLP computes it: ``quadrature_nodes`` Gauss–Legendre nodes per segment
    and Coulomb friction smoothed as tanh(q̇/ε); compare with :attr:`energy_N2m2s`."""
    family: str = "hybrid535"
    """The trajectory family (:mod:`optim.families`) the solution belongs to."""
    peak_snap_ratio: np.ndarray | None = None
    """(dof,) exact peak |q⁗ⱼ| / snap limit when the problem has a snap limit, else None."""
    lower_bound_s: float = float("nan")
    """A proven lower bound on the duration of any trajectory through the same waypoints
    within the same velocity, acceleration and jerk limits, from rest to rest
    (:func:`optim.time_lower_bound`); NaN when the problem does not start and end at rest."""

    energy_model: str = "torque_squared"
    """The energy model the solve minimised (:mod:`optim.objective`)."""
    energy_values: dict[str, float] | None = None
    """Exact value of every energy model the robot supports on this trajectory
    (:func:`kinematics.energy_values`, quadrature split at every kink, converged to
    1e-6 relative), keyed ``energy_<model>_<unit>``: ``energy_torque_squared_N2m2s``
    ((N·m)²·s), ``energy_copper_loss_J``, ``energy_electrical_regen_J``,
    ``energy_electrical_no_regen_J`` (these three need ``robot.drives``) and
    ``energy_mechanical_positive_work_J`` (J). None for a failed solve."""
    nlp_objective_energy: float = float("nan")
    """The minimised model's E as the NLP computes it (its quadrature nodes, smoothed
    Coulomb friction and smoothed max), in that model's unit: (N·m)²·s for
    ``torque_squared``, J for the others (``energy_model`` names it; its exact value is
    the :func:`energy_column` of the row)."""
    limit_ratios: dict[str, np.ndarray] | None = field(default=None, compare=False)
    """Exact peak/limit ratio of every polynomial limit of the problem, by its name
    (``"position"``, ``"velocity"``, …, ``"snap"`` and any limit part given as
    ``constraints=``, :mod:`optim.constraints`); None for a failed solve."""
    time_cap_ratio: float = float("nan")
    """T / ``max_time_s`` of an ε-constraint solve (NaN without a cap): ``success``
    requires it ≤ 1 + 1e-6, the tolerance of every limit (IPOPT holds the cap only to
    its own tolerance, about 1e-8 relative)."""
    first_stage_time_s: float = float("nan")
    """Lexicographic minimum time (:meth:`optim.TimeEnergyProblem.solve_min_time`): the
    minimum T of the first stage, s; the solution is the second stage's least energy
    subject to T ≤ this·(1 + :attr:`time_slack`). NaN for every other solve."""
    first_stage_energy: float = float("nan")
    """The exact minimised energy (:attr:`objective_energy`) of the first stage's
    minimum-time trajectory (NaN but for ``solve_min_time``; NaN for
    :class:`optim.PathProblem`'s, whose first stage skips the exact energies)."""
    first_stage_iterations: int = 0
    """IPOPT iterations of the first stage (:attr:`iterations` counts both; 0 but for
    ``solve_min_time``)."""
    time_slack: float = float("nan")
    """δ of the lexicographic second stage (NaN but for ``solve_min_time``)."""
    energy_spread: float = float("nan")
    """Minimum energy only (:meth:`optim.TimeEnergyProblem.single_objective_optima`):
    (largest − smallest) / smallest exact energy of the successful starts, 0 when they
    agree; > 1e-6 says the energy optimum may be only local. NaN for other solves."""

    @property
    def optimality_gap(self) -> float:
        """T / :attr:`lower_bound_s` − 1: how far, at most, this duration is from the
        fastest possible under these limits (an upper bound on the true gap)."""
        return float(self.total_time_s / self.lower_bound_s - 1.0)

    @property
    def second_stage_energy_saving(self) -> float:
        """1 − E / :attr:`first_stage_energy`: what the lexicographic second stage saved
        over the first stage's minimum-time trajectory (NaN but for ``solve_min_time``)."""
        return float(1.0 - self.objective_energy / self.first_stage_energy)

    @property
    def energy(self) -> float:
        """Alias of :attr:`energy_N2m2s`."""
        return self.energy_N2m2s

    @property
    def objective_energy(self) -> float:
        """Exact value of the minimised model: :attr:`energy_N2m2s` for ``torque_squared``,
        else ``energy_values[energy_<model>_J]`` (J); NaN without values."""
        if self.energy_model == "torque_squared":
            return self.energy_N2m2s
        if self.energy_values is None:
            return float("nan")
        return self.energy_values[energy_key(self.energy_model)]

    @property
    def worst_limit_ratio(self) -> float:
        """Largest peak/limit ratio of every limit the robot has, all joints.

        Position, velocity, acceleration, jerk and torque (torque whether enforced or
        not; see :attr:`torque_limits_enforced`); NaN entries (no such limit) are skipped.
        """
        ratios = [self.peak_velocity_ratio, self.peak_acceleration_ratio, self.peak_jerk_ratio,
                  self.peak_torque_ratio]  # fmt: skip
        for extra in (self.peak_position_ratio, self.peak_snap_ratio):
            if extra is not None:
                ratios.append(extra)
        ratios.extend((self.limit_ratios or {}).values())  # the limit parts given
        values = np.concatenate([np.ravel(r) for r in ratios])
        return float(np.nanmax(values)) if np.any(np.isfinite(values)) else float("nan")

    def to_dict(self) -> dict[str, Any]:
        """Flat row for a :class:`pandas.DataFrame` (per-joint values as own columns)."""
        row: dict[str, Any] = {
            "success": self.success,
            "status": self.status,
            "message": self.message,
            "weight": self.weight,
            "max_time_s": self.max_time_s,
            "total_time_s": self.total_time_s,
            "energy_N2m2s": self.energy_N2m2s,
            "mechanical_work_J": self.mechanical_work_J,
            "nlp_energy_N2m2s": self.nlp_energy_N2m2s,
            "worst_limit_ratio": self.worst_limit_ratio,
            "lower_bound_s": self.lower_bound_s,
            "optimality_gap": self.optimality_gap,
            "torque_limits_enforced": self.torque_limits_enforced,
            "extra_torque_nodes": self.extra_torque_nodes,
            "peak_velocity_ratio": float(np.max(self.peak_velocity_ratio)),
            "peak_acceleration_ratio": float(np.max(self.peak_acceleration_ratio)),
            "peak_jerk_ratio": float(np.max(self.peak_jerk_ratio)),
            "peak_torque_ratio": float(np.max(self.peak_torque_ratio)),
            "iterations": self.iterations,
            "solve_time_s": self.solve_time_s,
            "energy_model": self.energy_model,
            "nlp_objective_energy": self.nlp_objective_energy,
            "first_stage_time_s": self.first_stage_time_s,
            "second_stage_energy_saving": self.second_stage_energy_saving,
            "energy_spread": self.energy_spread,
        }
        row.update(self.energy_values or {})
        if self.peak_position_ratio is not None:
            row["peak_position_ratio"] = float(np.max(self.peak_position_ratio))
        for name, values in (self.limit_ratios or {}).items():  # the limit parts given
            if f"peak_{name}_ratio" not in row and name != "snap":
                row[f"peak_{name}_ratio"] = float(np.max(values))
        for name in ("position", "velocity", "acceleration", "jerk", "torque"):
            values = getattr(self, f"peak_{name}_ratio")
            if values is None:
                continue
            for j, value in enumerate(values):
                row[f"peak_{name}_ratio_j{j + 1}"] = float(value)
        for i, h in enumerate(self.durations_s):
            row[f"duration_{i}_s"] = float(h)
        return row


@dataclass(frozen=True)
class Evaluation:
    """Objectives and feasibility of decision vectors, as the NLP sees them.

    Arrays have shape ``(N,)`` for ``N`` decision vectors (scalars for one).
    ``worst_limit_ratio`` ≤ 1 means every bound the NLP enforces holds (these
    bounds imply the limits everywhere, see :mod:`optim.problem`).
    """

    total_time_s: np.ndarray | float
    energy_N2m2s: np.ndarray | float
    worst_limit_ratio: np.ndarray | float
    energy: np.ndarray | float | None = None
    """The NLP's E of ``energy_model`` (its unit: J, or (N·m)²·s for ``torque_squared``);
    ``energy_N2m2s`` is NaN when another model is minimised."""
    energy_model: str = "torque_squared"
