"""Continuous error norms by quadrature on a triangulation of the domain, for any field.

The same quadrature serves the FEM solution (interpolated by its basis) and
the SSPH field (``Solution.evaluate`` at the quadrature points), so both
methods are measured by one yardstick. Everything it is given or computes
from the problem (values, gradients, the exact solution and gradient at the
points) is checked for shape, realness and finiteness before it is summed,
so a wrong shape cannot be broadcast into a wrong norm.

Examples
--------
>>> import numpy as np, sspheat
>>> from skfem import MeshTri
>>> mesh = MeshTri.init_tensor(np.linspace(0.0, 1.0, 9), np.linspace(0.0, 2.0, 17))
>>> quad = ErrorQuadrature(mesh, intorder=6)
>>> p = sspheat.problems.example3()
>>> x, y = quad.points.T
>>> exact = p.exact(x, y)
>>> bool(np.isclose(quad.l2_error(exact + 0.01, p), 0.01 * np.sqrt(2.0)))   # area 2
True
"""

import numpy as np
from skfem import Basis, ElementQuad0, ElementTriP0, MeshQuad1, MeshTri1
from skfem.quadrature import get_quadrature

from .._validation import (check_finite, evaluate_field, field_values, integer_at_least,
                          real_array)
from ..geometry._bounds import bounding_box
from .problems import Problem

AREA_TOLERANCE = 0.03
"""Largest relative difference between a mesh's area and its domain's: polygons inscribed
in circles of n nodes miss about 2 pi^2 / (3 n^2) of them (0.6 % of the plate with a hole at
spacing 0.1)."""


def check_problem(problem):
    """Raise TypeError unless ``problem`` is a :class:`sspheat.problems.Problem`."""
    if not isinstance(problem, Problem):
        raise TypeError("problem must be a sspheat.problems.Problem, got "
                        f"{type(problem).__name__}")
    return problem


def check_intorder(intorder, refdom):
    """Return ``intorder`` as an int >= 1 for which scikit-fem has a rule on ``refdom``."""
    intorder = integer_at_least(intorder, 1, "intorder")
    try:
        get_quadrature(refdom, intorder)
    except NotImplementedError:
        raise ValueError(f"scikit-fem has no quadrature rule of degree {intorder} on "
                         f"{refdom.__name__} (intorder={intorder}); use a lower "
                         "intorder") from None
    return intorder


class ErrorQuadrature:
    """Quadrature points and weights of a mesh for error integrals.

    Parameters
    ----------
    mesh : skfem.MeshTri or skfem.MeshQuad
    intorder : int
        Degree (>= 1) of the quadrature rule on each cell. For the error of a
        degree-p approximation use at least ``2 * p + 2``: lower rules
        misstate the norms (see :func:`fem_reference.solve_poisson`).
    """

    def __init__(self, mesh, intorder=6):
        if not isinstance(mesh, (MeshTri1, MeshQuad1)):
            raise TypeError("mesh must be a scikit-fem triangle or quadrilateral mesh "
                            f"(skfem.MeshTri, skfem.MeshQuad), got {type(mesh).__name__}")
        self.intorder = check_intorder(intorder, mesh.elem.refdom)
        """Degree of the quadrature rule."""
        self.mesh = mesh
        """The mesh whose cells carry the rule."""
        element = ElementQuad0() if isinstance(mesh, MeshQuad1) else ElementTriP0()
        basis = Basis(mesh, element, intorder=self.intorder)
        global_points = basis.mapping.F(basis.quadrature[0])   # (2, cells, qp)
        self._shape = global_points.shape[1:]
        self.points = global_points.reshape(2, -1).T
        """Quadrature points, shape (K, 2)."""
        self.weights = np.asarray(basis.dx).ravel()
        """Quadrature weights (reference weights times |det J|), shape (K,)."""

    def l2_error(self, values, problem):
        """``||u - T||_L2`` for ``values`` of u at :attr:`points`, shape (K,)."""
        if check_problem(problem).exact is None:
            raise ValueError(f"problem {problem.name!r} has no exact solution, so its L2 error "
                             "cannot be computed")
        self.check_within(problem)
        values = field_values(values, len(self.points), "values")
        exact = evaluate_field(problem.exact, *self.points.T, "exact")
        return self._norm(values - exact)

    def check_within(self, problem):
        """Raise unless the mesh lies in the problem's domain's bounding box and has its area
        (to ``AREA_TOLERANCE``: circles are meshed by inscribed polygons): the error norms,
        and an export of the error, need the problem the mesh was made for."""
        x0, y0, x1, y1 = problem.domain.bounding_box
        margin = 1e-9 * max(x1 - x0, y1 - y0)
        (px0, py0), (px1, py1) = bounding_box(self.points)
        if px0 < x0 - margin or py0 < y0 - margin or px1 > x1 + margin or py1 > y1 + margin:
            raise ValueError(f"the mesh spans [{px0:.6g}, {px1:.6g}] x [{py0:.6g}, {py1:.6g}], "
                             f"outside problem {problem.name!r}'s domain "
                             f"[{x0:.6g}, {x1:.6g}] x [{y0:.6g}, {y1:.6g}]: mesh the problem's "
                             "domain")
        area, domain_area = float(self.weights.sum()), problem.domain.area
        if not abs(area - domain_area) <= AREA_TOLERANCE * domain_area:
            raise ValueError(f"the mesh has an area of {area:.6g}, problem {problem.name!r}'s "
                             f"domain {domain_area:.6g}: mesh the problem's domain")

    def h1_seminorm_error(self, gradients, problem):
        """``||grad u - grad T||_L2`` for ``gradients`` of u at :attr:`points`, shape (K, 2).

        Returns NaN when the problem has no exact gradient (e.g. Example 1,
        whose solution is not in H1).
        """
        if check_problem(problem).gradient is None:
            return float("nan")
        self.check_within(problem)
        n = len(self.points)
        gradients = real_array(gradients, "gradients")
        if gradients.shape != (n, 2):
            raise ValueError(f"gradients must have shape ({n}, 2), one (du/dx, du/dy) row per "
                             f"quadrature point, got shape {gradients.shape}")
        check_finite(gradients, "gradients")
        gx, gy = self._exact_gradient(problem)
        return self._norm(gradients[:, 0] - gx, gradients[:, 1] - gy)

    def _norm(self, *components):
        """``sqrt(sum_k w_k |e_k|^2)`` of an error field with these components, scaled by its
        largest magnitude so that it neither overflows nor underflows."""
        with np.errstate(over="ignore", invalid="ignore"):
            largest = max(float(np.max(np.abs(c))) for c in components)
            if not np.isfinite(largest):
                raise ValueError("the error overflows the floating-point range")
            if largest == 0.0:
                return 0.0
            squared = sum((c / largest) ** 2 for c in components)
        return largest * float(np.sqrt(np.sum(self.weights * squared)))

    def _exact_gradient(self, problem):
        pair = problem.gradient(*self.points.T)
        try:
            gx, gy = pair
        except (TypeError, ValueError) as exc:
            raise ValueError("gradient(x, y) must return a pair (dT/dx, dT/dy) with one value "
                             "of each per point; unpacking what it returned failed "
                             f"({exc})") from None
        n = len(self.points)
        return field_values(gx, n, "gradient(x, y)[0]"), field_values(gy, n, "gradient(x, y)[1]")
