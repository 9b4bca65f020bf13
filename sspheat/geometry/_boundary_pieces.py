"""The boundary of a domain as pieces (straight edges and circles): distances, tags, normals.

Boundary data of manufactured solutions need the outward normal at points
that are not nodes (the quadrature points of finite element facets), and the
finite element reference needs to know which tagged piece each mesh facet
lies on. Both come from the domain's own geometry here: every edge of a
:class:`~sspheat.domains.PolygonLoop` and every
:class:`~sspheat.domains.CircleLoop` is one piece with one tag.

The outward normal at a point is that of the nearest piece: constant along
an edge, radial on a circle (``(p - c) / |p - c|``, reversed for a hole), so
it is also defined at points just off a circle, such as those on the chords
of a mesh. At a polygon corner, where two pieces are equally near, it is the
normalised mean of their normals: the bisector, as in
:meth:`sspheat.domains.Domain.boundary_nodes`; asked for one tag, only that
tag's pieces count, so a corner between two tags gets each tag's own edge
normal (the rule of the SSPH flux rows, :mod:`sspheat.equations.boundary_rows`).

Examples
--------
>>> import numpy as np
>>> from sspheat import domains
>>> pieces = BoundaryPieces(domains.annulus(0.5, 1.0))
>>> pieces.tags.tolist()
['outer', 'inner']
>>> pieces.outward_normals(np.array([[0.0, 1.0], [0.5, 0.0]])).tolist()
[[0.0, 1.0], [-1.0, 0.0]]
>>> square = BoundaryPieces(domains.rectangle(1.0, 1.0))
>>> np.round(square.outward_normals(np.array([[0.0, 0.0]])), 4).tolist()   # corner: bisector
[[-0.7071, -0.7071]]
>>> square.outward_normals(np.array([[0.0, 0.0]]), tag="left").tolist()   # the left edge's
[[-1.0, 0.0]]
"""

import numpy as np

ON_PIECE_TOLERANCE = 1e-9
"""A point lies on a piece when it is closer than this fraction of the domain's size (boundary
nodes are on their circles up to rounding, 1e-16)."""
OFF_BOUNDARY_LIMIT = 0.05
"""Farthest a point may be from the boundary (as a fraction of the domain's size) and still be
given the nearest piece's normal: far enough for the chords of any mesh with at least 8 facets
round a circle (the midpoint of a chord of length L lies about L^2 / (8 r) inside), near enough
that a point inside the domain is refused."""
CHUNK_ENTRIES = 2 ** 21
"""Most point-piece distances held at once (points are processed in chunks)."""


