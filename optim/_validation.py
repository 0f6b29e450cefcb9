"""Argument checks shared by every part of :class:`optim.TimeEnergyProblem`.

Each check raises early, with one line naming the argument, the value and the rule
broken (TypeError for the wrong kind of value, ValueError for a wrong value), before
anything is allocated or built. The size limits below guard the NLP's allocation: a
problem beyond them would take minutes and gigabytes to build (10⁶ via points per
segment sat 10 min at 14 GB), far past any real use.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from kinematics import JointLimits, Robot
from kinematics._validation import refuse_text as _not_text
from kinematics.dynamics import missing_dynamics_reason  # "3" and True are no numbers

from .solution import Solution

__all__ = ["MAX_SEGMENT_TIME_S", "SIZE_LIMITS"]

# Sizes of the NLP, each far above real use (the 5-3-5 paper uses 8 quadrature nodes,
# 4 subdivisions, 12 torque nodes; 300 waypoints run; a via point per segment or two
# suffices on the shipped tasks).
SIZE_LIMITS = {
    "waypoints": 10_000,
    "via_points_per_segment": 100,
    "pieces": 20_000,  # segments × (via points + 1)
    "quadrature_nodes": 64,
    "hull_subdivisions": 64,
    "torque_nodes": 256,
    "torque_refinement_nodes": 64,
}
# The longest segment a rate limit may imply, s (31.7 years): a limit so small that
# the timing (Δq / limit)^(1/order) exceeds it would overflow the polynomial pieces
# (h⁷ of a septic) or stall IPOPT long before.
MAX_SEGMENT_TIME_S = 1e9


def check_size(value: int, name: str, limit_name: str | None = None) -> int:
    """``value`` if it is at most ``SIZE_LIMITS[limit_name or name]``, else ValueError."""
    key = limit_name or name
    limit = SIZE_LIMITS[key]
    if value > limit:
        what = name if limit_name is None else f"{name} ({key})"
        raise ValueError(f"{what} is {value}, above the limit {limit} of optim.TimeEnergyProblem "
                         "(SIZE_LIMITS in optim/_validation.py)")  # fmt: skip
    return value


def check_time_scale(waypoints: np.ndarray, rate_limits) -> None:
    """Raise when a rate limit is so small that a segment would last over 1e9 s.

    ``rate_limits``: (name, order r, limit (dof,)) triples; the rest-to-rest time of a
    move Δq under |q⁽ʳ⁾| ≤ L alone is of order (Δq / L)^(1/r).
    """
    dq = np.abs(np.diff(waypoints, axis=0))  # (n, dof)
    for name, order, limit in rate_limits:
        with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
            time_s = (dq / limit) ** (1.0 / order)
        bad = ~(time_s <= MAX_SEGMENT_TIME_S)
        if np.any(bad):
            segment, joint = np.argwhere(bad)[0]
            raise ValueError(
                f"{name} of joint {joint + 1} is {limit[joint]:.6g}: segment {segment} "
                f"would last about {time_s[segment, joint]:.3g} s at it, beyond "
                f"{MAX_SEGMENT_TIME_S:.0e} s (a limit this small overflows the timing)"
            )


def as_real_array(value, name: str) -> np.ndarray:
    """``value`` as a float array; bool, complex, string or other non-numbers raise TypeError."""
    try:
        array = np.asarray(value)
    except ValueError:  # ragged nested lists
        raise ValueError(f"{name} must be a regular array of numbers, got {value!r}") from None
    if array.dtype == object:  # mixed: check the elements
        flat = list(np.ravel(array))
        if flat and all(isinstance(v, (int, float, np.integer, np.floating)) for v in flat):
            if not any(isinstance(v, (bool, np.bool_)) for v in flat):
                return np.asarray(flat, dtype=float).reshape(array.shape)
    elif array.dtype.kind in "iuf":
        return array.astype(float)
    kinds = {"b": "bool", "c": "complex", "U": "string", "S": "bytes", "O": "non-numeric"}
    raise TypeError(
        f"{name} must be real numbers, got {kinds.get(array.dtype.kind, array.dtype)} "
        f"values: {value!r}"
    )


def check_positive(value, name: str) -> float:
    value = as_real_array(value, name)
    if value.shape != ():
        raise ValueError(f"{name} must be a single number, got shape {value.shape}")
    value = float(value)
    if not np.isfinite(value) or value <= 0:
        raise ValueError(f"{name} must be finite and > 0, got {value}")
    return value


def check_count(value, name: str) -> int:
    """A positive integer (an int or an integral float); bool and strings are refused."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.number)):
        raise TypeError(f"{name} must be a positive integer, got {type(value).__name__} {value!r}")
    if not np.isfinite(value) or int(value) != value or value < 1:
        raise ValueError(f"{name} must be a positive integer, got {value!r}")
    return int(value)


