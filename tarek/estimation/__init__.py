"""State and parameter estimation: the extended Kalman filter of chapters VIII-IX."""

from .ekf import EKFState, ExtendedKalmanFilter
from .parametrization import LogCholeskyParametrization, Parametrization

__all__ = ["EKFState", "ExtendedKalmanFilter", "LogCholeskyParametrization", "Parametrization"]