class BoundaryPieces:
    """The edges and circles of a domain's boundary loops, each with its tag.

    Parameters
    ----------
    domain : sspheat.domains.Domain

    Attributes
    ----------
    tags : ndarray of str
        One tag per piece: the polygon edges first (loop by loop), then the circles.
    size : float
        The larger side of the domain's bounding box, the unit of the tolerances.
    """

    def __init__(self, domain):
        from .domains import CircleLoop, Domain

        if not isinstance(domain, Domain):
            raise TypeError(f"domain must be a sspheat.domains.Domain, got {type(domain).__name__}")
        starts, ends, normals, edge_tags = [], [], [], []
        centers, radii, signs, circle_tags = [], [], [], []
        for k, loop in enumerate(domain.loops):
            # loops are stored counterclockwise: the domain's outward normal is the tangent
            # turned clockwise on the outer loop, and the opposite on a hole
            sign = 1.0 if k == 0 else -1.0
            if isinstance(loop, CircleLoop):
                centers.append(loop.center)
                radii.append(loop.radius)
                signs.append(sign)
                circle_tags.append(loop.tag)
                continue
            v = np.asarray(loop.vertices, float)
            w = np.roll(v, -1, axis=0)
            edge = w - v
            starts.append(v)
            ends.append(w)
            normals.append(sign * np.column_stack([edge[:, 1], -edge[:, 0]])
                           / np.hypot(edge[:, 0], edge[:, 1])[:, None])
            edge_tags.extend(loop.tags)
        empty = np.zeros((0, 2))
        self._starts = np.concatenate(starts) if starts else empty
        self._ends = np.concatenate(ends) if ends else empty
        self._edge_normals = np.concatenate(normals) if normals else empty
        self._centers = np.array(centers, float).reshape(-1, 2)
        self._radii = np.array(radii, float)
        self._signs = np.array(signs, float)
        self.tags = np.array(edge_tags + circle_tags, dtype=str)
        x0, y0, x1, y1 = domain.bounding_box
        self.size = float(max(x1 - x0, y1 - y0))

    def __len__(self):
        return len(self.tags)

    def chunks(self, count):
        """Slices of ``count`` points small enough for one distance matrix each."""
        step = max(1, CHUNK_ENTRIES // max(len(self), 1))
        return [slice(start, min(start + step, count)) for start in range(0, count, step)]

    def distances(self, points):
        """Distance from each point to each piece, shape (K, pieces), K at most a chunk."""
        points = np.asarray(points, float)
        e = self._ends - self._starts
        rel = points[:, None, :] - self._starts[None, :, :]
        length2 = np.sum(e * e, axis=1)
        t = np.clip(np.sum(rel * e, axis=2) / np.where(length2 > 0, length2, 1.0), 0.0, 1.0)
        to_edges = np.hypot(*np.moveaxis(rel - t[:, :, None] * e, 2, 0))
        offsets = points[:, None, :] - self._centers[None, :, :]
        to_circles = np.abs(np.hypot(offsets[..., 0], offsets[..., 1]) - self._radii)
        return np.concatenate([to_edges, to_circles], axis=1)

    def _piece_normals(self, points):
        """The outward normal of every piece at each point, shape (K, pieces, 2)."""
        offsets = points[:, None, :] - self._centers[None, :, :]
        radius = np.hypot(offsets[..., 0], offsets[..., 1])
        radial = offsets / np.where(radius > 0, radius, 1.0)[..., None]
        edges = np.broadcast_to(self._edge_normals, (len(points), *self._edge_normals.shape))
        return np.concatenate([edges, self._signs[None, :, None] * radial], axis=1)

    def outward_normals(self, points, tag=None):
        """The outward unit normal at points on (or just off) the boundary, shape (K, 2).

        With a ``tag``, only the pieces of that tag count: at a corner between
        two tags, each tag's normal is that of its own edge (the normal its
        flux data are meant along); at a corner within one tag, the bisector.

        Raises
        ------
        ValueError
            If a point is farther than :data:`OFF_BOUNDARY_LIMIT` of the
            domain's size from the boundary, or at a circle's centre.
        """
        points = np.asarray(points, float).reshape(-1, 2)
        normals = np.empty_like(points)
        if tag is not None and tag not in self.tags:
            raise ValueError(f"no boundary piece is tagged {tag!r}; the tags are "
                             f"{sorted(set(self.tags.tolist()))}")
        others = np.zeros(len(self), bool) if tag is None else self.tags != tag
        for part in self.chunks(len(points)):
            p = points[part]
            dist = np.where(others, np.inf, self.distances(p))
            nearest = dist.min(axis=1)
            far = np.flatnonzero(~(nearest <= OFF_BOUNDARY_LIMIT * self.size))
            if far.size:
                i = int(far[0])
                raise ValueError(f"boundary data asked at ({p[i, 0]:.6g}, {p[i, 1]:.6g}), "
                                 f"{nearest[i]:.3g} from the domain's boundary (more than "
                                 f"{OFF_BOUNDARY_LIMIT:g} of its size {self.size:.6g}): the "
                                 "outward normal is only defined on the boundary")
            # the pieces as near as the nearest: one, or the two edges at a corner
            near = dist <= nearest[:, None] + ON_PIECE_TOLERANCE * self.size
            total = np.sum(np.where(near[..., None], self._piece_normals(p), 0.0), axis=1)
            length = np.hypot(total[:, 0], total[:, 1])
            if not np.all(length > 1e-12):
                i = int(np.flatnonzero(~(length > 1e-12))[0])
                raise ValueError(f"the outward normal at ({p[i, 0]:.6g}, {p[i, 1]:.6g}) is not "
                                 "defined (a circle's centre, or opposite boundary pieces)")
            normals[part] = total / length[:, None]
        return normals