def check_vector(value, name: str, dof: int) -> np.ndarray:
    array = as_real_array(value, name)
    if array.shape not in ((), (dof,)):
        raise ValueError(f"{name} must be a number or {dof} values, got shape {array.shape}")
    array = np.broadcast_to(array, (dof,)).copy()
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return array


def check_robot(robot) -> Robot:
    """A :class:`kinematics.Robot` with dynamics and mass (the energy objective needs both)."""
    if not isinstance(robot, Robot):
        raise TypeError(f"robot must be a kinematics.Robot, got {type(robot).__name__} {robot!r}")
    where = f"robot {robot.name!r} ({robot.source})"
    if robot.dynamics is None:  # a URDF without <inertial>, a TOML without [dynamics]
        raise ValueError(
            f"{where} has no dynamics: {missing_dynamics_reason(robot)}; the energy "
            "objective and the torques need them"
        )
    check_energy_model(robot)
    return robot


def check_energy_model(robot: Robot) -> None:
    """Raise when E = ∫Στ² dt cannot normalise the objective: a robot without mass.

    With zero moving mass (links and payload) there is no gravity or inertial torque,
    E is (nearly) zero and E/E_ref divides by zero deep inside IPOPT.
    """
    dyn = robot.dynamics
    total = dyn.total_mass_kg + dyn.payload.mass_kg
    if not total > 0.0:
        raise ValueError(
            f"robot {robot.name!r} ({robot.source}): total moving mass is {total} kg "
            "(links + payload); the energy objective needs a model with mass"
        )


def check_limits(limits, robot: Robot) -> JointLimits:
    if not isinstance(limits, JointLimits):
        raise TypeError(
            f"limits must be a kinematics.JointLimits (None: the robot's), "
            f"got {type(limits).__name__} {limits!r}"
        )
    if limits.velocity.shape != (robot.n_joints,):
        raise ValueError(
            f"limits are for {limits.velocity.shape[0]} joints, the robot has {robot.n_joints}"
        )
    return limits


def check_boundary(boundary, limits: JointLimits) -> None:
    """Boundary velocities/accelerations must lie within the velocity/acceleration limits."""
    for name in ("start_velocity", "end_velocity", "start_acceleration", "end_acceleration"):
        check_boundary_value(name, getattr(boundary, name), limits)


def check_boundary_value(name: str, value: np.ndarray, limits: JointLimits) -> None:
    """Raise when boundary ``name`` (``start_velocity`` … ``end_acceleration``), ``value``
    (dof,) in rad/s or rad/s², exceeds the velocity or acceleration limit of a joint."""
    kind, unit = ("velocity", "rad/s") if "velocity" in name else ("acceleration", "rad/s²")
    limit = getattr(limits, kind)
    over = np.abs(value) > limit
    if np.any(over):
        j = int(np.argmax(over))
        raise ValueError(
            f"{name} of joint {j + 1} is {value[j]:.6g} {unit}, beyond its {kind} "
            f"limit {limit[j]:.6g} {unit}"
        )


def check_references(references) -> tuple[float, float]:
    values = as_real_array(references, "references")
    if values.shape != (2,):
        raise ValueError(f"references must be (T_ref s, E_ref (N·m)²·s), got {references!r}")
    return (
        check_positive(values[0], "references[0] (T_ref)"),
        check_positive(values[1], "references[1] (E_ref)"),
    )


