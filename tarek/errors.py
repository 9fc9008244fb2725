"""Exceptions of tarek: each message says what was wrong and what is allowed."""

__all__ = ["TarekError", "ConfigError", "ModelError", "DivergenceError", "BuildError", "CodeNotProvided"]


class TarekError(Exception):
    """Base class of every error tarek raises on purpose."""


class ConfigError(TarekError, ValueError):
    """An experiment configuration is invalid (names the file, the key and what is allowed)."""


class ModelError(TarekError, ValueError):
    """A robot model cannot be built or used as asked (missing file, bad URDF, wrong sizes)."""


class DivergenceError(TarekError, RuntimeError):
    """A simulation left the finite or allowed range (names the time and the signal)."""


class BuildError(TarekError, RuntimeError):
    """Generating or compiling code failed (no compiler, a compiler error)."""


class CodeNotProvided(BuildError):
    """A process that may not build code (a sweep's worker) needs code it was not given."""
