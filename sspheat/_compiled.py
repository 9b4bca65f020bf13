"""Compiled (numba) SSPH weights: one pass per point, no large temporaries.

The same maths as the batched numpy reference in :mod:`sspheat.basis`:
``C = sum_j w_j P_j P_j^T``, soundness from the positive-weight count and
the trace estimate of the reciprocal condition number, ``z = C^-1 c`` for
each requested derivative by Cholesky, weights ``w_j P_j . z``. Tests check
that both give the same weights to round-off.
"""

import numpy as np
from numba import njit, prange


@njit(cache=True, parallel=True)
def ssph_weights(scaled, w, exponents, rhs, min_rcond):
    """Weights of n stencils.

    Parameters
    ----------
    scaled : (n, k, 2) offsets divided by h
    w : (n, k) kernel values (zero outside the support)
    exponents : (T, 2) int Taylor exponents
    rhs : (n, T, R) the vectors c of the requested derivatives
    min_rcond : float

    Returns
    -------
    sound : (n,) bool, weights : (n, k, R), positive : (n,) int
    """
    n, k = w.shape
    T = exponents.shape[0]
    R = rhs.shape[2]
    order = 0
    for t in range(T):
        order = max(order, exponents[t, 0] + exponents[t, 1])
    sound = np.zeros(n, dtype=np.bool_)
    positive = np.zeros(n, dtype=np.int64)
    weights = np.zeros((n, k, R))
    for i in prange(n):
        P = np.empty((k, T))
        px = np.empty(order + 1)
        py = np.empty(order + 1)
        C = np.zeros((T, T))
        count = 0
        for j in range(k):
            px[0] = 1.0
            py[0] = 1.0
            for m in range(order):
                px[m + 1] = px[m] * scaled[i, j, 0]
                py[m + 1] = py[m] * scaled[i, j, 1]
            for t in range(T):
                P[j, t] = px[exponents[t, 0]] * py[exponents[t, 1]]
            wj = w[i, j]
            if wj > 0.0:
                count += 1
                for a in range(T):
                    pa = wj * P[j, a]
                    for b in range(a + 1):
                        C[a, b] += pa * P[j, b]
        positive[i] = count
        if count < T:
            continue
        trace = 0.0
        for a in range(T):
            trace += C[a, a]
        # Cholesky C = L L^T in the lower triangle
        L = np.zeros((T, T))
        ok = True
        for a in range(T):
            s = C[a, a]
            for m in range(a):
                s -= L[a, m] * L[a, m]
            if s <= 0.0:
                ok = False
                break
            L[a, a] = np.sqrt(s)
            for b in range(a + 1, T):
                s = C[b, a]
                for m in range(a):
                    s -= L[b, m] * L[a, m]
                L[b, a] = s / L[a, a]
        if not ok:
            continue
        # trace(C^-1) = ||L^-1||_F^2, column by column of L^-1
        inv_trace = 0.0
        col = np.empty(T)
        for c in range(T):
            for a in range(T):
                s = 1.0 if a == c else 0.0
                for m in range(c, a):
                    s -= L[a, m] * col[m]
                col[a] = s / L[a, a] if a >= c else 0.0
                if a >= c:
                    inv_trace += col[a] * col[a]
        if not 1.0 / (trace * inv_trace) > min_rcond:
            continue
        sound[i] = True
        z = np.empty(T)
        for r in range(R):
            for a in range(T):          # L y = c
                s = rhs[i, a, r]
                for m in range(a):
                    s -= L[a, m] * z[m]
                z[a] = s / L[a, a]
            for a in range(T - 1, -1, -1):   # L^T z = y
                s = z[a]
                for m in range(a + 1, T):
                    s -= L[m, a] * z[m]
                z[a] = s / L[a, a]
            for j in range(k):
                if w[i, j] > 0.0:
                    s = 0.0
                    for t in range(T):
                        s += P[j, t] * z[t]
                    weights[i, j, r] = w[i, j] * s
    return sound, weights, positive
