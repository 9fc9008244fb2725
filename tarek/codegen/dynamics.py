"""Pinocchio's dynamics of one arm as CasADi Functions (from :mod:`tarek.codegen.generator`).

``Dynamics.of(robot)`` returns the generated functions of a :class:`~tarek.dynamics.model.RobotModel`'s
``pin.Model`` (its joints, locked joints and gravity), with the inertial parameters ``pi``
(10 per body, ``RobotModel.standard_parameters`` order) as a last argument:

* ``aba_pi(q, v, tau, pi) -> a``, ``rnea_pi(q, v, a, pi) -> tau``, ``nle_pi(q, v, pi) -> h``,
  ``crba_pi(q, pi) -> M`` (rigid body only: friction is added by the blocks that use them);
* derived from them, :attr:`Dynamics.body_terms` ``(q, v, pi) -> (M_b, Mdot_b, h_b)``: every
  body's share of M, of its time derivative along v and of h (the dynamics are linear in pi), for
  the gain design's batched bounds (:mod:`tarek.control.bounds`).

Masses, payloads and estimates are runtime values, so the functions depend only on the arm's
structure: they are cached by the serialized model with its inertias replaced by a canonical
one (:attr:`Dynamics.key`), and two arms that differ only in their inertias share them. A process
without the generator (a sweep's worker) gets them from :meth:`Dynamics.export` of one that has
it, through :meth:`Dynamics.install`.

All are ``casadi.SX`` functions: called with SX arguments they inline into the caller's
expression graph, with MX arguments they stay calls.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import casadi as ca
import numpy as np
import pinocchio as pin

from tarek.codegen.generator import FUNCTION_NAMES, generate, generator_binary
from tarek.store.build_context import current
from tarek.store.cache import cached_entry, content_hash

__all__ = ["Dynamics"]


@dataclass(frozen=True)
class Dynamics:
    """The generated functions of one arm structure (see the module docstring)."""

    nq: int
    n_parameters: int
    aba_pi: ca.Function
    rnea_pi: ca.Function
    nle_pi: ca.Function
    crba_pi: ca.Function
    key: str

    @classmethod
    def of(cls, robot) -> Dynamics:
        """The functions of a :class:`~tarek.dynamics.model.RobotModel`, generated on first use."""
        model, key = structure(robot.model)
        loaded = current().dynamics
        if key in loaded:
            return loaded[key]
        folder, _ = cached_entry(
            "dynamics",
            f"{key}-{generator_binary().parent.name}",
            lambda out: generate(model, out),
            [f"{name}.casadi" for name in FUNCTION_NAMES],
        )
        functions = {name: ca.Function.load(str(folder / f"{name}.casadi")) for name in FUNCTION_NAMES}
        dyn = cls(nq=model.nq, n_parameters=10 * (model.njoints - 1), key=key, **functions)
        loaded[key] = dyn
        return dyn

    @cached_property
    def body_terms(self) -> ca.Function:
        """``body_terms(q, v, pi) -> (M, Mdot, h)``, one column per body b (``nb = n_parameters / 10``):
        ``M[:, b]`` is ``vec(crba_pi(q, pi_b))`` (n*n, column-major), ``Mdot[:, b]`` its derivative
        along ``q' = v`` (``sum_k dM_b/dq_k v_k``, = C_b + C_b^T), ``h[:, b] = nle_pi(q, v, pi_b)``,
        where ``pi_b`` keeps body b's 10 parameters of ``pi`` and zeroes the others. The dynamics are
        linear in pi, so the shares of any ``pi`` scaled per body by ``s`` add up to ``sum_b s_b M_b``.
        Built once per structure and process (an SX graph, evaluated by CasADi's virtual machine:
        no compiler, so a sweep's worker has it too); ``.map(S)`` evaluates it at S states in one call."""
        q, v, pi = ca.SX.sym("q", self.nq), ca.SX.sym("v", self.nq), ca.SX.sym("pi", self.n_parameters)
        shares: list[list[ca.SX]] = [[], [], []]
        for b in range(self.n_parameters // 10):
            mask = np.zeros(self.n_parameters)
            mask[10 * b : 10 * b + 10] = 1.0
            pi_b = pi * ca.DM(mask)
            M = self.crba_pi(q, pi_b)
            for out, value in zip(shares, (M, ca.jtimes(M, q, v), self.nle_pi(q, v, pi_b)), strict=True):
                out.append(ca.vec(value))
        return ca.Function(
            "body_terms", [q, v, pi], [ca.horzcat(*out) for out in shares], ["q", "v", "pi"], ["M", "Mdot", "h"]
        )

    def export(self) -> dict:
        """Everything :meth:`install` needs, as plain data (serialized CasADi functions)."""
        return {
            "nq": self.nq,
            "n_parameters": self.n_parameters,
            "key": self.key,
            **{name: getattr(self, name).serialize() for name in FUNCTION_NAMES},
        }

    @classmethod
    def install(cls, exported: dict) -> None:
        """Make :meth:`export`'s functions what :meth:`of` returns for that structure in the
        current build context."""
        loaded = current().dynamics
        if exported["key"] not in loaded:
            functions = {name: ca.Function.deserialize(exported[name]) for name in FUNCTION_NAMES}
            loaded[exported["key"]] = cls(
                nq=exported["nq"], n_parameters=exported["n_parameters"], key=exported["key"], **functions
            )


def structure(model: pin.Model) -> tuple[pin.Model, str]:
    """A copy of ``model`` with every body's inertia replaced by a unit one, and the content hash
    of its serialized bytes: what the generated functions depend on."""
    canonical = pin.Model(model)
    for j in range(1, canonical.njoints):
        canonical.inertias[j] = pin.Inertia(1.0, np.zeros(3), np.eye(3))
    return canonical, content_hash([binary(canonical)])


def binary(model: pin.Model) -> bytes:
    """``model.saveToBinary``'s bytes, serialized in memory (the same bytes as the file it writes:
    a sweep calls this for every run, a temporary file cost milliseconds)."""
    buffer = pin.serialization.StreamBuffer()
    model.saveToBinary(buffer)
    return bytes(buffer.tobytes())