def check_ipopt_options(options) -> dict:
    """IPOPT options with the ``ipopt.`` prefix, each checked by IPOPT itself.

    An unknown name or a value of the wrong type would otherwise only fail at the
    end of the (expensive) NLP build. Each option is tried on a one-variable NLP
    (a few ms), so the message names the culprit.
    """
    if options is None:
        return {}
    if not isinstance(options, dict):
        raise TypeError(f"ipopt_options must be a dict, got {type(options).__name__} {options!r}")
    checked = {}
    x = ca.SX.sym("x")
    quiet = {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False}
    for key, value in options.items():
        if not isinstance(key, str) or not key:
            raise TypeError(f"ipopt_options keys must be option names, got {key!r}")
        name = key if key.startswith("ipopt.") else f"ipopt.{key}"
        try:
            ca.nlpsol("option_check", "ipopt", {"x": x, "f": x**2}, {**quiet, name: value})
        except RuntimeError as exc:
            reason = str(exc).strip().splitlines()[-1].split(": ", 1)[-1]
            raise ValueError(
                f"ipopt_options: IPOPT rejects {key!r} = {value!r} ({reason})"
            ) from None
        checked[name] = value
    return checked


def check_waypoints(
    waypoints,
    dof: int,
    limits: JointLimits,
    minimum: int = 4,
    why: str = "the 5-3-5 spline needs at least 4 waypoints (quintic, cubic, quintic)",
) -> np.ndarray:
    """Waypoints (n+1, dof) as floats: finite, within the position limits, no repeats."""
    try:
        W = as_real_array(waypoints, "waypoints")
    except ValueError:
        raise ValueError(f"waypoints must be a numeric (n+1, dof) array: {waypoints!r}") from None
    if W.ndim != 2 or W.shape[1] != dof:
        raise ValueError(f"waypoints must have shape (n+1, {dof}), got {W.shape}")
    if W.shape[0] < minimum:
        raise ValueError(f"{why}, got {W.shape[0]}")
    check_size(W.shape[0], "number of waypoints", "waypoints")
    if not np.all(np.isfinite(W)):
        row, col = np.argwhere(~np.isfinite(W))[0]
        raise ValueError(f"waypoint {row} joint {col + 1} is not finite: {W[row, col]}")
    lower, upper = limits.position[:, 0], limits.position[:, 1]
    outside = (W < lower) | (W > upper)
    if np.any(outside):
        row, col = np.argwhere(outside)[0]
        raise ValueError(
            f"waypoint {row} joint {col + 1} = {W[row, col]:.6g} rad is outside its position "
            f"limits [{lower[col]:.6g}, {upper[col]:.6g}] rad"
        )
    repeated = np.all(np.diff(W, axis=0) == 0.0, axis=1)
    if np.any(repeated):
        i = int(np.argmax(repeated))
        raise ValueError(
            f"waypoints {i} and {i + 1} are identical; a zero-length segment has no "
            "well-defined duration (remove the repeated waypoint)"
        )
    return W


def check_rest_torque(robot: Robot, waypoints, limits: JointLimits, boundary, enforced) -> None:
    """Raise when a joint cannot hold an end waypoint at which the trajectory rests.

    At an end whose boundary velocity and acceleration are zero (``boundary.at_rest()``)
    the torque is the gravity torque g(q) = rne(q, 0, 0) (friction off: none at rest),
    N·m; above ``limits.torque`` no trajectory meets the torque limit there, and IPOPT
    would only report ``Infeasible_Problem_Detected`` without naming the joint. The
    formula of :func:`optim._path_check.check_static`, for the joint problem's rest ends;
    nothing to check unless the torque limits are ``enforced``.
    """
    ends = (0, waypoints.shape[0] - 1)
    for index, at_rest in zip(ends, boundary.at_rest(), strict=True):
        if not (enforced and at_rest):
            continue  # moving there: the torque is not g(q) alone
        q = waypoints[index]
        gravity = np.abs(robot.rne(q, 0 * q, 0 * q, friction=False))
        ratio = gravity / limits.torque
        j = int(np.argmax(ratio))
        if ratio[j] > 1.0:
            raise ValueError(f"joint {j + 1} cannot hold waypoint {index} at rest: its gravity "
                             f"torque {gravity[j]:.6g} N·m is above its torque limit "
                             f"{limits.torque[j]:.6g} N·m ({ratio[j]:.3g}×)")  # fmt: skip


