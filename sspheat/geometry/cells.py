"""The cell of each node in its domain, as triangles: the grid's dual cells or Voronoi cells.

Forcing by cell averages (:mod:`sspheat.equations.forcing`) integrates the source over the
cell of each node. The cells are built in the node set's normalised coordinates
(:attr:`sspheat.NodeSet.scale`) and tile the domain:

- on a tensor grid (every node at a pair of an x and a y value, all pairs present, as
  :func:`sspheat.uniform_grid`) in its bounding rectangle: the dual cell, from the midpoints
  between a node and its neighbours along x and along y, clipped to the rectangle. Each
  cell is split at its node into up to four rectangles of two triangles each, so that a jump
  along a grid line or along a line midway between grid lines follows triangle edges;
- otherwise: the Voronoi cell of each node (the points of the plane nearer to it than to any
  other node), clipped to the domain (shapely), as the triangles between the node and each
  edge of its cell (a Voronoi cell is convex and holds its node), clipped ones triangulated
  again. A cell is built on its own: a square about the node, of half-width
  :data:`START_HALF_WIDTH` spacings, clipped by the bisectors of the nodes near enough to
  cut it (:mod:`sspheat.geometry._voronoi`); where the cell, clipped to the domain, reaches
  the square's edge, it is built again in a square twice as wide. The cells equal
  scipy.spatial.Voronoi's (the tests compare them); qhull took 76 s to build those of
  10^6 random points on this project's 2-core machine, these 31 s for 10^6 perturbed grid
  nodes, clipped and checked (both while other work loaded the cores).

The domain is a :class:`sspheat.domains.Domain`, as a polygon (:func:`node_region`): exact
for polygonal loops; a circle is the polygon of vertices on it (around it, for a hole)
whose edges stray from it by at most :data:`CIRCLE_SAGITTA` of the smallest node spacing.
Without a domain, only a tensor grid has cells (its bounding rectangle).

Examples
--------
>>> import numpy as np, sspheat
>>> nodes = sspheat.uniform_grid(3, 3, a=2.0, b=2.0)
>>> cells = node_cells(nodes, node_region(nodes))
>>> (cells.area * nodes.scale ** 2).reshape(3, 3).tolist()   # corners, edges, the centre
[[0.25, 0.5, 0.25], [0.5, 1.0, 0.5], [0.25, 0.5, 0.25]]
>>> disc = sspheat.domains.disc(1.0)
>>> scattered = sspheat.scattered_nodes(disc, 0.25, seed=0)
>>> cells = node_cells(scattered, node_region(scattered))
>>> round(float(cells.area.sum() * scattered.scale ** 2), 4)   # the 64-gon in the circle
3.1365
"""

from typing import NamedTuple

import numpy as np
import shapely
from scipy.spatial import cKDTree

from . import _voronoi
from ._bounds import bounding_box
from ..equations.triangle_quadrature import triangle_areas
from .domains import CircleLoop

CIRCLE_SAGITTA = 0.01
"""Largest distance between a circle of a domain and the polygon that stands for it in the
cells, in units of the smallest node spacing: a node's cell misses at most about this
fraction of its width along the circle."""
MIN_CIRCLE_SEGMENTS = 64
"""Fewest edges of the polygon of a circle."""
AREA_TOLERANCE = 1e-9
"""Largest relative difference between the sum of the clipped cells' areas and the domain's."""
START_HALF_WIDTH = 1.0
"""Half-width, in units of a node's spacing, of the first square its Voronoi cell is built in;
a cell that reaches the square's edge (after clipping to the domain) is built again in a
square twice as wide. Measured share of cells built again: none on scattered nodes (uniform
and graded, rectangle, disc, plate with a hole) and on grids perturbed by 30 %, 0.01 % at
45 %; at 0.85 spacings 1.1 % at 45 %, at 0.75 0.5 % of scattered nodes."""
MAX_WIDENINGS = 4
"""Most times a cell's square is widened: a cell that still reaches its edge, 16 times as
wide as the first, lies in a part of the domain the nodes do not fill."""
MAX_VERTICES = (24, 256)
"""Vertex limits of a cell: the first for every cell, the second where a cell has more."""
CHUNK = 2 ** 17
"""Nodes whose Voronoi cells are built at once: bounds the memory of their vertices."""


class NodeRegion(NamedTuple):
    """A node set's domain as a prepared shapely polygon in the node set's normalised
    coordinates; ``box`` says whether it is the nodes' bounding rectangle."""

    polygon: object
    box: bool


class NodeCells(NamedTuple):
    """The cells of a node set as triangles, in its normalised coordinates.

    Attributes
    ----------
    triangles : ndarray, shape (K, 3, 2)
    owner : ndarray of int, shape (K,)
        The node whose cell each triangle is part of.
    area : ndarray, shape (n,)
        The area of the cell of each node asked for (the sum of its triangles' areas).
    """

    triangles: np.ndarray
    owner: np.ndarray
    area: np.ndarray


