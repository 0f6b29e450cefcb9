"""Energy models of a joint trajectory, in N²·m²·s (the proxy) and in joules.

Each model is one integrand :math:`e(q, \\dot q, \\tau)` written once, in
:func:`_integrand`, on sequences of per-joint *scalars* (numpy arrays of shape (N,)
or CasADi ``SX``), exactly as :func:`kinematics.dynamics._rnea` is; the numeric
values (:func:`energy_integrand`, :func:`energy_values`) and the symbolic integrands
for the optimiser (:func:`energy_integrand_casadi`) are both that function.
With :math:`\\tau_j` the link-side joint torque of ``robot.rne`` (armature and friction
included), :math:`i_j = \\tau_j/(G_j k_{t,j})` the motor current,
:math:`c_j = R_j/(G_j k_{t,j})^2` and the drive's electrical power
:math:`P_j = \\tau_j\\dot q_j + c_j\\tau_j^2` (see :mod:`kinematics.drives`):

=============================  =====================================================  ========
name                           integrand                                              unit
=============================  =====================================================  ========
``torque_squared``             :math:`\\sum_j \\tau_j^2`                                N²·m²·s
``copper_loss``                :math:`\\sum_j R_j i_j^2 = \\sum_j c_j \\tau_j^2`          J
``electrical_regen``           :math:`\\max(\\sum_j a_j(P_j) + P_0,\\ 0)`                J
``electrical_no_regen``        :math:`\\sum_j \\max(P_j, 0)/\\eta_j + P_0`                J
``mechanical_positive_work``   :math:`\\sum_j \\max(\\tau_j \\dot q_j, 0)`                J
=============================  =====================================================  ========

with :math:`a_j(P) = P/\\eta_j` for :math:`P > 0` (drawn through the amplifier) and
:math:`\\eta_j P` for :math:`P < 0` (returned to the bus),
i.e. :math:`a_j(P) = \\eta_j P + (1/\\eta_j - \\eta_j)\\max(P, 0)`, and :math:`P_0` the
bus idle power. ``electrical_regen`` is a shared DC bus that passes braking energy of
one drive to the others and never feeds the grid; ``electrical_no_regen`` burns every
drive's braking energy in its resistor. The electrical models need ``robot.drives``.

Exact values and the smooth surrogate
-------------------------------------
:func:`energy_values` integrates the exact integrands (``max``, and the Coulomb sign
of ``rne``) by Gauss–Legendre quadrature on pieces between every breakpoint, every
velocity reversal, every sign change of :math:`\\tau_j\\dot q_j` and of :math:`P_j`
and every sign change of the bus sum, so that each piece is smooth; the node count per
piece is doubled until every model changes by less than the requested relative
tolerance. The optimiser needs derivatives: with ``smoothing_W = s`` every
:math:`\\max(x, 0)` becomes

.. math:: \\max\\nolimits_s(x) = \\tfrac12\\left(x + \\sqrt{x^2 + s^2}\\right),
   \\qquad 0 < \\max\\nolimits_s(x) - \\max(x, 0) \\le s/2,

smooth everywhere and above the exact value by at most :math:`s/2` (W) per ``max``
term, i.e. by at most :math:`(s/2)\\,T` per term over a cycle of duration :math:`T`
(the error decays as :math:`s^2/(4|x|)` away from :math:`x = 0`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ._validation import as_finite_array, optional_positive
from .energy import EnergyMetrics, _analysis, _gauss_on_cuts
from .errors import RobotModelError

if TYPE_CHECKING:  # pragma: no cover
    import casadi

__all__ = [
    "DEFAULT_POWER_SMOOTHING_W",
    "ENERGY_MODELS",
    "ENERGY_MODEL_UNITS",
    "EnergyValues",
    "energy_integrand",
    "energy_integrand_casadi",
    "energy_metrics_and_values",
    "energy_values",
]

#: The models, by name, in the order of :class:`EnergyValues`.
ENERGY_MODELS = (
    "torque_squared",
    "copper_loss",
    "electrical_regen",
    "electrical_no_regen",
    "mechanical_positive_work",
)
#: Unit of each model's integral (suffix of the :class:`EnergyValues` field).
ENERGY_MODEL_UNITS = {
    "torque_squared": "N2m2s",
    "copper_loss": "J",
    "electrical_regen": "J",
    "electrical_no_regen": "J",
    "mechanical_positive_work": "J",
}
#: Models that need ``robot.drives`` (winding resistance, torque constant, efficiency).
_ELECTRICAL = ("copper_loss", "electrical_regen", "electrical_no_regen")
#: Default ``s`` (W) of the smooth max(x, 0) of :func:`energy_integrand_casadi`.
DEFAULT_POWER_SMOOTHING_W = 1.0
#: Values below this (J, or N²·m²·s) count as zero in the convergence test.
_ABS_FLOOR = 1e-9


# --- the integrands, generic over numpy arrays and CasADi SX --------------------------------


@dataclass(frozen=True)
class _Ops:
    """The few functions :func:`_integrand` needs, for numpy or CasADi."""

    sqrt: Any
    fmax: Any


_NUMPY = _Ops(np.sqrt, np.maximum)


def _casadi_ops() -> _Ops:
    import casadi

    return _Ops(casadi.sqrt, casadi.fmax)


def _positive_part(ops: _Ops, smoothing: float | None):
    """max(x, 0), or its smooth surrogate (x + sqrt(x² + s²))/2 when ``smoothing`` = s."""
    if smoothing is None:
        return lambda x: ops.fmax(x, 0.0)
    s2 = float(smoothing) ** 2
    return lambda x: 0.5 * (x + ops.sqrt(x * x + s2))


@dataclass(frozen=True)
class _Coefficients:
    """Per-joint constants of the integrands as Python floats (c_j, η_j) and P_0."""

    copper: tuple[float, ...]  # R / (G kt)², W/(N m)²
    efficiency: tuple[float, ...]
    idle_W: float


def _coefficients(robot: Any, model: str) -> _Coefficients | None:
    """The drive constants ``model`` needs (None for models without drives)."""
    if model not in _ELECTRICAL:
        return None
    drives = getattr(robot, "drives", None)
    if drives is None:
        raise RobotModelError(
            f"energy model {model!r} needs drive data, but robot {robot.name!r} "
            f"({getattr(robot, 'source', '<memory>')}) has no [drives] table "
            f"(models without drives: torque_squared, mechanical_positive_work)"
        )
    dyn = getattr(robot, "dynamics", None)
    if dyn is not None and not drives.agrees_with(dyn):
        raise RobotModelError(
            f"robot {robot.name!r}: robot.drives disagrees with robot.dynamics on the gear "
            f"ratio, motor inertia or friction (build it with DriveTrain.from_dynamics)"
        )
    return _Coefficients(
        tuple(float(c) for c in drives.copper_coefficient_W_per_Nm2),
        tuple(float(e) for e in drives.amplifier_efficiency),
        float(drives.bus_idle_power_W),
    )


def _integrand(model: str, qd, tau, coef: _Coefficients | None, positive):
    """Integrand of ``model`` (one source for numpy and CasADi); see the module table.

    ``qd``, ``tau``: sequences of n scalars (rad/s, N·m); ``positive``: max(·, 0) or
    its smooth surrogate. Returns one scalar, W (N²·m² for ``torque_squared``).
    """
    n = len(tau)
    if model == "torque_squared":
        return sum(tau[j] * tau[j] for j in range(n))
    if model == "mechanical_positive_work":
        return sum(positive(tau[j] * qd[j]) for j in range(n))
    copper = [coef.copper[j] * tau[j] * tau[j] for j in range(n)]
    if model == "copper_loss":
        return sum(copper)
    power = [tau[j] * qd[j] + copper[j] for j in range(n)]
    if model == "electrical_no_regen":
        eta = coef.efficiency
        drawn = sum(positive(power[j]) * (1.0 / eta[j]) for j in range(n))
        return drawn + coef.idle_W if coef.idle_W else drawn
    if model == "electrical_regen":
        return positive(_bus_power(power, coef, positive))
    raise AssertionError(model)  # pragma: no cover - names are checked before


def _bus_power(power, coef: _Coefficients, positive):
    """:math:`\\sum_j a_j(P_j) + P_0`: the net draw of the shared DC bus, W (may be < 0)."""
    eta = coef.efficiency

    def drawn(j):  # a_j(P_j) = η P + (1/η − η) max(P, 0)
        if eta[j] == 1.0:
            return power[j]
        return eta[j] * power[j] + (1.0 / eta[j] - eta[j]) * positive(power[j])

    bus = sum(drawn(j) for j in range(len(power)))
    return bus + coef.idle_W if coef.idle_W else bus


def _check_models(models) -> tuple[str, ...]:
    if isinstance(models, str):
        models = (models,)
    models = tuple(models)
    for m in models:
        if m not in ENERGY_MODELS:
            raise ValueError(f"unknown energy model {m!r}; expected one of {list(ENERGY_MODELS)}")
    if not models:
        raise ValueError("models must name at least one energy model")
    return models


def energy_integrand(robot, model: str, q, qd, tau, *, smoothing_W: float | None = None):
    """Integrand of an energy model at samples (numeric), exact or smoothed.

    Parameters
    ----------
    robot : Robot
        Needs ``robot.drives`` for the electrical models.
    model : str
        One of :data:`ENERGY_MODELS`.
    q, qd, tau : array_like, shape (N, n)
        Joint positions (rad; unused by the present models, kept for a uniform
        signature), rates (rad/s) and link-side torques from ``robot.rne`` (N·m).
    smoothing_W : float, optional
        None (default): the exact max(·, 0). Otherwise ``s`` of the smooth surrogate
        (module docstring), W.

    Returns
    -------
    ndarray, shape (N,)
        W (N²·m² for ``torque_squared``).
    """
    (model,) = _check_models(model)
    n = robot.n_joints
    as_finite_array(q, "q", last_dims=(n,))
    qd = as_finite_array(qd, "qd", last_dims=(n,))
    tau = as_finite_array(tau, "tau", last_dims=(n,))
    if qd.ndim != 2 or qd.shape != tau.shape:
        raise ValueError(f"qd and tau must both be (N, {n}), got {qd.shape} and {tau.shape}")
    coef = _coefficients(robot, model)
    positive = _positive_part(
        _NUMPY, optional_positive(smoothing_W, "smoothing_W", " (or None for exact)")
    )
    value = _integrand(model, list(qd.T), list(tau.T), coef, positive)
    return np.broadcast_to(np.asarray(value, dtype=float), (qd.shape[0],)).copy()


def energy_integrand_casadi(
    robot, model: str, *, smoothing_W: float | None = DEFAULT_POWER_SMOOTHING_W
) -> casadi.Function:
    """The same integrand as a CasADi ``Function`` of (q, q̇, τ), for quadrature nodes.

    Parameters
    ----------
    robot : Robot
    model : str
        One of :data:`ENERGY_MODELS`.
    smoothing_W : float or None
        ``s`` (W) of the smooth max(·, 0) (default :data:`DEFAULT_POWER_SMOOTHING_W`,
        overestimating each ``max`` term by at most s/2 W); None gives the exact
        ``fmax`` (not differentiable at the kinks; for evaluation).

    Returns
    -------
    casadi.Function
        ``energy_<model>(q[n×1], qd[n×1], tau[n×1]) -> e`` (rad, rad/s, N·m → W, or
        N²·m² for ``torque_squared``). ``.map(N)`` evaluates N nodes at once; the
        optimiser weights the nodes with its quadrature weights (s).
    """
    import casadi

    (model,) = _check_models(model)
    n = robot.n_joints
    coef = _coefficients(robot, model)
    positive = _positive_part(
        _casadi_ops(), optional_positive(smoothing_W, "smoothing_W", " (or None for exact)")
    )
    q, qd, tau = (casadi.SX.sym(name, n) for name in ("q", "qd", "tau"))
    value = _integrand(model, [qd[j] for j in range(n)], [tau[j] for j in range(n)], coef, positive)
    return casadi.Function(f"energy_{model}", [q, qd, tau], [value], ["q", "qd", "tau"], ["e"])


# --- exact values along a trajectory ----------------------------------------------------------


@dataclass(frozen=True)
class EnergyValues:
    """Exact value of every requested energy model on one trajectory (None = not asked).

    Attributes
    ----------
    torque_squared_N2m2s : float or None
    copper_loss_J, electrical_regen_J, electrical_no_regen_J : float or None
    mechanical_positive_work_J : float or None
    duration_s : float
    pieces : int
        Smooth pieces the quadrature used (breakpoints and every kink).
    nodes_per_piece : int
        Gauss–Legendre nodes per piece of the accepted rule.
    relative_change : float
        Largest relative change of any model between the accepted rule and the one
        with half the nodes (the convergence estimate, below ``rtol``).
    """

    torque_squared_N2m2s: float | None
    copper_loss_J: float | None
    electrical_regen_J: float | None
    electrical_no_regen_J: float | None
    mechanical_positive_work_J: float | None
    duration_s: float
    pieces: int
    nodes_per_piece: int
    relative_change: float

    def value(self, model: str) -> float:
        """The value of ``model`` (its unit is :data:`ENERGY_MODEL_UNITS`)."""
        (model,) = _check_models(model)
        out = getattr(self, f"{model}_{ENERGY_MODEL_UNITS[model]}")
        if out is None:
            raise ValueError(f"energy model {model!r} was not evaluated")
        return out

    def to_dict(self) -> dict[str, float]:
        """Field name → value for the evaluated models and the duration."""
        out = {
            f"{m}_{ENERGY_MODEL_UNITS[m]}": getattr(self, f"{m}_{ENERGY_MODEL_UNITS[m]}")
            for m in ENERGY_MODELS
        }
        out = {k: v for k, v in out.items() if v is not None}
        out["duration_s"] = self.duration_s
        return out


def _supported(robot) -> tuple[str, ...]:
    if getattr(robot, "drives", None) is None:
        return tuple(m for m in ENERGY_MODELS if m not in _ELECTRICAL)
    return ENERGY_MODELS


def energy_values(
    trajectory,
    robot,
    models=None,
    *,
    friction: bool = True,
    rtol: float = 1e-6,
    max_nodes_per_piece: int = 256,
) -> EnergyValues:
    """Exact values of energy models on a trajectory, quadrature split at every kink.

    Parameters
    ----------
    trajectory : EvaluableTrajectory
        ``.breakpoints`` (s) and ``.evaluate(t, derivative)`` (see
        :mod:`kinematics.energy`).
    robot : Robot
        Model with dynamics; with ``robot.drives`` for the electrical models.
    models : str or sequence of str, optional
        Names from :data:`ENERGY_MODELS`; default every model the robot supports
        (without drives: ``torque_squared`` and ``mechanical_positive_work``). Naming
        an electrical model for a robot without drives raises.
    friction : bool
        Use the model's friction in τ (exact Coulomb sign, as ``robot.rne``).
    rtol : float
        Relative convergence required of every model, in (0, 1e-2].
    max_nodes_per_piece : int
        Give up (ValueError) when the rule has not converged with this many nodes.

    Returns
    -------
    EnergyValues
        The second result of :func:`energy_metrics_and_values` (which computes the
        :class:`~kinematics.energy.EnergyMetrics` as well, in the same pass).

    Notes
    -----
    Kinks and jumps are located on the dense grid of :func:`kinematics.energy_metrics`
    (≤ 2 ms, per segment, and both sides of every velocity reversal) and refined to
    1e-10 s (checked by a sign change): zeros of each :math:`\\dot q_j` (Coulomb
    jumps), of each :math:`\\tau_j \\dot q_j`, of each :math:`P_j` and of the bus sum
    :math:`\\sum_j a_j(P_j) + P_0` (the last two only for the electrical models);
    samples at round-off (≤ 1e-13 of the largest of their family) count as exact zeros.
    Every piece between them gets the same Gauss–Legendre rule, 16 nodes first,
    doubled until the largest relative change is ≤ ``rtol`` (values below 1e-9 J or
    N²·m²·s count as 0).
    """
    return energy_metrics_and_values(
        trajectory, robot, models, friction=friction, rtol=rtol,
        max_nodes_per_piece=max_nodes_per_piece,
    )[1]  # fmt: skip


def energy_metrics_and_values(
    trajectory,
    robot,
    models=None,
    *,
    friction: bool = True,
    torque_limits_Nm=None,
    nodes_per_segment: int = 16,
    rtol: float = 1e-6,
    max_nodes_per_piece: int = 256,
) -> tuple[EnergyMetrics, EnergyValues]:
    """:func:`kinematics.energy_metrics` and :func:`energy_values` in one pass.

    The two share the dense grid, the velocity reversals, the power roots and the
    dynamics calls (four :func:`~kinematics.dynamics.rne` calls in all when the rule
    converges with 32 nodes per piece, see :func:`kinematics.energy._analysis`); the
    results equal those of the two functions called apart.

    Parameters
    ----------
    trajectory, robot, models, friction, rtol, max_nodes_per_piece
        As :func:`energy_values`.
    torque_limits_Nm, nodes_per_segment
        As :func:`kinematics.energy_metrics`.

    Returns
    -------
    metrics : EnergyMetrics
    values : EnergyValues
    """
    models = _check_models(_supported(robot) if models is None else models)
    coefs = {m: _coefficients(robot, m) for m in models}
    rtol = float(rtol)
    if not (0.0 < rtol <= 1e-2):
        raise ValueError(f"rtol must be in (0, 1e-2], got {rtol}")
    coef = next((c for c in coefs.values() if c is not None), None)
    exact = _positive_part(_NUMPY, None)

    def electrical_kinks(qd, tau):  # (K, n + 1): every P_j and the bus sum
        power = tau * qd + np.asarray(coef.copper) * tau * tau
        return np.column_stack([power, _bus_power(list(power.T), coef, exact)])

    found = _analysis(
        trajectory, robot, friction=friction, torque_limits_Nm=torque_limits_Nm,
        nodes_per_segment=nodes_per_segment,
        kink_columns=None if coef is None else electrical_kinks, rules=(16, 32),
    )  # fmt: skip

    def integrate(nodes: int) -> dict[str, float]:
        rule = found.rules.get(nodes)
        if rule is None:
            times, weights = _gauss_on_cuts(found.cuts, nodes)
            qd, tau = found.state(times)
        else:
            weights, qd, tau = rule.weights_s, rule.qd, rule.tau
        cols_qd, cols_tau = list(qd.T), list(tau.T)
        return {
            m: float(weights @ np.broadcast_to(_integrand(m, cols_qd, cols_tau, coefs[m], exact),
                                               weights.shape))
            for m in models
        }  # fmt: skip

    nodes = 16
    previous = integrate(nodes)
    while True:
        nodes *= 2
        current = integrate(nodes)
        change = max(
            abs(current[m] - previous[m]) / max(abs(current[m]), _ABS_FLOOR) for m in models
        )
        if change <= rtol:
            break
        if nodes * 2 > max_nodes_per_piece:
            raise ValueError(
                f"energy_values: quadrature not converged to rtol={rtol} with {nodes} nodes "
                f"per piece (relative change {change:.3g}); a kink may be missed"
            )
        previous = current
    fields = {f"{m}_{ENERGY_MODEL_UNITS[m]}": current.get(m) for m in ENERGY_MODELS}
    values = EnergyValues(
        **fields,
        duration_s=found.metrics.duration_s,
        pieces=int(found.cuts.size - 1),
        nodes_per_piece=nodes,
        relative_change=float(change),
    )
    return found.metrics, values
