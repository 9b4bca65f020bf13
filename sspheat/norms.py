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

from ._validation import check_finite, real_array


def _pair(numerical, exact):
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


def _norm(values):
    """Euclidean norm without overflow or underflow: scaled by the largest magnitude."""
    largest = float(np.max(np.abs(values)))
    if largest == 0.0:
        return 0.0
    return largest * float(np.linalg.norm(values / largest))


def l2_error_percent(numerical, exact):
    """Global L2 error norm of Eq. (15), in percent.

    ``100 * ||T_num - T_exact|| / ||T_exact||`` over all nodes, computed so that
    values near the ends of the floating-point range neither overflow nor
    underflow.

    >>> l2_error_percent([1e-160, 2e-160], [1e-160, 1e-160]) > 70
    True
    """
    numerical, exact = _pair(numerical, exact)
    norm = _norm(exact)
    if norm == 0.0:
        raise ValueError("the exact solution is zero at every node, so the relative error of "
                         "Eq. (15) is undefined; use max_error instead")
    with np.errstate(over="ignore"):
        difference = numerical - exact
    if not np.all(np.isfinite(difference)):   # values near the largest float, of opposite signs
        difference = numerical / 2 - exact / 2
        return float(100.0 * (_norm(difference) / norm) * 2)
    return float(100.0 * (_norm(difference) / norm))


def max_error(numerical, exact):
    """Largest absolute nodal error ``max |T_num - T_exact|``."""
    numerical, exact = _pair(numerical, exact)
    with np.errstate(over="ignore"):
        error = float(np.max(np.abs(numerical - exact)))
    if not np.isfinite(error):
        raise ValueError("the nodal error overflows the floating-point range")
    return error
