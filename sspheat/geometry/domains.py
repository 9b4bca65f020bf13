"""Domains: regions of the plane bounded by closed curves, with named (tagged) boundary parts.

A :class:`Domain` is one outer boundary loop and any number of hole loops.
A loop is a :class:`PolygonLoop` (straight edges, one tag per edge) or a
:class:`CircleLoop` (a whole circle, one tag). Every domain is immutable and
answers the same questions: which points it contains
(:meth:`Domain.contains`), nodes along its boundary at a spacing with their
tags and outward normals (:meth:`Domain.boundary_nodes`), its
:attr:`~Domain.area`, :attr:`~Domain.bounding_box` and
:attr:`~Domain.inradius`.

Conventions, the same for every domain and for the node sets built on them:

- Going round a loop, the domain is on the left: the outer loop runs
  counterclockwise, holes run clockwise (whatever order their vertices were
  given in); the outward normal is then the tangent turned clockwise.
- A corner (a polygon vertex where the boundary turns by :data:`CORNER_ANGLE`
  or more, or where the tag changes) is always a boundary node; between
  corners, nodes run along the chain of edges at the spacing. A corner takes the tag of
  the edge that *leaves* it in that direction of travel, and its normal is
  the normalised mean of the outward unit normals of the two edges that meet
  there (the bisector; at the re-entrant corner of the L-shape it points into
  the missing quadrant).
- Circles are discretised exactly on the circle (up to rounding), starting at
  angle 0, with at least :data:`MIN_CIRCLE_NODES` nodes.

The factories and their tags:

=====================================  ===========================================
``rectangle(a, b)``                    ``"bottom"``, ``"right"``, ``"top"``, ``"left"``
``disc(radius, center)``               ``"circle"``
``annulus(r_inner, r_outer, center)``  ``"inner"``, ``"outer"``
``l_shape()``                          ``"bottom"``, ``"reentrant"`` (both edges at the
                                       origin), ``"right"``, ``"top"``, ``"left"``
``plate_with_hole(a, b, radius)``      the rectangle's four, and ``"hole"``
``polygon(vertices, holes, tags)``     ``"edge0"``, ``"edge1"``, ... in the order of
                                       ``vertices``, or ``tags``; hole k: ``"hole<k>"``
``from_mesh(mesh_or_path)``            the mesh's physical groups of lines (gmsh), cell
                                       sets or named boundaries, ``"boundary"`` elsewhere
=====================================  ===========================================

Examples
--------
>>> import numpy as np
>>> from sspheat import domains
>>> square = domains.rectangle(a=1.0, b=1.0)
>>> square.contains([[0.5, 0.5], [1.5, 0.5], [1.0, 0.5]]).tolist()   # open set
[True, False, False]
>>> points, tags, normals = square.boundary_nodes(0.5)
>>> points.tolist()
[[0.0, 0.0], [0.5, 0.0], [1.0, 0.0], [1.0, 0.5], [1.0, 1.0], [0.5, 1.0], [0.0, 1.0], [0.0, 0.5]]
>>> tags.tolist()
['bottom', 'bottom', 'right', 'right', 'top', 'top', 'left', 'left']
>>> np.round(normals[:2], 4).tolist()   # corner (0, 0): bisector of (0, -1) and (-1, 0)
[[-0.7071, -0.7071], [0.0, -1.0]]
>>> ring = domains.annulus(r_inner=0.5, r_outer=1.0)
>>> round(ring.area, 6), ring.bounding_box, ring.tags
(2.356194, (-1.0, -1.0, 1.0, 1.0), ('outer', 'inner'))
"""

import numbers
import os
from dataclasses import dataclass
from functools import cached_property
from typing import NamedTuple

import numpy as np
import shapely
from scipy.spatial import cKDTree

from .._validation import as_points, check_finite, positive_number, real_array
from .nodes import EXTENT_RANGE

VERTEX_TOLERANCE = 1e-12
"""A boundary node closer than this fraction of its loop's length to a polygon vertex is at the
vertex and takes the bisector of the two edges' normals (a chain's nodes land on vertices up to
rounding, 1e-16)."""
CORNER_ANGLE = np.pi / 12
"""A polygon vertex where the boundary turns by this (15 degrees) or more, or where the tag
changes, is a corner: always a boundary node. Nodes run along the chains of edges between
corners at the spacing, so a finely sampled curve (a 30,000-gon) gets nodes at the spacing,
not one at each vertex; where a chain turns by less than 15 degrees at a vertex, the
straight line between two nodes deviates from it by at most 0.07 spacings."""
MIN_CIRCLE_NODES = 3
"""Fewest nodes on a circle, however coarse the spacing."""
CIRCLE_SEGMENTS = 256
"""Sides of the polygons that stand for circles in the geometric checks and the inradius."""
SAMPLES_PER_SPACING = 8
"""Resolution of a variable spacing along a boundary piece: samples per local spacing."""
MAX_SAMPLES_PER_PIECE = 2 ** 16
"""Upper bound on the samples of a variable spacing along one boundary piece."""
DEFAULT_TAG = "boundary"
"""Tag of the boundary parts that a mesh leaves unnamed."""


class BoundaryNodes(NamedTuple):
    """Nodes along a domain's boundary, loop by loop (outer loop first).

    Attributes
    ----------
    points : ndarray, shape (B, 2)
    tags : ndarray of str, shape (B,)
    normals : ndarray, shape (B, 2)
        Outward unit normals (the corner convention is in :mod:`sspheat.domains`).
    """

    points: np.ndarray
    tags: np.ndarray
    normals: np.ndarray


