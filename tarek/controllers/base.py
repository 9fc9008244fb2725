"""The interface every controller implements."""

from __future__ import annotations

from typing import NamedTuple

import casadi as ca
import numpy as np

__all__ = ["Controller", "Tunable"]


class Tunable(NamedTuple):
    """A gain a user may change between runs (a runtime parameter of the compiled law, a tunable
    FMU parameter): its public name, the controller attribute holding it (one value per joint),
    its unit (FMI spelling) and what it is."""

    name: str
    attribute: str
    unit: str
    description: str


class Controller:
    """A control law ``tau = law(state, q, v, q_ref, v_ref, a_ref)`` sampled every ``dt`` seconds,
    written once as CasADi expressions (:meth:`symbolic`) that run as generated code.

    Subclasses set ``n`` (joints), ``dt`` (s), ``signal_names`` (extra outputs, e.g. ``("s",)``
    for sliding surfaces), :attr:`tunables` (the gains; :meth:`parameters` gives their values,
    runtime parameters of the generated code) and :attr:`state_size` (the running state, a flat
    vector starting at :meth:`initial_state_vector`), and implement :meth:`symbolic`.
    """

    n: int
    dt: float
    signal_names: tuple[str, ...] = ()
    state_size: int = 0
    tunables: tuple[Tunable, ...] = ()
    #: CasADi's scalar graph (SX, fastest code) or its matrix graph (MX: a law that reads a large
    #: parameter such as a lookup table, which SX would copy element by element every step).
    symbol_type = ca.SX

    def parameters(self) -> dict[str, np.ndarray]:
        """The runtime parameters of :meth:`symbolic`: every tunable's name -> its values."""
        return {t.name: getattr(self, t.attribute) for t in self.tunables}

    def initial_state_vector(self) -> np.ndarray:
        return np.zeros(self.state_size)

    def symbolic(self, p: dict, x, q, v, q_ref, v_ref, a_ref, inverse_dynamics):
        """(tau, x_next, signals) as CasADi expressions.

        ``p``: the slots of :meth:`parameters` as symbols; ``x``: the state vector (size
        ``state_size``); ``inverse_dynamics(q, v, a)``: the controller model's M a + N (symbolic);
        ``signals``: name -> expression of n values, one per name of ``signal_names``.
        """
        raise NotImplementedError

    def describe(self) -> dict:
        """Parameters worth reporting in summary.json (JSON-serializable)."""
        return {}
