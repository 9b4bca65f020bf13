"""Algebraic multigrid: the hierarchies and the single-precision V-cycle that precondition
the BiCGStab of :mod:`sspheat.equations.solvers`.

Both hierarchies are pyamg's methods built level by level here, with pyamg's compiled
kernels for the splitting, aggregation and interpolation: Ruge-Stueben (classical
strength, RS splitting, direct interpolation) for matrices of M-matrix signs, smoothed
aggregation otherwise. Here the strength of connection is one compiled pass that marks
A's strong entries, where pyamg copies the matrix several times (profiled at 10^6 grid
nodes, on this project's machine running slow: its classical strength took 2.8 s of a 5.1 s
setup, half of it in copies; the setup built here took 0.48 s against pyamg's 0.78-1.3 s,
interleaved in one process). The V-cycle is written
over the levels: pyamg's ``solve(maxiter=1)`` computes two more fine residuals per
application than a cycle needs.
"""

import numpy as np
import scipy.sparse as sp
from numba import njit
from scipy.sparse.linalg import LinearOperator

from . import _csr

AMG_MAX_COARSE = 500
"""Unknowns at which coarsening stops (the coarsest level, solved directly by SuperLU, has
at most this many unless the hierarchy reaches its most levels first)."""
AMG_MAX_LEVELS = 10
"""Most levels of a smoothed-aggregation hierarchy (pyamg's default)."""
CLASSICAL_MAX_LEVELS = 30
"""Most levels of a Ruge-Stueben hierarchy (pyamg's default; the 10^7-node grid's has 9)."""
CLASSICAL_THRESHOLD = 0.25
"""Strength threshold of Ruge-Stueben (pyamg's default)."""
AGGREGATION_THRESHOLD = 0.05
"""Strength threshold of the aggregation (see :func:`amg_hierarchy`)."""
JACOBI_WEIGHT = 1.8
"""Weight omega of the Jacobi step that smooths the tentative prolongator, P = (I - omega D^-1 A)
T, D the absolute row sums (pyamg's "local" weighting, whose default omega is 4/3).

pyamg's 4/3 is its ``4/3 / rho(D^-1 A)`` with the spectral radius taken as 1, its value for
a Laplacian's rows (absolute sum twice the diagonal). SSPH's rows have absolute sums of
1.4-3.7 times their diagonal, and rho(D^-1 A) was about 0.77 (40 power iterations, 10^6 disc
nodes), for which the rule would give 1.73. 1.8 is the best of the weights tried on the
disc's scattered nodes, iterations to the discretisation target: at 10^6 nodes 12 with 4/3,
10 with 1.6, 9 with 1.8 and 2.0, 11 with 2.2; at 4 x 10^6 15, 12, 9, 10, 14; at 10^7 10
instead of 21 (BiCGStab 20.5 s instead of 43.5 s). On the other problems' scattered nodes at
10^6 (L-shape, annulus, plate with a hole, insulated pipe, convective plate; RGF; order 4) 92
iterations instead of 128 in all, none more than one more; at 10^5 the two with flux
conditions took more (12 and 17 instead of 11 and 12)."""


def amg_hierarchy(A):
    """The pyamg hierarchy :func:`~sspheat.equations.solvers.solve_linear` preconditions
    ``A`` with, and its kind ("amg-rs" or "amg-sa").

    A matrix of M-matrix signs (the condensed interior system on grids) gets
    Ruge-Stueben with direct interpolation and one forward Gauss-Seidel sweep
    before, one backward after: at 10^6 nodes setup + solve took 2.5 s instead of
    3.0 s with pyamg's defaults (classical interpolation, symmetric sweeps), for one
    more iteration. Any other gets smoothed aggregation with strength threshold
    0.05, the same sweeps, restriction P^T, and the Jacobi prolongation smoother
    weighted by each row's own sum ("local") instead of a spectral-radius estimate,
    with the weight :data:`JACOBI_WEIGHT`. Measured on scattered nodes of the disc (with
    pyamg's weight 4/3 still): setup 0.3-0.5 s of CPU at 10^5 nodes
    instead of 8-11 s with pyamg's nonsymmetric defaults (Arnoldi estimates, candidate
    smoothing); at 10^6, setup and solve to 7e-13 took 17 s of CPU, against 43 s for the
    defaults to 1e-10; 11 iterations to 1e-12 (20 with threshold 0; 35, at three times the
    cost, with 0.1); a transient 589 MB above the matrix's 202 MB instead of 872 MB
    with the restriction smoothed on A^T, for 12 iterations instead of 11. The
    coarsest level is factorised sparse (SuperLU) rather than pseudo-inverted densely.
    """
    A = A.astype(float, copy=False)   # pyamg's kernels take floating-point values only
    if _m_matrix_signs(A):
        return _classical_hierarchy(A), "amg-rs"
    return _aggregation_hierarchy(A), "amg-sa"