class Spacing:
    """A node spacing: a positive number, or a function ``spacing(x, y)`` checked at every call.

    Parameters
    ----------
    spacing : float or callable
        A number > 0, or a vectorised function of the coordinate arrays
        returning one positive, finite value per point (or a scalar).

    Examples
    --------
    >>> import numpy as np
    >>> Spacing(lambda x, y: 0.1 + x)(np.array([[0.0, 0.0], [1.0, 0.0]])).tolist()
    [0.1, 1.1]
    >>> Spacing(lambda x, y: x)(np.array([[0.0, 0.5]]))
    Traceback (most recent call last):
    ...
    ValueError: spacing(x, y) returned 0.0 at (x, y) = (0, 0.5); a spacing must be positive and finite everywhere in the domain
    """

    def __init__(self, spacing):
        if isinstance(spacing, Spacing):
            self.function, self.constant = spacing.function, spacing.constant
        elif callable(spacing):
            self.function, self.constant = spacing, None
        elif isinstance(spacing, numbers.Real) and not isinstance(spacing, bool):
            self.function, self.constant = None, positive_number(spacing, "spacing")
        else:
            raise TypeError(f"spacing must be a positive number or a function spacing(x, y), "
                            f"got {type(spacing).__name__}")

    def __call__(self, points):
        """The spacing at each of ``points`` (shape (K, 2)), as an array of shape (K,)."""
        if self.constant is not None:
            return np.full(len(points), self.constant)
        values = real_array(self.function(points[:, 0], points[:, 1]), "spacing(x, y)")
        if values.ndim == 0:
            values = np.full(len(points), float(values))
        if values.shape != (len(points),):
            raise ValueError(f"spacing(x, y) must return one value per point, shape "
                             f"({len(points)},), or a scalar; got shape {values.shape}")
        bad = np.flatnonzero(~(np.isfinite(values) & (values > 0)))
        if bad.size:
            i = int(bad[0])
            raise ValueError(f"spacing(x, y) returned {float(values[i])!r} at (x, y) = "
                             f"({points[i, 0]:.6g}, {points[i, 1]:.6g}); a spacing must be "
                             "positive and finite everywhere in the domain")
        return values


def _equidistributed(lengths, locate, spacing, minimum):
    """Positions of nodes along boundary pieces, spaced at most the local spacing apart.

    Piece p (of arc length ``lengths[p]``, point ``locate(p, t)`` at parameter
    t in [0, 1], proportional to arc length) gets the fewest intervals, and at
    least ``minimum[p]``, for which every interval spans at most one local
    spacing: ``n = ceil(integral of ds / spacing)``, with nodes where that
    integral takes the values ``k / n`` of its total.

    Returns
    -------
    piece, t : ndarray
        For each node, its piece and its parameter in [0, 1), starting with
        t = 0 at every piece (so corners are nodes), sorted by piece then t.
    """
    if spacing.constant is not None:
        # the small relative slack keeps exact multiples (L = 3 s) from rounding up
        counts = np.maximum(np.ceil(lengths / spacing.constant * (1 - 1e-12)), minimum)
        counts = counts.astype(np.int64)
        piece = np.repeat(np.arange(len(lengths)), counts)
        return piece, _ragged_arange(counts) / counts[piece]
    coarse = _sample(lengths, locate, spacing, np.full(len(lengths), 16))[2]
    finest = np.minimum.reduceat(coarse, np.arange(0, coarse.size, 17))
    samples = np.clip(np.ceil(SAMPLES_PER_SPACING * lengths / finest), 16,
                      MAX_SAMPLES_PER_PIECE).astype(np.int64)
    piece, t, s = _sample(lengths, locate, spacing, samples)
    # integral of ds / spacing along each piece by the trapezoid rule, chained over pieces
    density = lengths[piece] / s
    steps = 0.5 * (density[1:] + density[:-1]) * np.diff(t)
    steps[np.diff(piece) != 0] = 0.0
    integral = np.concatenate([[0.0], np.cumsum(steps)])
    ends = np.cumsum(samples + 1) - 1
    totals = np.diff(np.concatenate([[0.0], integral[ends]]))
    counts = np.maximum(np.ceil(totals * (1 - 1e-12)), minimum).astype(np.int64)
    node_piece = np.repeat(np.arange(len(lengths)), counts)
    fraction = _ragged_arange(counts) / counts[node_piece]
    offsets = integral[ends] - totals
    targets = offsets[node_piece] + fraction * totals[node_piece]
    position = np.interp(targets, integral, piece + t)
    node_t = np.where(fraction == 0.0, 0.0, np.clip(position - node_piece, 0.0, 1.0))
    return node_piece, node_t


def _sample(lengths, locate, spacing, samples):
    """Evaluate the spacing at ``samples[p] + 1`` equispaced parameters of each piece p."""
    piece = np.repeat(np.arange(len(lengths)), samples + 1)
    t = _ragged_arange(samples + 1) / samples[piece]
    return piece, t, spacing(locate(piece, t))


def _ragged_arange(counts):
    """``concatenate([arange(c) for c in counts])`` without a Python loop."""
    starts = np.repeat(np.cumsum(counts) - counts, counts)
    return np.arange(int(counts.sum())) - starts


def _unit(vectors):
    return vectors / np.hypot(vectors[:, 0], vectors[:, 1])[:, None]


def corner_normals(edge_normals):
    """Normals at the vertices of a closed polygonal loop: the normalised mean of the two edges'.

    Parameters
    ----------
    edge_normals : ndarray, shape (n, 2)
        Unit normal of edge k, from vertex k to vertex k + 1 (mod n).

    Returns
    -------
    ndarray, shape (n, 2)
        At vertex k, the normalised mean of the normals of edges k - 1 and k.

    Examples
    --------
    >>> corner_normals(np.array([[0.0, -1.0], [1.0, 0.0]])).round(4).tolist()
    [[0.7071, -0.7071], [0.7071, -0.7071]]
    """
    return _unit(edge_normals + np.roll(edge_normals, 1, axis=0))


def _as_tag(tag, what):
    if not isinstance(tag, str):
        raise TypeError(f"{what} must be a string, got {tag!r}")
    if not tag:
        raise ValueError(f"{what} must be a non-empty string (\"\" marks nodes off the boundary)")
    return str(tag)


def _readonly(array):
    array.setflags(write=False)
    return array


def _unit_offsets(vertices):
    """The offsets of ``vertices`` to the first one, over a power of two near their largest.

    Dividing by a power of two is exact, so the shoelace sum and the collinearity
    test of the unit offsets neither underflow on a tiny polygon (1e-200 a side)
    nor cancel on one far from the origin (translated by 1e15).

    Returns
    -------
    unit : ndarray, shape (n, 2)
    scale : float
        The power of two: ``offsets = unit * scale``.
    """
    with np.errstate(over="ignore", invalid="ignore"):
        offsets = vertices - vertices[0]
        largest = float(np.max(np.abs(offsets)))
    if not (np.isfinite(largest) and largest > 0):
        return offsets, 1.0
    scale = float(np.ldexp(1.0, int(np.frexp(largest)[1]) - 1))   # 2**1024 would overflow
    return offsets / scale, scale


def _shoelace(points):
    """The signed area of the polygon ``points`` (counter-clockwise positive)."""
    ahead = np.roll(points, -1, axis=0)
    with np.errstate(over="ignore", invalid="ignore"):
        return 0.5 * float(np.sum(points[:, 0] * ahead[:, 1] - ahead[:, 0] * points[:, 1]))


