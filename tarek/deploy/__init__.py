"""A config's pipeline as a real-time C library (an eFMI-style production-code block):
:func:`export_controller` writes it, :func:`bench_controller` measures its step."""

from tarek.deploy.bench import bench_controller
from tarek.deploy.export import export_controller

__all__ = ["export_controller", "bench_controller"]
