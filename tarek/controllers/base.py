"""The interface every controller implements."""

from __future__ import annotations

import numpy as np

__all__ = ["Controller"]


class Controller:
    """A control law ``tau = law(state, q, v, q_ref, v_ref, a_ref)`` sampled every ``dt`` seconds.

    Subclasses set ``n`` (joints), ``dt`` (s) and ``signal_names`` (extra outputs, e.g.
    ``("s",)`` for sliding surfaces) and implement :meth:`initial_state` and :meth:`torque`.
    ``torque`` may update ``state`` in place and returns the torque (N m, shape (n,));
    the extra outputs of the last call are in ``signals`` (name -> array of n). Both are
    new arrays at every call, never modified afterwards (the simulator keeps references).
    """

    n: int
    dt: float
    signal_names: tuple[str, ...] = ()

    def initial_state(self):
        raise NotImplementedError

    def torque(self, state, q: np.ndarray, v: np.ndarray, q_ref: np.ndarray, v_ref: np.ndarray, a_ref: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def describe(self) -> dict:
        """Parameters worth reporting in summary.json (JSON-serializable)."""
        return {}