@dataclass(frozen=True, eq=False)
class PolygonLoop:
    """A closed loop of straight edges: a simple polygon, as an outer boundary or a hole.

    Parameters
    ----------
    vertices : array_like, shape (n, 2)
        The corners in order round the polygon (either direction; a repeat of
        the first vertex at the end is dropped).
    tags : str or sequence of str
        One tag for every edge, or one per edge: ``tags[k]`` names the edge
        from ``vertices[k]`` to ``vertices[k + 1]`` (the last one closes the loop).

    Attributes
    ----------
    vertices : ndarray, shape (n, 2)
        Stored counterclockwise, ``tags`` reordered with them.

    Raises
    ------
    ValueError
        Fewer than 3 vertices, two consecutive equal vertices, zero area, or a
        boundary that crosses or touches itself.
    """

    vertices: np.ndarray
    tags: tuple

    def __post_init__(self):
        vertices = as_points(self.vertices, "polygon vertices")
        if len(vertices) > 3 and np.array_equal(vertices[0], vertices[-1]):
            vertices = vertices[:-1]
        n = len(vertices)
        if n < 3:
            raise ValueError(f"a polygon needs at least 3 vertices, got {n}")
        tags = self._edge_tags(self.tags, n)
        ahead = np.roll(vertices, -1, axis=0)
        same = np.flatnonzero((vertices == ahead).all(axis=1))
        if same.size:
            k = int(same[0])
            raise ValueError(f"polygon vertices {k} and {(k + 1) % n} coincide at "
                             f"({vertices[k, 0]:.6g}, {vertices[k, 1]:.6g}); remove one of them")
        unit, _ = _unit_offsets(vertices)
        if np.all(unit[:, 0] * unit[1, 1] == unit[:, 1] * unit[1, 0]):
            raise ValueError("polygon has zero area: its vertices lie on one line")
        signed = _shoelace(unit)
        # tested on the unit offsets, as shapely's predicates underflow on a polygon 1e-170 a
        # side; the reason names a point in the caller's coordinates
        if not shapely.is_valid(shapely.Polygon(unit)):
            reason = shapely.is_valid_reason(shapely.Polygon(vertices))
            raise ValueError(f"polygon is not simple ({reason}): its edges must not cross or "
                             "touch; give the vertices in order round the boundary")
        if signed < 0:
            vertices, tags = _reversed_loop(vertices, tags)
        object.__setattr__(self, "vertices", _readonly(vertices))
        object.__setattr__(self, "tags", tags)

    @staticmethod
    def _edge_tags(tags, n):
        if isinstance(tags, str):
            return (_as_tag(tags, "tag"),) * n
        try:
            tags = tuple(tags)
        except TypeError:
            raise TypeError(f"tags must be a string or one string per edge, got {tags!r}") from None
        if len(tags) != n:
            raise ValueError(f"tags must give one tag per edge: the polygon has {n} edges, "
                             f"got {len(tags)} tags")
        return tuple(_as_tag(t, f"tag of edge {k}") for k, t in enumerate(tags))

    @property
    def area(self):
        """Enclosed area (0 if it underflows, inf or NaN if it overflows: :class:`Domain`
        refuses both), from the offsets to the first vertex so that it does not cancel far
        from the origin."""
        unit, scale = _unit_offsets(self.vertices)
        with np.errstate(over="ignore", under="ignore", invalid="ignore"):
            return _shoelace(unit) * scale * scale

    @property
    def bounds(self):
        """``(xmin, ymin, xmax, ymax)``."""
        return (*map(float, self.vertices.min(axis=0)), *map(float, self.vertices.max(axis=0)))

    @property
    def corners(self):
        """The vertices that are corners (see :data:`CORNER_ANGLE`), shape (K, 2)."""
        return self.vertices[_corner_vertices(self.vertices, np.asarray(self.tags))]

    @cached_property
    def _shape(self):
        shape = shapely.Polygon(self.vertices)
        shapely.prepare(shape)
        return shape

    @cached_property
    def _rectangle(self):
        """``bounds`` if the loop is an axis-aligned rectangle (four vertices, every edge
        along an axis: a simple polygon), else None."""
        v = self.vertices
        edges = np.roll(v, -1, axis=0) - v
        return self.bounds if len(v) == 4 and np.all(np.any(edges == 0, axis=1)) else None

    def inside(self, points, closed):
        """Whether points are inside the loop: strictly, or with the loop itself if ``closed``.

        On an axis-aligned rectangle by comparing coordinates with its sides, which is exact
        as shapely's predicates are: shapely took 77 ms for 10^6 points in the prepared
        rectangle."""
        x, y = points[:, 0], points[:, 1]
        if self._rectangle is not None:
            x0, y0, x1, y1 = self._rectangle
            if closed:
                return (x0 <= x) & (x <= x1) & (y0 <= y) & (y <= y1)
            return (x0 < x) & (x < x1) & (y0 < y) & (y < y1)
        test = shapely.intersects_xy if closed else shapely.contains_xy
        return test(self._shape, x, y)

    def approximation(self, hole):
        """The polygon itself (exact, whatever ``hole``)."""
        return self._shape

    def discretise(self, spacing, hole):
        """Nodes, tags and outward normals, travelling with the domain on the left.

        Nodes are spaced along each chain of edges between corners (see
        :data:`CORNER_ANGLE`), corners included.
        """
        vertices, tags = (_reversed_loop(self.vertices, self.tags) if hole
                          else (self.vertices, self.tags))
        edges = np.roll(vertices, -1, axis=0) - vertices
        lengths = np.hypot(edges[:, 0], edges[:, 1])
        edge_normals = np.column_stack([edges[:, 1], -edges[:, 0]]) / lengths[:, None]
        tags = np.asarray(tags)
        corner = _corner_vertices(vertices, tags)
        corner[0] |= not corner.any()
        # edges in order from the first corner; chain c runs from corner c to corner c + 1
        edge = np.roll(np.arange(len(edges)), -int(np.argmax(corner)))
        first_edge = np.flatnonzero(corner[edge])
        along = np.cumsum(lengths[edge]) - lengths[edge]      # arc length before each edge
        chain_length = np.add.reduceat(lengths[edge], first_edge)
        single = np.diff(np.append(first_edge, len(edge))) == 1

        def locate(piece, t):
            arc = along[first_edge[piece]] + t * chain_length[piece]
            k = np.clip(np.searchsorted(along, arc, side="right") - 1, first_edge[piece],
                        np.append(first_edge[1:], len(edge))[piece] - 1)
            # a chain of one edge: exactly the point at fraction t of it
            fraction = np.where(single[piece], t, (arc - along[k]) / lengths[edge[k]])
            return vertices[edge[k]] + fraction[:, None] * edges[edge[k]], edge[k]

        piece, t = _equidistributed(chain_length, lambda p, t: locate(p, t)[0], spacing,
                                    np.ones(len(chain_length)))
        points, on_edge = locate(piece, t)
        # a node on a vertex (a corner, or one a chain's spacing lands on) takes the bisector,
        # the outward normal there of the domain's geometry (BoundaryPieces)
        vertex = np.where(t == 0.0, edge[first_edge[piece]], -1)
        tolerance = VERTEX_TOLERANCE * float(lengths.sum())
        for end in (on_edge, (on_edge + 1) % len(vertices)):
            close = np.hypot(*(points - vertices[end]).T) <= tolerance
            vertex = np.where((vertex < 0) & close, end, vertex)
        normals = edge_normals[on_edge]
        at_vertex = vertex >= 0
        normals[at_vertex] = corner_normals(edge_normals)[vertex[at_vertex]]
        return points, tags[on_edge], normals


