"""Node sets on general domains: scattered (Poisson-disk) nodes at a spacing, and mesh vertices.

:func:`scattered_nodes` puts nodes along the boundary of a
:class:`sspheat.domains.Domain` at a given spacing (corners included) and
fills the inside with blue-noise (Poisson-disk) nodes at that spacing,
which may vary over the domain. :func:`mesh_nodes` takes the vertices of a
mesh, with its boundary, tags and normals. Both return a
:class:`sspheat.NodeSet` with ``boundary``, ``tags`` and ``normals`` filled,
boundary nodes first for scattered nodes, the mesh's own order for mesh nodes.

Examples
--------
>>> import numpy as np, sspheat
>>> from sspheat import domains
>>> nodes = sspheat.scattered_nodes(domains.disc(), spacing=0.1, seed=1)
>>> len(nodes), int(nodes.boundary.sum()), sorted(set(nodes.tags.tolist()))
(350, 63, ['', 'circle'])
>>> bool(nodes.spacing.min() >= MIN_DISTANCE * 0.1)
True
"""

import math
import numbers

import numpy as np
from numba import njit
from scipy.spatial import cKDTree

from ._bounds import bounding_box
from ._buckets import sort_into_cells
from .._validation import integer_at_least
from .domains import Domain, Spacing, _mesh_domain, corner_normals, mesh_boundary
from .nodes import MIN_SEPARATION, NodeSet

MIN_DISTANCE = 0.85
"""beta of the guarantee ``|x - y| >= beta min(s(x), s(y))`` of :func:`scattered_nodes`."""
POOL_DENSITY = 2.0
"""Intensity of the first pass's candidates: a Poisson process of ``POOL_DENSITY / (beta s)^2``."""
MAX_GAP_PASSES = 20
"""Upper bound on the passes that fill the gaps left by the first pass (3 or 4 were needed
from 10^4 to 10^6 nodes)."""
JITTER = 0.25
"""A gap-filling candidate first tries a random point up to this many exclusion radii into
the gap from a corner (12 % of the interior nodes then end at exactly beta s from their
nearest neighbour, against 82 % without it, measured at 10^5 nodes)."""
DIRTY_REACH = 4.0
"""After a gap-filling pass by circle crossings, the next looks for gaps within this many
exclusion radii of the nodes just added."""
MAX_CELLS = 4 * 10 ** 6
"""Most cells of the grid that holds the nodes during the conflict checks (its memory bound)."""
CELL_SLOTS = 6
"""Nodes a cell of that grid stores side by side (coordinates and spacing, 144 bytes a cell);
further nodes of the cell go to a list of its own. The candidates come in a random order, so
the nodes a check reads lie anywhere in memory: read from a few neighbouring cells' slots,
they are a few cache lines, where a list per cell is a miss per node."""
MAX_NODES = 2 * 10 ** 7
"""Largest node count :func:`scattered_nodes` will attempt (about area / spacing^2): twice
the performance study's largest size, 10^7 nodes of the unit disc."""
MIN_SPACING_ULPS = 2 ** 16
"""Smallest spacing, in units in the last place of the domain's largest coordinate: below
it floating point cannot place nodes distinctly (a disc of radius 1 at x = 1e15, where
coordinates step by 0.125, gave coincident nodes at spacing 0.1)."""
PROBES = 4096
"""Random points at which the spacing is sampled before the nodes are placed."""
CANDIDATE_CHUNK = 2 ** 18
"""Candidates drawn or tested for the domain at a time (4 MB of coordinates)."""
GAP_CORNERS_PER_NODE = 4
"""Room for gap corners per node a gap pass looks near: a first pass found about 1.7
(measured on the disc, the L-shape and the plate with a hole), later ones fewer. With less
room the corners are counted and the pass scans again; the room is address space, and
memory only where corners are written."""


