"""Node sets: particle positions, which lie on the boundary, their tags, normals and spacing.

Geometry is done in coordinates normalised by the node set's extent (see
:attr:`NodeSet.scale`): the method is scale-invariant, and normalising keeps
distances far from overflow and underflow whatever the units of the points.

Examples
--------
>>> import sspheat
>>> nodes = sspheat.uniform_grid(nx=5, ny=10, a=1.0, b=2.0)
>>> nodes.points.shape, int(nodes.boundary.sum())
((50, 2), 26)
>>> round(float(nodes.spacing.min()), 4)   # Delta = min(dx, dy) = 2/9
0.2222
>>> str(nodes.tags[2]), nodes.normals[2].tolist(), str(nodes.tags[7])   # bottom edge; interior
('bottom', [0.0, -1.0], '')
"""

import numbers
from dataclasses import dataclass, field

import numpy as np

from .._validation import (as_points, integer_at_least, one_of, positive_number,
                           refuse_booleans, refuse_masked)
from .neighbours import BucketGrid, KDTree, neighbour_search

MIN_SEPARATION = 0.05
"""Smallest accepted nearest-node distance in units of a node's spacing Delta ('neighbours'
rule). Measured on a 9x18 grid of [0, 1] x [0, 2] with one node added next to another,
Example 3 (0.0066 % without it): Eq. (15) errors of 0.0076, 0.011 and 0.015 % at 0.34, 0.12
and 0.07 Delta, and 0.08, 0.8 and 813 % at 1e-2, 1e-3 and 1e-6 Delta, where the condition
number stayed below the solver's limit: the error grows like Delta / separation."""
SPACING_RULES = ("nearest", "neighbours")
"""How a NodeSet measures each particle's spacing Delta (see :class:`NodeSet`)."""
NEIGHBOUR_RANK = 8
"""The ``"neighbours"`` rule's neighbour: Delta is the distance to the 8th nearest other
particle over sqrt(2), which is exactly the grid step on a square grid (four neighbours at
one step, four at sqrt(2) steps). Measured on perturbed grids of [0, 1] x [0, 2] (17x33 to
65x129, Example exp_xy, d = 2): with the paper's nearest-neighbour rule, 30 % jitter gave
singular collocation matrices (condition ~1e16-1e20, errors ~1e10 %) even with grown
supports; this rule converged at second order with condition numbers 3e2-1e4 and no support
grown, up to 45 % jitter."""
DUPLICATE_TOLERANCE = 1e-12
"""Two particles closer than this fraction of the node set's extent count as duplicates."""
MAX_GRID_NODES = 10**8
"""Largest uniform grid: a NodeSet of 10^8 nodes already takes several GB, and its operators
and solve far more than the 24 GB of the machines this project runs on."""
EXTENT_RANGE = (2.0**-1000, 2.0**1000)
"""Extents (in the points' units) a NodeSet accepts: well inside the normal floating-point
range, so that spacings stay normal numbers. Derivative operators in the points' units scale
as 1/extent^k and may still not be representable near the ends of this range
(:func:`sspheat.ssph_operators` says so); :func:`sspheat.solve_poisson` works in normalised
coordinates and is not limited by that."""


