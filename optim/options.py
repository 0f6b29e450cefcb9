"""The numerical options of :class:`optim.TimeEnergyProblem`, and its boundary conditions.

:class:`ProblemOptions` holds what is neither the task, the family, a limit nor the
objective: node counts, duration bounds, normalisers, friction, IPOPT options and
compiling. It checks itself when made, so ``TimeEnergyProblem(..., options=opts)`` and
the keywords of the same names (``quadrature_nodes=16``) raise the same one-line errors.
:func:`split_keywords` routes the problem's keywords to the part each one configures.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from ._validation import (
    check_boundary,
    check_count,
    check_ipopt_options,
    check_positive,
    check_references,
    check_size,
    check_vector,
)

__all__ = ["Boundary", "ProblemOptions", "split_keywords"]

ENERGY_STARTS = ("min_time", "initial", "stretched", "stop_and_go")

# IPOPT's settings of every solve (``ipopt_options=`` adds to or overrides them)
DEFAULT_IPOPT_OPTIONS = {
    "ipopt.print_level": 0,
    "ipopt.sb": "yes",
    "print_time": False,
    "ipopt.tol": 1e-9,
    "ipopt.acceptable_tol": 1e-6,
    "ipopt.max_iter": 500,
    "ipopt.warm_start_init_point": "yes",
    "ipopt.warm_start_bound_push": 1e-6,
    "ipopt.warm_start_mult_bound_push": 1e-6,
    # a warm start's slacks and bound fractions stay near the previous optimum
    # too: 11-25 % fewer iterations per chained front point on the five tasks
    # measured (pick_and_place 110 -> 82 per 21-point ε front), E within 2.2e-8
    "ipopt.warm_start_bound_frac": 1e-6,
    "ipopt.warm_start_slack_bound_frac": 1e-6,
    "ipopt.warm_start_slack_bound_push": 1e-6,
    "ipopt.mu_strategy": "adaptive",
    "error_on_fail": False,
    # the multipliers of the parameters are never used; CasADi computes them
    # after every solve by default: 0.7 s of a 21-point ε front (2.5 s -> 1.8 s)
    "calc_lam_p": False,
}


@dataclass(frozen=True)
class Boundary:
    """Velocity (rad/s) and acceleration (rad/s²) at the two ends, (dof,) each."""

    start_velocity: np.ndarray
    start_acceleration: np.ndarray
    end_velocity: np.ndarray
    end_acceleration: np.ndarray

    def as_kwargs(self) -> dict:
        return {name: getattr(self, name) for name in self.__dataclass_fields__}

    def at_rest(self) -> tuple[bool, bool]:
        """(start, end): whether the velocity and acceleration are zero at that end."""
        return (
            bool(np.all(self.start_velocity == 0.0) and np.all(self.start_acceleration == 0.0)),
            bool(np.all(self.end_velocity == 0.0) and np.all(self.end_acceleration == 0.0)),
        )

    @classmethod
    def checked(cls, dof: int, limits, **values) -> Boundary:
        """From numbers or (dof,) arrays (default 0), within the velocity/acceleration limits."""
        names = cls.__dataclass_fields__
        boundary = cls(*(check_vector(values.get(name, 0.0), name, dof) for name in names))
        check_boundary(boundary, limits)
        return boundary


@dataclass(frozen=True)
class ProblemOptions:
    """Numerical options of a problem (see :class:`optim.TimeEnergyProblem` for each).

    Attributes
    ----------
    quadrature_nodes : int
        Gauss–Legendre nodes per segment for E inside the NLP (≤ 64).
    hull_subdivisions : int
        Sub-intervals per segment for the Bernstein bounds (≤ 64).
    torque_nodes : int
        Points per segment where the torque bound is imposed (≤ 256).
    torque_refinement_nodes : int
        Extra torque nodes per segment a solve may add (0 … 64).
    min_duration_s, max_duration_s : float, optional
        Bounds on each segment duration, s.
    references : (float, float), optional
        (T_ref s, E_ref in the objective's unit); default: the single-objective optima.
    friction : bool
        Include the model's friction in τ.
    ipopt_options : dict
        Extra IPOPT options, each checked by IPOPT when the options are made (stored
        with the ``ipopt.`` prefix).
    compiled : bool, optional
        Compile the node derivatives to C (None: ``$TIME_ENERGY_COMPILE`` or a compiler).
    energy_starts : tuple of str
        Starts of the minimum-energy solve (the least exact energy wins, the spread is
        reported): ``"min_time"`` (its optimum), ``"initial"`` (the initial guess),
        ``"stretched"`` (the min-time durations × 1.15) and ``"stop_and_go"`` (the
        rest-to-rest S-curve time of each segment's slowest joint); default all four
        (E is not convex in the durations: on the held-out septic tasks the starts
        ended up to 2 % apart).
    """

    quadrature_nodes: int = 8
    hull_subdivisions: int = 4
    torque_nodes: int = 12
    torque_refinement_nodes: int = 4
    min_duration_s: float | None = None
    max_duration_s: float | None = None
    references: tuple[float, float] | None = None
    friction: bool = True
    ipopt_options: dict | None = None
    compiled: bool | None = None
    energy_starts: tuple[str, ...] = ENERGY_STARTS

    def __post_init__(self) -> None:
        starts = self.energy_starts
        if isinstance(starts, str) or not starts or not set(starts) <= set(ENERGY_STARTS):
            raise ValueError(f"energy_starts must be a non-empty tuple of {ENERGY_STARTS}, "
                             f"got {starts!r}")  # fmt: skip
        self._set("energy_starts", tuple(starts))
        if not isinstance(self.friction, (bool, np.bool_)):
            raise TypeError(f"friction must be True or False, got "
                            f"{type(self.friction).__name__} {self.friction!r}")  # fmt: skip
        for name in ("quadrature_nodes", "hull_subdivisions", "torque_nodes"):
            self._set(name, check_size(check_count(getattr(self, name), name), name))
        slots = self.torque_refinement_nodes
        if isinstance(slots, bool) or slots != 0:
            check_count(slots, "torque_refinement_nodes")
        self._set("torque_refinement_nodes",
                  check_size(int(slots), "torque_refinement_nodes"))  # fmt: skip
        for name in ("min_duration_s", "max_duration_s"):
            if getattr(self, name) is not None:
                check_positive(getattr(self, name), name)
        if self.references is not None:
            self._set("references", check_references(self.references))
        self._set("ipopt_options", check_ipopt_options(self.ipopt_options))
        self._set("friction", bool(self.friction))

    def _set(self, name: str, value) -> None:
        object.__setattr__(self, name, value)


_OPTION_NAMES = tuple(f.name for f in fields(ProblemOptions))
_ROUTES = {
    "family": ("via_points_per_segment", "formulation"),
    "limits": ("snap_limit_rad_s4", "torque_limits"),
    "objective": ("energy", "energy_smoothing_W"),
    "boundary": tuple(Boundary.__dataclass_fields__),
    "options": _OPTION_NAMES,
}


def split_keywords(keywords: dict) -> dict[str, dict]:
    """The problem's keywords by the part they configure (``_ROUTES``); TypeError for others."""
    routed = {part: {} for part in _ROUTES}
    for key, value in keywords.items():
        part = next((p for p, names in _ROUTES.items() if key in names), None)
        if part is None:
            raise TypeError(f"TimeEnergyProblem() got an unexpected keyword argument {key!r}")
        routed[part][key] = value
    return routed
