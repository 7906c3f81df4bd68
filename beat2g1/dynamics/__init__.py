"""Physical feasibility of G1 motion: pinocchio dynamics, support polygon, ZMP, contact QP, motor limits.

Shared by the ``balance`` and ``torque`` filters and the benchmark's physical-feasibility metrics, so
a dataset and the scores computed on it use one model, one derivative filter and one motor table.
"""

from beat2g1.dynamics.model import DynamicsModel, check_robot, dynamics_model
from beat2g1.dynamics.motors import MOTOR_SOURCE, Motor, MotorLimits, motor_limits, motor_of
from beat2g1.dynamics.series import DynamicsConfig, PhysicalSeries, physical_series

__all__ = ["MOTOR_SOURCE", "DynamicsConfig", "DynamicsModel", "Motor", "MotorLimits", "PhysicalSeries",
           "check_robot", "dynamics_model", "motor_limits", "motor_of", "physical_series"]
