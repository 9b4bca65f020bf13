"""Stencil selection: which particles lie in the support of each evaluation point.

A stencil is the set of particles strictly inside a disc of a given radius
around the point. Particles within a relative ``EDGE_TOLERANCE`` of the disc's
edge count as on it, where every kernel is zero, so that round-off in the
coordinates cannot decide whether a node at exactly the cutoff distance (such
as the second neighbour along y on the paper's grids at d = 2) gets a weight.
"""

from dataclasses import dataclass

import numpy as np

EDGE_TOLERANCE = 1e-10


@dataclass(frozen=True)
class Stencils:
    """Neighbours of a batch of points, padded to a common width.

    Attributes
    ----------
    neighbours : ndarray of int, shape (n, k)
        Particle indices; padding entries hold 0 and are flagged by ``inside``.
    distance : ndarray, shape (n, k)
        Distance from the evaluation point to each particle; inf on padding.
    inside : ndarray of bool, shape (n, k)
        True where the particle lies strictly inside the support.
    """

    neighbours: np.ndarray
    distance: np.ndarray
    inside: np.ndarray


def find_stencils(search, points, radius):
    """The particles within ``radius[i]`` of ``points[i]``, for every i.

    Parameters
    ----------
    search : sspheat.geometry.neighbours.BucketGrid or sspheat.geometry.neighbours.KDTree
        The neighbour search of the particles (``NodeSet.search``).
    points : ndarray, shape (n, 2)
    radius : ndarray, shape (n,)
    """
    neighbours, distance = search.within(points, radius * (1.0 - EDGE_TOLERANCE))
    return Stencils(neighbours, distance, np.isfinite(distance))
