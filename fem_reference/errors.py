"""Continuous error norms by quadrature on a mesh, for any approximate field.

The same quadrature serves the FEM solution (interpolated by its basis) and
the SSPH field (``Solution.evaluate`` at the quadrature points), so both
methods are measured by one yardstick.

Examples
--------
>>> import numpy as np, sspheat
>>> from fem_reference import ErrorQuadrature, tensor_mesh
>>> quad = ErrorQuadrature(tensor_mesh(9, 17, 1.0, 2.0), intorder=6)
>>> p = sspheat.problems.example3()
>>> x, y = quad.points.T
>>> exact = p.exact(x, y)
>>> bool(np.isclose(quad.l2_error(exact + 0.01, p), 0.01 * np.sqrt(2.0)))   # area 2
True
"""

import numpy as np
from skfem import Basis, ElementQuad0, ElementTriP0, MeshQuad


class ErrorQuadrature:
    """Quadrature points and weights of a mesh for error integrals.

    Parameters
    ----------
    mesh : skfem.Mesh
    intorder : int
        Degree of the quadrature rule on each cell.
    """

    def __init__(self, mesh, intorder=6):
        element = ElementQuad0() if isinstance(mesh, MeshQuad) else ElementTriP0()
        basis = Basis(mesh, element, intorder=intorder)
        global_points = basis.mapping.F(basis.quadrature[0])   # (2, cells, qp)
        self._shape = global_points.shape[1:]
        self.points = global_points.reshape(2, -1).T
        """Quadrature points, shape (K, 2)."""
        self.weights = np.asarray(basis.dx).ravel()
        """Quadrature weights (reference weights times |det J|), shape (K,)."""

    def l2_error(self, values, problem):
        """``||u - T||_L2`` for ``values`` of u at :attr:`points`."""
        exact = problem.exact(*self.points.T)
        return float(np.sqrt(np.sum(self.weights * (np.asarray(values) - exact) ** 2)))

    def h1_seminorm_error(self, gradients, problem):
        """``||grad u - grad T||_L2`` for ``gradients`` of u at :attr:`points`, shape (K, 2).

        Returns NaN when the problem has no exact gradient (e.g. Example 1,
        whose solution is not in H1).
        """
        if problem.gradient is None:
            return float("nan")
        gx, gy = problem.gradient(*self.points.T)
        gradients = np.asarray(gradients)
        squared = (gradients[:, 0] - gx) ** 2 + (gradients[:, 1] - gy) ** 2
        return float(np.sqrt(np.sum(self.weights * squared)))
