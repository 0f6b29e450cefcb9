"""The one robot model, :class:`Robot`: a joint-frame chain with limits, dynamics and drives.

However a robot is made (a TOML DH table, a URDF and its sidecar, a DH table in
code), it is a :class:`Robot` whose kinematic model is a
:class:`kinematics.chain.JointChain`; a DH table is converted into it exactly
(:func:`kinematics.chain.chain_from_dh`) and kept in ``robot.dh`` for the
closed-form IK and for the tools that print the table. Forward kinematics, the
Jacobian and the dynamics work on the chain; IK is chosen by what the model is
(:attr:`Robot.ik_method`). The readers and writers (:mod:`kinematics.robot_toml`,
:mod:`kinematics.urdf`) and :func:`kinematics.load_robot` stand on this module.

Conventions
-----------
* SI units throughout the API: metres, radians, seconds (files may use mm/deg,
  they say so and the loader converts).
* Batched inputs: joint arrays have shape ``(..., n)``, poses ``(..., 4, 4)``;
  leading dimensions are broadcast, never looped over in Python.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ._validation import as_finite_array, readonly_array
from .chain import JointChain, chain_fk, chain_from_dh, chain_jacobian, chain_link_frames
from .dh import DHParameters
from .drives import DriveTrain
from .dynamics import RigidBodyDynamics, gravity_torque, inertia_matrix, rne, rne_casadi
from .dynamics import _require as _require_dynamics
from .errors import UnsupportedGeometryError
from .ik import ClosedFormIK
from .limits import JointLimits
from .numerical_ik import NumericalIK
from .opw import OpwEquivalent, opw_equivalent

__all__ = ["ChainRobot", "Robot"]

#: Writers of robot files by format ("urdf"), registered by the writer modules
#: (:mod:`kinematics.urdf`) when they are imported, which ``import kinematics`` does.
#: They stand on this module, so :meth:`Robot.to_urdf` reaches them through here.
_WRITERS: dict[str, Callable[[Robot, Path], Path]] = {}


def _identity() -> np.ndarray:
    return readonly_array(np.eye(4))


def _same_chain(a: JointChain, b: JointChain) -> bool:
    return a is b or all(
        np.array_equal(getattr(a, f), getattr(b, f))
        for f in ("origins", "axes", "offsets_rad", "flange", "body_frames")
    )


@dataclass(frozen=True, eq=False)
class Robot:
    """A serial revolute robot: joint chain, limits, optional dynamics and drives (SI).

    Build one with :func:`kinematics.load_robot` (TOML or URDF), with
    :meth:`from_dh` for a DH table in code, or directly from a
    :class:`~kinematics.chain.JointChain`. All methods are vectorised over
    leading batch dimensions.

    Attributes
    ----------
    name : str
    chain : JointChain
        The kinematic model: joint origins, axes, offsets, flange, inertial frames.
    limits : JointLimits
    base : ndarray, shape (4, 4)
        World ← chain base (frame 0) transform.
    tool : ndarray, shape (4, 4)
        Flange ← tool centre point transform.
    configurations : dict[str, ndarray]
        Named joint configurations from the file, rad.
    source : str
        File the model was read from.
    dynamics : RigidBodyDynamics or None
        Inertial and mechanical drive parameters (link ``i`` in the frame
        ``chain.body_frames[i]`` maps from, the payload in the flange frame), for ``rne``.
    drives : DriveTrain or None
        Drive-train data (gear, motor, friction and electrical constants), for the
        electrical energy models of :mod:`kinematics.energy_models`.
    joint_names, link_names : tuple of str
        The moving joints in chain order, and base link, moving links, tip link
        (from a URDF; empty otherwise).
    no_dynamics_reason : str
        Why ``dynamics`` is None, when a reader knows (names the link without
        ``<inertial>``).
    dh : DHParameters or None
        The standard-DH table the chain was made from (None for a URDF): its
        closed-form IK is used, and ``chain`` must equal ``chain_from_dh(dh)``.

    Raises
    ------
    TypeError
        ``chain`` or ``limits`` of the wrong type (a DHParameters in place of the
        chain names :meth:`from_dh`).
    ValueError
        ``limits``, ``dh`` or ``dynamics`` sized for another number of joints;
        ``chain`` and ``dh`` disagree; ``base`` or ``tool`` not a finite 4×4.
    """

    name: str
    chain: JointChain | None = None
    limits: JointLimits | None = None
    base: np.ndarray = field(default_factory=_identity)
    tool: np.ndarray = field(default_factory=_identity)
    configurations: dict[str, np.ndarray] = field(default_factory=dict)
    source: str = "<memory>"
    dynamics: RigidBodyDynamics | None = None
    drives: DriveTrain | None = None
    joint_names: tuple[str, ...] = ()
    link_names: tuple[str, ...] = ()
    no_dynamics_reason: str = ""
    dh: DHParameters | None = None

    def __post_init__(self) -> None:
        if isinstance(self.chain, DHParameters):
            raise TypeError(
                "Robot's second argument is its JointChain; for a DH table use "
                "Robot.from_dh(name, dh, limits, ...) or Robot(name, dh=dh, limits=limits)"
            )
        if self.dh is not None:
            if not isinstance(self.dh, DHParameters):
                raise TypeError(f"dh must be a kinematics.DHParameters, got {self.dh!r}")
            from_table = chain_from_dh(self.dh)
            if self.chain is None:
                object.__setattr__(self, "chain", from_table)
            elif not _same_chain(self.chain, from_table):
                raise ValueError(
                    f"robot {self.name!r}: chain and dh disagree; replace both "
                    "(Robot.from_dh) or set dh=None for a chain of its own"
                )
        if not isinstance(self.chain, JointChain):
            raise TypeError(f"chain must be a kinematics.JointChain, got {self.chain!r}")
        if not isinstance(self.limits, JointLimits):
            raise TypeError(
                f"limits must be a kinematics.JointLimits, got {type(self.limits).__name__} "
                f"{self.limits!r}"
            )
        n = self.chain.n_joints
        if self.limits.position.shape[0] != n:
            raise ValueError(
                f"robot {self.name!r}: limits are for {self.limits.position.shape[0]} "
                f"joints, the chain has {n}"
            )
        if self.dynamics is not None and self.dynamics.n_joints != n:
            raise ValueError(
                f"robot {self.name!r}: dynamics are for {self.dynamics.n_joints} joints, "
                f"the chain has {n}"
            )
        for key in ("base", "tool"):
            object.__setattr__(self, key, _rigid(getattr(self, key), f"{key} of {self.name!r}"))

    def __repr__(self) -> str:
        made = "DH table" if self.dh is not None else "joint chain"
        dynamics = "with dynamics" if self.dynamics is not None else "no dynamics"
        return (
            f"Robot({self.name!r}, {self.n_joints} joints, {made}, {dynamics}, "
            f"source={self.source!r})"
        )

    @classmethod
    def from_dh(cls, name: str, dh: DHParameters, limits: JointLimits, **fields) -> Robot:
        """A robot from a standard-DH table (the chain is ``chain_from_dh(dh)``).

        ``fields`` are the other attributes (``base``, ``tool``, ``dynamics``, ...).
        """
        return cls(name, chain_from_dh(dh), limits, dh=dh, **fields)

    @property
    def n_joints(self) -> int:
        return self.chain.n_joints

    @property
    def joint_chain(self) -> JointChain:
        """Alias of :attr:`chain` (the name of earlier versions)."""
        return self.chain

    def to_urdf(self, path: str | Path) -> Path:
        """Write the model as URDF (+ ``.limits.toml``); see :func:`kinematics.urdf.to_urdf`."""
        return _WRITERS["urdf"](self, Path(path))

    # --- forward kinematics (kinematics/chain.py) ----------------------------

    def _check_q(self, q) -> np.ndarray:
        return as_finite_array(q, "q", last_dims=(self.n_joints,))

    def fk(self, q) -> np.ndarray:
        """Forward kinematics: pose of the tool frame in the world frame.

        Parameters
        ----------
        q : array_like, shape (..., n)
            Joint angles, rad.

        Returns
        -------
        ndarray, shape (..., 4, 4)
            Homogeneous transform world ← tool, translation in m.
        """
        return chain_fk(self.chain, self.base, self.tool, self._check_q(q))

    def fk_frames(self, q) -> np.ndarray:
        """The base frame and the n link frames in the world frame.

        Link ``i``'s frame is the one its inertial data are given in
        (``chain.body_frames``): DH frame ``i`` for a DH table, the URDF link
        frame for a URDF.

        Returns
        -------
        ndarray, shape (..., n + 1, 4, 4)
            Index 0 is the base frame, index ``i`` link ``i``'s frame; the tool
            transform is *not* applied.
        """
        return chain_link_frames(self.chain, self.base, self._check_q(q))

    def jacobian(self, q) -> np.ndarray:
        """Geometric Jacobian of the tool point, expressed in the world frame.

        .. math:: J_i = \\begin{bmatrix} \\hat a_i \\times (p_e - o_i) \\\\ \\hat a_i \\end{bmatrix}

        Returns
        -------
        ndarray, shape (..., 6, n)
            Rows 0–2 map q̇ to linear velocity (m/s), rows 3–5 to angular
            velocity (rad/s) of the tool centre point.
        """
        return chain_jacobian(self.chain, self.base, self.tool, self._check_q(q))

    def within_limits(self, q, tolerance: float = 0.0) -> np.ndarray:
        """True where every joint of ``q`` (..., n) lies inside its position limits."""
        q = self._check_q(q)
        lower, upper = self.limits.position[:, 0], self.limits.position[:, 1]
        return np.all((q >= lower - tolerance) & (q <= upper + tolerance), axis=-1)

    # --- inverse kinematics (kinematics/ik.py, opw.py, numerical_ik.py) -------

    @functools.cached_property
    def _opw(self) -> OpwEquivalent | UnsupportedGeometryError:
        try:
            return opw_equivalent(
                self.chain, self.base, self.tool, self.limits, name=self.name, source=self.source
            )
        except UnsupportedGeometryError as exc:
            return exc

    def opw(self) -> OpwEquivalent:
        """The chain's OPW equivalent (:class:`kinematics.opw.OpwEquivalent`), or raise.

        Raises
        ------
        UnsupportedGeometryError
            Naming every OPW condition the chain breaks.
        """
        if isinstance(self._opw, Exception):
            raise self._opw
        return self._opw

    @functools.cached_property
    def _ik_solver(self) -> ClosedFormIK | OpwEquivalent | NumericalIK | Exception:
        if self.dh is not None:
            try:
                return ClosedFormIK(self.dh, self.base, self.tool, self.limits, self.name)
            except UnsupportedGeometryError as exc:
                return UnsupportedGeometryError(
                    f"{exc}. (Numerical IK: build the robot from its chain, "
                    "Robot(name, robot.chain, robot.limits, ...), without dh)"
                )
        if not isinstance(self._opw, Exception):
            return self._opw
        return NumericalIK(self.chain, self.base, self.tool, self.limits, self.name)

    @property
    def ik_method(self) -> str:
        """How :meth:`ik` solves: ``"opw"``, ``"numerical"`` or ``"none"``.

        ``"opw"``: the closed-form 8-branch solver, on the DH table the robot was
        made from, else on the chain's OPW equivalent (:mod:`kinematics.opw`).
        ``"numerical"``: damped least squares (:mod:`kinematics.numerical_ik`), for
        chains outside the OPW class. ``"none"``: a DH table outside the class
        (``ik`` raises, naming the conditions it breaks).
        """
        solver = self._ik_solver
        if isinstance(solver, Exception):
            return "none"
        return "numerical" if isinstance(solver, NumericalIK) else "opw"

    def _solver(self):
        solver = self._ik_solver
        if isinstance(solver, Exception):
            raise solver
        return solver

    def ik(self, T) -> np.ndarray:
        """All IK solutions, (..., 4, 4) → (..., 8, n) rad, NaN rows where absent.

        ``"opw"`` (:attr:`ik_method`): the 8 closed-form branches of
        :func:`kinematics.ik.ik` in its branch order. ``"numerical"``: the distinct
        solutions found by :func:`kinematics.numerical_ik.numerical_ik` (up to 8,
        first the ones within limits), each with pose error below its tolerance.
        """
        return self._solver().ik(T)

    def ik_nearest(self, T, q_ref) -> np.ndarray:
        """The IK solution within joint limits nearest ``q_ref`` (..., n), rad.

        See :func:`kinematics.ik.ik_nearest` (rules, errors); numerical IK also
        seeds from ``q_ref``. Raises if no solution fits.
        """
        return self._solver().ik_nearest(T, q_ref)

    # --- dynamics (kinematics/dynamics.py) ---------------------------------

    def rne(self, q, qd, qdd, *, friction: bool = True, gravity=None, **kwargs) -> np.ndarray:
        """Inverse dynamics τ (..., n), N·m; see :func:`kinematics.dynamics.rne`."""
        return rne(self, q, qd, qdd, friction=friction, gravity=gravity, **kwargs)

    def gravity_torque(self, q, *, gravity=None) -> np.ndarray:
        """Static gravity torque g(q) (..., n), N·m; see :func:`.dynamics.gravity_torque`."""
        return gravity_torque(self, q, gravity=gravity)

    def inertia_matrix(self, q) -> np.ndarray:
        """Mass matrix M(q) (..., n, n), kg·m²; see :func:`kinematics.dynamics.inertia_matrix`."""
        return inertia_matrix(self, q)

    def rne_casadi(self, *, friction: bool = True, **kwargs):
        """CasADi ``Function`` "rne"(q, qd, qdd) -> tau; see :func:`.dynamics.rne_casadi`."""
        return rne_casadi(self, friction=friction, **kwargs)

    def with_payload(self, mass_kg: float, com_m=(0.0, 0.0, 0.0), inertia_kg_m2=None) -> Robot:
        """Copy of the robot with the flange payload replaced (kg; COM in flange frame, m)."""
        dyn = _require_dynamics(self).with_payload(mass_kg, com_m, inertia_kg_m2)
        return dataclasses.replace(self, dynamics=dyn)


def _rigid(T, what: str) -> np.ndarray:
    """``T`` as a read-only finite 4×4 float array (``ValueError`` naming ``what``)."""
    array = as_finite_array(T, what)
    if array.shape != (4, 4):
        raise ValueError(f"{what} must be a 4x4 transform, got shape {array.shape}")
    return readonly_array(array)


#: Deprecated name of :class:`Robot` (the URDF robot class of earlier versions).
ChainRobot = Robot
