"""scikit-fem reference solution of Txx + Tyy = p with Dirichlet data on a rectangle.

The weak form is ``int grad T . grad v = -int p v`` for all v vanishing on the
boundary; Dirichlet values are interpolated at every boundary DOF
(``basis.doflocs``, so P2/Q2 edge midpoints get their own values), then
``condense`` and ``solve``.

Examples
--------
>>> import fem_reference, sspheat
>>> res = fem_reference.solve_poisson(sspheat.problems.example3(), nx=17, ny=37, element="P2")
>>> res.dofs, bool(res.l2_error < 1e-5)
(2409, True)
"""

import time
from dataclasses import dataclass, field

import numpy as np
from skfem import (Basis, ElementQuad1, ElementQuad2, ElementTriP1, ElementTriP2, LinearForm,
                   asm, condense, solve)
from skfem.models.poisson import laplace
from skfem.utils import solver_iter_pcg

import sspheat

from .errors import ErrorQuadrature
from .mesh import tensor_mesh

ELEMENTS = {
    "P1": ("tri", ElementTriP1, 1),
    "P2": ("tri", ElementTriP2, 2),
    "Q1": ("quad", ElementQuad1, 1),
    "Q2": ("quad", ElementQuad2, 2),
}
"""Element name -> (cell, scikit-fem element, polynomial degree)."""
SOLVERS = ("auto", "direct", "amg")
DEFAULT_RTOL = {1: 1e-10, 2: 1e-12}
"""CG tolerance by degree. Measured on exp_xy: at 10^6 nodes P1 reached the direct solver's
error with 1e-10; at 3x10^5 nodes P2 stopped at an Eq. (15) error of 1.1e-7 % with 1e-10,
against 6.3e-10 % with 1e-12."""
AUTO_DIRECT_LIMIT = 20_000
"""DOFs above which ``solver="auto"`` uses AMG-preconditioned CG: the measured crossover, where
SuperLU and AMG both took 0.06 s for P1 at 20,000 DOFs, and 0.50 s and 0.34 s at 100,000."""


@dataclass(frozen=True, eq=False)
class FEMResult:
    """A finite element solution and its errors.

    Attributes
    ----------
    points : ndarray, shape (M, 2)
        Grid vertices, in the order of ``sspheat.uniform_grid(nx, ny, a, b)``.
    nodal_temperature : ndarray, shape (M,)
    l2_error, h1_seminorm_error : float
        Continuous norms of the error by quadrature (NaN without an exact
        solution, or, for H1, without an exact gradient).
    l2_nodal_percent, max_nodal_error : float
        Eq. (15) and the max-norm over the vertices.
    dofs : int
    timings : dict
        Seconds for ``"mesh"``, ``"basis"``, ``"assembly"``, ``"solve"`` and ``"errors"``.
    solver, iterations
        The linear solver used and its iteration count (0 for direct).
    """

    element: str
    points: np.ndarray
    nodal_temperature: np.ndarray
    l2_error: float
    h1_seminorm_error: float
    l2_nodal_percent: float
    max_nodal_error: float
    dofs: int
    timings: dict
    solver: str
    iterations: int
    basis: object = field(repr=False)
    solution: np.ndarray = field(repr=False)


class _AMGConjugateGradient:
    """scikit-fem solver: CG preconditioned by pyamg smoothed aggregation, to relative
    residual ``rtol``; ``iterations`` counts the CG iterations of the last solve."""

    def __init__(self, rtol):
        self.rtol = rtol
        self.iterations = 0

    def __call__(self, A, b, **kwargs):
        import pyamg

        hierarchy = pyamg.smoothed_aggregation_solver(A, symmetry="symmetric")
        counter = []
        cg = solver_iter_pcg(M=hierarchy.aspreconditioner(), rtol=self.rtol, atol=0.0,
                             callback=lambda xk: counter.append(1))
        x = cg(A, b, **kwargs)
        self.iterations = len(counter)
        return x


