"""The energy part of the objective of :class:`optim.TimeEnergyProblem`: one model, by name.

The NLP's energy term is :math:`E_m = \\int_0^T e_m(q, \\dot q, \\tau)\\,dt`, integrated
with the NLP's Gauss–Legendre nodes, where :math:`e_m` is the integrand of energy model
``m`` (:mod:`kinematics.energy_models`: ``torque_squared`` (N²·m²·s, the default),
``copper_loss``, ``electrical_regen``, ``electrical_no_regen``,
``mechanical_positive_work`` (J)). Every family builds its energy term by calling
:meth:`EnergyObjective.integrand` on the states and torques of its quadrature nodes;
nothing else in the NLP depends on the model.

The non-smooth models (``max(·, 0)`` of a power) are optimised through the smooth
surrogate :math:`\\tfrac12(x + \\sqrt{x^2 + s^2})` with ``s = smoothing_W``, which
overestimates each ``max`` term by at most :math:`s/2` W; the values a
:class:`optim.Solution` reports are always the exact ones
(:func:`kinematics.energy_values`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca

from kinematics.energy_models import (
    DEFAULT_POWER_SMOOTHING_W,
    ENERGY_MODEL_UNITS,
    ENERGY_MODELS,
    energy_integrand_casadi,
)

__all__ = ["EnergyObjective", "energy_key", "energy_objective", "objective_part"]


@dataclass(frozen=True)
class EnergyObjective:
    """The energy model the NLP minimises and its smooth integrand.

    Attributes
    ----------
    model : str
        One of :data:`kinematics.energy_models.ENERGY_MODELS`.
    smoothing_W : float
        ``s`` of the smooth max(·, 0), W (unused by the smooth models
        ``torque_squared`` and ``copper_loss``).
    function : casadi.Function
        ``(q, q̇, τ) -> e`` (n × 1 each), W or N²·m² (:func:`kinematics.energy_integrand_casadi`).
    """

    model: str
    smoothing_W: float
    function: ca.Function = field(repr=False, compare=False)

    @property
    def unit(self) -> str:
        """``"N2m2s"`` for ``torque_squared``, else ``"J"``."""
        return ENERGY_MODEL_UNITS[self.model]

    @property
    def key(self) -> str:
        """Key of the model's value in ``Solution.energy_values`` (``energy_copper_loss_J``)."""
        return energy_key(self.model)

    def integrand(self, q, qd, tau):
        """e at m nodes: q, q̇, τ (dof × m, MX or SX) → 1 × m, W (N²·m² for torque_squared).

        For ``torque_squared`` this gives the NLP bit for bit the result of the former
        ``sum1(tau**2)`` (checked on the shipped tasks, dense, lifted and quintic).
        """
        return self.function.map(q.shape[1])(q, qd, tau)


def energy_key(model: str) -> str:
    """``energy_<model>_<unit>``: the column of a model's exact value (J or N2m2s)."""
    return f"energy_{model}_{ENERGY_MODEL_UNITS[model]}"


def energy_objective(robot, model, smoothing_W=DEFAULT_POWER_SMOOTHING_W) -> EnergyObjective:
    """Check ``model`` and ``smoothing_W`` for ``robot``; raise early with the reason.

    Raises
    ------
    ValueError
        ``model`` is not a model name, ``smoothing_W`` is not finite and > 0, or an
        electrical model is asked of a robot without ``[drives]``
        (:class:`kinematics.RobotModelError`, a ValueError, naming robot and file).
    TypeError
        ``model`` is not a string.
    """
    if not isinstance(model, str):
        raise TypeError(f"energy must be a model name (str), got {type(model).__name__} {model!r}")
    if model not in ENERGY_MODELS:
        raise ValueError(f"energy must be one of {', '.join(map(repr, ENERGY_MODELS))}, "
                         f"got {model!r}")  # fmt: skip
    if isinstance(smoothing_W, bool) or not isinstance(smoothing_W, (int, float)):
        raise TypeError(f"energy_smoothing_W must be a number (W), got {smoothing_W!r}")
    s = float(smoothing_W)
    if not (s > 0.0 and s < float("inf")):
        raise ValueError(f"energy_smoothing_W must be finite and > 0 (W), got {smoothing_W!r}")
    return EnergyObjective(model, s, energy_integrand_casadi(robot, model, smoothing_W=s))


def objective_part(robot, objective=None, energy=None, smoothing_W=None) -> EnergyObjective:
    """The energy part of a problem: ``objective`` (an :class:`EnergyObjective` made by
    :func:`energy_objective` for this robot, or a model name), or the older keywords
    ``energy`` / ``energy_smoothing_W``; the default is ``"torque_squared"``."""
    if isinstance(objective, EnergyObjective):
        if energy is not None or smoothing_W is not None:
            raise TypeError("give the energy model either as objective= or as energy= / "
                            "energy_smoothing_W=, not both")  # fmt: skip
        if objective.function.size1_in(0) != robot.n_joints:
            raise ValueError(f"objective was made for {objective.function.size1_in(0)} joints, "
                             f"the robot has {robot.n_joints}")  # fmt: skip
        return objective
    if objective is not None:
        if energy is not None:
            raise TypeError("give the energy model either as objective= or as energy=, not both")
        energy = objective
    model = "torque_squared" if energy is None else energy
    s = DEFAULT_POWER_SMOOTHING_W if smoothing_W is None else smoothing_W
    return energy_objective(robot, model, s)
