"""Error norms over nodal values.

Examples
--------
>>> import numpy as np
>>> from sspheat import l2_error_percent, max_error
>>> exact = np.array([1.0, 2.0, 2.0])
>>> round(l2_error_percent(exact + 0.03, exact), 6)
1.732051
>>> round(max_error(exact + [0.0, -0.5, 0.1], exact), 12)
0.5
"""

import numpy as np

from .._validation import check_finite, real_array, refuse_booleans


def _pair(numerical, exact):
    refuse_booleans(numerical, "numerical values")
    refuse_booleans(exact, "exact values")
    numerical = real_array(numerical, "numerical values")
    exact = real_array(exact, "exact values")
    if numerical.shape != exact.shape or numerical.ndim != 1:
        raise ValueError("numerical and exact values must be 1-D arrays of the same length, got "
                         f"shapes {numerical.shape} and {exact.shape}")
    if numerical.size == 0:
        raise ValueError("numerical and exact values are empty: there is nothing to measure")
    check_finite(numerical, "numerical values")
    check_finite(exact, "exact values")
    return numerical, exact


def _norm_ratio(a, b):
    """``||a|| / ||b||`` without overflow or underflow: each scaled by its largest magnitude."""
    la, lb = float(np.max(np.abs(a))), float(np.max(np.abs(b)))
    if la == 0.0:
        return 0.0
    with np.errstate(over="ignore"):
        return (la / lb) * float(np.linalg.norm(a / la) / np.linalg.norm(b / lb))


def l2_error_percent(numerical, exact):
    """Global L2 error norm of Eq. (15), in percent.

    ``100 * ||T_num - T_exact|| / ||T_exact||`` over all nodes, computed so that
    values near the ends of the floating-point range neither overflow nor
    underflow.

    >>> l2_error_percent([1e-160, 2e-160], [1e-160, 1e-160]) > 70
    True
    >>> round(l2_error_percent([1.7e308, -1.7e308], [-1.7e308, 1.7e308]), 9)
    200.0
    """
    numerical, exact = _pair(numerical, exact)
    if not np.any(exact):
        raise ValueError("the exact solution is zero at every node, so the relative error of "
                         "Eq. (15) is undefined; use max_error instead")
    with np.errstate(over="ignore"):
        difference = numerical - exact
    if np.all(np.isfinite(difference)):
        return float(100.0 * _norm_ratio(difference, exact))
    # values near the largest float, of opposite signs: halve both sides
    return float(100.0 * _norm_ratio(numerical / 2 - exact / 2, exact / 2))


def max_error(numerical, exact):
    """Largest absolute nodal error ``max |T_num - T_exact|``."""
    numerical, exact = _pair(numerical, exact)
    with np.errstate(over="ignore"):
        error = float(np.max(np.abs(numerical - exact)))
    if not np.isfinite(error):
        raise ValueError("the nodal error overflows the floating-point range")
    return error
