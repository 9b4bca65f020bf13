"""Right-preconditioned BiCGStab on vectors allocated once per call.

The iteration is pyamg's ``pyamg.krylov.bicgstab`` (Saad, Iterative Methods for Sparse
Linear Systems, 2nd ed., algorithm 7.7, with ``x`` updated through the preconditioned
directions), operation for operation, so that its iterates and residual norms are pyamg's
digit for digit (tested), on systems of more than one unknown (pyamg divides on a 1 x 1
system; :func:`~sspheat.equations.solvers.solve_checked` solves systems that small
directly). pyamg allocates about fifteen new vectors per iteration; at 10^7 unknowns each
is 80 MB of fresh pages (docs/scale.md). Here the ten vectors of the recurrence are
allocated once, and every update writes into them.
"""

import numpy as np

from . import _csr


def bicgstab(A, b, x0, rtol, maxiter, preconditioner):
    """Solve ``A x = b`` from ``x0`` (zero if None) until ``||r|| < rtol ||b||`` or
    ``maxiter`` iterations; return the iterate and the residual norms, the initial one
    first.

    ``A`` is a CSR matrix; ``preconditioner.apply(v, out)`` writes an approximation of
    ``A^-1 v`` into ``out`` (:func:`~sspheat.equations.multigrid.single_precision_cycle`).
    A breakdown (a zero denominator) gives non-finite values, for the caller to check.

    Examples
    --------
    >>> import scipy.sparse as sp
    >>> from types import SimpleNamespace
    >>> jacobi = SimpleNamespace(apply=lambda v, out: np.divide(v, 4.0, out=out))
    >>> A = sp.csr_array(sp.diags([[-1.0] * 9, [4.0] * 10, [-1.0] * 9], [-1, 0, 1]))
    >>> x, norms = bicgstab(A, np.ones(10), None, 1e-12, 50, jacobi)
    >>> bool(np.linalg.norm(A @ x - 1) < 1e-11), norms[-1] < 1e-12 * norms[0]
    (True, True)
    """
    n = b.size
    x = np.zeros(n) if x0 is None else np.array(x0, dtype=np.float64)
    r = _csr.residual(A, x, b, np.empty(n))
    norms = [_norm(r)]
    norm_b = _norm(b) or 1.0   # a zero b: the tolerance is absolute, as in pyamg
    if norms[0] < rtol * norm_b:
        return x, norms
    r_star, p = r.copy(), r.copy()
    Mp, AMp, s, Ms, AMs, scaled = (np.empty(n) for _ in range(6))
    rho = np.inner(r_star, r)
    for _ in range(maxiter):
        preconditioner.apply(p, Mp)
        _csr.product(A, Mp, AMp)
        alpha = rho / np.inner(r_star, AMp)
        np.subtract(r, np.multiply(AMp, alpha, out=s), out=s)           # s = r - alpha A M p
        preconditioner.apply(s, Ms)
        _csr.product(A, Ms, AMs)
        omega = np.inner(AMs, s) / np.inner(AMs, AMs)
        x += np.multiply(Mp, alpha, out=scaled)                         # x + alpha M p
        x += np.multiply(Ms, omega, out=scaled)                         #   + omega M s
        np.subtract(s, np.multiply(AMs, omega, out=scaled), out=r)      # r = s - omega A M s
        rho_next = np.inner(r_star, r)
        beta = (rho_next / rho) * (alpha / omega)
        rho = rho_next
        p -= np.multiply(AMp, omega, out=scaled)                        # p = r + beta (p -
        p *= beta                                                       #     omega A M p)
        p += r
        norms.append(_norm(r))
        if norms[-1] < rtol * norm_b:
            break
    return x, norms


def _norm(v):
    """The 2-norm as pyamg computes it (``sqrt(v . v)``, for the same digits)."""
    return float(np.sqrt(np.inner(v, v)))