@dataclass(frozen=True, eq=False)
class NodeSet:
    """An immutable set of SSPH particles.

    Parameters
    ----------
    points : array_like, shape (M, 2)
        Particle coordinates.
    boundary : array_like of bool, shape (M,)
        True where a particle carries a boundary condition.
    tags : array_like of str, shape (M,), optional
        The boundary part each particle lies on (such as ``"left"``, see
        :mod:`sspheat.domains`): a non-empty string on boundary particles,
        ``""`` exactly on the others. Default: ``"boundary"`` on every
        boundary particle.
    normals : array_like, shape (M, 2), optional
        Outward unit normal of the boundary at each boundary particle, NaN at
        the others. At a corner, node generators in this package give the
        normalised mean of the unit normals of the two boundary pieces that
        meet there. Default: NaN everywhere (normals unknown).
    spacing_rule : {"neighbours", "nearest"}, keyword-only
        How Delta, the unit of the support radius, is measured per particle:

        - ``"nearest"``: the paper's rule, the distance to the nearest other
          particle. Fragile on irregular nodes: two particles that happen to be
          close give each other tiny supports (see :data:`NEIGHBOUR_RANK`).
        - ``"neighbours"`` (default): the distance to the
          :data:`NEIGHBOUR_RANK`-th nearest other particle over sqrt(2), so that
          a support of d >= sqrt(2) always holds at least 8 other particles.
          On a square grid it equals the nearest-neighbour distance.

        :func:`uniform_grid` uses ``"nearest"``, so that d = 2 is the paper's
        h = Delta on its grids (with dx != dy the two rules differ).
    cells : array_like of int, shape (K, 3), optional, keyword-only
        Triangles (vertex indices into ``points``) of the mesh the particles
        are the vertices of, as :func:`sspheat.mesh_nodes` gives them; a method
        that needs a triangulation of the nodes (the FEM reference, error
        quadrature) then uses this mesh instead of making one. Default None:
        the node set is not a mesh's.

    Attributes
    ----------
    spacing : ndarray, shape (M,)
        Delta of each particle, by ``spacing_rule``. The support radius of a
        particle is ``support_factor * spacing``.
    nearest_distance : ndarray, shape (M,)
        Distance from each particle to its nearest other particle.
    origin, scale : ndarray of shape (2,), float
        The normalised coordinates used for all geometry are
        ``(points - origin) / scale``: origin is the lower-left corner of the
        bounding box, scale the power of two at or above its larger side (so
        that scaling by it is exact in floating point).
    search : sspheat.geometry.neighbours.BucketGrid or sspheat.geometry.neighbours.KDTree
        Neighbour search over the normalised points, built once for the
        spacing and the stencils (see :func:`sspheat.geometry.neighbours.neighbour_search`).

    Raises
    ------
    ValueError
        On non-finite coordinates, a boundary mask of the wrong length, fewer
        than two particles, two particles at the same position (closer than
        :data:`DUPLICATE_TOLERANCE` of the extent), an extent outside
        :data:`EXTENT_RANGE`, tags that are empty on a boundary particle or not
        empty on another, normals that are not of unit length on boundary
        particles or not NaN elsewhere, or cells that are not triangles of
        integer indices of the points.
    """

    points: np.ndarray
    boundary: np.ndarray
    tags: np.ndarray = None
    normals: np.ndarray = None
    spacing_rule: str = field(default="neighbours", kw_only=True)
    cells: np.ndarray = field(default=None, kw_only=True, repr=False)
    spacing: np.ndarray = field(init=False, repr=False)
    nearest_distance: np.ndarray = field(init=False, repr=False)
    origin: np.ndarray = field(init=False, repr=False)
    scale: float = field(init=False, repr=False)
    search: BucketGrid | KDTree = field(init=False, repr=False)

    def __post_init__(self):
        refuse_booleans(self.points, "points")
        points = as_points(self.points, "points").copy()
        boundary = _boundary_mask(self.boundary, points.shape[0])
        tags, normals = _tags_and_normals(self.tags, self.normals, boundary)
        one_of(self.spacing_rule, SPACING_RULES, "spacing_rule")
        cells = _triangles(self.cells, points.shape[0])
        if points.shape[0] < 2:
            raise ValueError("a NodeSet needs at least two points to define a spacing")
        origin, scale = _normalisation(points)
        unit = (points - origin) / scale
        _refuse_degenerate_cells(cells, unit)
        search = neighbour_search(unit)
        nearest, spacing = (scale * d for d in _unit_spacing(search, unit, points,
                                                             self.spacing_rule))
        for name, arr in (("points", points), ("boundary", boundary), ("tags", tags),
                          ("normals", normals), ("spacing", spacing),
                          ("nearest_distance", nearest), ("origin", origin)):
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        if cells is not None:
            cells.setflags(write=False)
        object.__setattr__(self, "cells", cells)
        object.__setattr__(self, "scale", scale)
        object.__setattr__(self, "search", search)

    def __len__(self):
        return self.points.shape[0]

    @property
    def interior(self):
        """Indices of the particles that are not on the boundary."""
        return np.flatnonzero(~self.boundary)

    def to_unit(self, points):
        """``points`` (K, 2) in the node set's normalised coordinates."""
        return (points - self.origin) / self.scale

    def __repr__(self):
        return (f"NodeSet({len(self)} points, {int(self.boundary.sum())} on the boundary, "
                f"spacing {self.spacing.min():.4g}..{self.spacing.max():.4g})")


def _boundary_mask(boundary, n):
    refuse_masked(boundary, "boundary")
    boundary = np.asarray(boundary)
    if boundary.shape != (n,):
        raise ValueError(f"boundary must be a mask with one entry per point, shape ({n},), "
                         f"got shape {boundary.shape}")
    if boundary.dtype != bool:
        if not np.isin(boundary, (0, 1)).all():
            raise ValueError("boundary must be a boolean mask (True on boundary nodes)")
        boundary = boundary.astype(bool)
    return boundary.copy()


