"""The cell of each node in its domain, as triangles: the grid's dual cells or Voronoi cells.

Forcing by cell averages (:mod:`sspheat.equations.forcing`) integrates the source over the
cell of each node. The cells are built in the node set's normalised coordinates
(:attr:`sspheat.NodeSet.scale`) and tile the domain:

- on a tensor grid (every node at a pair of an x and a y value, all pairs present, as
  :func:`sspheat.uniform_grid`) in its bounding rectangle: the dual cell, from the midpoints
  between a node and its neighbours along x and along y, clipped to the rectangle. Each
  cell is split at its node into up to four rectangles of two triangles each, so that a jump
  along a grid line or along a line midway between grid lines follows triangle edges;
- otherwise: the Voronoi cell of each node (scipy.spatial.Voronoi, the points of the plane
  nearer to it than to any other node), clipped to the domain (shapely), as the triangles
  between the node and each edge of its cell (a Voronoi cell is convex and holds its node),
  clipped ones triangulated again.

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
>>> cells = node_cells(scattered, node_region(scattered, disc))
>>> round(float(cells.area.sum() * scattered.scale ** 2), 4)   # the 64-gon in the circle
3.1365
"""

from typing import NamedTuple

import numpy as np
import shapely
from scipy.spatial import Voronoi

from .domains import CircleLoop, Domain

CIRCLE_SAGITTA = 0.01
"""Largest distance between a circle of a domain and the polygon that stands for it in the
cells, in units of the smallest node spacing: a node's cell misses at most about this
fraction of its width along the circle."""
MIN_CIRCLE_SEGMENTS = 64
"""Fewest edges of the polygon of a circle."""
BOUNDARY_OFFSET = 0.25
"""Largest distance from a boundary node to the domain's boundary, in units of its spacing:
a node set whose boundary nodes lie farther does not belong to the domain given."""
AREA_TOLERANCE = 1e-9
"""Largest relative difference between the sum of the clipped cells' areas and the domain's."""
_RING = 16
"""Far points added around the nodes so that every node's Voronoi cell is bounded."""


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
    area : ndarray, shape (M,)
        The area of each node's cell (the sum of its triangles' areas).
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


def node_region(nodes, domain=None):
    """The domain of ``nodes`` as a :class:`NodeRegion`, after checking that they fill it.

    Parameters
    ----------
    nodes : sspheat.NodeSet
    domain : sspheat.domains.Domain, optional
        Where the nodes lie; None for a tensor grid, whose domain is then its bounding
        rectangle.

    Raises
    ------
    ValueError
        No domain for nodes that are not a tensor grid; an interior node outside the domain,
        or a boundary node farther than :data:`BOUNDARY_OFFSET` of its spacing from the
        domain's boundary (the nodes are not the domain's).
    """
    unit = nodes.search.points
    low, high = unit.min(axis=0), unit.max(axis=0)
    if domain is None:
        if tensor_axes(unit) is None:
            raise ValueError("the cells and supports of these nodes cannot be clipped without "
                             "their domain: they are not a tensor grid, whose bounding "
                             "rectangle would be its domain; pass the sspheat.domains.Domain "
                             "the nodes were made for (domain=...)")
        return NodeRegion(_prepared(shapely.box(*low, *high)), True)
    if not isinstance(domain, Domain):
        raise TypeError(f"domain must be a sspheat.domains.Domain, got {type(domain).__name__}")
    smallest = float(nodes.spacing.min()) / nodes.scale
    shell, *holes = (_loop_vertices(nodes, loop, k > 0, smallest)
                     for k, loop in enumerate(domain.loops))
    polygon = _prepared(shapely.Polygon(shell, holes))
    box_area = float(np.prod(high - low))
    box = (not holes and np.isclose(polygon.area, box_area, rtol=1e-12, atol=0.0)
           and np.allclose(polygon.bounds, [*low, *high], rtol=0.0, atol=1e-12))
    _check_nodes_in(nodes, domain, polygon)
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


def _check_nodes_in(nodes, domain, polygon):
    """Raise unless the interior nodes lie in the domain and the boundary nodes on its edge."""
    interior = nodes.interior
    outside = interior[~domain.contains(nodes.points[interior])]
    if outside.size:
        i = int(outside[0])
        raise ValueError(f"interior node {i} at ({nodes.points[i, 0]:.6g}, "
                         f"{nodes.points[i, 1]:.6g}) lies outside the domain given "
                         f"({outside.size} interior node(s) in all): pass the domain the "
                         "nodes were made for")
    edge = np.flatnonzero(nodes.boundary)
    offset = shapely.distance(polygon.boundary, shapely.points(nodes.search.points[edge]))
    far = edge[offset * nodes.scale > BOUNDARY_OFFSET * nodes.spacing[edge]]
    if far.size:
        i = int(far[0])
        raise ValueError(f"boundary node {i} at ({nodes.points[i, 0]:.6g}, "
                         f"{nodes.points[i, 1]:.6g}) lies "
                         f"{offset[np.searchsorted(edge, i)] * nodes.scale:.3g} from the "
                         f"domain's boundary, over {BOUNDARY_OFFSET:g} of its spacing "
                         f"({far.size} boundary node(s) in all): pass the domain the nodes "
                         "were made for")


