"""Forcing: the source values of the collocation rows, sampled at the nodes or averaged.

SSPH collocation equates the SSPH Laplacian at a node to the source p there. The paper
samples p at the node (``forcing="nodal"``); where p jumps, a node next to the jump then
stands for one side only. Forcing by averaging gives each row a mean of p around its node,
which FEM's load vector has in effect:

- ``"nodal"``: ``p(x_i)``, the paper's.
- ``"cell"``: the mean of p over the node's cell (:mod:`sspheat.geometry.cells`): on a
  tensor grid the dual cell (the rectangle between the midpoints to the neighbours), on
  other nodes the Voronoi cell, either clipped to the domain.
- ``"kernel"``: the mean of p weighted by the SSPH kernel of the settings on the node's
  support, the disc of radius ``support_factor * Delta_i`` (before any growth), clipped to
  the domain: ``sum W(|y - x_i|) p(y) / sum W`` over the support's part in the domain.

On a node next to the boundary, the cell of a grid is whole; a Voronoi cell is bounded by
the boundary nodes' cells and clipped only where the boundary is curved or re-entrant; a
kernel support that reaches past the boundary keeps its part in the domain, so the mean is
one-sided. A Neumann or Robin node (whose constrained gradient row, or with ghost nodes
its PDE row, takes the source too) lies on the boundary: its cell is the half (a quarter
at a corner) of a whole cell, its support the part of a disc in the domain, and both means
are one-sided, shifted from p(x_i) by about a quarter of the spacing times the gradient of
p for a smooth source. Dirichlet nodes take no source.

Measured (continuous L2 error, RSGF, d = 2, uniform grids):

- ``disc_jump`` (9x18 ... 129x289 of [0, 1] x [0, 2]): nodal 1.3e-3 ... 1.74e-5 (rate 1.57),
  cell 4.2e-4 ... 1.63e-6 (1.97), kernel 5.1e-4 ... 1.61e-6 (2.03); FEM P1 on the same
  nodes 7.6e-4 ... 4.68e-6 (1.83).
- p = 2 H(x - s) on the unit square (9x9 ... 129x129): with the jump on a node line
  (s = 1/2), nodal forcing converges at rate 1.00, the cell means give the exact nodal
  solution (to 1e-13), the kernel means converge at 2.02; midway between node lines (s =
  1/2, 8x8 ... 128x128) the cells follow the jump and equal nodal forcing (rate 1.97),
  kernel 1.99; at s = 1/3 nodal 0.99, cell 1.99, kernel 2.01.
- ``disc_jump`` on scattered nodes of the rectangle (spacing 0.1 ... 0.00625, seeds 0 and 1,
  geometric means): nodal 2.1e-3 ... 1.65e-5 (rate 1.61), cell 1.3e-3 ... 6.6e-6 (1.70),
  kernel 3.3e-4 ... 2.4e-6 (1.76); FEM P1 on the same nodes 6.2e-4 ... 3.3e-6 (1.88). A
  likely cause of the cells' larger errors: a Voronoi cell's centroid is off its node by a
  fraction of the spacing, a kernel's support is symmetric about it.
- smooth sources: exp_xy (Dirichlet, 9x17 ... 129x257) nodal 2.2e-5, cell 1.6e-5 (both
  rate 2.00), kernel 4.1e-6 (1.87) at the finest grid; T = e^(xy) on the unit square with a
  Neumann and a Robin edge (9x9 ... 129x129), where the one-sided means enter the flux rows:
  ghost rows nodal 3.1e-6 (2.10), cell 9.1e-6 (1.91), kernel 1.6e-5 (1.94); constrained
  rows (d = 2.2, which the grid's corner needs) nodal 2.0e-5 (1.97), cell 7.2e-6 (1.92),
  kernel 6.1e-6 (2.05).

Cost, measured while other work kept the 2 cores 3 to 4 times oversubscribed (the nodal
solve's operators took 12.9 s at 10^6 nodes meanwhile, against about 3 s alone): cell means
of ``disc_jump`` took 3.4 s at 10^5 and 19 s at 10^6 nodes of a grid (peak memory 260 and
380 MB), 3.4-4.6 s and 47-51 s on perturbed and scattered nodes (Voronoi cells; 410 MB and
1.4 GB); kernel means took 71 s at 10^5 grid nodes (930 evaluations of p per node there,
against 150 for a cell; 1,120 and 255 at 65x145). Both grow linearly with the number of
nodes.

Both means are integrals by adaptive quadrature over triangles
(:mod:`sspheat.equations.triangle_quadrature`): a cell as its triangles, a support in polar
coordinates ``(s, theta)``, ``y = x_i + s R_i (cos theta, sin theta)``, as
:data:`KERNEL_RINGS` x :data:`KERNEL_SECTORS` rectangles of two triangles (sector edges at
multiples of 45 degrees, so that a grid's straight edges through a flux node follow them),
with the kernel as the weight. What is integrated is ``p - p(x_i)``, so each mean's error is
measured against how much p varies around its node: at most about :data:`TOLERANCE` of that
(see the measurements there). A jump along a grid line or midway between grid lines is
integrated exactly (the cells' triangles follow it); a source that is unbounded, or not
piecewise smooth at the scale of the spacing, is refused.

Examples
--------
p = 2 H(x - 1/2) on a grid with a node line at x = 1/2: the cells there are cut in half.

>>> import numpy as np, sspheat
>>> nodes = sspheat.uniform_grid(5, 5)
>>> def step(x, y):
...     return np.where(x >= 0.5, 2.0, 0.0)
>>> np.round(forcing_values(step, nodes, nodes.interior, "cell"), 12).reshape(3, 3)[0].tolist()
[0.0, 1.0, 2.0]
>>> sspheat.solve_poisson(nodes, step, lambda x, y: 0 * x, forcing="spread")
Traceback (most recent call last):
...
ValueError: unknown forcing 'spread'; choose one of 'nodal', 'cell', 'kernel'
"""