def _corner_vertices(vertices, tags):
    """Which vertices of a loop (vertex k starts edge k, of tag ``tags[k]``) are corners:
    the boundary turns there by :data:`CORNER_ANGLE` or more, or the tag changes."""
    edges = np.roll(vertices, -1, axis=0) - vertices
    before = np.roll(edges, 1, axis=0)
    turn = np.arctan2(before[:, 0] * edges[:, 1] - before[:, 1] * edges[:, 0],
                      np.einsum("ij,ij->i", before, edges))
    return (np.abs(turn) >= CORNER_ANGLE) | (tags != np.roll(tags, 1))


def _reversed_loop(vertices, tags):
    """The same loop travelled the other way: edge k of the result is an edge of the input."""
    return vertices[::-1].copy(), tuple(np.roll(np.asarray(tags, dtype=object)[::-1], -1))


@dataclass(frozen=True, eq=False)
class CircleLoop:
    """A whole circle, as an outer boundary or a hole.

    Parameters
    ----------
    center : (float, float)
    radius : float
    tag : str
    """

    center: tuple
    radius: float
    tag: str

    def __post_init__(self):
        object.__setattr__(self, "center", _as_center(self.center))
        object.__setattr__(self, "radius", positive_number(self.radius, "radius"))
        _as_tag(self.tag, "tag")

    @property
    def tags(self):
        """The loop's one tag, as a tuple like :attr:`PolygonLoop.tags`."""
        return (self.tag,)

    @property
    def corners(self):
        """A circle has none: an empty array of shape (0, 2)."""
        return np.zeros((0, 2))

    @property
    def area(self):
        """Enclosed area, pi r^2 (inf if that overflows: :class:`Domain` refuses it)."""
        with np.errstate(over="ignore"):
            return float(np.pi * np.float64(self.radius) ** 2)

    @property
    def bounds(self):
        """``(xmin, ymin, xmax, ymax)``."""
        (x, y), r = self.center, self.radius
        return (x - r, y - r, x + r, y + r)

    def inside(self, points, closed):
        """Whether points are inside the circle: strictly, or with the circle if ``closed``."""
        squared = (points[:, 0] - self.center[0]) ** 2 + (points[:, 1] - self.center[1]) ** 2
        return squared <= self.radius ** 2 if closed else squared < self.radius ** 2

    def approximation(self, hole):
        """A regular polygon inside the circle, or around it for a hole.

        Either way the checks that a hole lies inside the outer boundary and
        away from the other holes err on the safe side.
        """
        angle = np.linspace(0.0, 2 * np.pi, CIRCLE_SEGMENTS, endpoint=False)
        r = self.radius / np.cos(np.pi / CIRCLE_SEGMENTS) if hole else self.radius
        return shapely.Polygon(np.column_stack([self.center[0] + r * np.cos(angle),
                                                self.center[1] + r * np.sin(angle)]))

    def discretise(self, spacing, hole):
        """Nodes on the circle, tags and outward normals, travelling with the domain on the left."""
        turn = -1.0 if hole else 1.0

        def radial(t):
            angle = turn * 2 * np.pi * t
            return np.column_stack([np.cos(angle), np.sin(angle)])

        def locate(piece, t):
            return np.asarray(self.center) + self.radius * radial(t)

        _, t = _equidistributed(np.array([2 * np.pi * self.radius]), locate, spacing,
                                np.array([MIN_CIRCLE_NODES]))
        direction = radial(t)
        return (np.asarray(self.center) + self.radius * direction, np.full(len(t), self.tag),
                -direction if hole else direction)


def _as_center(center):
    try:
        center = np.asarray(center, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f"center must be a pair of numbers (x, y), got {center!r}") from None
    if center.shape != (2,):
        raise ValueError(f"center must be a pair of numbers (x, y), got shape {center.shape}")
    check_finite(center, "center")
    return (float(center[0]), float(center[1]))


LOOPS = (PolygonLoop, CircleLoop)


