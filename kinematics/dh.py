"""A standard Denavit-Hartenberg table: data only (:class:`DHParameters`).

Convention: standard DH (Craig's "distal" convention, as in Corke's Robotics
Toolbox ``DHRobot``); the transform from frame ``i-1`` to frame ``i`` is

.. math:: {}^{i-1}T_i = R_z(\\theta_i + \\theta^0_i)\\, T_z(d_i)\\, T_x(a_i)\\, R_x(\\alpha_i)

A table becomes the one kinematic model, a :class:`kinematics.chain.JointChain`,
exactly through :func:`kinematics.chain.chain_from_dh`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ._validation import readonly_array

__all__ = ["DHParameters"]


@dataclass(frozen=True)
class DHParameters:
    """Standard DH table of an ``n``-joint revolute arm (SI units).

    Attributes
    ----------
    a_m, alpha_rad, d_m, theta_offset_rad : ndarray, shape (n,)
        Link length (m), link twist (rad), link offset (m) and joint-angle offset (rad).
    """

    a_m: np.ndarray
    alpha_rad: np.ndarray
    d_m: np.ndarray
    theta_offset_rad: np.ndarray

    def __post_init__(self) -> None:
        n = np.asarray(self.a_m).shape
        for f in dataclasses.fields(self):
            object.__setattr__(self, f.name, readonly_array(getattr(self, f.name), n))

    @property
    def n_joints(self) -> int:
        return int(self.a_m.shape[0])