def solve_poisson(problem, nx, ny, element="P1", solver="auto", rtol=None, errors=None,
                  intorder=None):
    """Solve a :class:`sspheat.problems.Problem` by FEM on the ``nx`` by ``ny`` tensor mesh.

    Parameters
    ----------
    problem : sspheat.problems.Problem
    nx, ny : int
        Grid vertices along x and y (>= 2), the same as ``sspheat.uniform_grid``.
    element : {"P1", "P2", "Q1", "Q2"}
    solver : {"auto", "direct", "amg"}
        SuperLU, pyamg smoothed-aggregation preconditioned CG to relative
        residual ``rtol``, or direct up to ``AUTO_DIRECT_LIMIT`` DOFs and AMG above.
    rtol : float, optional
        CG tolerance; by default ``DEFAULT_RTOL`` of the element's degree, tight
        enough that the solve never limits the discretisation error.
    errors : bool, optional
        Compute the error norms; by default when the problem has an exact
        solution. True without an exact solution is an error.
    intorder : int, optional
        Quadrature degree of the error integrals; ``2 * degree + 4`` by default.
    """
    if not isinstance(problem, sspheat.problems.Problem):
        raise TypeError(f"problem must be a sspheat.problems.Problem, got {type(problem).__name__}")
    if element not in ELEMENTS:
        raise ValueError(f"unknown element {element!r}; choose one of {', '.join(ELEMENTS)}")
    if solver not in SOLVERS:
        raise ValueError(f"unknown solver {solver!r}; choose one of {', '.join(SOLVERS)}")
    for name, n in (("nx", nx), ("ny", ny)):
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 2:
            raise ValueError(f"{name} must be an integer >= 2 (grid vertices along that side), "
                             f"got {n!r}")
    if errors is None:
        errors = problem.exact is not None
    elif errors and problem.exact is None:
        raise ValueError(f"problem {problem.name!r} has no exact solution, so its errors cannot "
                         "be computed; pass errors=False")
    cell, element_type, degree = ELEMENTS[element]
    rtol = DEFAULT_RTOL[degree] if rtol is None else rtol

    t0 = time.perf_counter()
    mesh = tensor_mesh(nx, ny, problem.a, problem.b, cell)
    t1 = time.perf_counter()
    basis = Basis(mesh, element_type())
    t2 = time.perf_counter()

    @LinearForm
    def load(v, w):
        return -problem.source(w.x[0], w.x[1]) * v

    A = asm(laplace, basis)
    b = asm(load, basis)
    x = basis.zeros()
    boundary = basis.get_dofs().all()
    x[boundary] = problem.dirichlet(*basis.doflocs[:, boundary])
    t3 = time.perf_counter()

    use_amg = solver == "amg" or (solver == "auto" and basis.N > AUTO_DIRECT_LIMIT)
    linear = _AMGConjugateGradient(rtol) if use_amg else None
    x = solve(*condense(A, b, x=x, D=boundary), solver=linear)
    t4 = time.perf_counter()

    nodal = x[basis.nodal_dofs[0]]
    points = mesh.p.T
    l2 = h1 = l2_nodal = max_nodal = float("nan")
    if errors:
        order = intorder or 2 * degree + 4
        quad = ErrorQuadrature(mesh, order)
        # same mesh and rule as quad, hence the same quadrature points in the same order
        field = Basis(mesh, element_type(), intorder=order).interpolate(x)
        l2 = quad.l2_error(np.asarray(field).ravel(), problem)
        h1 = quad.h1_seminorm_error(field.grad.reshape(2, -1).T, problem)
        exact = problem.exact(*points.T)
        l2_nodal = sspheat.l2_error_percent(nodal, exact)
        max_nodal = sspheat.max_error(nodal, exact)
    t5 = time.perf_counter()

    timings = {"mesh": t1 - t0, "basis": t2 - t1, "assembly": t3 - t2, "solve": t4 - t3,
               "errors": t5 - t4}
    return FEMResult(element, points, nodal, l2, h1, l2_nodal, max_nodal, int(basis.N), timings,
                     "amg" if use_amg else "direct", linear.iterations if use_amg else 0,
                     basis, x)