def _classical_hierarchy(A):
    """pyamg's ``ruge_stuben_solver(A, interpolation="direct")`` with the options of
    :func:`amg_hierarchy`: the same splittings, and prolongators and coarse matrices to
    round-off (tested), from one compiled pass over each level for its strong connections
    (:func:`_classical_strength`) instead of pyamg's copies of the matrix."""
    from pyamg import amg_core
    from pyamg.multilevel import MultilevelSolver

    level = MultilevelSolver.Level()
    level.A = A
    levels = [level]
    while len(levels) < CLASSICAL_MAX_LEVELS and level.A.shape[0] > AMG_MAX_COARSE:
        fine, n = level.A, level.A.shape[0]
        strong = _classical_strength(fine.indptr, fine.indices, fine.data, CLASSICAL_THRESHOLD)
        # the splitting reads the strong graph without its diagonal, and its transpose; its
        # result depends on the order of the entries, and pyamg's graph is canonical (sorted,
        # duplicates summed), where the coarse matrices R A P are not sorted
        graph = _entries(fine, _off_diagonal(fine.indptr, fine.indices, strong), values=False)
        graph.sum_duplicates()
        transpose = graph.T.tocsr()
        splitting = np.empty(n, dtype=graph.indptr.dtype)
        amg_core.rs_cf_splitting(n, graph.indptr, graph.indices, transpose.indptr,
                                 transpose.indices, np.zeros(n, dtype=graph.indptr.dtype),
                                 splitting)
        del graph, transpose
        coarse = int(splitting.sum())
        if coarse in (0, n):
            break
        connections = _strong_connections(fine, strong)
        del strong
        indptr = np.empty_like(fine.indptr)
        amg_core.rs_direct_interpolation_pass1(n, connections.indptr, connections.indices,
                                               splitting, indptr)
        indices = np.empty(int(indptr[-1]), dtype=indptr.dtype)
        data = np.empty(int(indptr[-1]), dtype=fine.dtype)
        amg_core.rs_direct_interpolation_pass2(n, fine.indptr, fine.indices, fine.data,
                                               connections.indptr, connections.indices,
                                               connections.data, splitting, indptr, indices,
                                               data)
        del connections
        level = _coarsen(level, sp.csr_array((data, indices, indptr), shape=(n, coarse)))
        levels.append(level)
    return _multilevel(levels)


