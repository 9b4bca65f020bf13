"""Sparse assembly of SSPH operators from their per-batch entries."""

import numpy as np
import scipy.sparse as sp


def _csr_matrices(rows, counts, cols, vals, shape, names):
    """CSR operators from rows, their entry counts, columns and values, batch after batch.

    Each row's entries are contiguous, and every row occurs once, so ordering the
    rows is enough: no COO sort or duplicate summation.
    """
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    order = np.argsort(rows, kind="stable")
    if not np.array_equal(order, np.arange(order.size)):   # grown rows came later
        new_starts = np.cumsum(counts[order]) - counts[order]
        entry = np.repeat(starts[order] - new_starts, counts[order]) + np.arange(cols.size)
        cols, vals = cols[entry], vals[entry]
    # indptr and indices of one type, or scipy copies both
    index_type = cols.dtype if cols.size < np.iinfo(np.int32).max else np.int64
    cols = cols.astype(index_type, copy=False)
    indptr = np.zeros(shape[0] + 1, dtype=index_type)
    indptr[rows[order] + 1] = counts[order]
    indptr = np.cumsum(indptr, dtype=index_type)
    # each matrix owns its index arrays: scipy sorts them in place (abs(), max()), which
    # would scramble every other operator sharing them
    return {name: sp.csr_matrix((np.ascontiguousarray(vals[:, r]), cols if r == 0 else cols.copy(),
                                 indptr if r == 0 else indptr.copy()), shape=shape)
            for r, name in enumerate(names)}
