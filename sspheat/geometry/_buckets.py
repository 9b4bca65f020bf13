"""Compiled (numba) kernels of the bucket grid of :mod:`sspheat.geometry.neighbours`.

Particles are sorted by square cell of side ``cell``: the particles of cell
``b = cy * ncx + cx`` are ``order[start[b]:start[b + 1]]``. Queries scan the
cells that a disc, or a growing ring, can reach. Each query point is
independent: a kernel handles the queries ``first..last - 1``, and runs on
every core in blocks for large batches, on one core for small ones
(:func:`sspheat._parallel.in_blocks`).
"""

import math

import numpy as np
from numba import njit, prange

from .._parallel import in_blocks

BLOCK = 4096
"""Query points per parallel task."""

_MARGIN = 1e-9
"""Cells of slack on each side of a scanned range, so that round-off in binning cannot hide a
particle that lies within the radius."""


@njit(cache=True)
def _cell_of(v, origin, cell, n):
    """Index of the cell holding coordinate v along one axis, clamped to 0..n-1."""
    c = math.floor(min(max((v - origin) / cell, -1.0), float(n)))
    return min(max(c, 0), n - 1)


@njit(cache=True)
def sort_into_cells(points, origin, cell, ncx, ncy):
    """Counting sort of the particles by cell: returns ``order`` and ``start``."""
    n = points.shape[0]
    ids = np.empty(n, dtype=np.int64)
    start = np.zeros(ncx * ncy + 1, dtype=np.int64)
    for i in range(n):
        ids[i] = (_cell_of(points[i, 1], origin[1], cell, ncy) * ncx
                  + _cell_of(points[i, 0], origin[0], cell, ncx))
        start[ids[i] + 1] += 1
    for b in range(ncx * ncy):
        start[b + 1] += start[b]
    fill = start[:-1].copy()
    order = np.empty(n, dtype=np.int64)
    for i in range(n):
        order[fill[ids[i]]] = i
        fill[ids[i]] += 1
    return order, start


@njit(cache=True)
def _cell_range(v, r, origin, cell, n):
    """First and last cell along one axis that the interval [v - r, v + r] touches."""
    lo = math.floor(min(max((v - r - origin) / cell - _MARGIN, -1.0), float(n)))
    hi = math.floor(min(max((v + r - origin) / cell + _MARGIN, -1.0), float(n)))
    return max(lo, 0), min(hi, n - 1)


def within(queries, radius, points, order, start, origin, cell, ncx, ncy):
    """Particles strictly within ``radius[i]`` of ``queries[i]``.

    Returns ``neighbours`` and ``distance``, both of shape (n, k) with k the
    largest count (at least 1), padded with index 0 and distance inf.
    """
    n = len(queries)
    grid = (queries, radius, points, order, start, origin, cell, ncx, ncy)
    counts = np.empty(n, dtype=np.int64)
    # count, then fill arrays of the width the count gives
    in_blocks(_discs, _discs_in_blocks, n, *grid, counts, np.zeros((n, 0), dtype=np.int64),
               np.zeros((n, 0)))
    width = max(1, int(counts.max()))
    neighbours = np.zeros((n, width), dtype=np.int64)
    distance = np.full((n, width), np.inf)
    in_blocks(_discs, _discs_in_blocks, n, *grid, counts, neighbours, distance)
    return neighbours, distance


@njit(cache=True)
def _discs(first, last, queries, radius, points, order, start, origin, cell, ncx, ncy, counts,
           neighbours, distance):
    """Count the particles in the discs of queries first..last-1 into ``counts``, and list
    them in ``neighbours`` and ``distance`` if these have columns."""
    fill = neighbours.shape[1] > 0
    for i in range(first, last):
        x, y, r = queries[i, 0], queries[i, 1], radius[i]
        cx0, cx1 = _cell_range(x, r, origin[0], cell, ncx)
        cy0, cy1 = _cell_range(y, r, origin[1], cell, ncy)
        found = 0
        for cy in range(cy0, cy1 + 1):
            for b in range(cy * ncx + cx0, cy * ncx + cx1 + 1):
                for s in range(start[b], start[b + 1]):
                    j = order[s]
                    d2 = (points[j, 0] - x) ** 2 + (points[j, 1] - y) ** 2
                    if d2 < r * r:
                        if fill:
                            neighbours[i, found] = j
                            distance[i, found] = math.sqrt(d2)
                        found += 1
        counts[i] = found