def _aggregation_hierarchy(A):
    """pyamg's smoothed aggregation with the options of :func:`amg_hierarchy`, built level
    by level here to hold fewer copies of the matrix at once.

    pyamg's strength of connection and Jacobi step copy the matrix several times (a
    transient 589 MB on top of a 202 MB matrix at 10^6 disc nodes, 5.8 GB at 10^7, where the
    whole solve may have 10 GB); here the aggregation gets only the pattern of the strong
    connections (:func:`_symmetric_strength`) and the scaled matrix shares A's index arrays,
    for a transient of 297 MB. The fine level's prolongator is pyamg's; coarser aggregates
    may differ a little (the aggregation's second pass takes the first aggregated neighbour
    in storage order, and pyamg's coarse matrices are stored in another order); the level
    sizes and iterations were the same at 10^5 and 10^6 disc nodes.
    """
    from pyamg.aggregation.aggregate import standard_aggregation
    from pyamg.aggregation.tentative import fit_candidates
    from pyamg.multilevel import MultilevelSolver

    level = MultilevelSolver.Level()
    level.A, candidates = A, np.ones((A.shape[0], 1))
    levels = [level]
    while len(levels) < AMG_MAX_LEVELS and level.A.shape[0] > AMG_MAX_COARSE:
        fine = level.A
        strong = _symmetric_strength(fine.indptr, fine.indices, fine.data,
                                     AGGREGATION_THRESHOLD)
        aggregates = standard_aggregation(_entries(fine, strong, values=False))[0]
        del strong
        tentative, candidates = fit_candidates(aggregates, candidates)
        tentative = sp.csr_array(tentative)
        # Jacobi with each row weighted by its own absolute sum ("local"), no eigenvalue
        # estimate: P = T - omega D^-1 A T, D the absolute row sums
        counts = np.diff(fine.indptr)
        absolute = sp.csr_array((np.abs(fine.data), fine.indices, fine.indptr), shape=fine.shape)
        row_sums = absolute @ np.ones(fine.shape[0])
        del absolute
        weights = np.divide(JACOBI_WEIGHT, row_sums, out=np.zeros_like(row_sums),
                            where=row_sums != 0)
        scaled = np.repeat(weights, counts)
        scaled *= fine.data
        prolongator = sp.csr_array(tentative - sp.csr_array((scaled, fine.indices, fine.indptr),
                                                            shape=fine.shape) @ tentative)
        del scaled, tentative
        level = _coarsen(level, prolongator)
        levels.append(level)
    return _multilevel(levels)


def _coarsen(level, P):
    """Give ``level`` (a pyamg ``MultilevelSolver.Level``) the prolongator P and the
    restriction R = P^T; return the level below it, whose matrix is R A P."""
    from pyamg.multilevel import MultilevelSolver

    level.P, level.R = P, P.T.tocsr()
    coarser = MultilevelSolver.Level()
    coarser.A = sp.csr_array(level.R @ level.A @ P)
    return coarser


def _strong_connections(A, strong):
    """A's entries where ``strong`` (one per stored entry) is true, canonical (sorted, no
    duplicates), which is what direct interpolation reads, diagonal included: A itself if
    every entry is strong and A is canonical (the finest level on grids, whose copy was 9e6
    entries, 108 MB of fresh memory, at 10^6 nodes), else a copy of those entries. A's
    ``has_canonical_format`` is trusted, as scipy trusts it (nothing here sets it)."""
    if strong.all() and A.has_canonical_format:
        return A
    connections = _entries(A, strong)
    connections.sum_duplicates()
    return connections


_SWEEPS = dict(presmoother=("gauss_seidel", {"sweep": "forward"}),
               postsmoother=("gauss_seidel", {"sweep": "backward"}))
"""The smoothing of every AMG hierarchy: a forward Gauss-Seidel sweep before the coarse
correction, a backward one after."""


def _multilevel(levels):
    """A pyamg MultilevelSolver of ``levels`` with the :data:`_SWEEPS` and a SuperLU
    coarsest level."""
    from pyamg.multilevel import MultilevelSolver
    from pyamg.relaxation.smoothing import change_smoothers

    hierarchy = MultilevelSolver(levels, coarse_solver="splu")
    change_smoothers(hierarchy, _SWEEPS["presmoother"], _SWEEPS["postsmoother"])
    return hierarchy


def _entries(A, where, values=True):
    """The CSR matrix of A's entries where the boolean array ``where`` (one per stored
    entry) is true: with A's values, or as a boolean pattern.

    >>> A = sp.csr_array(np.array([[4.0, -1.0], [-2.0, 3.0]]))
    >>> _entries(A, np.array([True, False, True, True])).toarray().tolist()
    [[4.0, 0.0], [-2.0, 3.0]]
    """
    indptr = _kept_indptr(A.indptr, where)
    data = A.data[where] if values else np.ones(int(indptr[-1]), dtype=bool)
    return sp.csr_array((data, A.indices[where], indptr), shape=A.shape)