@dataclass(frozen=True, eq=False)
class Domain:
    """A region bounded by an outer loop, minus holes.

    Parameters
    ----------
    outer : PolygonLoop or CircleLoop
        The outer boundary.
    holes : sequence of PolygonLoop or CircleLoop
        Holes, each strictly inside ``outer`` and apart from the others.
    name : str
        A label for reports.

    Raises
    ------
    ValueError
        A hole that is not strictly inside the outer boundary, or two holes
        that overlap or touch. Circles are checked through regular
        :data:`CIRCLE_SEGMENTS`-gons (inside the outer circle, around a hole
        circle), so a hole within about 8e-5 radii of another loop is refused.

    Examples
    --------
    A square plate with a square hole, built from its loops:

    >>> from sspheat.geometry.domains import Domain, PolygonLoop
    >>> plate = Domain(PolygonLoop([[0, 0], [3, 0], [3, 3], [0, 3]], "outside"),
    ...                [PolygonLoop([[1, 1], [2, 1], [2, 2], [1, 2]], "inside")])
    >>> plate.area, plate.contains([[1.5, 1.5], [0.5, 1.5]]).tolist()
    (8.0, [False, True])
    """

    outer: PolygonLoop | CircleLoop
    holes: tuple = ()
    name: str = "domain"

    def __post_init__(self):
        if not isinstance(self.outer, LOOPS):
            raise TypeError(f"outer must be a PolygonLoop or a CircleLoop, got "
                            f"{type(self.outer).__name__}")
        holes = tuple(self.holes)
        for k, hole in enumerate(holes):
            if not isinstance(hole, LOOPS):
                raise TypeError(f"hole {k} must be a PolygonLoop or a CircleLoop, got "
                                f"{type(hole).__name__}")
        object.__setattr__(self, "holes", holes)
        x0, y0, x1, y1 = self.outer.bounds
        size = max(x1 - x0, y1 - y0)
        if not (np.isfinite(size) and EXTENT_RANGE[0] <= size <= EXTENT_RANGE[1]):
            raise ValueError(f"the domain spans {size:.3g}, outside the {EXTENT_RANGE[0]:.3g}.."
                             f"{EXTENT_RANGE[1]:.3g} that node sets accept; rescale it (the "
                             "method is scale-invariant)")
        outer = self.outer.approximation(hole=False)
        shapes = [hole.approximation(hole=True) for hole in holes]
        for k, shape in enumerate(shapes):
            if not outer.contains_properly(shape):
                raise ValueError(f"hole {k} is not strictly inside the outer boundary (it lies "
                                 "outside, crosses or touches it); move or shrink the hole")
        if len(shapes) > 1:
            # one spatial index keeps this linear in the holes of a perforated mesh
            tree = shapely.STRtree(shapes)
            first, second = tree.query(shapes, predicate="intersects")
            pairs = first < second
            if pairs.any():
                i, j = int(first[pairs][0]), int(second[pairs][0])
                raise ValueError(f"holes {i} and {j} overlap or touch; holes must be disjoint")
        area = self.area
        if not (np.isfinite(area) and area > 0):
            what = "underflows to 0" if area == 0 else "overflows"
            raise ValueError(f"the domain's area ({area:.3g}) is not a positive, finite "
                             f"floating-point number: it {what} at the domain's size "
                             f"({size:.3g}); rescale the domain to a size near 1 (the method is "
                             "scale-invariant)")

    @property
    def loops(self):
        """The outer loop, then the holes."""
        return (self.outer, *self.holes)

    @property
    def tags(self):
        """The boundary tags, each once, outer loop first."""
        return tuple(dict.fromkeys(tag for loop in self.loops for tag in loop.tags))

    @property
    def corners(self):
        """The corners of all loops, shape (K, 2): the polygon vertices where the boundary
        turns by :data:`CORNER_ANGLE` or more or the tag changes (circles have none). Every
        corner is a node of :meth:`boundary_nodes`."""
        return np.concatenate([loop.corners for loop in self.loops])

    def corner_mask(self, points, tolerance=1e-12):
        """Which of ``points`` are corners of the domain, for :class:`sspheat.NodeSet`'s ``corners``.

        Parameters
        ----------
        points : array_like, shape (K, 2)
        tolerance : float
            A point within this fraction of the domain's size of a corner is at it.

        Returns
        -------
        ndarray of bool, shape (K,)

        Examples
        --------
        >>> from sspheat import domains
        >>> domains.rectangle().corner_mask([[0, 0], [0.5, 0], [1, 1]]).tolist()
        [True, False, True]
        """
        points = as_points(points, "points")
        corners = self.corners
        if len(corners) == 0:
            return np.zeros(len(points), dtype=bool)
        distance, _ = cKDTree(corners).query(points)
        return distance <= positive_number(tolerance, "tolerance") * self._size

    @property
    def area(self):
        """Area: the outer loop's less the holes'."""
        return self.outer.area - sum(hole.area for hole in self.holes)

    @property
    def bounding_box(self):
        """``(xmin, ymin, xmax, ymax)`` of the outer boundary."""
        return self.outer.bounds

    @cached_property
    def inradius(self):
        """Radius of the largest disc inside the domain.

        Computed by shapely on the boundary polygons (circles as
        :data:`CIRCLE_SEGMENTS`-gons) to 1e-3 of the domain's size. A node
        spacing may not exceed it.
        """
        shape = shapely.Polygon(self.outer.approximation(hole=False).exterior,
                                [h.approximation(hole=True).exterior for h in self.holes])
        return float(shapely.maximum_inscribed_circle(shape, 1e-3 * self._size).length)

    @property
    def _size(self):
        xmin, ymin, xmax, ymax = self.bounding_box
        return max(xmax - xmin, ymax - ymin)

    def contains(self, points):
        """Whether each point lies in the open domain (points on the boundary do not).

        Parameters
        ----------
        points : array_like, shape (K, 2)
            K may be 0.

        Returns
        -------
        ndarray of bool, shape (K,)
            Exact for polygons (shapely's robust predicates); on a circle, up
            to the rounding of ``(x - cx)^2 + (y - cy)^2 < r^2``.
        """
        if np.shape(points) == (0, 2):
            return np.zeros(0, dtype=bool)
        points = as_points(points, "points")
        inside = self.outer.inside(points, closed=False)
        for hole in self.holes:
            inside &= ~hole.inside(points, closed=True)
        return inside

    def covers(self, points, margin=None):
        """Whether each point lies in the closed domain or within ``margin`` of it.

        Parameters
        ----------
        points : array_like, shape (K, 2)
        margin : float or array_like of shape (K,), optional
            Distances (in the points' units) by which a point may lie outside.
            Default: 1e-9 of the domain's size (rounding).

        Examples
        --------
        >>> from sspheat import domains
        >>> domains.disc().covers([[0.0, 0.0], [1.0, 0.0], [0.8, 0.8]]).tolist()
        [True, True, False]
        """
        points = as_points(points, "points")
        margin = 1e-9 * self._size if margin is None else np.asarray(margin, dtype=float)
        return self.contains(points) | (self.boundary_distance(points) <= margin)

    def boundary_distance(self, points):
        """The distance from each point to the domain's boundary (to the nearest loop).

        Examples
        --------
        >>> from sspheat import domains
        >>> domains.annulus(0.5, 1.0).boundary_distance([[0.0, 0.7], [2.0, 0.0]]).round(12).tolist()
        [0.2, 1.0]
        """
        points = as_points(points, "points")
        distance = np.full(len(points), np.inf)
        for loop in self.loops:
            if isinstance(loop, CircleLoop):
                gap = np.abs(np.hypot(points[:, 0] - loop.center[0],
                                      points[:, 1] - loop.center[1]) - loop.radius)
            else:
                gap = shapely.distance(loop.approximation(False).exterior,
                                       shapely.points(points))
            distance = np.minimum(distance, gap)
        return distance

    def boundary_nodes(self, spacing):
        """Nodes along every boundary loop, corners included, with their tags and normals.

        Parameters
        ----------
        spacing : float or callable
            Largest distance between consecutive nodes along the boundary: a
            number, or a function ``spacing(x, y)`` (then each interval spans
            at most one local spacing, measured along the curve). It may not
            exceed :attr:`inradius`.

        Returns
        -------
        BoundaryNodes
            ``points, tags, normals``, the outer loop first, each loop in its
            direction of travel (see :mod:`sspheat.domains`). On a piece of
            length L at constant spacing s the nodes are L / ceil(L / s) apart.

        Raises
        ------
        ValueError
            A spacing that is not positive and finite, or larger than the domain.
        """
        spacing = Spacing(spacing)
        if spacing.constant is not None:
            self.check_spacing(np.array([spacing.constant]))
        parts = [loop.discretise(spacing, hole=k > 0) for k, loop in enumerate(self.loops)]
        points, tags, normals = (np.concatenate(p) for p in zip(*parts))
        if spacing.constant is None:
            self.check_spacing(spacing(points))
        return BoundaryNodes(points, tags.astype(str), normals)

    def check_spacing(self, values):
        """Raise unless one of the spacing ``values`` is at most :attr:`inradius`."""
        smallest = float(np.min(values))
        # the inradius is computed to 1e-3 of the domain's size: do not refuse on that error
        if smallest > self.inradius + 1e-3 * self._size:
            raise ValueError(f"spacing {smallest:.6g} is larger than the domain: the largest "
                             f"disc inside it has radius {self.inradius:.6g}; use a spacing of "
                             "at most that (several times smaller for a useful node set)")

    def __repr__(self):
        return (f"Domain({self.name!r}, area {self.area:.6g}, {len(self.holes)} hole(s), "
                f"tags {list(self.tags)})")


