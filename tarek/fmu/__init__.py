"""Native FMI 2.0 and 3.0 co-simulation FMUs of a config's pipeline and plant, and co-simulation with fmpy."""

from tarek.fmu.build import build_fmu
from tarek.fmu.cosim import cosimulate

__all__ = ["build_fmu", "cosimulate"]
