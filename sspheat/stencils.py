"""Stencil selection: which particles lie in the support of each evaluation point.

A stencil is the set of particles strictly inside a disc of a given radius
around the point. Particles within a relative ``EDGE_TOLERANCE`` of the disc's
edge count as on it, where every kernel is zero, so that round-off in the
coordinates cannot decide whether a node at exactly the cutoff distance (such
as the second neighbour along y on the paper's grids at d = 2) gets a weight.
"""

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

EDGE_TOLERANCE = 1e-10


@dataclass(frozen=True)
class Stencils:
    """Neighbours of a batch of points, padded to a common width.

    Attributes
    ----------
    neighbours : ndarray of int, shape (n, k)
        Particle indices; padding entries hold 0 and are flagged by ``inside``.
    offsets : ndarray, shape (n, k, 2)
        Particle position minus evaluation point.
    inside : ndarray of bool, shape (n, k)
        True where the particle lies strictly inside the support.
    """

    neighbours: np.ndarray
    offsets: np.ndarray
    inside: np.ndarray


def find_stencils(tree: cKDTree, points, radius):
    """The particles of ``tree`` within ``radius[i]`` of ``points[i]``, for every i.

    Uses k-nearest-neighbour queries (vectorised, unlike ball queries that
    return Python lists), bounded by the largest radius so the search prunes
    early, and doubles k until every support is covered.
    """
    n_nodes = tree.n
    k = min(n_nodes, 16)
    bound = float(radius.max())
    while True:
        # neighbours beyond the bound come back at distance inf with index n_nodes
        distance, neighbours = tree.query(points, k=k, workers=-1, distance_upper_bound=bound)
        distance = distance.reshape(len(points), k)
        neighbours = neighbours.reshape(len(points), k)
        covered = distance[:, -1] >= radius
        if covered.all() or k == n_nodes:
            break
        k = min(n_nodes, 2 * k)
    inside = distance < radius[:, None] * (1.0 - EDGE_TOLERANCE)
    width = max(int(inside.sum(axis=1).max()), 1)
    # query returns neighbours sorted by distance, so the inside ones come first
    neighbours = np.where(inside, neighbours, 0)[:, :width]
    inside = inside[:, :width]
    offsets = tree.data[neighbours] - points[:, None, :]
    return Stencils(neighbours, offsets, inside)