def rectangle(a=1.0, b=1.0):
    """The rectangle [0, a] x [0, b], the domain of :func:`sspheat.uniform_grid`.

    Edges ``"bottom"``, ``"right"``, ``"top"``, ``"left"``; each corner takes the
    tag of the edge leaving it counterclockwise (``(0, 0)`` is ``"bottom"``).

    >>> rectangle(1.0, 2.0)
    Domain('rectangle', area 2, 0 hole(s), tags ['bottom', 'right', 'top', 'left'])
    """
    a, b = positive_number(a, "a"), positive_number(b, "b")
    return Domain(PolygonLoop([[0, 0], [a, 0], [a, b], [0, b]],
                              ("bottom", "right", "top", "left")), name="rectangle")


def disc(radius=1.0, center=(0.0, 0.0)):
    """The disc of ``radius`` about ``center``, tagged ``"circle"``.

    >>> round(disc(2.0).area, 6)
    12.566371
    """
    return Domain(CircleLoop(center, radius, "circle"), name="disc")


def annulus(r_inner=0.5, r_outer=1.0, center=(0.0, 0.0)):
    """The ring between two concentric circles, tagged ``"inner"`` and ``"outer"``.

    >>> annulus(0.5, 1.0).contains([[0.75, 0.0], [0.25, 0.0]]).tolist()
    [True, False]
    """
    r_inner, r_outer = positive_number(r_inner, "r_inner"), positive_number(r_outer, "r_outer")
    if r_inner >= r_outer:
        raise ValueError(f"r_inner must be smaller than r_outer, got {r_inner} >= {r_outer}")
    return Domain(CircleLoop(center, r_outer, "outer"), (CircleLoop(center, r_inner, "inner"),),
                  name="annulus")


def l_shape():
    """(-1, 1)^2 without [0, 1] x [-1, 0]: the L-shape, re-entrant corner at the origin.

    Edges counterclockwise from (-1, -1): ``"bottom"`` (y = -1), ``"reentrant"``
    (x = 0, y < 0), ``"reentrant"`` (y = 0, x > 0), ``"right"`` (x = 1),
    ``"top"`` (y = 1), ``"left"`` (x = -1). The origin is a ``"reentrant"``
    node with normal (1, -1) / sqrt(2).

    >>> l_shape().area
    3.0
    """
    return Domain(PolygonLoop([[-1, -1], [0, -1], [0, 0], [1, 0], [1, 1], [-1, 1]],
                              ("bottom", "reentrant", "reentrant", "right", "top", "left")),
                  name="l_shape")


def plate_with_hole(a=1.0, b=1.0, radius=0.25, center=None):
    """The rectangle [0, a] x [0, b] with a circular hole (tag ``"hole"``), centred by default.

    >>> round(plate_with_hole(1.0, 1.0, 0.25).area, 4)   # 1 - pi / 16
    0.8037
    """
    a, b = positive_number(a, "a"), positive_number(b, "b")
    center = (0.5 * a, 0.5 * b) if center is None else center
    return Domain(rectangle(a, b).outer, (CircleLoop(center, radius, "hole"),),
                  name="plate_with_hole")


def polygon(vertices, holes=(), tags=None):
    """A simple polygon, with optional polygonal holes.

    Parameters
    ----------
    vertices : array_like, shape (n, 2)
        Corners in order round the boundary (either direction).
    holes : sequence of array_like
        Each hole's corners, in order.
    tags : sequence of str, optional
        One tag per edge, ``tags[k]`` for the edge from ``vertices[k]`` to
        ``vertices[k + 1]``; default ``"edge0"``, ``"edge1"``, .... Every edge
        of hole k is tagged ``"hole<k>"``.

    Raises
    ------
    ValueError
        Fewer than 3 vertices, a self-intersecting boundary, a hole outside
        the polygon or touching it, overlapping holes.

    Examples
    --------
    >>> tri = polygon([[0, 0], [1, 0], [0, 1]])
    >>> tri.tags, tri.area
    (('edge0', 'edge1', 'edge2'), 0.5)
    >>> polygon([[0, 0], [1, 1], [1, 0], [0, 1]])
    Traceback (most recent call last):
    ...
    ValueError: polygon is not simple (Self-intersection[0.5 0.5]): its edges must not cross or touch; give the vertices in order round the boundary
    """
    vertices = as_points(vertices, "polygon vertices")
    if isinstance(tags, str):
        raise TypeError(f"tags must be a sequence of one tag per edge, got the string {tags!r}; "
                        "pass a list such as [\"bottom\", \"right\", ...] (to give every edge "
                        "one tag, use [tag] * number_of_edges)")
    if tags is None:
        closing = len(vertices) > 3 and np.array_equal(vertices[0], vertices[-1])
        tags = tuple(f"edge{k}" for k in range(len(vertices) - closing))
    return Domain(PolygonLoop(vertices, tags),
                  tuple(PolygonLoop(hole, f"hole{k}") for k, hole in enumerate(holes)),
                  name="polygon")