def check_warm_start(warm_start, n_var: int | None = None) -> None:
    """A solve's ``warm_start``: None, True, False, a :class:`optim.Solution` or a
    decision vector (anything else, e.g. the string "no", would be read as its truth
    value). With ``n_var``, a decision vector must hold ``n_var`` finite real numbers
    (segment durations, s, then the family's free parameters): a NaN would reach IPOPT
    and come back as a NaN result."""
    if isinstance(warm_start, np.ndarray):
        if n_var is None:
            return
        x = as_real_array(warm_start, "warm_start")
        if x.shape != (n_var,):
            raise ValueError(f"warm_start decision vector must have {n_var} entries, "
                             f"got shape {x.shape}")  # fmt: skip
        if not np.all(np.isfinite(x)):
            i = int(np.argmax(~np.isfinite(x)))
            raise ValueError(f"warm_start decision vector must be finite, entry {i} is {x[i]}")
        return
    if warm_start is None or isinstance(warm_start, (bool, np.bool_, Solution)):
        return
    raise TypeError(f"warm_start must be None, True, False, a Solution or a decision vector, "
                    f"got {type(warm_start).__name__} {warm_start!r}")  # fmt: skip


def _single_number(value, name: str) -> float:
    """``value`` as a float, or an error naming ``name``: an array (even of one entry,
    ``np.array([0.5])``) is refused with its shape, as one solve takes one number, where
    ``float`` would fail with numpy's unnamed "only 0-dimensional arrays" TypeError."""
    if np.ndim(value) != 0:
        raise ValueError(f"{name} must be a single number, got an array of shape "
                         f"{np.shape(value)}")  # fmt: skip
    try:
        return float(value)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a number, got "
                        f"{type(value).__name__} {value!r}") from None  # fmt: skip


def check_weight(weight) -> float:
    """A weighted solve's ``weight`` w as a float in [0, 1] (a string or bool refused)."""
    _not_text(weight, "weight", "a number in [0, 1]")
    w = _single_number(weight, "weight")
    if not np.isfinite(w) or not 0.0 <= w <= 1.0:
        raise ValueError(f"weight must be in [0, 1], got {w}")
    return w


def check_time_cap(max_time_s) -> float:
    """A solve's ``max_time_s`` as its time cap, s: a number > 0, or None (no cap: inf)."""
    _not_text(max_time_s, "max_time_s", "a number of seconds or None")
    cap = np.inf if max_time_s is None else _single_number(max_time_s, "max_time_s")
    if np.isnan(cap) or cap <= 0:
        raise ValueError(f"max_time_s must be > 0, got {max_time_s}")
    return cap


#: what a sweep calls on its problem (optim.TimeEnergyProblem and optim.PathProblem)
_PROBLEM_METHODS = ("solve", "solve_min_energy", "single_objective_optima")


def check_sweep_problem(problem) -> None:
    """TypeError unless ``problem`` can be swept (a str would fail on every point)."""
    missing = [name for name in _PROBLEM_METHODS if not callable(getattr(problem, name, None))]
    if missing:
        raise TypeError(
            f"problem must be an optim.TimeEnergyProblem or optim.PathProblem (it has no "
            f"{', '.join(missing)}), got {type(problem).__name__} {problem!r}"
        )


def check_sweep_point(method, parameter, methods: tuple[str, ...]) -> float:
    """A sweep point's ``parameter`` as a float in [0, 1] (the weight w, or the fraction f
    of the ε range [T_min, T(E_min)]), after ``method`` is one of ``methods``."""
    if method not in methods:
        raise ValueError(f"method must be one of {methods}, got {method!r}")
    what = "the weight w" if method == "weighted" else "the fraction f of the ε range"
    _not_text(parameter, f"parameter ({what})", "a number in [0, 1]")
    try:
        value = float(parameter)
    except (TypeError, ValueError):
        raise TypeError(f"parameter ({what}) must be a number in [0, 1], got "
                        f"{type(parameter).__name__} {parameter!r}") from None  # fmt: skip
    if not 0.0 <= value <= 1.0:  # NaN too
        raise ValueError(f"parameter ({what}) must be in [0, 1], got {value}")
    return value
