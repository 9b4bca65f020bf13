"""The Taylor basis of SSPH and the derivatives read from its coefficients."""

import numbers
from math import factorial

import numpy as np

NAMED_DERIVATIVES = {
    "value": {(0, 0): 1.0},
    "dx": {(1, 0): 1.0},
    "dy": {(0, 1): 1.0},
    "dxx": {(2, 0): 1.0},
    "dyy": {(0, 2): 1.0},
    "dxy": {(1, 1): 1.0},
    "laplacian": {(2, 0): 1.0, (0, 2): 1.0},
}
"""Operators by name, as linear combinations of partial derivatives (a, b) = d^(a+b)/dx^a dy^b."""


def taylor_exponents(order):
    """Exponents (a, b) of the 2D Taylor terms ``dx^a dy^b`` up to total degree ``order``.

    >>> taylor_exponents(2)
    [(0, 0), (1, 0), (0, 1), (2, 0), (1, 1), (0, 2)]
    """
    return [(m - b, b) for m in range(order + 1) for b in range(m + 1)]


def _resolve_derivatives(derivatives, order):
    """The requested derivatives as {name: {(a, b): coefficient}}, checked against ``order``."""
    if isinstance(derivatives, str):
        derivatives = (derivatives,)
    combos = {}
    for d in derivatives:
        if isinstance(d, str):
            if d not in NAMED_DERIVATIVES:
                raise ValueError(f"unknown derivative {d!r}; choose from "
                                 f"{', '.join(map(repr, NAMED_DERIVATIVES))} or give an "
                                 "exponent pair (a, b) for d^(a+b)/dx^a dy^b")
            combos[d] = NAMED_DERIVATIVES[d]
        else:
            pair = tuple(d) if isinstance(d, (tuple, list)) else ()
            if len(pair) != 2 or not all(isinstance(v, numbers.Integral) and not
                                         isinstance(v, bool) and v >= 0 for v in pair):
                raise ValueError(f"derivative {d!r} must be a name or a pair (a, b) of "
                                 "non-negative integers, for d^(a+b)/dx^a dy^b")
            combos[tuple(int(v) for v in pair)] = {tuple(int(v) for v in pair): 1.0}
    if not combos:
        raise ValueError("derivatives is empty: name at least one operator")
    for name, combo in combos.items():
        too_high = [e for e in combo if sum(e) > order]
        if too_high:
            raise ValueError(f"derivative {name!r} needs Taylor order {sum(too_high[0])}, "
                             f"but order={order}; raise order")
    return combos


def _right_hand_sides(combos, exponents, h):
    """Per point, the vectors c with ``c . Q`` = each requested derivative: shape (n, T, R)."""
    rhs = np.zeros((h.size, len(exponents), len(combos)))
    for r, combo in enumerate(combos.values()):
        for (a, b), coeff in combo.items():
            t = exponents.index((a, b))
            rhs[:, t, r] = coeff * factorial(a) * factorial(b) / h ** (a + b)
    return rhs


def _taylor_terms(offsets, exponents):
    """P: the Taylor terms dx^a dy^b of each offset, shape offsets.shape[:-1] + (T,)."""
    order = max(a + b for a, b in exponents)
    dx = [np.ones(offsets.shape[:-1])]
    dy = [np.ones(offsets.shape[:-1])]
    for _ in range(order):
        dx.append(dx[-1] * offsets[..., 0])
        dy.append(dy[-1] * offsets[..., 1])
    return np.stack([dx[a] * dy[b] for a, b in exponents], axis=-1)