def scattered_nodes(domain, spacing, seed=0):
    """Boundary nodes at a spacing and Poisson-disk (blue-noise) nodes inside.

    Parameters
    ----------
    domain : sspheat.domains.Domain
    spacing : float or callable
        Target distance between neighbouring nodes: a number, or a function
        ``spacing(x, y)`` of coordinate arrays for graded nodes (finer where
        it is smaller). It must be positive and finite in the domain, and
        somewhere at most the domain's :attr:`~sspheat.domains.Domain.inradius`.
    seed : int
        Seed of the random generator: the same seed gives the same nodes.

    Returns
    -------
    NodeSet
        The boundary nodes of :meth:`Domain.boundary_nodes` first (tags and
        outward normals from it, ``corners`` at the domain's corners), then the
        interior nodes (tag ``""``, normal NaN).

    Notes
    -----
    With s the spacing function and beta = :data:`MIN_DISTANCE`, the nodes satisfy:

    - every interior node x lies in the open domain, and
      ``|x - y| >= beta * min(s(x), s(y))`` for every other node y, interior
      or on the boundary (checked exactly for each accepted node);
    - boundary nodes are at most one local spacing apart along each boundary
      piece (exactly ``L / ceil(L / s)`` at constant s), corners included.

    - no gap is left: every point of the domain lies within beta s(y) of
      some node y. On a constant spacing the set is then maximal (no disc of
      radius beta s is free of nodes); on a graded one, a node of a spacing
      finer than its neighbours' may still fit in a few places (measured: 1
      spot among about 490 nodes of the L-shape graded 0.02 to 0.17, seeds 0 to 4).

    The interior is filled in passes, each of which visits its candidates in
    turn and keeps every one that conflicts with no node so far (exact
    checks on a grid of cells, compiled). The first pass draws a Poisson
    process of candidates of intensity ``POOL_DENSITY / (beta s)^2`` in a
    random order (random sequential adsorption). Its gaps, the regions outside
    every node's exclusion circle (radius beta s), are bounded by arcs of
    those circles, so each later pass proposes, for every crossing of two
    circles that no third covers, a random point up to ``JITTER * beta s``
    into the gap and then the crossing itself. Passes stop when no gap is
    left, or after :data:`MAX_GAP_PASSES`. Measured at 10^5 nodes on a
    constant spacing: about area / s^2 nodes (0.99 of that), the
    nearest-neighbour distance between beta s and 1.7 beta s, median 1.03 beta s.

    Raises
    ------
    TypeError
        ``domain`` not a Domain, ``spacing`` neither number nor callable, ``seed`` not an int.
    ValueError
        A spacing that is not positive and finite, larger than the domain, or
        so small that more than :data:`MAX_NODES` nodes would be needed; or one
        that puts two boundary nodes closer than ``sspheat.geometry.nodes.MIN_SEPARATION``
        of it (edges much shorter than the spacing, with corners or tag changes
        at both ends; parts of the domain thinner than that), which no solve
        would accept.

    Examples
    --------
    Nodes graded toward the re-entrant corner of the L-shape:

    >>> import numpy as np, sspheat
    >>> from sspheat import domains
    >>> graded = sspheat.scattered_nodes(domains.l_shape(),
    ...                                  lambda x, y: 0.02 + 0.15 * np.hypot(x, y))
    >>> near = np.hypot(*graded.points.T) < 0.2
    >>> bool(near.sum() > 0.2 * len(graded))   # 1 % of the area, over 20 % of the nodes
    True
    """
    if not isinstance(domain, Domain):
        raise TypeError(f"domain must be a sspheat.domains.Domain (for example "
                        f"domains.rectangle()), got {type(domain).__name__}")
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral):
        raise TypeError(f"seed must be an integer, got {seed!r}")
    spacing = Spacing(spacing)
    if spacing.constant is not None:
        domain.check_spacing(np.array([spacing.constant]))
    rng = np.random.default_rng(integer_at_least(seed, 0, "seed"))
    probes = _uniform_points(domain, PROBES, rng)
    probe_spacing = spacing(probes)
    domain.check_spacing(probe_spacing)
    _check_resolution(domain, float(np.min(probe_spacing)))
    estimate = domain.area * float(np.mean(probe_spacing ** -2.0))
    if estimate > MAX_NODES:
        raise ValueError(f"this spacing needs about {estimate:.3g} nodes, more than MAX_NODES = "
                         f"{MAX_NODES:.3g}; use a larger spacing")
    boundary = domain.boundary_nodes(spacing)
    boundary_spacing = spacing(boundary.points)
    _check_boundary_separation(boundary.points, boundary_spacing)
    interior = _interior_nodes(domain, spacing, boundary.points, boundary_spacing, probes,
                               probe_spacing, rng)
    n_b, n_i = len(boundary.points), len(interior)
    return NodeSet(np.concatenate([boundary.points, interior]),
                   np.arange(n_b + n_i) < n_b,
                   np.concatenate([boundary.tags, np.full(n_i, "")]),
                   np.concatenate([boundary.normals, np.full((n_i, 2), np.nan)]),
                   corners=np.concatenate([domain.corner_mask(boundary.points),
                                           np.zeros(n_i, dtype=bool)]), domain=domain)


