"""Drive-train data of a robot: gear, motor, friction and electrical constants per joint.

A robot file may carry an optional ``[drives]`` table with the *electrical* data of
the joint drives. The *mechanical* drive terms (gear ratio, motor inertia, viscous and
Coulomb friction) have one home, ``[dynamics.drive]``, because :func:`kinematics.rne`
uses them; :class:`DriveTrain` copies them from there, so ``robot.drives`` and
``robot.rne`` can never disagree (a ``gear_ratio`` inside ``[drives]`` is an error).

Conventions (those of :mod:`kinematics.dynamics`, the Robotics Toolbox's): every
drive term is referred to the **motor side**; motor rate = G × link rate. The joint
torque :math:`\\tau_j` returned by ``robot.rne`` (link side) already contains the
armature term :math:`J_m G^2 \\ddot q` and the friction
:math:`B G^2 \\dot q + |G| T_c(\\dot q)`, so it is :math:`G` times the torque the motor
must *produce* electromagnetically (to drive the arm, spin up its own rotor and
overcome the friction, all lumped at the motor; the gear itself is ideal). The motor
current and the electrical power of drive ``j`` are then

.. math::

    i_j = \\frac{\\tau_j}{G_j k_{t,j}}, \\qquad
    P_j = \\underbrace{k_{t,j} i_j \\, G_j \\dot q_j}_{=\\,\\tau_j \\dot q_j}
          + R_j i_j^2

(back-EMF power plus copper loss; a permanent-magnet motor's back-EMF constant
equals its torque constant in SI). ``resistance_ohm`` is the resistance *seen by that
current*: for a DC motor the armature resistance; for a three-phase PMSM with
:math:`k_t` per A(rms) of phase current and line-to-line resistance
:math:`R_{LL}`, :math:`R = 1.5 R_{LL}` (copper loss :math:`3 I^2 R_{LL}/2`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .dynamics import _DRIVE_RANGES, _range_error

__all__ = ["DriveTrain"]

#: Keys of ``[dynamics.drive]`` (the mechanical drive terms used by rne), copied into DriveTrain.
_MECHANICAL = (
    "gear_ratio",
    "motor_inertia_kg_m2",
    "viscous_Nm_s_rad",
    "coulomb_positive_Nm",
    "coulomb_negative_Nm",
)
#: Keys a ``[drives]`` table may hold.
_DRIVES_KEYS = (
    "torque_constant_Nm_per_A",
    "resistance_ohm",
    "amplifier_efficiency",
    "bus_idle_power_W",
)
#: Sane physical range ``(low, high, unit)`` of the electrical constants (after the sign
#: rules). A k_t of 1e-300 or an efficiency of 1e-300 passes "> 0" but makes the current
#: i = tau/(G k_t) or the bus power P/eta overflow inside the optimiser. Servo motors have
#: k_t from ~0.01 (small) to a few N·m/A (large torque motors), winding resistances from
#: ~0.1 to ~100 ohm, amplifiers 85-98 % efficiency, cabinets draw tens to hundreds of W.
_ELECTRICAL_RANGES = {
    "torque_constant_Nm_per_A": (1e-3, 100.0, "N m/A"),
    "resistance_ohm": (0.0, 1e4, "ohm"),
    "amplifier_efficiency": (0.1, 1.0, ""),
    "bus_idle_power_W": (0.0, 1e5, "W"),
}


def _vector(name: str, value, n: int) -> np.ndarray:
    array = np.array(value, dtype=float)
    if array.shape != (n,):
        raise ValueError(f"{name} must have one value per joint (shape ({n},)), got {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name} must be finite, got {array.tolist()}")
    array.setflags(write=False)
    return array


@dataclass(frozen=True)
class DriveTrain:
    """Per-joint drive data, SI; mechanical terms motor side, as ``robot.dynamics``.

    Attributes
    ----------
    gear_ratio : ndarray, shape (n,)
        :math:`G` (motor rate / link rate), nonzero; sign = motor direction.
    motor_inertia_kg_m2 : ndarray, shape (n,)
        Rotor (armature) inertia :math:`J_m` at the motor, kg·m².
    viscous_Nm_s_rad : ndarray, shape (n,)
        Viscous friction :math:`B` at the motor, N·m·s/rad.
    coulomb_positive_Nm, coulomb_negative_Nm : ndarray, shape (n,)
        Coulomb friction at the motor for q̇ > 0 (>= 0) and q̇ < 0 (<= 0), N·m.
    torque_constant_Nm_per_A : ndarray, shape (n,)
        :math:`k_t` > 0, N·m/A (= back-EMF constant, V·s/rad).
    resistance_ohm : ndarray, shape (n,)
        Winding resistance seen by the current :math:`i = \\tau/(G k_t)`, Ω, >= 0.
    amplifier_efficiency : ndarray, shape (n,)
        :math:`\\eta_j \\in (0, 1]` of the power stage in both directions: drive
        ``j`` draws :math:`P_j/\\eta_j` from the bus when :math:`P_j > 0` and returns
        :math:`\\eta_j P_j` when braking. 1 = ideal (the default).
    bus_idle_power_W : float
        Constant draw of the DC bus while the arm moves (amplifier electronics,
        released brakes), W, >= 0; default 0.
    friction_side : str
        ``"motor"``: the friction and inertia above are motor-side, exactly the
        terms ``robot.rne`` adds to the link torque (see :mod:`kinematics.dynamics`).

    Notes
    -----
    Build it with :meth:`from_dynamics` (what the robot loader does), which takes the
    mechanical terms from the rigid-body model so that there is one source of them.
    """

    gear_ratio: np.ndarray
    motor_inertia_kg_m2: np.ndarray
    viscous_Nm_s_rad: np.ndarray
    coulomb_positive_Nm: np.ndarray
    coulomb_negative_Nm: np.ndarray
    torque_constant_Nm_per_A: np.ndarray
    resistance_ohm: np.ndarray
    amplifier_efficiency: np.ndarray
    bus_idle_power_W: float = 0.0
    friction_side: str = "motor"

    def __post_init__(self) -> None:
        n = np.asarray(self.gear_ratio).reshape(-1).shape[0]
        for name in (*_MECHANICAL, "torque_constant_Nm_per_A", "resistance_ohm"):
            object.__setattr__(self, name, _vector(name, getattr(self, name), n))
        efficiency = self.amplifier_efficiency
        if efficiency is None:
            efficiency = np.ones(n)
        object.__setattr__(
            self, "amplifier_efficiency", _vector("amplifier_efficiency", efficiency, n)
        )
        checks = (
            ("gear_ratio", self.gear_ratio != 0.0, "nonzero"),
            ("motor_inertia_kg_m2", self.motor_inertia_kg_m2 >= 0.0, ">= 0"),
            ("viscous_Nm_s_rad", self.viscous_Nm_s_rad >= 0.0, ">= 0"),
            ("coulomb_positive_Nm", self.coulomb_positive_Nm >= 0.0, ">= 0"),
            ("coulomb_negative_Nm", self.coulomb_negative_Nm <= 0.0, "<= 0"),
            ("torque_constant_Nm_per_A", self.torque_constant_Nm_per_A > 0.0, "> 0"),
            ("resistance_ohm", self.resistance_ohm >= 0.0, ">= 0"),
            ("amplifier_efficiency", self.amplifier_efficiency > 0.0, "in (0, 1]"),
            ("amplifier_efficiency", self.amplifier_efficiency <= 1.0, "in (0, 1]"),
        )
        for name, ok, rule in checks:
            if not np.all(ok):
                j = int(np.argmin(ok))
                value = float(getattr(self, name)[j])
                raise ValueError(f"{name} of joint {j + 1} must be {rule}, got {value}")
        idle = float(self.bus_idle_power_W)
        if not np.isfinite(idle) or idle < 0.0:
            raise ValueError(f"bus_idle_power_W must be finite and >= 0, got {idle}")
        object.__setattr__(self, "bus_idle_power_W", idle)
        for name, (low, high, unit) in (_DRIVE_RANGES | _ELECTRICAL_RANGES).items():
            message = _range_error(name, getattr(self, name), low, high, unit)
            if message is not None:
                raise ValueError(message)
        if self.friction_side != "motor":
            raise ValueError(f"friction_side must be 'motor', got {self.friction_side!r}")

    @classmethod
    def from_dynamics(
        cls,
        dynamics: Any,
        torque_constant_Nm_per_A,
        resistance_ohm,
        amplifier_efficiency=None,
        bus_idle_power_W: float = 0.0,
    ) -> DriveTrain:
        """Electrical data joined to the mechanical drive terms of a :class:`RigidBodyDynamics`."""
        return cls(
            **{name: getattr(dynamics, name) for name in _MECHANICAL},
            torque_constant_Nm_per_A=torque_constant_Nm_per_A,
            resistance_ohm=resistance_ohm,
            amplifier_efficiency=amplifier_efficiency,
            bus_idle_power_W=bus_idle_power_W,
        )

    @property
    def n_joints(self) -> int:
        return int(self.gear_ratio.shape[0])

    @property
    def copper_coefficient_W_per_Nm2(self) -> np.ndarray:
        """:math:`c_j = R_j / (G_j k_{t,j})^2`: copper loss per squared link torque, W/(N·m)²."""
        return self.resistance_ohm / (self.gear_ratio * self.torque_constant_Nm_per_A) ** 2

    def agrees_with(self, dynamics: Any) -> bool:
        """Whether the mechanical terms are exactly those of ``dynamics`` (what rne uses)."""
        return all(
            np.array_equal(getattr(self, name), getattr(dynamics, name)) for name in _MECHANICAL
        )


def drives_from_reader(
    r: Any, n: int, dynamics: Any, drive_table: str = "dynamics.drive"
) -> DriveTrain | None:
    """Build :class:`DriveTrain` from the optional ``[drives]`` table (private use).

    ``r`` is the loader's :class:`kinematics.tomlfile.TomlReader`; errors name the file
    and the key. ``drive_table`` is where that file keeps the mechanical drive terms
    (``dynamics.drive`` in robot files, ``drive`` in a URDF sidecar).
    """
    if "drives" not in r.data:
        return None
    table = r.get("drives", kind=dict)
    for name in _MECHANICAL:
        if name in table:
            raise r.error(
                f"drives.{name}",
                f"belongs in [{drive_table}], where robot.rne reads it; robot.drives takes "
                "it from there (one source), remove it from [drives]",
            )
    r.check_keys("drives", table, _DRIVES_KEYS)
    if dynamics is None:
        raise r.error("drives", "a [drives] table needs the robot's dynamics")
    if r.get(f"{drive_table}.gear_ratio", None, kind=list) is None:
        raise r.error(
            f"{drive_table}.gear_ratio",
            "is missing: the electrical drive model needs the real gear ratios "
            "(the default G = 1 only suits a torque model without drive terms)",
        )
    kt = r.vector("drives.torque_constant_Nm_per_A", n)
    resistance = r.vector("drives.resistance_ohm", n)
    efficiency = r.vector("drives.amplifier_efficiency", n, default=None)
    idle = r.get("drives.bus_idle_power_W", 0.0, kind=(int, float))
    try:
        return DriveTrain.from_dynamics(dynamics, kt, resistance, efficiency, idle)
    except ValueError as exc:
        name = str(exc).split(" ", 1)[0]
        key = f"drives.{name}" if name in _DRIVES_KEYS else drive_table
        raise r.error(key, str(exc)) from None
