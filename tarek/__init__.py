"""tarek: robust and adaptive trajectory-tracking control of robot arms.

Physics comes from Pinocchio (URDF or example-robot-data), controllers follow the
dissertation "Design of Adaptive Sliding Mode Fuzzy Control for Robot Manipulator
Based on Extended Kalman Filter" (2000), with its errata corrected.
"""

from .errors import BuildError, ConfigError, DataError, FuzzyError, ModelError, TarekError
from .model import RobotModel

__all__ = ["RobotModel", "TarekError", "ConfigError", "ModelError", "FuzzyError", "DataError", "BuildError"]
__version__ = "0.1.0"