def _check_resolution(domain, smallest):
    """Raise unless a spacing of ``smallest`` spans :data:`MIN_SPACING_ULPS` units in the
    last place of the domain's coordinates."""
    magnitude = float(np.max(np.abs(domain.bounding_box)))
    if smallest < MIN_SPACING_ULPS * np.spacing(magnitude):
        raise ValueError(f"spacing {smallest:.3g} is too fine for coordinates of magnitude "
                         f"{magnitude:.3g}, which floating point resolves only to "
                         f"{np.spacing(magnitude):.3g}: nodes would coincide; shift the domain "
                         "toward the origin (the method is translation-invariant) or use a "
                         f"spacing of at least {MIN_SPACING_ULPS * np.spacing(magnitude):.3g}")


def _uniform_points(domain, count, rng):
    """Up to ``count`` independent uniform points in the domain, drawn in its bounding box.

    Twice the expected number of draws are made, so fewer come back only
    with a negligible probability (the spacing checks work with any number).
    """
    xmin, ymin, xmax, ymax = domain.bounding_box
    draws = int(np.ceil(2 * count * (xmax - xmin) * (ymax - ymin) / domain.area)) + 64
    box = np.column_stack([rng.uniform(xmin, xmax, draws), rng.uniform(ymin, ymax, draws)])
    return box[domain.contains(box)][:count]


def _check_boundary_separation(points, spacing):
    """Refuse boundary nodes closer than MIN_SEPARATION of their spacing.

    The boundary nodes are fixed before the interior is filled: corners and tag
    changes are always nodes, and the two sides of a thin part are discretised
    apart. Interior nodes keep MIN_DISTANCE of the spacing from them, so only
    boundary pairs can come this close; a solve refuses such a node set, and
    filling the interior around thousands of such nodes is slow.
    """
    if len(points) < 2:
        return
    distance, nearest = cKDTree(points).query(points, k=2)
    ratio = distance[:, 1] / np.minimum(spacing, spacing[nearest[:, 1]])
    i = int(np.argmin(ratio))
    if ratio[i] >= MIN_SEPARATION:
        return
    j = int(nearest[i, 1])
    close = int(np.count_nonzero(ratio < MIN_SEPARATION))
    raise ValueError(f"boundary nodes at ({points[i, 0]:.6g}, {points[i, 1]:.6g}) and "
                     f"({points[j, 0]:.6g}, {points[j, 1]:.6g}) are {distance[i, 1]:.3g} apart, "
                     f"{ratio[i]:.2g} of the spacing {min(spacing[i], spacing[j]):.3g} (below "
                     f"MIN_SEPARATION = {MIN_SEPARATION:g}; {close} node(s) in all), which no "
                     "solve accepts: the boundary has edges much shorter than the spacing with "
                     "a corner or a tag change at both ends, or a part thinner than the spacing. "
                     f"Use a spacing at most {distance[i, 1] / MIN_SEPARATION:.3g} there, give "
                     "runs of short edges one tag (domains.polygon(..., tags=...)), or simplify "
                     "the outline")


