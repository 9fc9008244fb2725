"""State and parameter estimation: the extended Kalman filter of chapters VIII-IX."""

from .ekf import Estimator, ExtendedKalmanFilter
from .parametrization import PARAMETRIZATIONS, LogCholeskyParametrization, Parametrization, ThetaParametrization

__all__ = [
    "Estimator",
    "ExtendedKalmanFilter",
    "LogCholeskyParametrization",
    "Parametrization",
    "ThetaParametrization",
    "PARAMETRIZATIONS",
]
