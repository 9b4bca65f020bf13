"""CSR operations at 10^7 unknowns: products written into given arrays, and a column
selection in one compiled pass.

scipy's ``A @ x`` returns a new vector each time; in the iterations of a solve at 10^7
unknowns every such vector (80 MB) is above glibc's mmap threshold, so each is fresh pages
from the kernel, faulted in one by one (docs/scale.md measured the cost). These products
write into arrays the caller keeps, with the compiled kernel ``A @ x`` itself calls
(``scipy.sparse._sparsetools.csr_matvec``, which adds ``A x`` to its output): so the results
are scipy's digit for digit (tested), in the precision of the arrays. The kernel is private
to scipy, hence this one module; a loop compiled with numba took 1.6-3 times as long (9.7-15
ms against 4.5-5.6 ms for 5 x 10^6 entries).
"""

import numpy as np
import scipy.sparse as sp
from numba import njit


def product(A, x, out):
    """``out = A @ x`` for a CSR matrix ``A`` (types of ``A``, ``x`` and ``out`` alike);
    returns ``out``.

    >>> import numpy as np, scipy.sparse as sp
    >>> A = sp.csr_array(np.array([[2.0, -1.0], [0.0, 3.0]]))
    >>> product(A, np.array([1.0, 1.0]), np.empty(2)).tolist()
    [1.0, 3.0]
    """
    # imported here, where it is used: a scipy that moved its private kernel breaks the AMG
    # solve with this import's error, not the import of sspheat
    from scipy.sparse._sparsetools import csr_matvec

    out.fill(0)
    csr_matvec(A.shape[0], A.shape[1], A.indptr, A.indices, A.data, x, out)
    return out


def residual(A, x, b, out):
    """``out = b - A @ x`` for a CSR matrix ``A``; returns ``out``.

    >>> import numpy as np, scipy.sparse as sp
    >>> A = sp.csr_array(np.array([[2.0, -1.0], [0.0, 3.0]]))
    >>> residual(A, np.array([1.0, 1.0]), np.array([1.0, 1.0]), np.empty(2)).tolist()
    [0.0, -2.0]
    """
    product(A, x, out)
    return np.subtract(b, out, out=out)


def add_product(A, x, out, work):
    """``out += A @ x`` for a CSR matrix ``A``, the product formed in ``work`` first (as
    ``out += A @ x`` with scipy rounds it); returns ``out``.

    >>> import numpy as np, scipy.sparse as sp
    >>> A = sp.csr_array(np.array([[2.0, -1.0], [0.0, 3.0]]))
    >>> add_product(A, np.array([1.0, 1.0]), np.array([1.0, 1.0]), np.empty(2)).tolist()
    [2.0, 4.0]
    """
    return np.add(out, product(A, x, work), out=out)


def column_selection(A, columns):
    """``A[:, columns]`` for ``columns`` without repeats: the same matrix, of the same class
    (``csr_matrix`` or ``csr_array``), in one pass (profiled on the 10^7-node grid's Laplacian:
    0.70 s, where scipy's ``csr_column_index2`` took 2.07 s).

    >>> import numpy as np, scipy.sparse as sp
    >>> A = sp.csr_array(np.array([[4.0, -1.0, 0.5], [-2.0, 3.0, 0.0]]))
    >>> column_selection(A, np.array([0, 2])).toarray().tolist()
    [[4.0, 0.5], [-2.0, 0.0]]
    """
    kind = sp.csr_matrix if isinstance(A, sp.spmatrix) else sp.csr_array
    A = A.tocsr()
    position = np.full(A.shape[1], -1, dtype=A.indices.dtype)
    position[columns] = np.arange(columns.size, dtype=A.indices.dtype)
    indptr, indices, data = _selected(A.indptr, A.indices, A.data, position)
    return kind((data, indices, indptr), shape=(A.shape[0], columns.size))


@njit(cache=True)
def _selected(indptr, indices, data, position):
    """The CSR arrays of the entries whose column has a ``position`` (>= 0), renumbered to it:
    a count per row, then one copy in storage order."""
    n = indptr.size - 1
    kept_indptr = np.zeros_like(indptr)
    for i in range(n):
        kept_indptr[i + 1] = kept_indptr[i]
        for k in range(indptr[i], indptr[i + 1]):
            kept_indptr[i + 1] += position[indices[k]] >= 0
    kept_indices = np.empty(kept_indptr[n], dtype=indices.dtype)
    kept_data = np.empty(kept_indptr[n], dtype=data.dtype)
    at = 0
    for k in range(indptr[n]):
        if position[indices[k]] >= 0:
            kept_indices[at] = position[indices[k]]
            kept_data[at] = data[k]
            at += 1
    return kept_indptr, kept_indices, kept_data