def tensor_axes(unit):
    """The sorted x and y values of a tensor grid, or None if ``unit`` is not one.

    >>> import numpy as np
    >>> x, y = tensor_axes(np.array([[0, 0], [1, 0], [0, 3], [1, 3]], float))
    >>> x.tolist(), y.tolist()
    ([0.0, 1.0], [0.0, 3.0])
    >>> print(tensor_axes(np.array([[0, 0], [1, 0], [0, 3]], float)))
    None
    """
    x, y = np.unique(unit[:, 0]), np.unique(unit[:, 1])
    # the points are distinct, so len(x) * len(y) of them are every pair of an x and a y
    return (x, y) if x.size >= 2 and y.size >= 2 and x.size * y.size == len(unit) else None


def node_region(nodes):
    """The domain of ``nodes`` (``nodes.domain``) as a :class:`NodeRegion`.

    A node set without a domain must be a tensor grid, whose domain is then its
    bounding rectangle. That the nodes fill their domain, the node set checked
    when it was made.

    Raises
    ------
    ValueError
        No domain for nodes that are not a tensor grid.
    """
    domain = nodes.domain
    unit = nodes.search.points
    low, high = bounding_box(unit)
    if domain is None:
        if tensor_axes(unit) is None:
            raise ValueError("the cells and supports of these nodes cannot be clipped without "
                             "their domain: they are not a tensor grid, whose bounding "
                             "rectangle would be its domain; give the node set the "
                             "sspheat.domains.Domain it was made for "
                             "(nodes.replace(domain=...))")
        return NodeRegion(_prepared(shapely.box(*low, *high)), True)
    smallest = float(nodes.spacing.min()) / nodes.scale
    shell, *holes = (_loop_vertices(nodes, loop, k > 0, smallest)
                     for k, loop in enumerate(domain.loops))
    polygon = _prepared(shapely.Polygon(shell, holes))
    box_area = float(np.prod(high - low))
    box = (not holes and np.isclose(polygon.area, box_area, rtol=1e-12, atol=0.0)
           and np.allclose(polygon.bounds, [*low, *high], rtol=0.0, atol=1e-12))
    return NodeRegion(polygon, bool(box))


def _prepared(polygon):
    shapely.prepare(polygon)
    return polygon


def _loop_vertices(nodes, loop, hole, smallest):
    """A loop's polygon in the nodes' normalised coordinates (see :data:`CIRCLE_SAGITTA`)."""
    if not isinstance(loop, CircleLoop):
        return nodes.to_unit(loop.vertices)
    radius = loop.radius / nodes.scale
    # sagitta r (1 - cos(pi / n)) <= CIRCLE_SAGITTA * smallest spacing
    n = int(np.ceil(np.pi / np.arccos(max(1.0 - CIRCLE_SAGITTA * smallest / radius, -1.0))))
    n = max(n, MIN_CIRCLE_SEGMENTS)
    angle = 2.0 * np.pi * np.arange(n) / n
    reach = radius / np.cos(np.pi / n) if hole else radius
    center = nodes.to_unit(np.asarray(loop.center)[None, :])[0]
    return center + reach * np.column_stack([np.cos(angle), np.sin(angle)])


def node_cells(nodes, region, at=None):
    """The cells of ``nodes`` in ``region`` (:func:`node_region`) as :class:`NodeCells`.

    Parameters
    ----------
    nodes : sspheat.NodeSet
    region : NodeRegion
    at : array_like of int, optional
        The nodes whose cells are wanted (default all).

    Raises
    ------
    ValueError
        See :func:`cell_pieces`, and if a node wanted has a cell of zero area.
    """
    at = np.arange(len(nodes)) if at is None else np.asarray(at)
    triangles, owner = cell_pieces(nodes, region, at)(0, at.size)
    area = np.bincount(owner, weights=triangle_areas(triangles), minlength=at.size)
    check_cells(nodes, at, area)
    return NodeCells(triangles, at[owner], area)