def _normalisation(points):
    """Origin and power-of-two scale that map the bounding box into [0, 1]^2."""
    origin = points.min(axis=0)
    with np.errstate(over="ignore"):
        extent = float(np.max(points.max(axis=0) - origin))
    if extent == 0.0:
        raise ValueError(f"duplicate nodes: all {len(points)} points are at ({points[0, 0]:.12g}, "
                         f"{points[0, 1]:.12g}); remove all but one")
    low, high = EXTENT_RANGE
    if not low <= extent <= high:
        raise ValueError(f"the points span {extent:.3g} (largest side of their bounding box), "
                         f"outside the supported {low:.3g}..{high:.3g}; rescale the coordinates "
                         "(the method is scale-invariant) or remove far-away points")
    return origin, float(2.0 ** np.ceil(np.log2(extent)))


UNIT_TOLERANCE = 1e-9
"""Largest accepted deviation of a boundary normal's length from 1."""


def _tags_and_normals(tags, normals, boundary):
    """Validated per-node tags and normals, with the defaults of :class:`NodeSet`."""
    m = boundary.shape[0]
    refuse_masked(tags, "tags")
    refuse_masked(normals, "normals")
    if tags is None:
        tags = np.where(boundary, "boundary", "")
    else:
        tags = np.asarray(tags)
        if tags.shape != (m,):
            raise ValueError(f"tags must hold one string per point, shape ({m},), "
                             f"got shape {tags.shape}")
        if tags.dtype.kind != "U":
            if not all(isinstance(t, str) for t in tags.tolist()):
                raise TypeError("tags must be strings: a boundary part's name on boundary "
                                "nodes, \"\" on the others")
            tags = tags.astype(str)
        wrong = np.flatnonzero((tags == "") == boundary)
        if wrong.size:
            i = int(wrong[0])
            raise ValueError(f"node {i} is {'on' if boundary[i] else 'off'} the boundary but "
                             f"has tag {str(tags[i])!r}; tags must be \"\" exactly at the "
                             f"nodes off the boundary ({wrong.size} node(s) disagree)")
        tags = tags.copy()
    if normals is None:
        return tags, np.full((m, 2), np.nan)
    normals = np.array(normals, dtype=float)
    if normals.shape != (m, 2):
        raise ValueError(f"normals must have shape ({m}, 2), one vector per point, "
                         f"got shape {normals.shape}")
    length = np.hypot(normals[:, 0], normals[:, 1])
    off_unit = np.flatnonzero(boundary & ~(np.abs(length - 1.0) <= UNIT_TOLERANCE))
    if off_unit.size:
        i = int(off_unit[0])
        raise ValueError(f"normals must be unit vectors on boundary nodes; node {i} has "
                         f"{normals[i].tolist()} ({off_unit.size} node(s) affected)")
    not_nan = np.flatnonzero(~boundary & ~np.isnan(normals).all(axis=1))
    if not_nan.size:
        raise ValueError(f"normals must be NaN at nodes off the boundary; node "
                         f"{int(not_nan[0])} has {normals[not_nan[0]].tolist()}")
    return tags, normals


def _triangles(cells, m):
    """Validated triangles of vertex indices in [0, m), as a new int array, or None."""
    if cells is None:
        return None
    cells = np.asarray(cells)
    if cells.ndim != 2 or cells.shape[1] != 3 or len(cells) == 0:
        raise ValueError(f"cells must be triangles, an array of shape (K, 3) with K >= 1, got "
                         f"shape {cells.shape}")
    if cells.dtype.kind not in "iu":
        raise TypeError(f"cells must hold integer vertex indices, got {cells.dtype} values")
    outside = np.flatnonzero(((cells < 0) | (cells >= m)).any(axis=1))
    if outside.size:
        k = int(outside[0])
        raise ValueError(f"cell {k} has vertices {cells[k].tolist()}, but the node set's "
                         f"indices run from 0 to {m - 1} ({outside.size} cell(s) affected)")
    return cells.astype(np.int64)


def _refuse_degenerate_cells(cells, unit):
    """Raise if a cell repeats a vertex or has three collinear ones (an area of exactly 0)."""
    if cells is None:
        return
    a, b, c = (unit[cells[:, k]] for k in range(3))
    cross = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
    flat = np.flatnonzero(cross == 0)
    if flat.size:
        k = int(flat[0])
        raise ValueError(f"cell {k} (vertices {cells[k].tolist()}) is degenerate: it repeats a "
                         "vertex or its vertices lie on one line, so it covers no area "
                         f"({flat.size} cell(s) affected); remove such cells")


