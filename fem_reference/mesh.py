"""Tensor meshes whose vertices are exactly the nodes of ``sspheat.uniform_grid``.

Vertex ``j * nx + i`` of the mesh is node ``j * nx + i`` of the grid, so FEM
nodal values line up with SSPH's without any search.
"""

import numpy as np
from skfem import MeshQuad, MeshTri

from sspheat._validation import integer_at_least, one_of, positive_number


def tensor_mesh(nx, ny, a=1.0, b=1.0, cell="tri"):
    """A mesh of [0, a] x [0, b] on the ``nx`` by ``ny`` uniform grid.

    Parameters
    ----------
    nx, ny : int
        Nodes along x and y (at least 2 each).
    cell : {"tri", "quad"}
        Triangles (each grid cell cut along the diagonal from its lower-left
        to its upper-right corner) or quadrilaterals.

    Examples
    --------
    >>> m = tensor_mesh(3, 4, 1.0, 2.0)
    >>> m.p.shape, m.t.shape
    ((2, 12), (3, 12))
    """
    nx, ny = integer_at_least(nx, 2, "nx"), integer_at_least(ny, 2, "ny")
    a, b = positive_number(a, "a"), positive_number(b, "b")
    one_of(cell, ("tri", "quad"), "cell")
    # the same construction as sspheat.uniform_grid, which needs 3 nodes a side
    x, y = np.meshgrid(np.linspace(0.0, a, nx), np.linspace(0.0, b, ny))
    points = np.vstack([x.ravel(), y.ravel()])
    i, j = np.meshgrid(np.arange(nx - 1), np.arange(ny - 1))
    v0 = (j * nx + i).ravel()
    v1, v2, v3 = v0 + 1, v0 + nx + 1, v0 + nx
    if cell == "quad":
        return MeshQuad(points, np.vstack([v0, v1, v2, v3]))
    return MeshTri(points, np.hstack([np.vstack([v0, v1, v2]), np.vstack([v0, v2, v3])]))