import numpy as np
import shapely

from .._validation import evaluate_field, one_of
from ..approximation.basis import SSPHSettings
from ..geometry.cells import cell_pieces, check_cells, node_region
from .triangle_quadrature import integrate, triangle_areas

FORCINGS = ("nodal", "cell", "kernel")
"""The forcing modes of :func:`sspheat.solve_poisson` (see :mod:`sspheat.equations.forcing`)."""
TOLERANCE = 1e-3
"""Relative error budget of each mean, against the variation of p around its node (see
:mod:`sspheat.equations.triangle_quadrature`). Measured on ``disc_jump`` (5x10 ... 129x289):
the continuous L2 errors with cell means at 1e-3 are within 0.4 % of those at 1e-4 on every
grid, at 1e-2 up to 12 % off; kernel means at 1e-3 within 0.4 % of 1e-4. The means
themselves: a disc's indicator over grid cells it cuts (h = 1/64) is off by at most 2.6e-4
at 1e-3 (5,500 evaluations per cut cell), 5.5e-3 at 1e-2 (560), 1.1e-5 at 1e-4 (55,000);
the cost grows like 1 / TOLERANCE."""
KERNEL_RINGS = 4
"""Rings of the first subdivision of a support in polar coordinates."""
KERNEL_SECTORS = 8
"""Sectors of the first subdivision of a support in polar coordinates. With 4 the kernel
means of ``disc_jump`` cost 40 % fewer evaluations, but its errors moved by up to 3.9 %
against those at TOLERANCE 1e-4; with 8, by 0.4 %. Fewer rings cost more refinement."""
OWNER_CHUNK = 2 ** 14
"""Nodes whose means are integrated at once: bounds the memory of the quadrature."""


def forcing_values(source, nodes, at, forcing="nodal", settings=None):
    """The source values of the rows of the nodes ``at``, by the ``forcing`` mode.

    Parameters
    ----------
    source : callable
        ``p(x, y)``, vectorised over arrays.
    nodes : sspheat.NodeSet
    at : array_like of int
        The nodes whose values are wanted.
    forcing : {"nodal", "cell", "kernel"}
        See :mod:`sspheat.equations.forcing`.
        The means clip cells and supports to ``nodes.domain``; a node set without a
        domain must be a tensor grid (then its bounding rectangle is the domain).
    settings : SSPHSettings, optional
        The kernel and support factor of the kernel means (default ``SSPHSettings()``).

    Returns
    -------
    ndarray, shape (len(at),)

    Raises
    ------
    ValueError
        An unknown forcing, a mean without a domain on nodes that are not a tensor grid
        (see :func:`sspheat.geometry.cells.node_region`), or a source that is not finite or not
        piecewise smooth at the scale of the spacing.
    """
    one_of(forcing, FORCINGS, "forcing")
    at = np.asarray(at, dtype=np.int64)
    nodal = evaluate_field(source, *nodes.points[at].T, "source")
    if forcing == "nodal":
        return nodal
    region = node_region(nodes)
    if at.size == 0:
        return nodal
    if forcing == "cell":
        return cell_means(source, nodes, at, region, nodal)
    return kernel_means(source, nodes, at, region, nodal,
                        SSPHSettings() if settings is None else settings)


def cell_means(source, nodes, at, region, nodal):
    """The mean of ``source`` over the cell of each node ``at`` in ``region``, given its
    values ``nodal`` at those nodes."""
    def integrand(points, k):
        return _source_at(source, nodes, points) - nodal[k]

    sums, area = _integrated(at.size, cell_pieces(nodes, region, at), integrand,
                             _describer(nodes, at, "cell"))
    check_cells(nodes, at, area)
    return nodal + sums[:, 0] / area


