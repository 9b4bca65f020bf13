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
import dataclasses
from dataclasses import dataclass, field

import numpy as np

from .._validation import (as_points, integer_at_least, one_of, positive_number,
                           refuse_booleans, refuse_masked)
from ._bounds import bounding_box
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
    domain : sspheat.domains.Domain, optional, keyword-only
        The domain the particles fill, if known (:func:`sspheat.scattered_nodes`
        and the grids give it): :meth:`sspheat.Solution.evaluate` then refuses
        points outside it, and the flux rows check the normals against it.
        The boundary particles must lie on its boundary and the others in it,
        within :data:`DOMAIN_TOLERANCE` of their spacing (about 0.15 s for 10^6
        particles on a rectangle). Default None.
    corners : array_like of bool, shape (M,), optional, keyword-only
        True at the boundary particles that are corners of the domain (polygon
        vertices; :meth:`sspheat.domains.Domain.corner_mask` tells them).
        :func:`sspheat.scattered_nodes`, :func:`uniform_grid` and
        :func:`perturbed_grid` fill it in. The flux rows treat exactly these
        nodes as corners (:mod:`sspheat.equations.boundary_rows`); with the
        default None they find corners from the nodes' geometry instead, which
        misses the obtuse vertices of polygons with more than about 30 sides.
        With a ``domain``, the mask must mark exactly the boundary particles at
        its corners.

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
        particles or not NaN elsewhere, cells that are not triangles of
        integer indices of the points, particles that are not on (boundary) or
        in (the others) the given ``domain``, or ``corners`` that are not the
        domain's.
    """

    points: np.ndarray
    boundary: np.ndarray
    tags: np.ndarray = None
    normals: np.ndarray = None
    spacing_rule: str = field(default="neighbours", kw_only=True)
    cells: np.ndarray = field(default=None, kw_only=True, repr=False)
    corners: np.ndarray = field(default=None, kw_only=True, repr=False)
    domain: object = field(default=None, kw_only=True, repr=False)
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
        corners = _corner_mask(self.corners, boundary)
        _check_domain(self.domain)
        if points.shape[0] < 2:
            raise ValueError("a NodeSet needs at least two points to define a spacing")
        origin, scale = _normalisation(points)
        unit = (points - origin) / scale
        _refuse_degenerate_cells(cells, unit)
        search = neighbour_search(unit)
        nearest, spacing = (scale * d for d in _unit_spacing(search, unit, points,
                                                             self.spacing_rule))
        if self.domain is not None:
            _check_in_domain(self.domain, points, boundary, spacing)
            _check_corners(self.domain, corners, points, boundary, spacing)
        for name, arr in (("points", points), ("boundary", boundary), ("tags", tags),
                          ("normals", normals), ("spacing", spacing),
                          ("nearest_distance", nearest), ("origin", origin)):
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        for name, arr in (("cells", cells), ("corners", corners)):
            if arr is not None:
                arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        object.__setattr__(self, "scale", scale)
        object.__setattr__(self, "search", search)

    def __len__(self):
        return self.points.shape[0]

    @property
    def interior(self):
        """Indices of the particles that are not on the boundary."""
        return np.flatnonzero(~self.boundary)

    def replace(self, **changes):
        """A new node set with the parameters in ``changes`` and the others of this one.

        Examples
        --------
        >>> g = uniform_grid(5, 5)
        >>> g.replace(spacing_rule="neighbours").spacing_rule, g.spacing_rule
        ('neighbours', 'nearest')
        """
        return dataclasses.replace(self, **changes)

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


def _check_domain(domain):
    from .domains import Domain

    if domain is not None and not isinstance(domain, Domain):
        raise TypeError(f"domain must be a sspheat.domains.Domain or None, got "
                        f"{type(domain).__name__}")


DOMAIN_TOLERANCE = 1e-3
"""Farthest a boundary node may lie from its domain's boundary, an interior node outside the
domain, or a node marked as a corner from the domain's corner, in units of the node's spacing,
plus 16 units in the last place of the largest coordinate. The package's node sets are on
their domain to rounding (1e-16 of its size); a node set written with 6 decimals (a CSV round
trip: 8.4e-8 off the unit circle at spacing 0.05, 1.7e-6 of it) must still be accepted, and an
offset of 1e-3 of the spacing is far below what moves SSPH's rows."""


