"""The limits of the time–energy NLP, one class each: NLP rows and exact verification.

Every limit knows two things:

* ``piece_rows(c, h, ...)``: the rows it adds to the NLP for one polynomial piece
  (power coefficients ``c`` in local time, duration ``h``, CasADi symbols), each to
  lie in [-1, 1]. The kinematic limits bound the Bernstein coefficients of the
  derivative (:func:`planning.bernstein_coefficients`) over equal sub-intervals: by the
  convex-hull property the derivative then stays within its limit at every instant.
* ``ratio(trajectory)``: the exact peak of the quantity over a numeric trajectory
  (:class:`planning.PiecewisePolynomial`, extrema at the roots of the next derivative)
  divided by the limit, per joint: the independent check every solution passes.

The torque limit is not polynomial: it is imposed at nodes (rows built by the NLP from
the joint states there) and verified densely by :func:`kinematics.energy.energy_metrics`.

A limit is a part
-----------------
The problem knows no limit by name. It takes the robot's (:func:`kinematic_constraints`
of its ``limits``, and :class:`TorqueLimit`) plus any part given as
``TimeEnergyProblem(..., constraints=[part, ...])``; a part is any object with

``name`` (str)
    unique among the problem's limits; its peak ratio is reported as
    ``Solution.limit_ratios[name]`` and its check named in ``Solution.message``;
``order`` (int ≥ 0)
    the derivative q⁽ʳ⁾ its value depends on (used for the initial guess of the knot
    families: its ratio must scale as c⁻ʳ when the time is stretched by c);
``piece_rows(c, h, subdivisions, drop)``
    CasADi column of rows that must lie in [-1, 1] for one polynomial piece (``c``:
    (degree+1) × dof power coefficients in local time, ``h`` its duration, both
    symbolic); they must imply the limit at every instant of the piece (e.g. by the
    convex-hull property of :func:`planning.bernstein_coefficients`). ``drop`` =
    (start, end) says which end values of the derivative ``order`` the family bounds
    elsewhere *for the robot's own limits* (a neighbour's equal row, the knot
    variables' bounds, the checked waypoints); a new part keeps those rows (ignores it);
``ratio(trajectory)``
    the exact peak / limit over a :class:`planning.PiecewisePolynomial` (≤ 1 holds),
    an array: ``success`` requires its maximum ≤ 1 + 1e-6.

A new limit is one new file with such a class, passed to the problem: nothing here or
in the problem changes (``tests/test_custom_limit.py`` shows one).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from kinematics import JointLimits
from planning import bernstein_coefficients

from ._validation import check_time_scale, check_vector

__all__ = [
    "DerivativeLimit",
    "PositionLimit",
    "TorqueLimit",
    "kinematic_constraints",
    "limit_parts",
]

_PART_ATTRIBUTES = ("name", "order", "piece_rows", "ratio")

# Sub-intervals of the position hull. Joint ranges are wide and rarely bind, so fewer
# sub-intervals than for the rates suffice (the hull's overshoot shrinks as 1/S²; on
# long_path 2 cost ~10 % per Pareto point, 4 cost ~2x).
POSITION_SUBDIVISIONS = 2


def kept_rows(degree: int, subdivisions: int, drop_start: bool, drop_end: bool) -> list[int]:
    """Rows of :func:`planning.bernstein_coefficients` that are not repeated elsewhere.

    Adjacent sub-intervals share their end coefficient; ``drop_start``/``drop_end``
    also leave out the piece's own first/last coefficient (its end values, bounded
    by a neighbour or by the knot variables' bounds).
    """
    rows = []
    for j in range(subdivisions):
        for k in range(degree + 1):
            if k == 0 and (j > 0 or (drop_start and degree > 0)):
                continue
            if k == degree and j == subdivisions - 1 and drop_end and degree > 0:
                continue
            rows.append(j * (degree + 1) + k)
    return rows


@dataclass(frozen=True)
class PositionLimit:
    """q_min,j ≤ qⱼ(t) ≤ q_max,j, as |q − mid| / half-range ≤ 1."""

    lower_rad: np.ndarray
    upper_rad: np.ndarray
    name: str = "position"
    order: int = 0

    @property
    def _middle_half(self):
        return (self.upper_rad + self.lower_rad) / 2.0, (self.upper_rad - self.lower_rad) / 2.0

    def piece_rows(self, c, h, subdivisions: int, drop=(True, True)):
        """Scaled Bernstein coefficients of q over ``POSITION_SUBDIVISIONS`` sub-intervals.

        ``subdivisions`` (the rates') is not used: joint ranges rarely bind. The piece
        ends are left out by default (waypoints, checked on input).
        """
        middle, half = self._middle_half
        degree = c.shape[0] - 1
        keep = kept_rows(degree, POSITION_SUBDIVISIONS, *drop)
        if not keep:
            return ca.SX(0, 1)
        b = bernstein_coefficients(c, h, 0, subdivisions=POSITION_SUBDIVISIONS)[keep, :]
        centred = b - ca.repmat(ca.DM(middle).T, len(keep), 1)
        return ca.vec(centred @ ca.DM(np.diag(1.0 / half)))

    def ratio(self, trajectory) -> np.ndarray:
        """(dof,) max |qⱼ − mid| / half-range, exact (1 = at a position limit)."""
        middle, half = self._middle_half
        q_min, q_max = trajectory.value_range(0)
        return np.maximum(np.abs(q_min - middle), np.abs(q_max - middle)) / half


@dataclass(frozen=True)
class DerivativeLimit:
    """|q⁽ʳ⁾ⱼ(t)| ≤ limitⱼ for the derivative ``order`` r (1 velocity … 4 snap)."""

    name: str
    order: int
    limit: np.ndarray  # rad/sʳ, (dof,)

    def piece_rows(self, c, h, subdivisions: int, drop=(False, False)):
        """Scaled Bernstein coefficients of q⁽ʳ⁾ on the piece, each in [-1, 1].

        A derivative of degree ≤ 1 (linear) needs one interval: its end coefficients
        are its exact extrema. ``drop``: leave out the (start, end) coefficient.
        """
        degree = c.shape[0] - 1 - self.order
        if degree < 0:
            return ca.SX(0, 1)
        s = 1 if degree <= 1 else subdivisions
        keep = kept_rows(degree, s, *drop)
        if not keep:
            return ca.SX(0, 1)
        b = bernstein_coefficients(c, h, self.order, subdivisions=s)
        return ca.vec(b[keep, :] @ ca.DM(np.diag(1.0 / self.limit)))

    def ratio(self, trajectory) -> np.ndarray:
        """(dof,) exact max_t |q⁽ʳ⁾ⱼ| / limitⱼ."""
        return trajectory.peak_abs(self.order) / self.limit


@dataclass(frozen=True)
class TorqueLimit:
    """|τⱼ(t)| ≤ τⱼ,max: rows at nodes (``rows``), verified densely (``ratio``)."""

    limit_Nm: np.ndarray
    name: str = "torque"

    def rows(self, tau):
        """τ / τ_max at the nodes (``tau``: dof × m), flattened node-major."""
        return ca.vec(ca.DM(np.diag(1.0 / self.limit_Nm)) @ tau)

    @staticmethod
    def ratio(metrics) -> np.ndarray:
        """(dof,) peak |τⱼ| / τⱼ,max from :func:`kinematics.energy.energy_metrics`."""
        return np.asarray(metrics.peak_torque_ratio, dtype=float)

    def violations(self, metrics, tolerance: float) -> tuple[np.ndarray, np.ndarray]:
        """(times s, ratios) of the refined torque maxima above the limit·(1 + tolerance)."""
        peaks = metrics.torque_peaks
        over = peaks.abs_torque_Nm / self.limit_Nm[peaks.joint]
        bad = over > 1.0 + tolerance
        return peaks.time_s[bad], over[bad]


def kinematic_constraints(limits: JointLimits, snap_rad_s4=None) -> tuple:
    """Position, velocity, acceleration, jerk (and snap when given) limits, in NLP order."""
    out = [
        PositionLimit(limits.position[:, 0], limits.position[:, 1]),
        DerivativeLimit("velocity", 1, limits.velocity),
        DerivativeLimit("acceleration", 2, limits.acceleration),
        DerivativeLimit("jerk", 3, limits.jerk),
    ]
    if snap_rad_s4 is not None:
        out.append(DerivativeLimit("snap", 4, np.asarray(snap_rad_s4, dtype=float)))
    return tuple(out)


def limit_parts(
    limits: JointLimits, waypoints, parts=(), snap_limit_rad_s4=None, torque_limits=None
):
    """(the polynomial limits, the torque limit or None) of a problem, checked.

    The robot's position, velocity, acceleration and jerk limits, the snap limit when
    given (``snap_limit_rad_s4``, rad/s⁴, a number or one per joint), then ``parts`` in
    their order; the torque limit ``limits.torque`` unless ``torque_limits`` is False
    (None: on whenever the limits have torque values). Raises (naming the value) for a
    part without the attributes of a limit, a repeated name, or a rate limit so small
    that a segment would last beyond :data:`optim._validation.MAX_SEGMENT_TIME_S`.
    """
    dof = limits.velocity.shape[0]
    if snap_limit_rad_s4 is not None:
        snap_limit_rad_s4 = check_vector(snap_limit_rad_s4, "snap_limit_rad_s4", dof)
        if np.any(snap_limit_rad_s4 <= 0):
            raise ValueError(f"snap_limit_rad_s4 must be > 0, got {snap_limit_rad_s4}")
    if not (torque_limits is None or isinstance(torque_limits, (bool, np.bool_))):
        raise TypeError(f"torque_limits must be True or False, got "
                        f"{type(torque_limits).__name__} {torque_limits!r}")  # fmt: skip
    if torque_limits is None:
        torque_limits = limits.torque is not None
    if torque_limits and limits.torque is None:
        raise ValueError("torque_limits=True but the limits have no torque values")
    own = kinematic_constraints(limits, snap_limit_rad_s4)
    labels = {"snap": "snap_limit_rad_s4"}
    check_time_scale(waypoints, [(labels.get(k.name, f"{k.name} limit"), k.order, k.limit)
                                 for k in own[1:]])  # fmt: skip
    parts = () if parts is None else parts
    if isinstance(parts, (str, bytes)) or not hasattr(parts, "__iter__"):
        raise TypeError(f"constraints must be a sequence of limit parts, got {parts!r}")
    names = [k.name for k in own]
    for part in parts:
        missing = [a for a in _PART_ATTRIBUTES if not hasattr(part, a)]
        if missing:
            raise TypeError(f"constraints: {part!r} is not a limit part (it has no "
                            f"{', '.join(missing)}; see optim.constraints)")  # fmt: skip
        if not isinstance(part.name, str) or not isinstance(part.order, int) or part.order < 0:
            raise TypeError(f"constraints: {part!r} needs a str name and an int order >= 0, got "
                            f"{part.name!r}, {part.order!r}")  # fmt: skip
        if part.name in names:
            raise ValueError(f"constraints: a limit named {part.name!r} is already in the "
                             f"problem ({', '.join(names)})")  # fmt: skip
        names.append(part.name)
    torque = TorqueLimit(limits.torque) if torque_limits else None
    return own + tuple(parts), torque


def piece_rows(constraints, c, h, subdivisions: int, drop: dict):
    """All kinematic rows of one piece, constraint by constraint (position first).

    ``drop`` maps a derivative order to (drop start, drop end); position defaults to
    dropping both ends (the waypoints).
    """
    rows = [
        k.piece_rows(c, h, subdivisions, drop.get(k.order, (True, True) if k.order == 0
                                                   else (False, False)))
        for k in constraints
    ]  # fmt: skip
    return ca.vertcat(*rows)
