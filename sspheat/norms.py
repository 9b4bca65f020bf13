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

from ._validation import check_finite


def _pair(numerical, exact):
    numerical = np.asarray(numerical, dtype=float)
    exact = np.asarray(exact, dtype=float)
    if numerical.shape != exact.shape or numerical.ndim != 1:
        raise ValueError("numerical and exact values must be 1-D arrays of the same length, got "
                         f"shapes {numerical.shape} and {exact.shape}")
    check_finite(numerical, "numerical values")
    check_finite(exact, "exact values")
    return numerical, exact


def l2_error_percent(numerical, exact):
    """Global L2 error norm of Eq. (15), in percent.

    ``100 * ||T_num - T_exact|| / ||T_exact||`` over all nodes.
    """
    numerical, exact = _pair(numerical, exact)
    norm = np.linalg.norm(exact)
    if norm == 0.0:
        raise ValueError("the exact solution is zero at every node, so the relative error of "
                         "Eq. (15) is undefined; use max_error instead")
    return float(100.0 * np.linalg.norm(numerical - exact) / norm)


def max_error(numerical, exact):
    """Largest absolute nodal error ``max |T_num - T_exact|``."""
    numerical, exact = _pair(numerical, exact)
    return float(np.max(np.abs(numerical - exact)))
