"""Compiled (numba) SSPH weights: one pass per point, no large temporaries.

The same maths as the batched numpy reference in :mod:`sspheat.approximation.basis`:
``C = sum_j w_j P_j P_j^T``, soundness from the positive-weight count and
the trace estimate of the reciprocal condition number, ``z = C^-1 c`` for
each requested derivative by Cholesky, weights ``w_j P_j . z``. Tests check
that both give the same weights to round-off.
"""

import numpy as np
from numba import njit, prange

from ._parallel import in_blocks

BLOCK = 256
"""Points per parallel task: the small work arrays are allocated once per block, not per point."""


def ssph_weights(xy, points, neighbours, w, h, exponents, rhs, min_rcond):
    """Weights of n stencils.

    Parameters
    ----------
    xy : (N, 2) particle coordinates
    points : (n, 2) evaluation points
    neighbours : (n, k) particle indices of each stencil
    w : (n, k) kernel values (zero outside the support and on padding)
    h : (n,) smoothing lengths, by which the offsets are scaled
    exponents : (T, 2) int Taylor exponents
    rhs : (n, T, R) the vectors c of the requested derivatives
    min_rcond : float

    Returns
    -------
    sound : (n,) bool, weights : (n, k, R), positive : (n,) int
    """
    n, k = w.shape
    sound = np.zeros(n, dtype=np.bool_)
    positive = np.zeros(n, dtype=np.int64)
    weights = np.zeros((n, k, rhs.shape[2]))
    args = (xy, points, neighbours, w, h, exponents, rhs, min_rcond, sound, weights, positive)
    in_blocks(_weights_of_points, _weights_in_blocks, n, *args)
    return sound, weights, positive


@njit(cache=True, parallel=True)
def _weights_in_blocks(n, *args):
    for block in prange((n + BLOCK - 1) // BLOCK):
        _weights_of_points(block * BLOCK, min(n, (block + 1) * BLOCK), *args)


@njit(cache=True)
def _weights_of_points(first, last, xy, points, neighbours, w, h, exponents, rhs, min_rcond,
                       sound, weights, positive):
    """Weights of the points first..last-1, into ``sound``, ``weights`` and ``positive``."""
    k, T = w.shape[1], exponents.shape[0]
    order = 0
    for t in range(T):
        order = max(order, exponents[t, 0] + exponents[t, 1])
    P = np.empty((k, T))
    powers = np.empty((2, order + 1))
    C = np.empty((T, T))
    L = np.empty((T, T))
    work = np.empty(T)
    for i in range(first, last):
        positive[i] = _moment_matrix(i, xy, points, neighbours, w, h, exponents, P, powers, C)
        if positive[i] >= T and _cholesky(C, L) and _rcond_estimate(C, L, work) > min_rcond:
            sound[i] = True
            _solve_weights(i, L, P, w, rhs, work, weights)


@njit(cache=True)
def _moment_matrix(i, xy, points, neighbours, w, h, exponents, P, powers, C):
    """Fill P (Taylor terms of the scaled offsets) and the lower triangle of C; return the
    number of positive weights."""
    C[:] = 0.0
    count = 0
    for j in range(w.shape[1]):
        powers[:, 0] = 1.0
        for axis in range(2):
            offset = (xy[neighbours[i, j], axis] - points[i, axis]) / h[i]
            for m in range(powers.shape[1] - 1):
                powers[axis, m + 1] = powers[axis, m] * offset
        for t in range(exponents.shape[0]):
            P[j, t] = powers[0, exponents[t, 0]] * powers[1, exponents[t, 1]]
        if w[i, j] > 0.0:
            count += 1
            for a in range(exponents.shape[0]):
                pa = w[i, j] * P[j, a]
                for b in range(a + 1):
                    C[a, b] += pa * P[j, b]
    return count


@njit(cache=True)
def _cholesky(C, L):
    """C = L L^T in the lower triangle of L; False if C is not positive definite."""
    T = C.shape[0]
    L[:] = 0.0
    for a in range(T):
        s = C[a, a]
        for m in range(a):
            s -= L[a, m] * L[a, m]
        if s <= 0.0:
            return False
        L[a, a] = np.sqrt(s)
        for b in range(a + 1, T):
            s = C[b, a]
            for m in range(a):
                s -= L[b, m] * L[a, m]
            L[b, a] = s / L[a, a]
    return True


@njit(cache=True)
def _rcond_estimate(C, L, col):
    """1 / (trace(C) trace(C^-1)), with trace(C^-1) = ||L^-1||_F^2 column by column."""
    T = C.shape[0]
    trace = 0.0
    inv_trace = 0.0
    for c in range(T):
        trace += C[c, c]
        for a in range(c, T):
            s = 1.0 if a == c else 0.0
            for m in range(c, a):
                s -= L[a, m] * col[m]
            col[a] = s / L[a, a]
            inv_trace += col[a] * col[a]
    return 1.0 / (trace * inv_trace)


@njit(cache=True)
def _solve_weights(i, L, P, w, rhs, z, weights):
    """weights[i, j, r] = w_ij P_j . z with C z = c_r, for every requested derivative r."""
    T = L.shape[0]
    for r in range(rhs.shape[2]):
        for a in range(T):               # L y = c
            s = rhs[i, a, r]
            for m in range(a):
                s -= L[a, m] * z[m]
            z[a] = s / L[a, a]
        for a in range(T - 1, -1, -1):   # L^T z = y
            s = z[a]
            for m in range(a + 1, T):
                s -= L[m, a] * z[m]
            z[a] = s / L[a, a]
        for j in range(w.shape[1]):
            if w[i, j] > 0.0:
                s = 0.0
                for t in range(T):
                    s += P[j, t] * z[t]
                weights[i, j, r] = w[i, j] * s


@njit(cache=True)
def largest_angular_gaps(indptr, indices, xy, centres):
    """Per CSR row, the largest angle between consecutive neighbours around its centre.

    Row i's neighbours are ``xy[indices[indptr[i]:indptr[i + 1]]]`` around
    ``centres[i]`` (the centre itself, at zero offset, is skipped). A gap of pi
    or more means every neighbour lies in one closed half-plane: the centre is
    on the edge of the node cloud. Rows with fewer than two neighbours give 2 pi.
    """
    n = indptr.size - 1
    gaps = np.empty(n)
    longest = 0
    for i in range(n):
        longest = max(longest, indptr[i + 1] - indptr[i])
    angles = np.empty(longest)   # one buffer, sorted in place (rows hold tens of entries)
    for i in range(n):
        count = 0
        for k in range(indptr[i], indptr[i + 1]):
            dx = xy[indices[k], 0] - centres[i, 0]
            dy = xy[indices[k], 1] - centres[i, 1]
            if dx != 0.0 or dy != 0.0:
                angle = np.arctan2(dy, dx)
                m = count
                while m > 0 and angles[m - 1] > angle:
                    angles[m] = angles[m - 1]
                    m -= 1
                angles[m] = angle
                count += 1
        if count < 2:
            gaps[i] = 2.0 * np.pi
            continue
        gap = angles[0] + 2.0 * np.pi - angles[count - 1]
        for k in range(1, count):
            gap = max(gap, angles[k] - angles[k - 1])
        gaps[i] = gap
    return gaps
