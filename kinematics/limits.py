"""Joint limits of a robot: data only (:class:`JointLimits`), SI units."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ._validation import readonly_array, refuse_text

__all__ = ["LIMIT_SCALE_RANGE", "JointLimits"]

#: The factors :meth:`JointLimits.scaled` accepts, (smallest, largest): a thousand
#: either way, far beyond any real use (the shipped tasks use 1 and 2). Beyond them the
#: limits stop being usable: at 1e-5 the 7-segment pick-and-place cycle lasts ~20 h and
#: its 0.5 ms dense check runs out of memory; at 1e300 the segments last ~1e-100 s and
#: the h⁻³ terms of the 5-3-5 pieces overflow.
LIMIT_SCALE_RANGE = (1e-3, 1e3)


@dataclass(frozen=True)
class JointLimits:
    """Joint limits of a robot, in SI units.

    Attributes
    ----------
    position : ndarray, shape (n, 2)
        Lower and upper joint position, rad.
    velocity, acceleration, jerk : ndarray, shape (n,)
        Symmetric bounds on |q̇| (rad/s), |q̈| (rad/s²) and |q⃛| (rad/s³).
    torque : ndarray, shape (n,) or None
        Symmetric bound on |τ| (N·m), when the model has dynamics.
    """

    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray
    torque: np.ndarray | None = None

    def __post_init__(self) -> None:
        shape = np.shape(self.velocity)
        if len(shape) != 1:
            raise ValueError(f"velocity limits need one value per joint, shape (n,), got "
                             f"shape {shape}")  # fmt: skip
        n = shape[0]
        object.__setattr__(self, "position", _field("position", self.position, (n, 2)))
        for name in ("velocity", "acceleration", "jerk", "torque"):
            value = getattr(self, name)
            if value is None:
                continue
            array = _field(name, value, (n,))
            if not np.all(np.isfinite(array)) or np.any(array <= 0.0):
                raise ValueError(f"{name} limits must be finite and positive, got {array}")
            object.__setattr__(self, name, array)
        if not np.all(np.isfinite(self.position)):
            raise ValueError(f"position limits must be finite, got {self.position}")
        if np.any(self.position[:, 0] >= self.position[:, 1]):
            raise ValueError(f"position limits need min < max per joint, got {self.position}")

    def scaled(self, factor: float) -> JointLimits:
        """Copy with velocity, acceleration and jerk limits multiplied by ``factor``.

        Position and torque limits are unchanged. ``factor`` (dimensionless) must lie
        in :data:`LIMIT_SCALE_RANGE`, [1e-3, 1e3]: beyond it the scaled limits overflow
        the timing of the planners or the memory of the dense limit check.
        """
        refuse_text(factor, "limit scale factor", "a number")  # float("2") would be 2
        if np.ndim(factor) != 0:  # one factor for every joint and limit
            raise ValueError(f"limit scale factor must be a single number (shape ()), got "
                             f"shape {np.shape(factor)}: {factor!r}")  # fmt: skip
        try:
            factor = float(factor)
        except (TypeError, ValueError):
            raise TypeError(f"limit scale factor must be a number, got "
                            f"{type(factor).__name__} {factor!r}") from None  # fmt: skip
        if not np.isfinite(factor) or factor <= 0.0:
            raise ValueError(f"limit scale factor must be finite and > 0, got {factor}")
        low, high = LIMIT_SCALE_RANGE
        if not low <= factor <= high:
            raise ValueError(
                f"limit scale factor must be in [{low:g}, {high:g}] (kinematics.limits."
                f"LIMIT_SCALE_RANGE: beyond it the timing overflows), got {factor:g}"
            )
        return dataclasses.replace(
            self,
            velocity=self.velocity * factor,
            acceleration=self.acceleration * factor,
            jerk=self.jerk * factor,
        )


def _field(name: str, values, shape: tuple[int, ...]) -> np.ndarray:
    """``values`` as the read-only float array of limit ``name``; an error names it."""
    try:
        return readonly_array(values, shape)
    except (ValueError, TypeError) as exc:
        raise ValueError(f"{name} limits: {exc}") from None
