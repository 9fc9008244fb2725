"""Pinocchio's dynamics of one arm as CasADi Functions (from :mod:`tarek.codegen.generator`).

``Dynamics.of(robot)`` returns the generated functions of a :class:`~tarek.model.RobotModel`'s
``pin.Model`` (its locked joints and gravity included), cached by the model's serialized bytes:

* ``aba(q, v, tau) -> a``, ``rnea(q, v, a) -> tau``, ``nle(q, v) -> h``, ``crba(q) -> M`` with the
  model's own inertias (rigid body only: friction is added by the blocks that use them);
* ``aba_pi``, ``rnea_pi``, ``nle_pi``, ``crba_pi``: the same with the inertial parameters
  ``pi`` (10 per body, ``RobotModel.standard_parameters`` order) as a last argument, so masses,
  payloads and estimates are runtime values.

All are ``casadi.SX`` functions: called with SX arguments they inline into the caller's
expression graph, with MX arguments they stay calls.
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass
from pathlib import Path

import casadi as ca

from .cache import cached_entry, content_hash
from .generator import FUNCTION_NAMES, generate, generator_binary

__all__ = ["Dynamics"]

_loaded: dict[str, "Dynamics"] = {}


@dataclass(frozen=True)
class Dynamics:
    """The generated functions of one model (see the module docstring)."""

    nq: int
    n_parameters: int
    aba: ca.Function
    aba_pi: ca.Function
    rnea: ca.Function
    rnea_pi: ca.Function
    nle: ca.Function
    nle_pi: ca.Function
    crba: ca.Function
    crba_pi: ca.Function
    key: str

    @classmethod
    def of(cls, robot) -> "Dynamics":
        """The functions of a :class:`~tarek.model.RobotModel`, generated on first use."""
        model = robot.model
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "model.bin"
            model.saveToBinary(str(path))
            serialized = path.read_bytes()
        key = content_hash([serialized, generator_binary().parent.name])
        if key in _loaded:
            return _loaded[key]
        folder, _ = cached_entry("dynamics", key, lambda out: generate(model, out))
        functions = {name: ca.Function.load(str(folder / f"{name}.casadi")) for name in FUNCTION_NAMES}
        dyn = cls(nq=model.nq, n_parameters=10 * (model.njoints - 1), key=key, **functions)
        _loaded[key] = dyn
        return dyn