def _unit_spacing(search, unit, points, rule):
    """Nearest-particle distance and Delta per particle in normalised coordinates, refusing
    duplicate particles."""
    nearest, index = search.nearest_other()
    close = nearest <= DUPLICATE_TOLERANCE
    if close.any():
        i = int(np.flatnonzero(close)[0])
        j = int(index[i])
        i, j = min(i, j), max(i, j)
        extent = float(np.max(np.ptp(points, axis=0)))
        if np.array_equal(points[i], points[j]):
            where, fix = f"are both at ({points[i, 0]:.12g}, {points[i, 1]:.12g})", ""
        else:   # apart in the caller's units, but not at the node set's extent
            where = (f"at ({points[i, 0]:.12g}, {points[i, 1]:.12g}) and ({points[j, 0]:.12g}, "
                     f"{points[j, 1]:.12g}) are {np.hypot(*(points[i] - points[j])):.3g} apart")
            fix = " (or, if the node set is that elongated, make its sides closer in size)"
        raise ValueError(f"duplicate nodes: points {i} and {j} {where}, closer than "
                         f"{DUPLICATE_TOLERANCE:g} of the node set's extent ({extent:.3g}); "
                         f"remove one of them{fix}")
    if rule == "nearest":
        return nearest, nearest
    rank = min(NEIGHBOUR_RANK, len(unit) - 1)
    return nearest, search.kth_nearest_other(rank) / np.sqrt(2.0)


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
        Node ``j * nx + i`` sits at ``(i a / (nx - 1), j b / (ny - 1))``; its
        spacing is the paper's nearest-neighbour distance (``spacing_rule="nearest"``). The
        edges are tagged as by :func:`sspheat.domains.rectangle`: ``"bottom"``,
        ``"right"``, ``"top"``, ``"left"``, and each corner takes the tag of
        the edge that leaves it counterclockwise (``(0, 0)`` is ``"bottom"``,
        ``(a, 0)`` ``"right"``, ``(a, b)`` ``"top"``, ``(0, b)`` ``"left"``).
        Normals are outward; at a corner, the normalised mean of its two
        edges' normals, ``(+-1, +-1) / sqrt(2)``.
    """
    nx = integer_at_least(nx, 3, "nx")
    ny = integer_at_least(ny, 3, "ny")
    if nx * ny > MAX_GRID_NODES:
        raise ValueError(f"a {nx} x {ny} grid has {nx * ny:,} nodes, more than the "
                         f"{MAX_GRID_NODES:,} this machine class can hold with its operators")
    a = positive_number(a, "a")
    b = positive_number(b, "b")
    aspect = max(a, b) / min(a / (nx - 1), b / (ny - 1))
    if not aspect * DUPLICATE_TOLERANCE < 1.0:
        raise ValueError(f"a {a:g} x {b:g} grid of {nx} x {ny} nodes has an aspect ratio "
                         f"(longest side over node spacing) of {aspect:.3g}, above the "
                         f"{1 / DUPLICATE_TOLERANCE:.0e} at which node sets take neighbours as "
                         "duplicates; make a and b closer in size")
    x, y = np.meshgrid(np.linspace(0.0, a, nx), np.linspace(0.0, b, ny))
    i, j = np.meshgrid(np.arange(nx), np.arange(ny))
    boundary = (i == 0) | (i == nx - 1) | (j == 0) | (j == ny - 1)
    normals = np.stack([(i == nx - 1).astype(float) - (i == 0),
                        (j == ny - 1).astype(float) - (j == 0)], axis=-1).reshape(-1, 2)
    with np.errstate(invalid="ignore"):   # interior nodes: 0 / 0 gives the NaN they need
        normals /= np.hypot(normals[:, 0], normals[:, 1])[:, None]
    # later assignments win: each corner ends up with the edge leaving it counterclockwise
    tags = np.full((ny, nx), "", dtype="<U6")
    tags[:, 0], tags[:, -1], tags[-1, :], tags[0, :] = "left", "right", "top", "bottom"
    tags[0, -1], tags[-1, 0] = "right", "left"
    return NodeSet(np.column_stack([x.ravel(), y.ravel()]), boundary.ravel(), tags.ravel(),
                   normals, spacing_rule="nearest")


def perturbed_grid(nx, ny, a=1.0, b=1.0, fraction=0.1, seed=0, spacing_rule="neighbours"):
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
    spacing_rule : {"neighbours", "nearest"}
        See :class:`NodeSet`; the paper's ``"nearest"`` is fragile beyond
        about 20 % jitter.
    """
    seed = integer_at_least(seed, 0, "seed")
    grid = uniform_grid(nx, ny, a, b)
    if isinstance(fraction, bool) or not isinstance(fraction, numbers.Real):
        raise TypeError(f"fraction must be a number in [0, 0.5), got {fraction!r}")
    fraction = float(fraction)
    if not 0.0 <= fraction < 0.5:
        raise ValueError(f"fraction must be in [0, 0.5) so that nodes cannot meet, got {fraction}")
    step = np.array([a / (nx - 1), b / (ny - 1)])
    rng = np.random.default_rng(seed)
    offsets = rng.uniform(-fraction, fraction, size=grid.points.shape) * step
    points = grid.points + np.where(grid.boundary[:, None], 0.0, offsets)
    return NodeSet(points, grid.boundary, grid.tags, grid.normals, spacing_rule=spacing_rule)