@njit(cache=True, parallel=True)
def _discs_in_blocks(n, *args):
    for block in prange((n + BLOCK - 1) // BLOCK):
        _discs(block * BLOCK, min(n, (block + 1) * BLOCK), *args)


def nearest(queries, skip, points, order, start, origin, cell, ncx, ncy):
    """Nearest particle to each query point, leaving out particle ``skip[i]`` (-1: none).

    Returns the distances and the indices.
    """
    return _scan_rings(1, queries, skip, points, order, start, origin, cell, ncx, ncy)[:2]


def nearest_and_kth_other(k, points, order, start, origin, cell, ncx, ncy):
    """For every particle, the distance to and index of its nearest other particle, and the
    distance to its k-th nearest (k >= 1, at most the number of other particles): one scan."""
    return _scan_rings(k, points, np.arange(len(points)), points, order, start, origin, cell,
                       ncx, ncy)


def _scan_rings(k, queries, skip, points, order, start, origin, cell, ncx, ncy):
    """Distance to and index of each query's nearest particle, and distance to its k-th
    nearest, leaving out ``skip[i]``."""
    n = len(queries)
    closest, kth = np.full(n, np.inf), np.full(n, np.inf)
    index = np.full(n, -1, dtype=np.int64)
    in_blocks(_rings, _rings_in_blocks, n, k, queries, skip, points, order, start, origin,
              cell, ncx, ncy, closest, index, kth)
    return closest, index, kth


@njit(cache=True)
def _rings(first, last, k, queries, skip, points, order, start, origin, cell, ncx, ncy,
           closest, index, kth):
    """The distances to and indices of the nearest particles of queries first..last-1 into
    ``closest`` and ``index``, the distances to their k-th nearest into ``kth``.

    Scans rings of cells outwards from the query's cell, keeping the k best so far in
    ascending order by insertion (ties: the first found); once the k-th best distance is
    below ``ring * cell``, no particle in an unscanned ring can be closer. The k best live
    in one buffer per call, not one row per query (an (n, k) array was 640 MB at 10^7 nodes).
    """
    best = np.empty(k)
    which = np.empty(k, dtype=np.int64)
    last_ring = max(ncx, ncy)
    for i in range(first, last):
        best[:] = np.inf
        which[:] = -1
        x, y = queries[i, 0], queries[i, 1]
        cx = _cell_of(x, origin[0], cell, ncx)
        cy = _cell_of(y, origin[1], cell, ncy)
        for ring in range(last_ring + 1):
            for ry in range(cy - ring, cy + ring + 1):
                if ry < 0 or ry >= ncy:
                    continue
                # on the ring's top and bottom rows every cell, elsewhere its two ends
                step = 1 if ring == 0 or ry == cy - ring or ry == cy + ring else 2 * ring
                for rx in range(cx - ring, cx + ring + 1, step):
                    if rx < 0 or rx >= ncx:
                        continue
                    b = ry * ncx + rx
                    for s in range(start[b], start[b + 1]):
                        j = order[s]
                        if j == skip[i]:
                            continue
                        d = math.sqrt((points[j, 0] - x) ** 2 + (points[j, 1] - y) ** 2)
                        if d < best[k - 1]:
                            m = k - 1
                            while m > 0 and best[m - 1] > d:
                                best[m], which[m] = best[m - 1], which[m - 1]
                                m -= 1
                            best[m], which[m] = d, j
            if best[k - 1] < ring * cell:
                break
        closest[i], index[i], kth[i] = best[0], which[0], best[k - 1]


@njit(cache=True, parallel=True)
def _rings_in_blocks(n, *args):
    for block in prange((n + BLOCK - 1) // BLOCK):
        _rings(block * BLOCK, min(n, (block + 1) * BLOCK), *args)
