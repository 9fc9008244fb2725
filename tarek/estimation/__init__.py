"""State and parameter estimation: the extended Kalman filter of chapters VIII-IX."""

from tarek.estimation.ekf import Estimator, ExtendedKalmanFilter
from tarek.estimation.parametrization import (
    PARAMETRIZATIONS,
    LogCholeskyParametrization,
    Parametrization,
    ThetaParametrization,
)

__all__ = [
    "Estimator",
    "ExtendedKalmanFilter",
    "LogCholeskyParametrization",
    "Parametrization",
    "ThetaParametrization",
    "PARAMETRIZATIONS",
]