def _describe(points, index, what):
    """``node i at (x, y) <what> (n node(s) in all)`` for the first of the nodes ``index``."""
    i = int(index[0])
    return (f"node {i} at ({points[i, 0]:.6g}, {points[i, 1]:.6g}) {what} ({index.size} "
            "node(s) in all)")


def _check_in_domain(domain, points, boundary, spacing):
    """Raise unless the boundary nodes lie on the domain's boundary and the others in it,
    within :data:`DOMAIN_TOLERANCE` of their spacing."""
    fix = (f"the domain {domain!r} is not the one the nodes fill; give the nodes' own domain "
           "(or none)")
    # far from the origin, the coordinates themselves are rounded by more than that
    tolerance = DOMAIN_TOLERANCE * spacing + 16 * np.spacing(np.max(np.abs(points)))
    edge = np.flatnonzero(boundary)
    gap = domain.boundary_distance(points[edge])
    off = ~(gap <= tolerance[edge])
    if off.any():
        raise ValueError(_describe(points, edge[off], f"is a boundary node {gap[off][0]:.3g} off "
                                                      "the boundary of the node set's domain")
                         + f": boundary nodes must lie on that boundary; {fix}")
    inner = np.flatnonzero(~boundary)
    maybe = inner[~domain.contains(points[inner])] if inner.size else inner
    # the few outside the open domain: on its boundary, or outside
    outside = maybe[~domain.covers(points[maybe], tolerance[maybe])] if maybe.size else maybe
    if outside.size:
        raise ValueError(_describe(points, outside, "is an interior node outside the node "
                                                    "set's domain") + f"; {fix}")


def _check_corners(domain, corners, points, boundary, spacing):
    """Raise unless a given corner mask marks exactly the boundary nodes at the domain's corners."""
    if corners is None:
        return
    edge = np.flatnonzero(boundary)
    x0, y0, x1, y1 = domain.bounding_box
    tolerance = ((DOMAIN_TOLERANCE * float(spacing[edge].min())
                  + 16 * np.spacing(np.max(np.abs(points)))) / max(x1 - x0, y1 - y0))
    expected = domain.corner_mask(points[edge], tolerance)
    missed, extra = edge[expected & ~corners[edge]], edge[~expected & corners[edge]]
    if missed.size or extra.size:
        what = (_describe(points, missed, "is a corner of the node set's domain, but corners "
                                          "does not mark it") if missed.size
                else _describe(points, extra, "is marked in corners, but is not a corner of "
                                              "the node set's domain"))
        raise ValueError(f"{what}: corners must be True exactly at the boundary nodes at the "
                         "domain's corners; give corners=domain.corner_mask(points) & boundary, "
                         "or corners=None to let the flux rows find corners from the nodes")


def _corner_mask(corners, boundary):
    """The validated corner mask (a new bool array, True only on boundary nodes), or None."""
    if corners is None:
        return None
    refuse_masked(corners, "corners")
    corners = np.asarray(corners)
    if corners.shape != boundary.shape or corners.dtype != bool:
        raise ValueError(f"corners must be a boolean mask with one entry per point, shape "
                         f"{boundary.shape} (True at the boundary nodes that are corners of "
                         f"the domain), got {corners.dtype} values of shape {corners.shape}")
    off = np.flatnonzero(corners & ~boundary)
    if off.size:
        raise ValueError(f"corners marks node {int(off[0])}, which is not a boundary node "
                         f"({off.size} such node(s)); corners are boundary nodes")
    return corners.copy()


def _normalisation(points):
    """Origin and power-of-two scale that map the bounding box into [0, 1]^2."""
    origin, highest = bounding_box(points)
    with np.errstate(over="ignore"):
        extent = float(np.max(highest - origin))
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
    refuse_booleans(normals, "normals")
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
    rank = min(NEIGHBOUR_RANK, len(unit) - 1) if rule == "neighbours" else 1
    nearest, index, kth = search.nearest_and_kth_other(rank)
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
    return nearest, (nearest if rule == "nearest" else kth / np.sqrt(2.0))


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
    corners = ((i == 0) | (i == nx - 1)) & ((j == 0) | (j == ny - 1))
    from .domains import rectangle

    return NodeSet(np.column_stack([x.ravel(), y.ravel()]), boundary.ravel(), tags.ravel(),
                   normals, spacing_rule="nearest", corners=corners.ravel(),
                   domain=rectangle(a, b))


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
    return NodeSet(points, grid.boundary, grid.tags, grid.normals, spacing_rule=spacing_rule,
                   corners=grid.corners, domain=grid.domain)
