"""Compiled (numba) kernel of :mod:`sspheat.geometry.cells`: Voronoi cells in squares.

The Voronoi cell of node i is the intersection of the half-planes nearer to it than to each
other node. Within the square of half-width b about the node, only nodes nearer than
``2 sqrt(2) b`` can cut it (a bisector lies half the distance away, and no point of the
square is farther than ``sqrt(2) b``), so clipping the square by their bisectors gives the
cell's part in the square exactly. A node's cell is independent of the others': the kernel
handles nodes ``first..last - 1``, on every core in blocks for large batches
(:func:`sspheat._parallel.in_blocks`).
"""

import numpy as np
from numba import njit, prange

from .._parallel import in_blocks

BLOCK = 1024
"""Nodes per parallel task."""


def clipped_squares(points, centres, half, bounds, neighbours, distance, vmax):
    """The parts of the Voronoi cells of ``centres`` in the squares about them, within
    ``bounds``.

    Parameters
    ----------
    points : (N, 2) every node
    centres : (n, 2) the nodes whose cells are wanted
    half : (n,) half-width of each square
    bounds : (4,) xmin, ymin, xmax, ymax of a rectangle that holds the centres: each square
        is cut to it
    neighbours, distance : (n, k) the nodes within ``2 sqrt(2) half`` of each centre and
        their distances; padding at distance inf; the centre itself, at distance 0, is skipped
    vmax : int, most vertices a cell may have

    Returns
    -------
    vertices : (n, vmax, 2), counterclockwise, the first ``counts[i]`` of row i
    counts : (n,) int, -1 where a cell would have more than ``vmax`` vertices
    """
    n = len(centres)
    vertices = np.zeros((n, vmax, 2))
    counts = np.zeros(n, dtype=np.int64)
    in_blocks(_clip_range, _clip_blocks, n, points, centres, half, np.asarray(bounds, float),
              neighbours, distance, vertices, counts)
    return vertices, counts


@njit(cache=True, parallel=True)
def _clip_blocks(n, *args):
    for block in prange((n + BLOCK - 1) // BLOCK):
        _clip_range(block * BLOCK, min(n, (block + 1) * BLOCK), *args)


@njit(cache=True)
def _clip_range(first, last, points, centres, half, bounds, neighbours, distance, vertices,
                counts):
    vmax = vertices.shape[1]
    polygon = np.empty((vmax + 1, 2))
    clipped = np.empty((vmax + 1, 2))
    for i in range(first, last):
        # the square cut to the bounds, counterclockwise, relative to the centre
        x0 = max(-half[i], bounds[0] - centres[i, 0])
        y0 = max(-half[i], bounds[1] - centres[i, 1])
        x1 = min(half[i], bounds[2] - centres[i, 0])
        y1 = min(half[i], bounds[3] - centres[i, 1])
        polygon[0, 0], polygon[0, 1] = x0, y0
        polygon[1, 0], polygon[1, 1] = x1, y0
        polygon[2, 0], polygon[2, 1] = x1, y1
        polygon[3, 0], polygon[3, 1] = x0, y1
        m = 4
        for t in range(neighbours.shape[1]):
            if not 0.0 < distance[i, t] < np.inf:
                continue   # padding, or the centre itself
            j = neighbours[i, t]
            dx = points[j, 0] - centres[i, 0]
            dy = points[j, 1] - centres[i, 1]
            m = _clip(polygon, clipped, m, dx, dy, 0.5 * (dx * dx + dy * dy), vmax)
            if m < 0:
                break
            polygon, clipped = clipped, polygon
        counts[i] = m
        for a in range(max(m, 0)):
            vertices[i, a, 0] = polygon[a, 0] + centres[i, 0]
            vertices[i, a, 1] = polygon[a, 1] + centres[i, 1]


@njit(cache=True)
def _clip(polygon, clipped, m, dx, dy, bound, vmax):
    """Clip the m-gon ``polygon`` to the half-plane v . (dx, dy) <= bound, into ``clipped``:
    its vertex count, or -1 if it would exceed ``vmax``."""
    kept = 0
    for a in range(m):
        c = (a + 1) % m
        sa = polygon[a, 0] * dx + polygon[a, 1] * dy - bound
        sc = polygon[c, 0] * dx + polygon[c, 1] * dy - bound
        if sa <= 0.0:
            if kept == vmax:
                return -1
            clipped[kept, 0], clipped[kept, 1] = polygon[a, 0], polygon[a, 1]
            kept += 1
        if (sa < 0.0 < sc) or (sc < 0.0 < sa):
            if kept == vmax:
                return -1
            f = sa / (sa - sc)
            clipped[kept, 0] = polygon[a, 0] + f * (polygon[c, 0] - polygon[a, 0])
            clipped[kept, 1] = polygon[a, 1] + f * (polygon[c, 1] - polygon[a, 1])
            kept += 1
    return kept