def _interior_nodes(domain, spacing, fixed, fixed_spacing, probes, probe_spacing, rng):
    """Poisson-disk nodes inside the domain, apart from the ``fixed`` (boundary) nodes.

    ``probes``: random points of the domain, where the spacing is ``probe_spacing``.
    """
    sample = np.concatenate([probe_spacing, fixed_spacing])
    # cells of side c: a candidate of spacing s scans about (2 beta s / c)^2 cells and about
    # (c / beta s)^2 nodes in each of the few cells around it; with about 1 / s^2 candidates
    # per unit area, the work is least for c^4 = 4 beta^4 / mean(s^-4) (sqrt(2) beta s on a
    # constant spacing; measured as fast as 0.5 to 1.4 times that, on 10^5 nodes)
    # in units of the smallest spacing, so that s^-4 cannot overflow on a tiny domain
    smallest = sample.min()
    with np.errstate(under="ignore"):
        cell = np.sqrt(2) * MIN_DISTANCE * smallest * np.mean((sample / smallest) ** -4.0) ** -0.25
    grid = _Grid(domain, fixed, fixed_spacing, cell)
    # the pool's points are independent, so their order is already a random one
    grid.add(*_first_pass_pool(domain, spacing, probes, probe_spacing, rng))
    since = 0
    for _ in range(MAX_GAP_PASSES):
        candidates, candidate_spacing = _gap_candidates(domain, spacing, grid, since, rng)
        since = grid.count
        if not grid.add(candidates, candidate_spacing).any():
            break
    return _in_cell_order(grid.points[len(fixed):grid.count])


