"""Sparse linear solvers for the collocation system.

``"direct"`` is SuperLU through :func:`scipy.sparse.linalg.spsolve`;
``"amg"`` is BiCGStab (the SSPH collocation matrix is not symmetric, so CG
does not apply) preconditioned by a pyamg hierarchy: Ruge-Stueben when the
matrix has a positive diagonal and no positive off-diagonal entry (the
condensed interior system on grids: 4 iterations to 1e-10 at 250,000 nodes),
smoothed aggregation for non-symmetric matrices otherwise (Ruge-Stueben
diverged on the full system with SSPH boundary rows in our trials);
``"auto"`` picks the direct solver up to ``AUTO_DIRECT_LIMIT`` unknowns and
AMG above.
"""

from dataclasses import dataclass

import numpy as np
import scipy.sparse.linalg as spla

from ._validation import one_of, positive_number

SOLVERS = ("direct", "amg", "auto")
AUTO_DIRECT_LIMIT = 20_000
"""Unknowns above which ``solver="auto"`` uses AMG: measured crossover on grids, where
SuperLU took 0.09 s and AMG 0.07 s at 20,000 nodes, 0.73 s and 0.29 s at 100,000."""


@dataclass(frozen=True)
class SolveInfo:
    """How a linear system was solved.

    ``solver`` is "direct", "amg-rs" (Ruge-Stueben) or "amg-sa" (smoothed
    aggregation); ``iterations`` the BiCGStab iterations; ``residual`` the
    final relative residual.
    """

    solver: str
    iterations: int
    residual: float


def solve_linear(A, rhs, solver="auto", rtol=1e-10, maxiter=200):
    """Solve ``A x = rhs``; return ``(x, SolveInfo)``.

    Parameters
    ----------
    A : sparse matrix, shape (n, n)
    rhs : ndarray, shape (n,)
    solver : {"direct", "amg", "auto"}
    rtol : float
        Relative residual the AMG solver must reach; it raises if it does not.
    maxiter : int
        Largest number of AMG-preconditioned BiCGStab iterations.
    """
    one_of(solver, SOLVERS, "solver")
    rtol = positive_number(rtol, "rtol")
    if solver == "auto":
        solver = "direct" if A.shape[0] <= AUTO_DIRECT_LIMIT else "amg"
    A = A.tocsr()
    norm_rhs = np.linalg.norm(rhs) or 1.0
    if solver == "direct":
        x = spla.spsolve(A.tocsc(), rhs)
        residual = np.linalg.norm(A @ x - rhs) / norm_rhs
        if not np.all(np.isfinite(x)):
            raise np.linalg.LinAlgError("the collocation matrix is singular: the direct solve "
                                        "returned non-finite values")
        return x, SolveInfo("direct", 0, float(residual))
    import pyamg  # imported here: only large systems need it

    residuals = []
    if _m_matrix_signs(A):
        # direct interpolation, and one forward Gauss-Seidel sweep before and one backward
        # after: at 10^6 nodes setup + solve took 2.5 s instead of 3.0 s with pyamg's
        # defaults (classical interpolation, symmetric sweeps), for one more iteration
        kind, hierarchy = "amg-rs", pyamg.ruge_stuben_solver(
            A, max_coarse=500, interpolation="direct",
            presmoother=("gauss_seidel", {"sweep": "forward"}),
            postsmoother=("gauss_seidel", {"sweep": "backward"}))
    else:
        kind, hierarchy = "amg-sa", pyamg.smoothed_aggregation_solver(
            A, symmetry="nonsymmetric", max_coarse=500)
    with np.errstate(all="ignore"):   # a breakdown shows as a residual check failure below
        x = hierarchy.solve(rhs, tol=rtol, maxiter=maxiter, accel="bicgstab",
                            residuals=residuals)
    residual = np.linalg.norm(A @ x - rhs) / norm_rhs
    if not residual <= 10 * rtol:
        raise RuntimeError(f"AMG-preconditioned BiCGStab reached a relative residual of "
                           f"{residual:.3g} after {len(residuals) - 1} iterations, short of "
                           f"rtol={rtol:g}; use solver='direct' or raise maxiter")
    return x, SolveInfo(kind, len(residuals) - 1, float(residual))


def _m_matrix_signs(A):
    """True if A has a positive diagonal and no positive off-diagonal entry.

    With every diagonal entry positive (and stored once, as in canonical CSR),
    the off-diagonal entries are all non-positive exactly when A has n positive
    entries: a count, where comparing row and column indices would build
    nnz-sized temporaries (0.07-0.25 s instead of 0.02 s at 10^6 rows).
    """
    if not A.has_canonical_format:
        A = A.copy()
        A.sum_duplicates()
    return bool(np.all(A.diagonal() > 0) and np.count_nonzero(A.data > 0) == A.shape[0])