@njit(cache=True)
def _kept_indptr(indptr, where):
    kept = np.zeros_like(indptr)
    for i in range(indptr.size - 1):
        kept[i + 1] = kept[i]
        for k in range(indptr[i], indptr[i + 1]):
            kept[i + 1] += where[k]
    return kept


@njit(cache=True)
def _classical_strength(indptr, indices, data, theta):
    """Which entries pyamg's classical strength of connection ("abs") keeps: a nonzero
    diagonal, and the a_ij with |a_ij| >= theta max_(k != i) |a_ik|.

    >>> A = sp.csr_array(np.array([[4.0, -1.0, -0.1], [-1.0, 4.0, 0.0], [0.0, -0.1, 4.0]]))
    >>> _classical_strength(A.indptr, A.indices, A.data, 0.25).tolist()
    [True, True, False, True, True, True, True]
    """
    strong = np.zeros(indices.size, dtype=np.bool_)
    for i in range(indptr.size - 1):
        largest = 2.2250738585072014e-308   # the smallest normal double, as in pyamg
        for k in range(indptr[i], indptr[i + 1]):
            if indices[k] != i:
                largest = max(largest, abs(data[k]))
        for k in range(indptr[i], indptr[i + 1]):
            if indices[k] == i:
                strong[k] = data[k] != 0
            else:
                strong[k] = abs(data[k]) >= theta * largest
    return strong


@njit(cache=True)
def _symmetric_strength(indptr, indices, data, theta):
    """Which entries pyamg's symmetric strength of connection keeps: the diagonal, and the
    a_ij with a_ij^2 >= theta^2 |a_ii| |a_jj| (diagonal duplicates summed, as pyamg does).

    >>> A = sp.csr_array(np.array([[4.0, -1.0, -0.01], [-1.0, 4.0, 0.0], [-0.01, 0.0, 4.0]]))
    >>> _symmetric_strength(A.indptr, A.indices, A.data, 0.05).tolist()
    [True, True, False, True, True, False, True]
    """
    n = indptr.size - 1
    magnitude = np.zeros(n)
    for i in range(n):
        for k in range(indptr[i], indptr[i + 1]):
            if indices[k] == i:
                magnitude[i] += data[k]
    magnitude = np.abs(magnitude)
    strong = np.zeros(indices.size, dtype=np.bool_)
    for i in range(n):
        for k in range(indptr[i], indptr[i + 1]):
            j = indices[k]
            strong[k] = i == j or data[k] * data[k] >= theta * theta * magnitude[i] * magnitude[j]
    return strong


@njit(cache=True)
def _off_diagonal(indptr, indices, where):
    """``where`` without the diagonal entries."""
    kept = where.copy()
    for i in range(indptr.size - 1):
        for k in range(indptr[i], indptr[i + 1]):
            if indices[k] == i:
                kept[k] = False
    return kept


def single_precision_cycle(hierarchy):
    """One V-cycle of ``hierarchy`` in single precision, from zero, as a preconditioner of
    double-precision vectors (a ``scipy.sparse.linalg.LinearOperator``, whose ``apply(v,
    out)`` writes the result into ``out``).

    The cycle moves half the bytes, and the Krylov iteration around it, in double
    precision, still reaches residuals of 1e-14 (a preconditioner is only ever an
    approximate inverse: a cycle removes about nine tenths of the error). Measured side
    by side, medians of 3: 4.1 s instead of 5.4 s on the 10^6-node grid, 11.8 s instead of
    14.5 s on 10^6 scattered disc nodes, with the same iterations and residuals. It gives
    the values of pyamg's ``solve(maxiter=1)`` (tested) without the two fine residuals more
    that this computes per application: one cycle on the 10^6-node grid took 58 ms instead
    of 74 ms (medians of 15, interleaved). Its products run on one core (compiled products
    on both cores made the whole BiCGStab solve slower: 1.27 s against 0.89-0.95 s), into
    vectors of each level allocated once (:mod:`._csr`); so one operator must not
    be applied by two threads at once.
    """
    return _SinglePrecisionCycle(hierarchy)


