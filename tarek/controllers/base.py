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
    """A control law ``tau = law(state, q, v, q_ref, v_ref, a_ref)`` sampled every ``dt`` seconds.

    Subclasses set ``n`` (joints), ``dt`` (s) and ``signal_names`` (extra outputs, e.g.
    ``("s",)`` for sliding surfaces) and implement :meth:`initial_state` and :meth:`torque`.
    ``torque`` may update ``state`` in place and returns the torque (N m, shape (n,));
    the extra outputs of the last call are in ``signals`` (name -> array of n). Both are
    new arrays at every call, never modified afterwards (the simulator keeps references).

    The same law is written once more as CasADi expressions for the compiled pipeline:
    :attr:`tunables` declares the gains (:meth:`parameters` gives their values), :attr:`state_size` and
    :meth:`initial_state_vector` give the running state as a flat vector, and :meth:`symbolic`
    returns the torque, the next state and the signals from symbolic inputs.
    """

    n: int
    dt: float
    signal_names: tuple[str, ...] = ()
    state_size: int = 0
    tunables: tuple[Tunable, ...] = ()
    #: CasADi's scalar graph (SX, fastest code) or its matrix graph (MX: a law that reads a large
    #: parameter such as a lookup table, which SX would copy element by element every step).
    symbol_type = ca.SX

    def initial_state(self):
        raise NotImplementedError

    def torque(self, state, q: np.ndarray, v: np.ndarray, q_ref: np.ndarray, v_ref: np.ndarray, a_ref: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def refresh(self) -> None:
        """Re-derive cached values after a tunable's array was changed in place (default: none)."""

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
