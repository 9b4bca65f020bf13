"""Tensor meshes whose vertices are exactly the nodes of ``sspheat.uniform_grid``.

Vertex ``j * nx + i`` of the mesh is node ``j * nx + i`` of the grid, so FEM
nodal values line up with SSPH's without any search.
"""

import numpy as np
from skfem import MeshQuad, MeshTri

from sspheat._validation import integer_at_least, one_of, positive_number
from sspheat.verification.quadrature import AREA_TOLERANCE


MAX_MESH_VERTICES = 10 ** 7
"""Most vertices of a tensor mesh: its P2 system (about 4 times as many DOFs) is then about
what this machine class assembles and solves; ``sspheat.uniform_grid`` and the studies cap
their grids likewise."""


def tensor_mesh(nx, ny, a=1.0, b=1.0, cell="tri"):
    """A mesh of [0, a] x [0, b] on the ``nx`` by ``ny`` uniform grid.

    Parameters
    ----------
    nx, ny : int
        Nodes along x and y (at least 2 each, at most :data:`MAX_MESH_VERTICES` in all).
    cell : {"tri", "quad"}
        Triangles (each grid cell cut along the diagonal from its lower-left
        to its upper-right corner) or quadrilaterals.

    Examples
    --------
    >>> m = tensor_mesh(3, 4, 1.0, 2.0)
    >>> m.p.shape, m.t.shape
    ((2, 12), (3, 12))
    """
    points, cells = tensor_cells(nx, ny, a, b, cell)
    return (MeshQuad if cell == "quad" else MeshTri)(points, cells)


def tensor_cells(nx, ny, a=1.0, b=1.0, cell="tri"):
    """The vertices (2, nx ny) and cells (3 or 4, K) of :func:`tensor_mesh`, as arrays: for a
    code other than scikit-fem to mesh the same grid (the performance study's NGSolve peer).

    >>> points, cells = tensor_cells(3, 2)
    >>> points[:, 4].tolist(), cells[:, 0].tolist(), cells[:, 2].tolist()
    ([0.5, 1.0], [0, 1, 4], [0, 4, 3])
    """
    nx, ny = integer_at_least(nx, 2, "nx"), integer_at_least(ny, 2, "ny")
    if nx * ny > MAX_MESH_VERTICES:
        raise ValueError(f"a {nx} x {ny} mesh has {nx * ny:,} vertices, more than "
                         f"MAX_MESH_VERTICES = {MAX_MESH_VERTICES:,}; use a coarser mesh")
    a, b = positive_number(a, "a"), positive_number(b, "b")
    one_of(cell, ("tri", "quad"), "cell")
    # the same construction as sspheat.uniform_grid, which needs 3 nodes a side
    x, y = np.meshgrid(np.linspace(0.0, a, nx), np.linspace(0.0, b, ny))
    points = np.vstack([x.ravel(), y.ravel()])
    i, j = np.meshgrid(np.arange(nx - 1), np.arange(ny - 1))
    v0 = (j * nx + i).ravel()
    v1, v2, v3 = v0 + 1, v0 + nx + 1, v0 + nx
    if cell == "quad":
        return points, np.vstack([v0, v1, v2, v3])
    return points, np.hstack([np.vstack([v0, v1, v2]), np.vstack([v0, v2, v3])])


MIN_ANGLE_SINE = 1e-8
"""Triangles flatter than this (the sine of their smallest angle) are degenerate."""


def _twice_area_and_sine(corners):
    """Twice the area of triangles (K, 3, 2) and the sine of their smallest angle."""
    edges = np.roll(corners, -1, axis=1) - corners
    lengths = np.linalg.norm(edges, axis=2)
    twice_area = np.abs(edges[:, 0, 0] * edges[:, 1, 1] - edges[:, 0, 1] * edges[:, 1, 0])
    # sine of the smallest angle: 2 area / (product of the two longest sides)
    with np.errstate(invalid="ignore", divide="ignore"):
        sine = twice_area / (np.prod(lengths, axis=1) / lengths.min(axis=1))
    return twice_area, np.nan_to_num(sine, nan=0.0)