class _SinglePrecisionCycle(LinearOperator):
    """The operator of :func:`single_precision_cycle`."""

    def __init__(self, hierarchy):
        from pyamg.multilevel import coarse_grid_solver

        self._matrices = [_in_single_precision(level.A) for level in hierarchy.levels]
        self._prolongators = [_in_single_precision(level.P) for level in hierarchy.levels[:-1]]
        self._restrictions = [_in_single_precision(level.R) for level in hierarchy.levels[:-1]]
        self._coarsest = coarse_grid_solver("splu")
        # every level's right-hand side; every level's but the coarsest's smoothed iterate
        # and residual
        sizes = [A.shape[0] for A in self._matrices]
        self._right_hand_sides = [np.empty(n, dtype=np.float32) for n in sizes]
        self._iterates = [np.empty(n, dtype=np.float32) for n in sizes[:-1]]
        self._residuals = [np.empty(n, dtype=np.float32) for n in sizes[:-1]]
        super().__init__(dtype=np.float64, shape=(sizes[0], sizes[0]))

    def _matvec(self, v):
        return self.apply(np.ravel(v), np.empty(self.shape[0]))

    def apply(self, v, out):
        """``out`` = the cycle applied to ``v`` (float64 vectors); returns ``out``."""
        from pyamg import amg_core

        matrices = self._matrices
        # the cycle is linear: scaled near 1, any vector a double holds fits float32's range
        # (1e-38..3e38); the product is rounded once, to float32, as (scale * v).astype would
        scale = _unit_scale(v)
        b = np.multiply(v, scale, out=self._right_hand_sides[0], casting="same_kind")
        # a loop over the levels: a nested function that called itself held itself in its
        # closure cell, a reference cycle that kept each solve's hierarchy alive until
        # Python's cyclic collector ran (measured in docs/scale.md)
        for depth in range(len(matrices) - 1):
            A, x = matrices[depth], self._iterates[depth]
            x.fill(0)
            amg_core.gauss_seidel(A.indptr, A.indices, A.data, x, b, 0, b.size, 1)
            r = _csr.residual(A, x, b, self._residuals[depth])
            b = _csr.product(self._restrictions[depth], r, self._right_hand_sides[depth + 1])
        # as pyamg: a coarse correction is stored in single precision; a hierarchy of one
        # level returns SuperLU's solution as it comes
        x = self._coarsest(matrices[-1], b)
        if len(matrices) > 1:
            x = np.asarray(x, dtype=np.float32)
        for depth in reversed(range(len(matrices) - 1)):
            A, b = matrices[depth], self._right_hand_sides[depth]
            # the residual's vector is free again: it takes the prolonged correction
            x = _csr.add_product(self._prolongators[depth], x, self._iterates[depth],
                                 self._residuals[depth])
            amg_core.gauss_seidel(A.indptr, A.indices, A.data, x, b, b.size - 1, -1, -1)
        return np.divide(x, scale, out=out, dtype=np.float64)


def _unit_scale(v):
    """A power of two s with the largest ``|s v|`` in [0.5, 1) (1 if v is zero or not
    finite; at most 2^1023, which leaves subnormal v below 0.5 but normal): multiplying by
    it is exact, so a linear solve of ``s v`` is that of ``v``, digit for digit, unless
    ``v`` is beyond the range of the arithmetic.

    >>> _unit_scale(np.array([3e300, -1.0])) * 3e300 < 1, _unit_scale(np.zeros(2))
    (True, 1.0)
    >>> bool(np.isfinite(_unit_scale(np.array([1e-315]))))
    True
    """
    # the largest |v| from the extremes: np.abs(v) would be a new vector (0.9 s in the 19
    # calls of a 10^7-node solve)
    largest = float(max(v.max(), -v.min())) if v.size else 0.0
    if not 0 < largest < np.inf:
        return 1.0
    return float(np.ldexp(1.0, min(-int(np.frexp(largest)[1]), 1023)))


def _in_single_precision(matrix):
    """A CSR copy of ``matrix`` with float32 values, sharing its index arrays where it is
    CSR already."""
    matrix = sp.csr_array(matrix)
    return sp.csr_array((matrix.data.astype(np.float32), matrix.indices, matrix.indptr),
                        shape=matrix.shape)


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