def node_cells(nodes, region, at=None):
    """The cells of ``nodes`` in ``region`` (:func:`node_region`) as :class:`NodeCells`.

    Parameters
    ----------
    nodes : sspheat.NodeSet
    region : NodeRegion
    at : array_like of int, optional
        The nodes whose cells' triangles are wanted (default all); ``area`` is that of every
        node's cell either way.

    Raises
    ------
    ValueError
        If a node wanted has a cell of zero area in the region, or the cells do not tile the
        region (their areas do not add up to its area within :data:`AREA_TOLERANCE`).
    """
    unit = nodes.search.points
    axes = tensor_axes(unit)
    if region.box and axes is not None:
        triangles, owner = _grid_triangles(unit, *axes)
    else:
        triangles, owner, neighbours = _voronoi_triangles(unit)
        triangles, owner = _clipped(triangles, owner, region.polygon,
                                    _near_boundary(triangles, owner, neighbours, nodes,
                                                   region.polygon))
        _check_tiling(_areas(triangles).sum(), region.polygon.area)
    area = np.bincount(owner, weights=_areas(triangles), minlength=len(unit))
    at = np.arange(len(unit)) if at is None else np.asarray(at)
    empty = at[~(area[at] > 0.0)]
    if empty.size:
        i = int(empty[0])
        raise ValueError(f"node {i} at ({nodes.points[i, 0]:.6g}, {nodes.points[i, 1]:.6g}) has "
                         "no cell inside the domain: does the domain given hold the nodes?")
    wanted = np.isin(owner, at)
    return NodeCells(triangles[wanted], owner[wanted], area)


def _areas(triangles):
    edges = triangles[:, 1:] - triangles[:, :1]
    return 0.5 * np.abs(edges[:, 0, 0] * edges[:, 1, 1] - edges[:, 0, 1] * edges[:, 1, 0])


def _grid_triangles(unit, x, y):
    """The dual cells of a tensor grid, each split at its node into up to four rectangles
    (none of zero area), two triangles each."""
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


def _voronoi_triangles(unit):
    """The triangles between each node and the edges of its Voronoi cell, their owners, and
    the pairs of nodes whose cells share an edge."""
    m = len(unit)
    low, high = unit.min(axis=0), unit.max(axis=0)
    angle = 2.0 * np.pi * np.arange(_RING) / _RING
    # far enough that the ring's cells stay outside the nodes' bounding box
    ring = (low + high) / 2.0 + 4.0 * float(np.max(high - low)) * np.column_stack(
        [np.cos(angle), np.sin(angle)])
    voronoi = Voronoi(np.vstack([unit, ring]))
    pairs = voronoi.ridge_points
    ends = np.fromiter((v for ridge in voronoi.ridge_vertices for v in ridge), dtype=np.int64,
                       count=2 * len(pairs)).reshape(-1, 2)
    real = pairs < m
    triangles, owner = [], []
    for side in (0, 1):
        mine = real[:, side]
        if np.any(ends[mine] < 0):
            raise RuntimeError("a node's Voronoi cell is unbounded despite the far ring")
        triangles.append(np.stack([unit[pairs[mine, side]], voronoi.vertices[ends[mine, 0]],
                                   voronoi.vertices[ends[mine, 1]]], axis=1))
        owner.append(pairs[mine, side])
    triangles, owner = np.concatenate(triangles), np.concatenate(owner)
    keep = _areas(triangles) > 0.0   # degenerate edges (four nodes on a circle, as on grids)
    return triangles[keep], owner[keep], pairs[real.all(axis=1)]


def _near_boundary(triangles, owner, neighbours, nodes, polygon):
    """The triangles that may stick out of the region: those with a vertex not inside it,
    and those of boundary nodes and of the nodes whose cells touch theirs."""
    inside = shapely.contains_xy(polygon, triangles[:, :, 0].ravel(), triangles[:, :, 1].ravel())
    near = nodes.boundary.copy()
    near[neighbours[nodes.boundary[neighbours].any(axis=1)].ravel()] = True
    return ~inside.reshape(-1, 3).all(axis=1) | near[owner]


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
    keep = _areas(corners) > 0.0
    return (np.concatenate([triangles[~near], corners[keep]]),
            np.concatenate([owner[~near], clipped_owner[keep]]))


def _check_tiling(total, expected):
    if not abs(total - expected) <= AREA_TOLERANCE * expected:
        raise ValueError(f"the nodes' cells cover {total:.12g} of the domain's {expected:.12g} "
                         "(normalised units): they do not tile it, so some cell sticks out "
                         "of the domain or misses part of it; check that the nodes fill the "
                         "domain given, with boundary nodes along all of its boundary")