def node_mesh(nodes, domain):
    """A triangle mesh whose vertices are exactly ``nodes``, in their order, filling ``domain``.

    The node set's own mesh where it has one (``nodes.cells``, as
    :func:`sspheat.mesh_nodes` gives); otherwise the Delaunay triangulation of
    the nodes (in their normalised coordinates), without the triangles whose
    centroid lies outside the domain (outside a concave corner, across a
    hole) and the flat slivers of three collinear boundary nodes that close
    the convex hull along a straight edge. The result is checked: every node is a
    vertex, no triangle is degenerate, and the vertices on the mesh's
    boundary are exactly the node set's boundary nodes (which fails where the
    boundary nodes are too sparse for the domain's concave parts).

    Parameters
    ----------
    nodes : sspheat.NodeSet
    domain : sspheat.domains.Domain

    Examples
    --------
    >>> import sspheat
    >>> from sspheat import domains
    >>> ring = domains.annulus(0.5, 1.0)
    >>> nodes = sspheat.scattered_nodes(ring, 0.2, seed=0)
    >>> mesh = node_mesh(nodes, ring)
    >>> bool((mesh.p.T == nodes.points).all())
    True
    """
    from scipy.spatial import Delaunay

    import sspheat

    if not isinstance(nodes, sspheat.NodeSet):
        raise TypeError(f"nodes must be a sspheat.NodeSet, got {type(nodes).__name__}")
    if not isinstance(domain, sspheat.domains.Domain):
        raise TypeError(f"domain must be a sspheat.domains.Domain (such as problem.domain or "
                        f"sspheat.domains.disc()), got {type(domain).__name__}")
    unit = nodes.search.points
    if nodes.cells is not None:
        triangles = nodes.cells
        twice_area, sine = _twice_area_and_sine(unit[triangles])
    else:
        triangles = Delaunay(unit).simplices
        triangles = triangles[domain.contains(nodes.points[triangles].mean(axis=1))]
        twice_area, sine = _twice_area_and_sine(unit[triangles])
        # boundary nodes along a straight edge are collinear: the Delaunay triangulation of
        # a convex hull with them closes it with flat slivers of three boundary nodes, whose
        # centroid rounding may put inside (the package's own 6- to 40-gons); they cover
        # no area, so the triangles inside are the triangulation of the domain
        sliver = (sine < MIN_ANGLE_SINE) & nodes.boundary[triangles].all(axis=1)
        triangles, twice_area, sine = triangles[~sliver], twice_area[~sliver], sine[~sliver]
    if triangles.size == 0 or np.any(sine < MIN_ANGLE_SINE):
        raise ValueError("the nodes give degenerate triangles in the domain (collinear nodes "
                         "along a boundary?); use a finer or more regular node set")
    area = 0.5 * twice_area.sum() * nodes.scale**2
    if not abs(area - domain.area) <= AREA_TOLERANCE * domain.area:
        raise ValueError(f"the nodes' triangulation covers an area of {area:.6g}, the domain "
                         f"{domain.area:.6g}: the nodes do not fill the domain (or fill another); "
                         "use node sets made for this domain")
    mesh = MeshTri(nodes.points.T.copy(), triangles.T.copy())
    unused = np.setdiff1d(np.arange(len(nodes)), triangles)
    on_boundary = np.zeros(len(nodes), dtype=bool)
    on_boundary[mesh.boundary_nodes()] = True
    mismatch = np.flatnonzero(on_boundary != nodes.boundary)
    if unused.size or mismatch.size:
        i = int(unused[0] if unused.size else mismatch[0])
        raise ValueError(f"the triangulation of the nodes in the domain does not match the node "
                         f"set: node {i} at ({nodes.points[i, 0]:.6g}, {nodes.points[i, 1]:.6g}) "
                         f"is {'in no triangle' if unused.size else 'misplaced on or off the boundary'}"
                         f" ({unused.size} unused, {mismatch.size} mismatched node(s)); the "
                         "boundary nodes are too sparse for the domain's concave parts, or do "
                         "not lie on its boundary")
    return mesh
