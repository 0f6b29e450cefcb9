"""Robot models, forward/inverse kinematics and inverse dynamics.

Knows nothing of planning or optimisation. Everything is SI (m, rad, s, N·m)
and vectorised over leading batch dimensions. One robot class, :class:`Robot`,
whatever the source (:func:`load_robot`); the modules are layered as
docs/architecture.md says (checked by tests/test_architecture.py).
"""

from .chain import JointChain
from .dh import DHParameters
from .drives import DriveTrain
from .dynamics import LinkInertia, RigidBodyDynamics
from .energy import (
    EnergyMetrics,
    energy_metrics,
    gauss_legendre,
    segment_quadrature,
    torque_squared_integral,
)
from .energy_models import (
    DEFAULT_POWER_SMOOTHING_W,
    ENERGY_MODEL_UNITS,
    ENERGY_MODELS,
    EnergyValues,
    energy_integrand,
    energy_integrand_casadi,
    energy_metrics_and_values,
    energy_values,
)
from .errors import (
    KinematicsError,
    RobotModelError,
    UnreachablePoseError,
    UnsupportedGeometryError,
)
from .ik import IK_BRANCHES, check_ik_geometry
from .jacobian_rates import jacobian_derivative, jacobian_rates, jacobian_second_derivative
from .limits import JointLimits
from .loading import builtin_robots, load_robot
from .robot import ChainRobot, Robot
from .urdf import load_urdf, to_urdf

__all__ = [
    "DEFAULT_POWER_SMOOTHING_W",
    "ENERGY_MODELS",
    "ENERGY_MODEL_UNITS",
    "IK_BRANCHES",
    "ChainRobot",
    "DHParameters",
    "DriveTrain",
    "EnergyMetrics",
    "EnergyValues",
    "JointChain",
    "JointLimits",
    "KinematicsError",
    "LinkInertia",
    "RigidBodyDynamics",
    "Robot",
    "RobotModelError",
    "UnreachablePoseError",
    "UnsupportedGeometryError",
    "builtin_robots",
    "check_ik_geometry",
    "energy_integrand",
    "energy_integrand_casadi",
    "energy_metrics",
    "energy_metrics_and_values",
    "energy_values",
    "gauss_legendre",
    "jacobian_derivative",
    "jacobian_rates",
    "jacobian_second_derivative",
    "load_robot",
    "load_urdf",
    "segment_quadrature",
    "to_urdf",
    "torque_squared_integral",
]