def cell_pieces(nodes, region, at):
    """The cells of the nodes ``at`` in ``region``, a part at a time.

    Returns
    -------
    callable
        ``pieces(first, last)``: the triangles (K, 3, 2) of the cells of
        ``at[first:last]`` and their owners (K,), counted from ``first``. On a tensor grid
        each call builds its cells only; Voronoi cells are built, clipped and checked for
        all nodes at once.

    Raises
    ------
    ValueError
        If the Voronoi cells, clipped, do not tile the region (their areas do not add up to
        its area within :data:`AREA_TOLERANCE`).
    """
    unit, at = nodes.search.points, np.asarray(at)
    axes = tensor_axes(unit)
    if region.box and axes is not None:
        return lambda first, last: _grid_triangles(unit[at[first:last]], *axes)
    triangles, owner = _voronoi_triangles(nodes, region)
    _check_tiling(triangle_areas(triangles).sum(), region.polygon.area)
    position = np.full(len(unit), -1)
    position[at] = np.arange(at.size)
    wanted = np.flatnonzero(position[owner] >= 0)
    take = wanted[np.argsort(position[owner[wanted]], kind="stable")]
    triangles, owner = triangles[take], position[owner[take]]

    def pieces(first, last):
        part = slice(*np.searchsorted(owner, [first, last]))
        return triangles[part], owner[part] - first
    return pieces


def check_cells(nodes, at, area):
    """Raise if a node of ``at`` has a cell of zero ``area`` (one per node of ``at``)."""
    empty = np.asarray(at)[~(np.asarray(area) > 0.0)]
    if empty.size:
        i = int(empty[0])
        raise ValueError(f"node {i} at ({nodes.points[i, 0]:.6g}, {nodes.points[i, 1]:.6g}) has "
                         "no cell inside the domain: does the domain given hold the nodes?")


def _grid_triangles(unit, x, y):
    """The dual cells of the nodes ``unit`` of the tensor grid of ``x`` and ``y``, each
    split at its node into up to four rectangles (none of zero area), two triangles each;
    and the owners, indices into ``unit``."""
    edges = []
    for values, coordinate in ((x, unit[:, 0]), (y, unit[:, 1])):
        middle = (values[:-1] + values[1:]) / 2.0
        k = np.searchsorted(values, coordinate)
        below = np.concatenate([values[:1], middle])[k]
        above = np.concatenate([middle, values[-1:]])[k]
        edges.append(np.stack([np.column_stack([below, coordinate]),
                               np.column_stack([coordinate, above])], axis=1))  # (M, 2, 2)
    (ex, ey), owner_of = edges, np.arange(len(unit))
    # rectangle (i, j) of node m: [ex[m, i, 0], ex[m, i, 1]] x [ey[m, j, 0], ey[m, j, 1]]
    x0, x1 = np.repeat(ex[:, :, 0], 2, axis=1), np.repeat(ex[:, :, 1], 2, axis=1)
    y0, y1 = np.tile(ey[:, :, 0], 2), np.tile(ey[:, :, 1], 2)
    keep = (x1 > x0) & (y1 > y0)
    x0, x1, y0, y1 = x0[keep], x1[keep], y0[keep], y1[keep]
    owner = np.repeat(np.broadcast_to(owner_of[:, None], keep.shape)[keep], 2)
    corners = [np.column_stack(c) for c in ((x0, y0), (x1, y0), (x1, y1), (x0, y1))]
    lower = np.stack([corners[0], corners[1], corners[2]], axis=1)
    upper = np.stack([corners[0], corners[2], corners[3]], axis=1)
    return np.stack([lower, upper], axis=1).reshape(-1, 3, 2), owner


