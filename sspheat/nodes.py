"""Node sets: particle positions, which of them lie on the boundary, and their spacing.

Examples
--------
>>> import sspheat
>>> nodes = sspheat.uniform_grid(nx=5, ny=10, a=1.0, b=2.0)
>>> nodes.points.shape, int(nodes.boundary.sum())
((50, 2), 26)
>>> round(float(nodes.spacing.min()), 4)   # Delta = min(dx, dy) = 2/9
0.2222
"""

from dataclasses import dataclass, field

import numpy as np
from ._validation import as_points, integer_at_least, positive_number
from .neighbours import BucketGrid, KDTree, neighbour_search


@dataclass(frozen=True, eq=False)
class NodeSet:
    """An immutable set of SSPH particles.

    Parameters
    ----------
    points : array_like, shape (M, 2)
        Particle coordinates.
    boundary : array_like of bool, shape (M,)
        True where a particle carries a boundary condition.

    Attributes
    ----------
    spacing : ndarray, shape (M,)
        Delta of the paper: the distance from each particle to its nearest
        neighbour. The support radius of a particle is ``support_factor * spacing``.
    search : sspheat.neighbours.BucketGrid or sspheat.neighbours.KDTree
        Neighbour search over the points, built once for the spacing and the
        stencils (see :func:`sspheat.neighbours.neighbour_search`).

    Raises
    ------
    ValueError
        On non-finite coordinates, a boundary mask of the wrong length, fewer
        than two particles, or two particles at the same position.
    """

    points: np.ndarray
    boundary: np.ndarray
    spacing: np.ndarray = field(init=False, repr=False)
    search: BucketGrid | KDTree = field(init=False, repr=False)

    def __post_init__(self):
        points = as_points(self.points, "points").copy()
        boundary = np.asarray(self.boundary)
        if boundary.shape != (points.shape[0],):
            raise ValueError(f"boundary must be a mask with one entry per point, shape "
                             f"({points.shape[0]},), got shape {boundary.shape}")
        if boundary.dtype != bool:
            if not np.isin(boundary, (0, 1)).all():
                raise ValueError("boundary must be a boolean mask (True on boundary nodes)")
            boundary = boundary.astype(bool)
        boundary = boundary.copy()
        if points.shape[0] < 2:
            raise ValueError("a NodeSet needs at least two points to define a spacing")
        search = neighbour_search(points)
        spacing = _nearest_neighbour_distance(search, points)
        for name, arr in (("points", points), ("boundary", boundary), ("spacing", spacing)):
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        object.__setattr__(self, "search", search)

    def __len__(self):
        return self.points.shape[0]

    @property
    def interior(self):
        """Indices of the particles that are not on the boundary."""
        return np.flatnonzero(~self.boundary)

    def __repr__(self):
        return (f"NodeSet({len(self)} points, {int(self.boundary.sum())} on the boundary, "
                f"spacing {self.spacing.min():.4g}..{self.spacing.max():.4g})")


def _nearest_neighbour_distance(search, points):
    nearest, index = search.nearest_other()
    if np.any(nearest == 0.0):
        i = int(np.flatnonzero(nearest == 0.0)[0])
        j = int(index[i])
        raise ValueError(f"duplicate nodes: points {min(i, j)} and {max(i, j)} are both at "
                         f"({points[i, 0]:.12g}, {points[i, 1]:.12g}); remove one of them")
    return nearest


def uniform_grid(nx, ny, a=1.0, b=1.0):
    """A uniform ``nx`` by ``ny`` grid of particles on the rectangle [0, a] x [0, b].

    Parameters
    ----------
    nx, ny : int
        Number of nodes along x and along y (the paper's 17x37 is nx=17, ny=37).
    a, b : float
        Width and height of the domain.

    Returns
    -------
    NodeSet
        Node ``j * nx + i`` sits at ``(i a / (nx - 1), j b / (ny - 1))``.
    """
    nx = integer_at_least(nx, 3, "nx")
    ny = integer_at_least(ny, 3, "ny")
    a = positive_number(a, "a")
    b = positive_number(b, "b")
    x, y = np.meshgrid(np.linspace(0.0, a, nx), np.linspace(0.0, b, ny))
    i, j = np.meshgrid(np.arange(nx), np.arange(ny))
    boundary = (i == 0) | (i == nx - 1) | (j == 0) | (j == ny - 1)
    return NodeSet(np.column_stack([x.ravel(), y.ravel()]), boundary.ravel())


def perturbed_grid(nx, ny, a=1.0, b=1.0, fraction=0.1, seed=0):
    """A uniform grid whose interior nodes are moved at random.

    Each interior node moves by independent uniform offsets in
    ``[-fraction * dx, fraction * dx]`` and ``[-fraction * dy, fraction * dy]``;
    boundary nodes stay on the boundary.

    Parameters
    ----------
    nx, ny, a, b
        As in :func:`uniform_grid`.
    fraction : float
        Largest offset in units of the grid spacing, in [0, 0.5).
    seed : int
        Seed of the random generator, so a node set can be reproduced.
    """
    grid = uniform_grid(nx, ny, a, b)
    fraction = float(fraction)
    if not 0.0 <= fraction < 0.5:
        raise ValueError(f"fraction must be in [0, 0.5) so that nodes cannot meet, got {fraction}")
    step = np.array([a / (nx - 1), b / (ny - 1)])
    rng = np.random.default_rng(seed)
    offsets = rng.uniform(-fraction, fraction, size=grid.points.shape) * step
    points = grid.points + np.where(grid.boundary[:, None], 0.0, offsets)
    return NodeSet(points, grid.boundary)