def _in_cell_order(points):
    """The points sorted by square cells of about one point each, row by row of cells.

    The first pass accepts nodes in a random order; in that order the neighbours of a node
    lie anywhere in memory, and every later step that visits them (neighbour search,
    weights, the sparse matrix's products and Gauss-Seidel sweeps) waits on the memory. In
    cell order they lie close, as on a grid: on 10^6 scattered nodes of the disc, the AMG
    solve took 16 s of CPU instead of 73 s.
    """
    if len(points) < 2:
        return points
    origin, highest = bounding_box(points)
    extent = highest - origin
    cell = float(max(np.sqrt(extent[0] * extent[1] / len(points)), extent.max() / len(points)))
    if cell == 0.0:
        return points
    shape = (int(extent[0] // cell) + 1, int(extent[1] // cell) + 1)
    order, _ = sort_into_cells(points, origin, cell, *shape)
    return points[order]


def _gap_candidates(domain, spacing, grid, since, rng):
    """A random point into each gap from each of its corners, then the corners, in random orders."""
    corners, away = grid.gap_corners(since)
    inside = _contains(domain, corners)
    corners, away = corners[inside], away[inside]
    corner_spacing = spacing(corners)
    step = np.multiply(corner_spacing, JITTER * MIN_DISTANCE)
    step *= rng.random(len(corners))
    jittered = np.multiply(away, step[:, None], out=away)   # away's copy is not needed after
    jittered += corners
    jittered = jittered[_contains(domain, jittered)]
    jittered_order = rng.permutation(len(jittered))
    corner_order = rng.permutation(len(corners))
    # the jittered points in their random order, then the corners in theirs, gathered into
    # the arrays returned ("clip": the orders are in range, and take then writes into its
    # output directly instead of through a buffer)
    n = len(jittered)
    candidates = np.empty((n + len(corners), 2))
    candidate_spacing = np.empty(len(candidates))
    np.take(jittered, jittered_order, axis=0, out=candidates[:n], mode="clip")
    np.take(corners, corner_order, axis=0, out=candidates[n:], mode="clip")
    np.take(spacing(jittered), jittered_order, out=candidate_spacing[:n], mode="clip")
    np.take(corner_spacing, corner_order, out=candidate_spacing[n:], mode="clip")
    return candidates, candidate_spacing


def _contains(domain, points):
    """``domain.contains(points)``, :data:`CANDIDATE_CHUNK` points at a time: its temporaries are
    several arrays of a coordinate each (five on a circle), which at 10^7 nodes are fresh
    memory from the operating system each time (docs/scale.md, "Why the times drift")."""
    return np.concatenate([domain.contains(points[start:start + CANDIDATE_CHUNK])
                           for start in range(0, len(points), CANDIDATE_CHUNK)]
                          or [np.zeros(0, dtype=bool)])


class _Grid:
    """The nodes so far, in square cells of the domain's bounding box, for conflict checks."""

    def __init__(self, domain, fixed, fixed_spacing, cell):
        xmin, ymin, xmax, ymax = domain.bounding_box
        self.origin = np.array([xmin, ymin])
        self.cell = max(cell, np.sqrt((xmax - xmin) * (ymax - ymin) / MAX_CELLS))
        self.shape = (int((xmax - xmin) // self.cell) + 1, int((ymax - ymin) // self.cell) + 1)
        self.points, self.spacing, self.count = fixed.copy(), fixed_spacing.copy(), len(fixed)
        cells = self.shape[0] * self.shape[1]
        self.slots = np.empty((cells, CELL_SLOTS, 3))
        self.filled = np.zeros(cells, dtype=np.int32)
        self.head = np.full(cells, -1, dtype=np.int64)
        self.next = np.full(len(fixed), -1, dtype=np.int64)
        _insert(self.points, self.spacing, self.origin, self.cell, self.shape[0], self.shape[1],
                self.slots, self.filled, self.head, self.next, 0, len(fixed))

    def gap_corners(self, since=0):
        """Candidates where two nodes' exclusion circles cross outside all the others'.

        Only near nodes ``since`` and later: a gap left by a pass lies next to
        a node that the pass added (its corners were all refused because of one).
        """
        ncx, ncy = self.shape
        order, start = sort_into_cells(self.points[:self.count], self.origin, self.cell, ncx,
                                       ncy)
        dirty = np.zeros(ncx * ncy, dtype=bool)
        _mark_cells(self.points, self.spacing, since, self.count, DIRTY_REACH * MIN_DISTANCE,
                    self.origin, self.cell, ncx, ncy, dirty)
        args = (self.points[order], MIN_DISTANCE * self.spacing[order], start, dirty,
                self.origin, self.cell, ncx, ncy)
        out = np.empty((GAP_CORNERS_PER_NODE * (self.count - since) + 16, 4))
        found = _gap_corners(*args, out)
        if found > len(out):
            out = np.empty((found, 4))
            _gap_corners(*args, out)
        return out[:found, :2], out[:found, 2:]

    def add(self, candidates, candidate_spacing):
        """Visit the candidates in order, keeping each that conflicts with no node so far.

        Returns which candidates became nodes.
        """
        capacity = self.count + len(candidates)
        if capacity > len(self.points):
            grow = capacity - len(self.points)
            self.points = np.concatenate([self.points, np.empty((grow, 2))])
            self.spacing = np.concatenate([self.spacing, np.empty(grow)])
            self.next = np.concatenate([self.next, np.full(grow, -1, dtype=np.int64)])
        accepted = np.zeros(len(candidates), dtype=bool)
        self.count = _add_greedily(candidates, candidate_spacing, self.points, self.spacing,
                                   self.count, self.origin, self.cell, self.shape[0],
                                   self.shape[1], self.slots, self.filled, self.head, self.next,
                                   MIN_DISTANCE, accepted)
        return accepted


def _first_pass_pool(domain, spacing, probes, probe_spacing, rng):
    """Candidates of intensity about ``POOL_DENSITY / (beta s)^2``, in a random order.

    The bounding box is cut into about ``PROBES / 4`` blocks; each block
    draws a Poisson number of uniform points for the smallest spacing s_b of
    the probes in it (or of the probe nearest to it), and keeps those inside
    the domain with probability (s_b / s)^2, so that a graded spacing costs
    draws in proportion to its nodes, not to its finest part. The points are
    drawn and tested for the domain :data:`CANDIDATE_CHUNK` at a time.
    """
    xmin, ymin, xmax, ymax = domain.bounding_box
    width, height = xmax - xmin, ymax - ymin
    side = np.sqrt(width * height * 4 / PROBES)
    nx, ny = int(np.ceil(width / side)), int(np.ceil(height / side))
    size = np.array([width / nx, height / ny])
    block_of = np.minimum((probes - [xmin, ymin]) // size, [nx - 1, ny - 1]).astype(np.int64)
    block_of = block_of[:, 1] * nx + block_of[:, 0]
    finest = np.full(nx * ny, np.inf)
    np.minimum.at(finest, block_of, probe_spacing)
    empty = np.flatnonzero(np.isinf(finest))
    centres = (np.column_stack([empty % nx, empty // nx]) + 0.5) * size + [xmin, ymin]
    finest[empty] = probe_spacing[cKDTree(probes).query(centres)[1]]
    counts = rng.poisson(POOL_DENSITY * size.prod() / (MIN_DISTANCE * finest) ** 2)
    blocks = np.arange(nx * ny)
    corners = np.column_stack([blocks % nx, blocks // nx]) * size + [xmin, ymin]
    # the draws are one stream whatever the chunks: the points block after block, then one
    # draw per point inside (so this loop draws and tests each chunk, where _contains only
    # tests); np.empty commits no memory until written, so only the points inside take pages
    ends = np.cumsum(counts)
    total = int(ends[-1])
    pool, block, found = np.empty((total, 2)), np.empty(total, np.int32), 0
    for start in range(0, total, CANDIDATE_CHUNK):
        blocks_drawn = np.searchsorted(ends, np.arange(start, min(start + CANDIDATE_CHUNK, total)),
                                       side="right")
        points = rng.random((len(blocks_drawn), 2)) * size + corners[blocks_drawn]
        inside = domain.contains(points)
        kept = int(np.count_nonzero(inside))
        pool[found:found + kept] = points[inside]
        block[found:found + kept] = blocks_drawn[inside]
        found += kept
    pool, block = pool[:found], block[:found]
    pool_spacing = spacing(pool)
    keep = np.empty(found, dtype=bool)
    for start in range(0, found, CANDIDATE_CHUNK):
        chunk = slice(start, min(start + CANDIDATE_CHUNK, found))
        keep[chunk] = (rng.random(chunk.stop - start)
                       < (finest[block[chunk]] / pool_spacing[chunk]) ** 2)
    order = rng.permutation(int(keep.sum()))
    # on a constant spacing every point is kept
    chosen = order if keep.all() else np.flatnonzero(keep)[order]
    return pool[chosen], pool_spacing[chosen]


@njit(cache=True)
def _cell_range(v, r, origin, cell, n):
    """Cells along one axis that the interval [v - r, v + r] meets, with slack for round-off."""
    r = r * (1 + 1e-9) + 1e-9 * cell
    low = int(math.floor((v - r - origin) / cell))
    high = int(math.floor((v + r - origin) / cell))
    return max(low, 0), min(high, n - 1)


@njit(cache=True)
def _insert(points, spacing, origin, cell, ncx, ncy, slots, filled, head, nxt, first, last):
    """Store nodes first..last-1 in their cells: in the cell's slots while it has room, then
    in its list."""
    for i in range(first, last):
        cx = min(max(int(math.floor((points[i, 0] - origin[0]) / cell)), 0), ncx - 1)
        cy = min(max(int(math.floor((points[i, 1] - origin[1]) / cell)), 0), ncy - 1)
        b = cy * ncx + cx
        k = filled[b]
        if k < slots.shape[1]:
            slots[b, k, 0], slots[b, k, 1], slots[b, k, 2] = points[i, 0], points[i, 1], spacing[i]
            filled[b] = k + 1
        else:
            nxt[i] = head[b]
            head[b] = i


@njit(cache=True)
def _in_conflict(x, y, s, xj, yj, sj, beta):
    """Whether (x, y) of spacing s lies closer than beta min(s, sj) to (xj, yj) of spacing sj."""
    limit = beta * min(s, sj)
    return (xj - x) ** 2 + (yj - y) ** 2 < limit * limit


@njit(cache=True)
def _add_greedily(candidates, candidate_spacing, points, spacing, count, origin, cell, ncx,
                  ncy, slots, filled, head, nxt, beta, accepted):
    """Append, in order, each candidate with no node y such that |x - y| < beta min(s_x, s_y).

    Every node y that could conflict lies within beta s_x of x, so scanning
    the cells that the disc of that radius reaches finds them all: the check
    is exact.
    """
    for c in range(candidates.shape[0]):
        x, y, s = candidates[c, 0], candidates[c, 1], candidate_spacing[c]
        r = beta * s
        x0, x1 = _cell_range(x, r, origin[0], cell, ncx)
        y0, y1 = _cell_range(y, r, origin[1], cell, ncy)
        free = True
        for cy in range(y0, y1 + 1):
            for cx in range(x0, x1 + 1):
                b = cy * ncx + cx
                for k in range(filled[b]):
                    if _in_conflict(x, y, s, slots[b, k, 0], slots[b, k, 1], slots[b, k, 2],
                                    beta):
                        free = False
                        break
                j = head[b] if free else -1
                while j >= 0:
                    if _in_conflict(x, y, s, points[j, 0], points[j, 1], spacing[j], beta):
                        free = False
                        break
                    j = nxt[j]
                if not free:
                    break
            if not free:
                break
        if free:
            points[count, 0], points[count, 1], spacing[count] = x, y, s
            _insert(points, spacing, origin, cell, ncx, ncy, slots, filled, head, nxt, count,
                    count + 1)
            accepted[c] = True
            count += 1
    return count


@njit(cache=True)
def _covered(px, py, i, j, reach, xy, radius, start, origin, cell, ncx, ncy):
    """Whether a node other than i and j has p strictly inside its exclusion circle."""
    x0, x1 = _cell_range(px, reach, origin[0], cell, ncx)
    y0, y1 = _cell_range(py, reach, origin[1], cell, ncy)
    for cy in range(y0, y1 + 1):
        for k in range(start[cy * ncx + x0], start[cy * ncx + x1 + 1]):
            if k != i and k != j and (xy[k, 0] - px) ** 2 + (xy[k, 1] - py) ** 2 < radius[k] ** 2:
                return True
    return False


@njit(cache=True)
def _gap_corners(xy, radius, start, dirty, origin, cell, ncx, ncy, out):
    """Crossings of two exclusion circles that no other node's circle covers.

    ``xy`` and ``radius`` (beta s) are sorted by cell (``start``). A gap, a
    region outside every node's circle, is bounded by arcs of those circles
    (the boundary nodes' circles cover the boundary), so its corners are such
    crossings. Each pair is handled at its node of larger radius, and only
    for nodes in ``dirty`` cells. The circles are enlarged by 1e-9 so that
    the crossings clear both nodes after round-off. Fills ``out`` as far as
    it goes; returns the number found.
    """
    found = 0
    grow = 1.0 + 1e-9
    for b in range(ncx * ncy):
        if not dirty[b]:
            continue
        for i in range(start[b], start[b + 1]):
            xi, yi, ri = xy[i, 0], xy[i, 1], radius[i] * grow
            x0, x1 = _cell_range(xi, 2 * ri, origin[0], cell, ncx)
            y0, y1 = _cell_range(yi, 2 * ri, origin[1], cell, ncy)
            for cy in range(y0, y1 + 1):
                for j in range(start[cy * ncx + x0], start[cy * ncx + x1 + 1]):
                    rj = radius[j] * grow
                    if j == i or rj > ri or (rj == ri and j > i):
                        continue
                    dx, dy = xy[j, 0] - xi, xy[j, 1] - yi
                    d = math.sqrt(dx * dx + dy * dy)
                    if not ri - rj < d < ri + rj:
                        continue
                    a = (ri * ri - rj * rj + d * d) / (2 * d)
                    h = math.sqrt(max(ri * ri - a * a, 0.0))
                    mx, my = xi + a * dx / d, yi + a * dy / d
                    for sign in (-1.0, 1.0):
                        px, py = mx - sign * h * dy / d, my + sign * h * dx / d
                        if not _covered(px, py, i, j, ri, xy, radius, start, origin, cell,
                                        ncx, ncy):
                            if found < out.shape[0]:
                                # the gap opens away from both centres
                                wx = (px - xi) / ri + (px - xy[j, 0]) / rj
                                wy = (py - yi) / ri + (py - xy[j, 1]) / rj
                                w = math.sqrt(wx * wx + wy * wy)
                                out[found, 0], out[found, 1] = px, py
                                out[found, 2], out[found, 3] = wx / w, wy / w
                            found += 1
    return found


@njit(cache=True)
def _mark_cells(points, spacing, first, last, reach, origin, cell, ncx, ncy, dirty):
    """Mark the cells within ``reach * spacing`` of nodes first..last-1."""
    for i in range(first, last):
        x0, x1 = _cell_range(points[i, 0], reach * spacing[i], origin[0], cell, ncx)
        y0, y1 = _cell_range(points[i, 1], reach * spacing[i], origin[1], cell, ncy)
        for cy in range(y0, y1 + 1):
            for cx in range(x0, x1 + 1):
                dirty[cy * ncx + cx] = True


def mesh_nodes(mesh):
    """The vertices of a 2D mesh as a NodeSet, with its boundary, tags and normals.

    Parameters
    ----------
    mesh : skfem.Mesh, meshio.Mesh, str or os.PathLike
        A scikit-fem ``MeshTri``/``MeshQuad``, a meshio mesh of triangles or
        quads, or the path of a mesh file meshio reads (such as a gmsh .msh).

    Returns
    -------
    NodeSet
        The vertices in the mesh's order, with the mesh's cells as its
        ``cells`` (quads split into two triangles by :func:`mesh_triangles`).
        Boundary nodes are the vertices of
        the boundary facets; each takes the tag of the boundary facet that
        leaves it with the mesh on the left (tags as in
        :func:`sspheat.domains.from_mesh`), and its normal is the normalised
        mean of the outward unit normals of its two boundary facets. Its
        ``domain`` is the mesh's (:func:`sspheat.domains.from_mesh`), so that
        :meth:`sspheat.Solution.evaluate` refuses points outside the mesh.

    Raises
    ------
    FileNotFoundError, ValueError, TypeError
        A missing or unreadable file, a mesh without triangle or quad cells
        (hence without boundary information), vertices that no cell uses, or
        a boundary that touches itself.

    Examples
    --------
    >>> import skfem, sspheat
    >>> nodes = sspheat.mesh_nodes(skfem.MeshTri().refined(2).with_defaults())
    >>> len(nodes), int(nodes.boundary.sum())
    (25, 16)
    >>> str(nodes.tags[0]), nodes.normals[0].round(4).tolist()   # the corner (0, 0)
    ('bottom', [-0.7071, -0.7071])
    """
    boundary = mesh_boundary(mesh)
    unused = np.flatnonzero(~boundary.used)
    if unused.size:
        x, y = boundary.points[unused[0]]
        raise ValueError(f"{unused.size} mesh vertices belong to no triangle or quad (the first "
                         f"is {int(unused[0])} at ({x:.6g}, {y:.6g})); remove them, for example "
                         "with meshio's Mesh.remove_orphaned_nodes()")
    n = len(boundary.points)
    on_boundary = np.zeros(n, dtype=bool)
    tags = np.full(n, "", dtype=object)
    normals = np.full((n, 2), np.nan)
    for loop, loop_tags in zip(boundary.loops, boundary.tags):
        facets = boundary.points[np.roll(loop, -1)] - boundary.points[loop]
        facet_normals = np.column_stack([facets[:, 1], -facets[:, 0]])
        facet_normals /= np.hypot(facet_normals[:, 0], facet_normals[:, 1])[:, None]
        on_boundary[loop] = True
        tags[loop] = loop_tags
        normals[loop] = corner_normals(facet_normals)
    return NodeSet(boundary.points, on_boundary, tags.astype(str), normals,
                   cells=mesh_triangles(boundary.points, boundary.cells),
                   domain=_mesh_domain(boundary))


def mesh_triangles(points, cells):
    """Triangles (K, 3) of blocks of triangle and quad cells of vertices ``points``.

    A quad is split along the diagonal whose two halves turn the same way as
    it: either diagonal of a convex quad (then the one from its first vertex),
    the one through the reflex vertex of a non-convex one.

    >>> import numpy as np
    >>> square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    >>> mesh_triangles(square, [np.array([[0, 1, 2, 3]])]).tolist()
    [[0, 1, 2], [0, 2, 3]]
    """
    triangles = [c for c in cells if c.shape[1] == 3]
    quads = [c for c in cells if c.shape[1] == 4]
    if quads:
        q = np.concatenate(quads)
        corners = points[q]

        def turn(a, b, c):
            u, v = corners[:, b] - corners[:, a], corners[:, c] - corners[:, a]
            return np.sign(u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0])

        first = (turn(0, 1, 2) == turn(0, 2, 3))[:, None]
        triangles += [np.where(first, q[:, [0, 1, 2]], q[:, [0, 1, 3]]),
                      np.where(first, q[:, [0, 2, 3]], q[:, [1, 2, 3]])]
    return np.concatenate(triangles)