def from_mesh(mesh_or_path):
    """The domain covered by a 2D mesh, its boundary polygons tagged as the mesh names them.

    Parameters
    ----------
    mesh_or_path : meshio.Mesh, skfem.Mesh, str or os.PathLike
        A scikit-fem triangle or quad mesh (tags from ``mesh.boundaries``), a
        meshio mesh (tags from the cell sets or gmsh physical groups of its
        line cells), or the path of a file meshio reads, such as a gmsh .msh.

    Returns
    -------
    Domain
        One outer polygon and a polygonal hole per inner boundary loop; every
        boundary vertex of the mesh is a polygon vertex. Boundary facets that
        no group names are tagged ``"boundary"``.

    Raises
    ------
    FileNotFoundError, ValueError, TypeError
        A missing or unreadable file, a mesh without triangle or quad cells (so
        without a boundary), a mesh in several pieces, or a non-planar mesh.

    Examples
    --------
    >>> import skfem
    >>> square = from_mesh(skfem.MeshTri().refined(2).with_defaults())
    >>> square.area, sorted(square.tags)
    (1.0, ['bottom', 'left', 'right', 'top'])
    """
    return _mesh_domain(mesh_boundary(mesh_or_path))


def _mesh_domain(boundary):
    """The :class:`Domain` of a :class:`MeshBoundary` (see :func:`from_mesh`)."""
    outer, holes = [], []
    for loop, tags in zip(boundary.loops, boundary.tags):
        vertices = boundary.points[loop]
        ahead = np.roll(vertices, -1, axis=0)
        signed = np.sum(vertices[:, 0] * ahead[:, 1] - ahead[:, 0] * vertices[:, 1])
        (outer if signed > 0 else holes).append(PolygonLoop(vertices, tuple(tags)))
    if len(outer) != 1:
        raise ValueError(f"the mesh has {len(outer)} separate parts; pass a mesh of one "
                         "connected domain")
    return Domain(outer[0], holes, name="mesh")


class MeshBoundary(NamedTuple):
    """The boundary of a 2D mesh as closed loops of its vertices.

    Attributes
    ----------
    points : ndarray, shape (N, 2)
        The mesh's vertices.
    used : ndarray of bool, shape (N,)
        Whether each vertex belongs to a triangle or quad.
    loops : list of ndarray of int
        Each boundary loop's vertices, in order with the mesh on the left.
    tags : list of ndarray of str
        ``tags[l][k]``: tag of the facet from ``loops[l][k]`` to the next vertex.
    cells : list of ndarray of int
        The mesh's triangle and quad cells: one (K, 3) or (K, 4) array of
        vertex indices per block of cells.
    """

    points: np.ndarray
    used: np.ndarray
    loops: list
    tags: list
    cells: list


def mesh_boundary(mesh_or_path):
    """Read a mesh (see :func:`from_mesh`) and find its boundary loops and their tags.

    Returns
    -------
    MeshBoundary
    """
    points, cells, named = _read_mesh(mesh_or_path)
    cells = [_cell_indices(c, len(points)) for c in cells if len(c)]
    if not cells:
        raise ValueError("the mesh has no triangle or quad cells, so it has no boundary "
                         "information; pass a 2D mesh of triangles or quads")
    used = np.zeros(len(points), dtype=bool)
    for c in cells:
        used[c] = True
    edges = _boundary_facets(points, cells)
    tags = _facet_tags(edges, named, len(points))
    loops = _loops(edges, points)
    return MeshBoundary(points, used, [edges[loop, 0] for loop in loops],
                        [tags[loop] for loop in loops], cells)


def _cell_indices(cells, n):
    """A block of cells as an int array of vertex indices in [0, n), or a clear error."""
    cells = np.asarray(cells)
    if cells.dtype.kind not in "iu":
        raise TypeError(f"the mesh's cells must hold integer vertex indices, got {cells.dtype} "
                        "values; pass cells of an integer type")
    if cells.ndim != 2:
        raise ValueError(f"the mesh's cells must be an array of shape (K, 3) or (K, 4), got "
                         f"shape {cells.shape}")
    outside = np.flatnonzero(((cells < 0) | (cells >= n)).any(axis=1))
    if outside.size:
        k = int(outside[0])
        raise ValueError(f"mesh cell {k} has vertices {cells[k].tolist()}, but the mesh's "
                         f"{n} vertices are numbered 0 to {n - 1} ({outside.size} cell(s) "
                         "affected); fix the mesh's cells")
    return cells.astype(np.int64)


def _read_mesh(mesh_or_path):
    """Vertices (N, 2), the 2D cells as vertex-index arrays, and named facets [(name, (F, 2))]."""
    import meshio
    import skfem

    if isinstance(mesh_or_path, (str, os.PathLike)):
        mesh_or_path = _read_file(mesh_or_path, meshio)
    if isinstance(mesh_or_path, skfem.Mesh):
        return _skfem_parts(mesh_or_path)
    if isinstance(mesh_or_path, meshio.Mesh):
        return _meshio_parts(mesh_or_path)
    raise TypeError(f"expected a meshio.Mesh, a scikit-fem mesh or the path of a mesh file, got "
                    f"{type(mesh_or_path).__name__}")


def _read_file(path, meshio):
    if os.path.isdir(path):
        raise IsADirectoryError(f"mesh file {os.fspath(path)!r} is a folder; give the path of "
                                "a mesh file in it")
    if not os.path.isfile(path):
        raise FileNotFoundError(f"mesh file {os.fspath(path)!r} does not exist")
    # .msh is also an ANSYS suffix; naming the format makes meshio raise instead of exiting
    fmt = "gmsh" if os.fspath(path).lower().endswith(".msh") else None
    try:
        return meshio.read(path, file_format=fmt)
    except (Exception, SystemExit) as exc:   # meshio exits when no reader accepts a file
        raise ValueError(f"could not read {os.fspath(path)!r} as a mesh "
                         f"({type(exc).__name__}: {exc}); pass a gmsh .msh or another "
                         "format meshio reads") from None


