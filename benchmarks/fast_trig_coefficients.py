"""The constants of ``tarek/codegen/c/fast_trig.h``: pi/2 in three parts and the sin/cos kernels'
polynomial coefficients on [-pi/4, pi/4], computed here in 80-digit decimal arithmetic.

Usage: python benchmarks/fast_trig_coefficients.py   (prints the C lines of the header's constants)

* pi/2 = P1 + P2 + P3 (Cody-Waite): P1 and P2 keep 33 significant bits, so n * P1 and n * P2 are
  exact for |n| < 2^20, P3 is the rest rounded to a double.
* sin r = r + r^3 (S1 + S2 z + ... + S6 z^5), cos r = 1 - z/2 + z^2 (C1 + C2 z + ... + C6 z^5),
  z = r^2: the coefficients minimise the weighted squared error of the relative error of sin / cos
  over 120 Chebyshev nodes of z in [0, (pi/4)^2] (a near-minimax fit), then are rounded to doubles;
  the script prints the largest relative error of the rounded polynomials on a dense grid.
"""

from __future__ import annotations

from decimal import Decimal, getcontext

getcontext().prec = 80
DEGREE = 6  # coefficients per kernel
NODES = 120


def _pi() -> Decimal:
    """Machin: pi = 16 atan(1/5) - 4 atan(1/239)."""

    def atan_inv(k: int) -> Decimal:
        x, term, total, n = Decimal(1) / k, Decimal(1) / k, Decimal(0), 0
        while term != 0:
            total += term / (2 * n + 1) * (-1) ** n
            term *= x * x
            n += 1
            if term < Decimal(10) ** -85:
                break
        return total

    return 16 * atan_inv(5) - 4 * atan_inv(239)


PI = _pi()


def _sin(r: Decimal) -> Decimal:
    term, total, n = r, Decimal(0), 1
    while abs(term) > Decimal(10) ** -85:
        total += term
        term *= -r * r / ((n + 1) * (n + 2))
        n += 2
    return total


def _cos(r: Decimal) -> Decimal:
    term, total, n = Decimal(1), Decimal(0), 0
    while abs(term) > Decimal(10) ** -85:
        total += term
        term *= -r * r / ((n + 1) * (n + 2))
        n += 2
    return total


def _bits(x: Decimal, bits: int) -> float:
    """x rounded to a double of ``bits`` significant bits."""
    exponent = 0
    while abs(x) * 2**exponent < 2 ** (bits - 1):
        exponent += 1
    return float(Decimal(round(x * 2**exponent)) / Decimal(2) ** exponent)


def pio2_parts() -> tuple[float, float, float]:
    half = PI / 2
    p1 = _bits(half, 33)
    p2 = _bits(half - Decimal(p1), 33)
    p3 = float(half - Decimal(p1) - Decimal(p2))
    return p1, p2, p3


def _solve(a: list[list[Decimal]], b: list[Decimal]) -> list[Decimal]:
    """Gaussian elimination with partial pivoting."""
    n = len(b)
    m = [row[:] + [rhs] for row, rhs in zip(a, b, strict=True)]
    for i in range(n):
        p = max(range(i, n), key=lambda k: abs(m[k][i]))
        m[i], m[p] = m[p], m[i]
        for k in range(i + 1, n):
            f = m[k][i] / m[i][i]
            m[k] = [x - f * y for x, y in zip(m[k], m[i], strict=True)]
    out = [Decimal(0)] * n
    for i in reversed(range(n)):
        out[i] = (m[i][n] - sum(m[i][j] * out[j] for j in range(i + 1, n))) / m[i][i]
    return out


def _fit(kind: str) -> list[float]:
    """Weighted least squares of the kernel's tail polynomial in z (see the module docstring)."""
    zmax = (PI / 4) ** 2
    rows, rhs = [], []
    for k in range(NODES):
        c = _cos(PI * (2 * k + 1) / (2 * NODES))  # Chebyshev node in [-1, 1]
        z = zmax * (1 + c) / 2
        r = z.sqrt()
        if kind == "sin":  # relative error of sin: z * (P - f) / (sin r / r)
            f = (_sin(r) - r) / (r * z)
            w = z / (_sin(r) / r)
        else:  # relative error of cos: z^2 * (Q - f) / cos r
            f = (_cos(r) - 1 + z / 2) / (z * z)
            w = z * z / _cos(r)
        rows.append([w * z**j for j in range(DEGREE)])
        rhs.append(w * f)
    normal = [[sum(row[i] * row[j] for row in rows) for j in range(DEGREE)] for i in range(DEGREE)]
    right = [sum(row[i] * y for row, y in zip(rows, rhs, strict=True)) for i in range(DEGREE)]
    return [float(c) for c in _solve(normal, right)]


def max_relative_error(kind: str, coefficients: list[float], samples: int = 2000) -> float:
    """Largest relative error of the rounded kernel (exact arithmetic) on [0, pi/4]."""
    worst = Decimal(0)
    for k in range(1, samples + 1):
        r = PI / 4 * k / samples
        z = r * r
        tail = sum(Decimal(c) * z**j for j, c in enumerate(coefficients))
        if kind == "sin":
            exact, approx = _sin(r), r + r * z * tail
        else:
            exact, approx = _cos(r), 1 - z / 2 + z * z * tail
        worst = max(worst, abs(approx / exact - 1))
    return float(worst)


def main() -> None:
    p1, p2, p3 = pio2_parts()
    print(f"#define TAREK_PIO2_1 {p1.hex()} /* pi/2 = P1 + P2 + P3 */")
    print(f"#define TAREK_PIO2_2 {p2.hex()}")
    print(f"#define TAREK_PIO2_3 {p3.hex()}")
    for kind, name in (("sin", "S"), ("cos", "C")):
        coefficients = _fit(kind)
        for j, c in enumerate(coefficients, 1):
            print(f"#define TAREK_{name}{j} {c.hex()}")
        print(f"/* {kind} kernel: max relative error {max_relative_error(kind, coefficients):.3g} */")


if __name__ == "__main__":
    main()
