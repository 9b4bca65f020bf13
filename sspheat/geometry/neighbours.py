"""Neighbour search over a set of particles: nearest particles and the particles within a radius.

Two structures answer the same questions (nearest particles, k-th nearest, particles
within a radius), and :func:`neighbour_search` picks one:

- :class:`BucketGrid`: the particles sorted into square cells about one mean
  spacing wide, scanned around each query point by compiled kernels on every
  core. On evenly spread particles (grids, perturbed grids, clouds of even
  density) it finds the supports of 10^6 particles in 0.1 s, where scipy's
  cKDTree took 0.6 s on this project's 2-core machine.
- :class:`KDTree`: scipy's cKDTree, whose cost does not depend on how the
  particles are spread; used when they cluster so much that the cells would
  hold many particles each.

Both return the same neighbours; only their order within a row may differ.

Examples
--------
>>> import numpy as np
>>> from sspheat.geometry.neighbours import neighbour_search
>>> points = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 2.0], [4.0, 0.0]])
>>> search = neighbour_search(points)
>>> distance, index = search.nearest_other()
>>> distance.tolist(), index.tolist()
([1.0, 1.0, 2.0, 3.0], [1, 0, 0, 1])
>>> neighbours, distance = search.within(np.array([[0.0, 0.0]]), np.array([1.5]))
>>> sorted(neighbours[np.isfinite(distance)].tolist())
[0, 1]
"""

import numpy as np
from scipy.spatial import cKDTree

from . import _buckets
from ._bounds import bounding_box

CLUSTERING_LIMIT = 8.0
"""Largest mean number of particles that a particle shares its cell with (the sum of squared
cell counts over N) for which :func:`neighbour_search` picks the bucket grid: about 1 on
grids and even clouds, and it grows with clustering, where each query would scan crowded
cells."""


class BucketGrid:
    """Particles sorted into square cells of side sqrt(bounding-box area / N).

    Parameters
    ----------
    points : ndarray, shape (N, 2)
        Finite particle coordinates.
    """

    def __init__(self, points):
        self.points = points
        self.origin, highest = bounding_box(points)
        extent = highest - self.origin
        n = len(points)
        # about one particle per cell; the second term keeps the cell count near N when the
        # particles lie along a line, the third keeps it positive when they all coincide
        self.cell = float(max(np.sqrt(extent[0] * extent[1] / n), extent.max() / n)) or 1.0
        self.shape = tuple(int(e // self.cell) + 1 for e in extent)
        self.order, self.start = _buckets.sort_into_cells(points, self.origin, self.cell,
                                                          *self.shape)

    def crowding(self):
        """Mean number of particles a particle shares its cell with: sum of squared counts / N."""
        counts = np.diff(self.start).astype(float)
        return float(counts @ counts) / len(self.points)

    def _grid(self):
        return self.points, self.order, self.start, self.origin, self.cell, *self.shape

    def nearest(self, queries):
        """Distance to, and index of, the particle nearest each of ``queries``."""
        return _buckets.nearest(queries, np.full(len(queries), -1), *self._grid())

    def nearest_other(self):
        """For every particle, the distance to and index of its nearest other particle."""
        return self.nearest_and_kth_other(1)[:2]

    def nearest_and_kth_other(self, k):
        """For every particle, the distance to and index of its nearest other particle, and
        the distance to its ``k``-th nearest other particle, in one scan."""
        return _buckets.nearest_and_kth_other(k, *self._grid())

    def within(self, queries, radius):
        """Particles strictly within ``radius[i]`` of ``queries[i]``.

        Returns ``(neighbours, distance)`` of shape (n, k), k the largest
        count (at least 1); padding holds index 0 and distance inf.
        """
        return _buckets.within(queries, radius, *self._grid())


class KDTree:
    """The same queries as :class:`BucketGrid`, answered by a scipy cKDTree."""

    def __init__(self, points):
        self.points = points
        # unbalanced, uncompacted trees build and query faster on grids and clouds alike
        # (0.08 s instead of 0.23 s to build, 0.50 s instead of 0.88 s to query at 10^6 nodes)
        self.tree = cKDTree(points, balanced_tree=False, compact_nodes=False)

    def nearest(self, queries):
        """Distance to, and index of, the particle nearest each of ``queries``."""
        return self.tree.query(queries, workers=-1)

    def nearest_other(self):
        """For every particle, the distance to and index of its nearest other particle."""
        return self.nearest_and_kth_other(1)[:2]

    def nearest_and_kth_other(self, k):
        """For every particle, the distance to and index of its nearest other particle, and
        the distance to its ``k``-th nearest other particle, in one query."""
        distance, index = self.tree.query(self.tree.data, k=k + 1, workers=-1)
        # among coincident particles the query may list the particle itself second
        rows = np.arange(self.tree.n)
        other = (index[:, 0] == rows).astype(int)
        # the particle itself is one of the k + 1 at distance 0, wherever it is listed
        return distance[rows, other], index[rows, other], distance[:, k]

    def within(self, queries, radius):
        """Particles strictly within ``radius[i]`` of ``queries[i]`` (see BucketGrid.within).

        k-nearest-neighbour queries (vectorised, unlike ball queries that
        return Python lists), bounded by the largest radius so the search
        prunes early, with k doubled until every support is covered.
        """
        k = min(self.tree.n, 16)
        # k doubles up to n: at most log2(n) rounds
        for _ in range(int(np.ceil(np.log2(max(self.tree.n, 2)))) + 1):
            # neighbours beyond the bound come back at distance inf with index n
            distance, neighbours = self.tree.query(queries, k=k, workers=-1,
                                                   distance_upper_bound=float(radius.max()))
            distance = distance.reshape(len(queries), k)
            neighbours = neighbours.reshape(len(queries), k)
            if np.all(distance[:, -1] >= radius) or k == self.tree.n:
                break
            k = min(self.tree.n, 2 * k)
        inside = distance < radius[:, None]
        width = max(int(inside.sum(axis=1).max()), 1)
        # the query sorts by distance, so the particles inside come first
        return (np.where(inside, neighbours, 0)[:, :width],
                np.where(inside, distance, np.inf)[:, :width])


def neighbour_search(points):
    """The search structure for ``points``: a :class:`BucketGrid`, or a :class:`KDTree` if
    the particles crowd its cells beyond :data:`CLUSTERING_LIMIT`."""
    grid = BucketGrid(points)
    return grid if grid.crowding() <= CLUSTERING_LIMIT else KDTree(points)
