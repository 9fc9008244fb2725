"""Offline identification of inertial parameters (and friction) from a recorded or simulated run.

The standard practice (Gautier & Khalil; Swevers et al.): drive the arm along an exciting
trajectory, stack the base regressor over the samples and solve by least squares.

* :mod:`.excitation` — finite Fourier series per joint within joint limits, coefficients
  optimized for the condition number of the stacked base regressor;
* :mod:`.logs`, :mod:`.log_files` — robot logs as recorded (CSV of any common dialect, Parquet,
  ROS 1 and ROS 2 bags), joined, cleaned and resampled into recordings;
* :mod:`.data` — recordings (``tarek run``'s time series or your own), zero-phase filtering and
  differentiation (Savitzky-Golay or Butterworth filtfilt), decimation;
* :mod:`.estimate` — OLS / WLS with the standard deviation of every base parameter,
  optional viscous and Coulomb friction;
* :mod:`.consistent` — physically consistent standard parameters (log-Cholesky) that map
  onto the base estimate; :mod:`.urdf` writes them as a URDF;
* :mod:`.config`, :mod:`.workflow`, :mod:`.cli` — ``tarek identify CONFIG.yaml``.

See ``docs/identification.md``.
"""

from tarek.dynamics.inertia import physical_checks
from tarek.dynamics.regressor import condition_number, stacked_regressor, trajectory_condition_number
from tarek.errors import DataError
from tarek.identification.consistent import ConsistentEstimate, consistent_estimate
from tarek.identification.data import Recording, Samples, process
from tarek.identification.estimate import Estimate, identify, least_squares, predict
from tarek.identification.excitation import (
    ExcitationLimits,
    ExcitationResult,
    FourierExcitation,
    limits_from_model,
    optimize_excitation,
    random_excitation,
)
from tarek.identification.logs import LogReport, LogSpec, read_log

__all__ = [
    "ConsistentEstimate",
    "consistent_estimate",
    "physical_checks",
    "DataError",
    "Recording",
    "Samples",
    "process",
    "read_log",
    "LogSpec",
    "LogReport",
    "Estimate",
    "identify",
    "least_squares",
    "predict",
    "stacked_regressor",
    "ExcitationLimits",
    "ExcitationResult",
    "FourierExcitation",
    "condition_number",
    "limits_from_model",
    "optimize_excitation",
    "random_excitation",
    "trajectory_condition_number",
]