def _voronoi_triangles(nodes, region):
    """The triangles between each node and the edges of its Voronoi cell clipped to
    ``region``, and their owners (see :data:`START_HALF_WIDTH`)."""
    unit = nodes.search.points
    half = START_HALF_WIDTH * nodes.spacing / nodes.scale
    polygon = region.polygon
    # a triangle with its vertices in a convex region lies in it; else it may cross an edge
    convex = not polygon.interiors and polygon.area >= (1.0 - 1e-12) * polygon.convex_hull.area
    clip_near = None if region.box or convex else _near_edge(nodes, half)
    pending, done = np.arange(len(unit)), []
    for _ in range(MAX_WIDENINGS + 1):
        # blocks of squares of about one size: the neighbour lists of a block are as long
        # as its widest square's
        pending = pending[np.argsort(half[pending], kind="stable")]
        triangles, owner = (np.concatenate(part) for part in zip(*(
            _cell_triangles(nodes, region, block, half[block], clip_near)
            for block in np.array_split(pending, -(-pending.size // CHUNK)))))
        reach = np.zeros(len(unit), dtype=bool)
        reach[owner[_reaches_square(triangles, unit[owner], half[owner])]] = True
        keep = ~reach[owner]
        done.append((triangles, owner) if keep.all() else (triangles[keep], owner[keep]))
        pending = np.flatnonzero(reach)
        if pending.size == 0:
            return done[0] if len(done) == 1 else tuple(np.concatenate(a) for a in zip(*done))
        half[pending] *= 2.0
    i = int(pending[0])
    raise ValueError(f"the Voronoi cell of node {i} at ({nodes.points[i, 0]:.6g}, "
                     f"{nodes.points[i, 1]:.6g}) reaches over "
                     f"{half[i] * nodes.scale / nodes.spacing[i] / 2.0:.3g} spacings from it "
                     f"inside the domain ({pending.size} node(s) in all): the nodes do not "
                     "fill the domain there; pass the domain the nodes were made for")


def _near_edge(nodes, half):
    """Nodes whose cells may cross the domain's boundary: those within the reach of their
    first square (sqrt(2) half-widths) and two boundary spacings of a boundary node."""
    if not nodes.boundary.any():
        return np.ones(len(nodes), dtype=bool)
    edge = nodes.search.points[nodes.boundary]
    distance, _ = cKDTree(edge).query(nodes.search.points, workers=-1)
    gap = 2.0 * float(nodes.spacing[nodes.boundary].max()) / nodes.scale
    return nodes.boundary | (distance < np.sqrt(2.0) * half + gap)


def _cell_triangles(nodes, region, block, half, clip_near):
    """The Voronoi cells of the nodes ``block`` in squares of half-width ``half``, clipped to
    ``region``, as triangles from each node and their owners. The squares are cut to the
    region's bounding box, which clips the cells of a box region exactly; other cells are
    clipped by shapely where a vertex is not inside, and for the nodes ``clip_near``."""
    unit, polygon = nodes.search.points, region.polygon
    centres = unit[block]
    neighbours, distance = nodes.search.within(centres, 2.0 * np.sqrt(2.0) * half)
    vertices, counts = _voronoi.clipped_squares(unit, centres, half, polygon.bounds,
                                                neighbours, distance, MAX_VERTICES[0])
    many = np.flatnonzero(counts < 0)
    if many.size:
        more, counts_more = _voronoi.clipped_squares(
            unit, centres[many], half[many], polygon.bounds, neighbours[many],
            distance[many], MAX_VERTICES[1])
        if np.any(counts_more < 0):
            i = int(block[many[np.argmax(counts_more < 0)]])
            raise ValueError(f"the Voronoi cell of node {i} at ({nodes.points[i, 0]:.6g}, "
                             f"{nodes.points[i, 1]:.6g}) has over {MAX_VERTICES[1]} edges: "
                             "the nodes around it are degenerate")
        vertices = np.concatenate([vertices, np.zeros((len(block), MAX_VERTICES[1]
                                                       - MAX_VERTICES[0], 2))], axis=1)
        vertices[many], counts[many] = more, counts_more
    # triangle (node, vertex a, vertex a + 1) for each edge of each cell
    row, first = np.nonzero(np.arange(vertices.shape[1])[None, :] < counts[:, None])
    second = np.where(first + 1 < counts[row], first + 1, 0)
    triangles = np.stack([centres[row], vertices[row, first], vertices[row, second]], axis=1)
    keep = triangle_areas(triangles) > 0.0   # a boundary node's cell has edges through it
    triangles, owner = triangles[keep], block[row[keep]]
    if region.box:
        return triangles, owner
    inside = shapely.contains_xy(polygon, triangles[..., 0].ravel(), triangles[..., 1].ravel())
    clip = ~inside.reshape(-1, 3).all(axis=1)
    if clip_near is not None:
        clip |= clip_near[owner]
    return _clipped(triangles, owner, polygon, clip)


def _reaches_square(triangles, centres, half):
    """Whether a vertex of each triangle lies on the edge of its owner's square."""
    offset = np.abs(triangles - centres[:, None, :]).max(axis=2)
    return np.any(offset >= (1.0 - 1e-9) * half[:, None], axis=1)


def _clipped(triangles, owner, polygon, near):
    """The triangles with those flagged ``near`` replaced by their parts inside ``polygon``."""
    pieces = shapely.intersection(shapely.polygons(triangles[near]), polygon)
    parts, source = shapely.get_parts(pieces, return_index=True)
    polygonal = shapely.get_type_id(parts) == shapely.GeometryType.POLYGON
    parts, source = parts[polygonal], source[polygonal]
    split, piece = shapely.get_parts(shapely.constrained_delaunay_triangles(parts),
                                     return_index=True)
    corners = shapely.get_coordinates(split).reshape(-1, 4, 2)[:, :3]
    clipped_owner = owner[near][source[piece]]
    keep = triangle_areas(corners) > 0.0
    return (np.concatenate([triangles[~near], corners[keep]]),
            np.concatenate([owner[~near], clipped_owner[keep]]))


def _check_tiling(total, expected):
    if not abs(total - expected) <= AREA_TOLERANCE * expected:
        raise ValueError(f"the nodes' cells cover {total:.12g} of the domain's {expected:.12g} "
                         "(normalised units): they do not tile it, so some cell sticks out "
                         "of the domain or misses part of it; check that the nodes fill the "
                         "domain given, with boundary nodes along all of its boundary")
