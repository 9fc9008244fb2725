"""The generated code's sin/cos (``tarek/codegen/c/fast_trig.h``) in Python, bit for bit.

What the compiled pipeline computes from sin/cos (the trajectory's references) and what Python
computes for the same (:func:`tarek.blocks.trajectories.JointTrajectory.__call__`, which feeds
the pipeline FMU in a co-simulation and the vm backend) are then the same numbers: the same
operations in the same order on IEEE doubles (the header uses no fma and the code is compiled
without contraction), the constants read from the header itself. :func:`sin`/:func:`cos` take
a float or an array; glibc's (``math``/NumPy) beyond the header's range and for non-finite x.
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["sin", "cos"]

_HEADER = Path(__file__).resolve().parents[1] / "codegen" / "c" / "fast_trig.h"


def _constants() -> dict[str, float]:
    text = _HEADER.read_text()
    found = re.findall(r"#define TAREK_(\w+) (-?0x[0-9a-f.]+p[+-]?\d+|\d+\.\d*)", text)
    return {name: float.fromhex(value) if "0x" in value else float(value) for name, value in found}


_K = _constants()
LIMIT, TWO_OVER_PI, ROUND = _K["TRIG_LIMIT"], _K["2_OVER_PI"], _K["ROUND"]
P1, P2, P3 = _K["PIO2_1"], _K["PIO2_2"], _K["PIO2_3"]
S1, S2, S3, S4, S5, S6 = (_K[f"S{i}"] for i in range(1, 7))
C1, C2, C3, C4, C5, C6 = (_K[f"C{i}"] for i in range(1, 7))


def _sin_kernel(x: Any, e: Any) -> Any:
    z = x * x
    z2 = z * z
    v = z * x
    p = (S1 + z * S2) + z2 * ((S3 + z * S4) + z2 * (S5 + z * S6))
    return x - (e * (1.0 - 0.5 * z) - v * p)


def _cos_kernel(x: Any, e: Any) -> Any:
    z = x * x
    z2 = z * z
    q = (C1 + z * C2) + z2 * ((C3 + z * C4) + z2 * (C5 + z * C6))
    hz = 0.5 * z
    w = 1.0 - hz
    return w + (((1.0 - w) - hz) + (z2 * q + x * e))


def _reduce(x: Any) -> tuple[Any, Any, Any]:
    fn = (x * TWO_OVER_PI + ROUND) - ROUND
    t = x - fn * P1
    w = fn * P2
    d = t - w
    b = d - t
    return d, ((d - b) - t) + (w + b) + fn * P3, fn


def _both(x: Any) -> tuple[Any, Any, Any]:
    r, e, fn = _reduce(x)
    return _sin_kernel(r, e), _cos_kernel(r, e), fn


def sin(x: Any) -> Any:
    if isinstance(x, float):
        if not abs(x) <= LIMIT:
            return math.sin(x)
        s, c, fn = _both(x)
        n = int(fn)
        m = c if n & 1 else s
        return -m if n & 2 else m
    x = np.asarray(x, dtype=float)
    inside = np.abs(x) <= LIMIT
    s, c, fn = _both(np.where(inside, x, 0.0))
    n = fn.astype(np.int64)
    m = np.where(n & 1, c, s)
    return np.where(inside, np.where(n & 2, -m, m), np.sin(x))


def cos(x: Any) -> Any:
    if isinstance(x, float):
        if not abs(x) <= LIMIT:
            return math.cos(x)
        s, c, fn = _both(x)
        n = int(fn)
        m = -s if n & 1 else c
        return -m if n & 2 else m
    x = np.asarray(x, dtype=float)
    inside = np.abs(x) <= LIMIT
    s, c, fn = _both(np.where(inside, x, 0.0))
    n = fn.astype(np.int64)
    m = np.where(n & 1, -s, c)
    return np.where(inside, np.where(n & 2, -m, m), np.cos(x))