def _skfem_parts(mesh):
    if mesh.p.shape[0] != 2 or mesh.t.shape[0] not in (3, 4):
        raise ValueError(f"expected a 2D triangle or quad mesh, got a {type(mesh).__name__} in "
                         f"{mesh.p.shape[0]}D")
    named = [(name, mesh.facets[:, np.asarray(facets)].T)
             for name, facets in (mesh.boundaries or {}).items()]
    return np.asarray(mesh.p.T, dtype=float), [np.asarray(mesh.t.T)], named


MESHIO_CELLS = {"triangle": 3, "quad": 4}
MESHIO_LINES = ("line", "line3")


def _meshio_parts(mesh):
    points = real_array(mesh.points, "the mesh's points")
    if points.ndim != 2 or points.shape[1] not in (2, 3) or len(points) == 0:
        raise ValueError(f"the mesh's points must have shape (N, 2) or (N, 3), got "
                         f"{points.shape}")
    if points.shape[1] == 3:
        if np.ptp(points[:, 2]) > 1e-12 * max(np.ptp(points[:, :2]), 1.0):
            raise ValueError("the mesh is not planar (its z coordinates differ); pass a 2D mesh")
        points = points[:, :2]
    check_finite(points, "mesh points")
    cells, names = [], _line_names(mesh)
    named = []
    for k, block in enumerate(mesh.cells):
        if block.type in MESHIO_CELLS:
            cells.append(np.asarray(block.data))
        elif block.type in MESHIO_LINES:
            data = np.asarray(block.data)[:, :2]
            for name, index in names(k):
                named.append((name, data[index]))
        elif block.type != "vertex":
            raise ValueError(f"mesh cells of type {block.type!r} are not supported; pass a "
                             "linear triangle or quad mesh (lines and vertices may come with it)")
    return points, cells, named


def _line_names(mesh):
    """A function: block index -> [(name, cell indices)] of the named line cells of that block."""
    sets = {name: blocks for name, blocks in mesh.cell_sets.items()
            if not name.startswith("gmsh:")}
    if sets:
        def names(k):
            return [(name, np.asarray(blocks[k])) for name, blocks in sets.items()
                    if k < len(blocks) and blocks[k] is not None and len(blocks[k])]
        return names
    physical = mesh.cell_data.get("gmsh:physical")
    if physical is None:
        return lambda k: []
    label = {int(value[0]): name for name, value in mesh.field_data.items()
             if len(value) > 1 and int(value[1]) == 1}

    def names(k):
        ids = np.asarray(physical[k])
        return [(label.get(int(i), str(int(i))), np.flatnonzero(ids == i))
                for i in np.unique(ids)]
    return names


def _boundary_facets(points, cells):
    """Facets on one cell only, as (F, 2) vertex pairs oriented with the mesh on their left."""
    edges, inner = [], []
    for c in cells:
        k = c.shape[1]
        edges.append(np.stack([c, np.roll(c, -1, axis=1)], axis=-1).reshape(-1, 2))
        inner.append(np.repeat(points[c].mean(axis=1), k, axis=0))
    edges, inner = np.concatenate(edges), np.concatenate(inner)
    keys = np.sort(edges, axis=1)
    _, first, count = np.unique(keys, axis=0, return_index=True, return_counts=True)
    if (count > 2).any():
        raise ValueError("the mesh is not a 2D manifold: some facet belongs to more than two "
                         "cells")
    single = first[count == 1]
    edges, inner = edges[single], inner[single]
    d = points[edges[:, 1]] - points[edges[:, 0]]
    mid = 0.5 * (points[edges[:, 1]] + points[edges[:, 0]])
    # the right-hand normal must point away from the facet's cell
    flip = np.einsum("ij,ij->i", np.column_stack([d[:, 1], -d[:, 0]]), inner - mid) > 0
    edges[flip] = edges[flip, ::-1]
    return edges


def _facet_tags(edges, named, n_points):
    """Tag of each boundary facet: the name of the group holding it, else ``"boundary"``."""
    weights = np.array([n_points, 1], dtype=np.int64)
    key = np.sort(edges, axis=1).astype(np.int64) @ weights
    order = np.argsort(key)
    sorted_key = key[order]
    tags = np.full(len(edges), "", dtype=object)
    for name, facets in named:
        name = _as_tag(str(name), "boundary group name")
        wanted = np.sort(np.asarray(facets, dtype=np.int64).reshape(-1, 2), axis=1) @ weights
        where = np.minimum(np.searchsorted(sorted_key, wanted), len(key) - 1)
        hit = order[where[sorted_key[where] == wanted]]   # the group's facets on the boundary
        clash = hit[(tags[hit] != "") & (tags[hit] != name)]
        if clash.size:
            raise ValueError(f"a boundary facet is named both {tags[clash[0]]!r} and {name!r}; "
                             "give each boundary facet one name")
        tags[hit] = name
    tags[tags == ""] = DEFAULT_TAG
    return tags.astype(str)


def _loops(edges, points):
    """Split boundary facets into closed loops, each as facet indices in order of travel."""
    outgoing = np.bincount(edges[:, 0], minlength=len(points))
    incoming = np.bincount(edges[:, 1], minlength=len(points))
    bad = np.flatnonzero((outgoing != incoming) | (outgoing > 1))
    if bad.size:
        x, y = points[bad[0]]
        raise ValueError(f"the mesh's boundary touches itself at vertex {int(bad[0])} "
                         f"({x:.6g}, {y:.6g}); pass a mesh whose boundary is a set of simple "
                         "closed curves")
    n = len(edges)
    leaving = np.empty(len(points), dtype=np.int64)
    leaving[edges[:, 0]] = np.arange(n)
    successor = leaving[edges[:, 1]]
    doublings = int(np.ceil(np.log2(max(n, 2)))) + 1
    # pointer doubling: each loop's head is its smallest facet index ...
    head, jump = np.arange(n), successor.copy()
    for _ in range(doublings):
        head = np.minimum(head, head[jump])
        jump = jump[jump]
    # ... and cutting every loop before its head, each facet's distance to the loop's tail
    tail = successor == head
    jump = np.where(tail, np.arange(n), successor)
    to_tail = (~tail).astype(np.int64)
    for _ in range(doublings):
        to_tail = to_tail + to_tail[jump]
        jump = jump[jump]
    order = np.lexsort((to_tail[head] - to_tail, head))
    cuts = np.flatnonzero(np.diff(head[order])) + 1
    return np.split(order, cuts)