def kernel_means(source, nodes, at, region, nodal, settings):
    """The mean of ``source`` weighted by the kernel of ``settings`` on the support of each
    node ``at`` (radius ``support_factor * spacing``), clipped to ``region``."""
    unit = nodes.search.points[at]
    radius = settings.support_factor * nodes.spacing[at] / nodes.scale
    crossing = _distance_to_edge(region, unit) < radius
    shape = settings.kernel.shape
    template = _polar_template()

    def pieces(first, last):
        count = last - first
        return (np.tile(template, (count, 1, 1)),
                np.repeat(np.arange(count), len(template)))

    def integrand(points, k):
        s, theta = points[:, 0], points[:, 1]
        xy = unit[k] + (radius[k] * s)[:, None] * np.column_stack([np.cos(theta), np.sin(theta)])
        weight = shape(2.0 * s) * s
        clip = crossing[k]
        weight[clip] *= shapely.contains_xy(region.polygon, xy[clip, 0], xy[clip, 1])
        varied = _source_at(source, nodes, xy) - nodal[k]
        return np.column_stack([varied, np.ones(len(points))]), weight

    sums, _ = _integrated(at.size, pieces, integrand, _describer(nodes, at, "support"))
    return nodal + sums[:, 0] / sums[:, 1]


def _source_at(source, nodes, unit):
    """The source at points given in the nodes' normalised coordinates."""
    x = nodes.origin[0] + nodes.scale * unit[:, 0]
    y = nodes.origin[1] + nodes.scale * unit[:, 1]
    values = np.asarray(source(x, y))
    if values.dtype.kind not in "fc" or values.shape != x.shape:
        return evaluate_field(lambda *_: values, x, y, "source")   # it names what is wrong
    finite = np.isfinite(values)
    if not finite.all():
        i = int(np.argmin(finite))
        raise ValueError(f"source(x, y) is not finite at ({x[i]:.6g}, {y[i]:.6g}), in a cell "
                         "or support it is averaged over: it must be finite in the whole "
                         "domain")
    return values if values.dtype.kind == "f" else evaluate_field(lambda *_: values, x, y,
                                                                  "source")


def _polar_template():
    """The first subdivision of a support, (s, theta) in [0, 1] x [0, 2 pi]: triangles."""
    s = np.linspace(0.0, 1.0, KERNEL_RINGS + 1)
    theta = np.linspace(0.0, 2.0 * np.pi, KERNEL_SECTORS + 1)
    s0, t0 = (a.ravel() for a in np.meshgrid(s[:-1], theta[:-1], indexing="ij"))
    s1, t1 = (a.ravel() for a in np.meshgrid(s[1:], theta[1:], indexing="ij"))
    corners = [np.column_stack(c) for c in ((s0, t0), (s1, t0), (s1, t1), (s0, t1))]
    lower = np.stack([corners[0], corners[1], corners[2]], axis=1)
    upper = np.stack([corners[0], corners[2], corners[3]], axis=1)
    return np.concatenate([lower, upper])


def _distance_to_edge(region, unit):
    """Distance from each point (in the region) to the region's boundary."""
    if region.box:
        low, high = np.array(region.polygon.bounds[:2]), np.array(region.polygon.bounds[2:])
        return np.minimum(unit - low, high - unit).min(axis=1)
    rings = [region.polygon.exterior, *region.polygon.interiors]
    segments = np.concatenate([np.stack([c[:-1], c[1:]], axis=1) for c in
                               (np.asarray(r.coords) for r in rings)])
    tree = shapely.STRtree(shapely.linestrings(segments))
    (point, _), nearest = tree.query_nearest(shapely.points(unit), return_distance=True,
                                             all_matches=False)
    distance = np.empty(len(unit))
    distance[point] = nearest
    return distance


def _integrated(count, pieces, integrand, where):
    """The integrals of the owners 0..count-1 and the areas of their triangles,
    :data:`OWNER_CHUNK` owners at a time; ``pieces(first, last)`` gives their triangles
    and owners counted from ``first``."""
    sums, areas = [], []
    for first in range(0, count, OWNER_CHUNK):
        last = min(count, first + OWNER_CHUNK)
        triangles, owner = pieces(first, last)
        areas.append(np.bincount(owner, weights=triangle_areas(triangles),
                                 minlength=last - first))
        sums.append(integrate(triangles, owner, last - first,
                              lambda points, k, first=first: integrand(points, first + k),
                              TOLERANCE, lambda k, first=first: where(first + k)))
    return np.concatenate(sums), np.concatenate(areas)


def _describer(nodes, at, what):
    def where(k):
        i = int(at[k])
        return f"the {what} of node {i} at ({nodes.points[i, 0]:.6g}, {nodes.points[i, 1]:.6g})"
    return where
