"""scikit-fem reference solution of Txx + Tyy = p, on a rectangle or on the nodes of a domain.

The weak form is ``int grad T . grad v = -int p v`` for all v vanishing on the
Dirichlet boundary, plus the Neumann and Robin facet terms of
``problem.boundary`` (:mod:`fem_reference.boundary`, which also states the
corner rules); Dirichlet values are interpolated at every Dirichlet DOF
(``basis.doflocs``, so P2/Q2 edge midpoints and the two edge points and the
centroid of P3 get their own values), then ``condense`` and ``solve``.

P3 has two DOFs on each edge, at 1/3 and 2/3 of it, and a triangle's DOFs are
numbered along its edges from its lower-numbered vertex: two triangles that share
an edge agree on which DOF lies where only if each triangle lists its vertices
in increasing order (``MeshTri`` sorts them). Otherwise the P3 space is not
conforming and Dirichlet values land on the wrong points, silently (a mesh with
shuffled vertex orders put edge DOFs up to 1/12 of the cell off their points),
so every solve checks that each cell's DOF locations are the global ones
(:func:`_check_dof_locations`).

Nothing is returned that was not checked: the problem's source and Dirichlet
data (shape, realness, finiteness), the linear solve (its relative residual,
recorded in :attr:`FEMResult.residual`, and that CG converged) and the
solution (finite).

The solver names and the size at which ``solver="auto"`` switches to AMG are
those of :mod:`sspheat.equations.solvers`. The FEM crossover was measured on its own and
agrees: SuperLU and AMG both took 0.06 s for P1 at 20,000 DOFs, and 0.50 s and
0.34 s at 100,000 (the performance report: direct faster at 10^4 DOFs, AMG at
3x10^4).

Examples
--------
>>> import fem_reference, sspheat
>>> res = fem_reference.solve_poisson(sspheat.problems.example3(), nx=17, ny=37, element="P2")
>>> res.dofs, bool(res.l2_error < 1e-5), bool(res.residual < 1e-13)
(2409, True, True)
"""

import time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse.linalg as spla
from skfem import (Basis, ElementQuad1, ElementQuad2, ElementTriP1, ElementTriP2, ElementTriP3,
                   LinearForm, asm, condense, solve)
from skfem.models.poisson import laplace

import sspheat
from sspheat._random import seeded_global_generator
from sspheat._validation import (evaluate_field, integer_at_least, one_of, relative_tolerance,
                                 warn_caller)
from sspheat.verification.quadrature import ErrorQuadrature, check_intorder, check_problem
from sspheat.equations.solvers import AUTO_DIRECT_LIMIT, SOLVERS

from .boundary import apply_conditions, tag_mesh
from .mesh import node_mesh, tensor_mesh

ELEMENTS = {
    "P1": ("tri", ElementTriP1, 1),
    "P2": ("tri", ElementTriP2, 2),
    "P3": ("tri", ElementTriP3, 3),
    "Q1": ("quad", ElementQuad1, 1),
    "Q2": ("quad", ElementQuad2, 2),
}
"""Element name -> (cell, scikit-fem element, polynomial degree)."""
TRIANGLE_ELEMENTS = tuple(name for name, (cell, _, _) in ELEMENTS.items() if cell == "tri")
"""The elements of :func:`solve_on_nodes`, which triangulates the nodes."""
RTOL_FLOOR = 1e-12
"""Tightest default CG tolerance: round-off leaves the true relative residual at 1e-14 to
2e-14 on these systems (measured on exp_xy, P1 and P2 at 3x10^4 to 5x10^5 DOFs, for CG and
for SuperLU alike, growing slowly with N), so tighter targets are not reliably reachable;
P2 with 1e-12 ended at 6.2e-13 at 1.2x10^6 DOFs."""
AMG_SEED = 0
"""Seed of numpy's global generator while pyamg builds the hierarchy: its spectral-radius
estimates start from random vectors, which made FEM's AMG errors differ between two runs of
the work-precision study (P3 at 129x257: 7.001428e-09 and 6.999929e-09 %)."""
CG_MAXITER = 200
"""Most CG iterations per solve. Measured to the default tolerances on exp_xy: P1 needs at
most 11 (10^6 DOFs), P2 54 (4x10^6 DOFs); a solve that needs 200 is not converging."""


def default_rtol(degree):
    """Default CG tolerance for elements of ``degree`` p: ``max(10^-(8 + 2p), RTOL_FLOOR)``.

    The error of a degree-p element falls as h^(p+1), so higher degrees need a
    tighter solve. The rule passes through the two measured tolerances (exp_xy,
    Eq. (15) error against the direct solver's): 1e-10 is enough for P1 up to
    10^6 DOFs (relative change of the L2 error 2e-5 at 5x10^5 DOFs, 1.3e-3 with
    1e-8); P2 needs 1e-12 (at 1.2x10^6 DOFs its Eq. (15) error was 1.1e-7 %
    with 1e-10 against 6.3e-10 % with 1e-12). Degree 3 and above get
    :data:`RTOL_FLOOR`, which CG reaches reliably (50 to 100 times above the
    round-off level). P3 needs it: on exp(xy) sin y with Dirichlet edges, at
    129x257 (3x10^5 DOFs), AMG to 1e-10 gave an L2 error of 1.18e-9 and to
    1e-11 2.31e-10, against 1.227e-10 with 1e-12 (49, 54 and 60 iterations).
    With Neumann and Robin edges the round-off level of P3 systems is higher:
    a direct solve left 7.5e-13 at 7x10^4 DOFs (6e-15 with Dirichlet edges),
    and CG stalled at 1.5e-12 at 3x10^5 DOFs, which raises (use
    ``solver="direct"`` there, or a looser rtol, checked against a direct solve:
    1e-10 and 1e-11 left the L2 error at 7x10^4 DOFs, 1.928e-9, unchanged to 4
    digits).

    From about 10^6 DOFs P2's nodal error meets the round-off floor of its assembled
    system, which no tolerance removes: on exp_xy at 300,700 vertices (1,195,831 DOFs),
    where the h^4 rate from 59,685 vertices (1.18e-8 %) predicts 4.6e-10 %, CG to
    1e-12 gave an Eq. (15) error of 1.29e-9 % (restarted from its iterate at 1e-11; from
    a zero start, 6.3e-10 % above: on the floor the result depends on the path), CG to
    1e-13 7.5e-10 %, SuperLU 2.0e-9 %, and the solution refined with residuals in extended
    precision (exact to double precision) 1.19e-9 %: four solutions of one system
    further apart than the discretisation error. At 10^6 vertices the performance
    study's P2 error (3.2e-9 %) no longer falls.

    Examples
    --------
    >>> default_rtol(1), default_rtol(2), default_rtol(3)
    (1e-10, 1e-12, 1e-12)
    """
    degree = integer_at_least(degree, 1, "degree")
    return max(10.0 ** -(8 + 2 * degree), RTOL_FLOOR)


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
    residual : float
        Relative residual ``||b - A x|| / ||b||`` of the solved (condensed) system.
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
    residual: float
    basis: object = field(repr=False)
    solution: np.ndarray = field(repr=False)


def _relative_residual(A, x, b):
    return float(np.linalg.norm(b - A @ x) / (np.linalg.norm(b) or 1.0))


class _AMGConjugateGradient:
    """scikit-fem solver: CG preconditioned by pyamg smoothed aggregation, to relative
    residual ``rtol`` in at most :data:`CG_MAXITER` iterations, or RuntimeError;
    ``iterations`` counts the CG iterations of the last solve."""

    def __init__(self, rtol):
        self.rtol = rtol
        self.iterations = 0

    def __call__(self, A, b):
        import pyamg

        if b.size == 0:   # no interior DOF: nothing to solve, and nothing for pyamg to coarsen
            return b.copy()
        with seeded_global_generator(AMG_SEED):
            preconditioner = pyamg.smoothed_aggregation_solver(A, symmetry="symmetric")
        M = preconditioner.aspreconditioner()
        counter, x = [], None
        # scipy's CG stops on its recursively updated residual, which round-off can carry
        # below the true one; a restart from the last iterate (at most two) starts from the
        # true residual. Convergence is judged on the true residual, not on CG's info.
        for _ in range(3):
            x, _ = spla.cg(A, b, x0=x, M=M, rtol=self.rtol, atol=0.0,
                           maxiter=CG_MAXITER - len(counter),
                           callback=lambda xk: counter.append(1))
            residual = _relative_residual(A, x, b)
            if residual <= self.rtol or len(counter) >= CG_MAXITER:
                break
        self.iterations = len(counter)
        if not residual <= self.rtol:
            raise RuntimeError(
                f"AMG-preconditioned CG did not converge: relative residual {residual:.1e} "
                f"after {self.iterations} iterations (at most {CG_MAXITER}), above rtol="
                f"{self.rtol:g}. Use solver='direct', or an rtol of at least {RTOL_FLOOR:g} "
                "(round-off keeps it above 1e-16 to 1e-14, growing with the mesh)")
        return x


def _error_intorder(intorder, element):
    """Quadrature degree of the error integrals: ``2 * degree + 4`` unless given.

    Below ``2 * degree + 2`` the rule misstates the norms. Measured on exp_xy at
    33x65 against the default rule: P1 with 3 gives an L2 error 9 % low, P2 with
    4 17 % low, and Q2 with 3 an H1-seminorm error 57 times too small (its
    points are the superconvergent Gauss points); with ``2 * degree + 2`` the
    L2 errors agree with the default's to 3e-5.
    """
    _, element_type, degree = ELEMENTS[element]
    if intorder is None:
        return 2 * degree + 4
    intorder = check_intorder(intorder, element_type.refdom)
    if intorder < 2 * degree + 2:
        raise ValueError(f"intorder={intorder} is too low for {element}: the error norms of a "
                         f"degree-{degree} element need a rule of degree at least "
                         f"{2 * degree + 2} (2 * degree + 2), lower ones misstate them; omit "
                         f"intorder for the default {2 * degree + 4}")
    return intorder


def _check_rtol(rtol, degree):
    """The CG tolerance: ``default_rtol(degree)`` unless given, else a number in (0, 1)."""
    return default_rtol(degree) if rtol is None else relative_tolerance(rtol, "rtol")


def _warn_if_loose(rtol, element, degree):
    """Warn when an AMG tolerance is looser than the default, which could limit the error.

    The default was measured not to (see :func:`default_rtol`); looser ones
    were measured to: at 5x10^5 DOFs on exp_xy, rtol=1e-6 made the P1 L2 error
    2.8 times the direct solver's, rtol=1e-8 the P2 one 8 times, and at 2x10^3
    DOFs rtol=1e-3 the P1 one 3 times.
    """
    default = default_rtol(degree)
    if rtol > default:
        warn_caller(f"rtol={rtol:g} is looser than {default:g}, the default for {element}: "
                    "the AMG solve's algebraic error can then exceed the discretisation "
                    "error and inflate the error norms (measured: rtol=1e-6 made the P1 L2 "
                    "error 2.8 times the direct solver's at 5x10^5 DOFs); leave rtol at its "
                    "default unless you have checked against solver='direct'")


def _assemble(problem, basis):
    """Stiffness matrix and load vector with the boundary conditions' facet terms, a DOF
    vector holding the Dirichlet data, and the Dirichlet DOFs."""
    # the source is called with 1-D arrays, like sspheat.solve_poisson calls it, and
    # checked before scikit-fem could broadcast a wrongly shaped result over the cells
    x, y = basis.mapping.F(basis.quadrature[0])   # each (cells, quadrature points)
    source = evaluate_field(problem.source, x.ravel(), y.ravel(), "source").reshape(x.shape)

    @LinearForm
    def load(v, w):
        return -w.source * v

    A = asm(laplace, basis)
    b = asm(load, basis, source=source)
    return apply_conditions(problem, basis, A, b)


def _solve_checked(A, b, dofs, boundary, linear, degree):
    """Solve the condensed system; return the full DOF vector and its relative residual."""
    A_inner, b_inner, dofs, interior = condense(A, b, x=dofs, D=boundary)
    dofs = solve(A_inner, b_inner, dofs, interior, solver=linear)
    bad = ~np.isfinite(dofs)
    if bad.any():
        raise RuntimeError(f"the FEM solution has {int(bad.sum())} NaN or infinite value(s) "
                           "although the data were finite: the data are too large for double "
                           "precision, or the linear solve broke down")
    residual = _relative_residual(A_inner, dofs[interior], b_inner)
    # the direct solve must be as accurate as the CG tolerance measured not to limit the
    # error; measured direct residuals are 5e-16 to 1.6e-14 (P1 to Q2, 150 to 5x10^5 DOFs)
    if linear is None and not residual <= default_rtol(degree):   # NaN fails too
        raise RuntimeError(f"the direct solve's relative residual is {residual:.1e}, above "
                           f"{default_rtol(degree):g}: the solution cannot be trusted")
    return dofs, residual


def solve_poisson(problem, nx, ny, element="P1", solver="auto", rtol=None, errors=None,
                  intorder=None):
    """Solve a :class:`sspheat.problems.Problem` by FEM on the ``nx`` by ``ny`` tensor mesh.

    Parameters
    ----------
    problem : sspheat.problems.Problem
        Its ``source`` is called with 1-D arrays of the x and y coordinates of
        the quadrature points, the Dirichlet data of its ``boundary`` with
        those of the Dirichlet DOFs, the other conditions' data with those of
        their facets' quadrature points, as ``sspheat.solve_poisson`` calls
        them: each must return one finite real value per point (an array of
        the same length), or a scalar for a constant. Anything else (another
        shape, complex values, NaN) raises, naming the function. The mesh's
        boundary facets are tagged ``left``, ``right``, ``bottom``, ``top``
        (:func:`fem_reference.boundary.tag_facets`), the tags of
        ``problem.domain``, which must be the rectangle [0, a] x [0, b].
    nx, ny : int
        Grid vertices along x and y (>= 2), the same as ``sspheat.uniform_grid``.
    element : {"P1", "P2", "P3", "Q1", "Q2"}
    solver : {"direct", "amg", "auto"}
        SuperLU, pyamg smoothed-aggregation preconditioned CG to relative
        residual ``rtol``, or direct up to ``AUTO_DIRECT_LIMIT`` DOFs and AMG above.
        A direct solve whose relative residual exceeds ``default_rtol(degree)``,
        or a CG that does not reach ``rtol`` in ``CG_MAXITER`` iterations,
        raises RuntimeError.
    rtol : float, optional
        CG tolerance, in (0, 1); by default :func:`default_rtol` of the
        element's degree, tight enough that the solve never limits the
        discretisation error. A looser one gives a UserWarning when AMG is used.
    errors : bool, optional
        Compute the error norms; by default when the problem has an exact
        solution. True without an exact solution is an error.
    intorder : int, optional
        Quadrature degree of the error integrals; ``2 * degree + 4`` by default,
        at least ``2 * degree + 2`` (lower rules misstate the norms).
    """
    check_problem(problem)
    nx, ny = integer_at_least(nx, 2, "nx"), integer_at_least(ny, 2, "ny")
    one_of(element, tuple(ELEMENTS), "element")
    options = _options(problem, element, solver, rtol, errors, intorder)
    start = time.perf_counter()
    mesh = tag_mesh(tensor_mesh(nx, ny, problem.a, problem.b, ELEMENTS[element][0]),
                    problem.domain)
    return _solve_on_mesh(problem, mesh, element, time.perf_counter() - start, *options)


def solve_on_nodes(problem, nodes, element="P1", solver="auto", rtol=None, errors=None,
                   intorder=None):
    """Solve ``problem`` by FEM on a triangulation whose vertices are exactly ``nodes``.

    The triangulation (:func:`fem_reference.node_mesh`) is constrained to the
    problem's domain, and vertex i is node i, so ``nodal_temperature`` lines
    up with an SSPH solution on the same :class:`sspheat.NodeSet`. A node set
    made from a mesh (:func:`sspheat.mesh_nodes`) is solved on that mesh.

    Parameters
    ----------
    problem : sspheat.problems.Problem
        On any domain (``problem.domain``).
    nodes : sspheat.NodeSet
        Its boundary nodes must be the vertices on the triangulation's boundary.
    element : {"P1", "P2", "P3"}
    solver, rtol, errors, intorder
        As in :func:`solve_poisson`.

    Examples
    --------
    >>> import fem_reference, sspheat
    >>> p = sspheat.problems.disc_exp_xy()
    >>> nodes = sspheat.scattered_nodes(p.domain, 0.1, seed=1)
    >>> res = fem_reference.solve_on_nodes(p, nodes, element="P2")
    >>> bool(res.l2_nodal_percent < 1e-3), res.points.shape == nodes.points.shape
    (True, True)
    """
    check_problem(problem)
    one_of(element, TRIANGLE_ELEMENTS, "element")
    options = _options(problem, element, solver, rtol, errors, intorder)
    start = time.perf_counter()
    mesh = tag_mesh(node_mesh(nodes, problem.domain), problem.domain, nodes)
    return _solve_on_mesh(problem, mesh, element, time.perf_counter() - start, *options)


def _options(problem, element, solver, rtol, errors, intorder):
    """The validated (solver, rtol, errors, intorder) of a solve, before any work."""
    one_of(solver, SOLVERS, "solver")
    rtol = _check_rtol(rtol, ELEMENTS[element][2])
    order = _error_intorder(intorder, element)
    if errors is None:
        errors = problem.exact is not None
    elif not isinstance(errors, (bool, np.bool_)):
        raise TypeError(f"errors must be True, False or None (the default), got {errors!r}")
    elif errors and problem.exact is None:
        raise ValueError(f"problem {problem.name!r} has no exact solution, so its errors cannot "
                         "be computed; pass errors=False")
    return solver, rtol, bool(errors), order


def _check_dof_locations(basis, element):
    """Raise unless every cell's DOFs lie where the global DOFs it shares say they do.

    For elements with several DOFs per edge (P3) this fails on a mesh whose cells do
    not list their vertices in increasing order, where neighbouring cells would
    disagree on which edge DOF is which (see the module's notes).
    """
    local = basis.mapping.F(basis.elem.doflocs.T)                         # (2, cells, dofs)
    shared = basis.doflocs[:, basis.element_dofs].transpose(0, 2, 1)     # (2, cells, dofs)
    extent = float(np.ptp(basis.mesh.p, axis=1).max())
    offset = float(np.abs(local - shared).max())
    if not offset <= 1e-9 * extent:
        raise ValueError(f"the mesh's cells disagree on where their shared {element} DOFs lie "
                         f"(by up to {offset:.3g}): its triangles do not list their vertices "
                         "in increasing order, so the element would not be conforming; build "
                         "the mesh with skfem.MeshTri (which sorts them) or sort mesh.t by column")


def _solve_on_mesh(problem, mesh, element, mesh_seconds, solver, rtol, errors, order):
    _, element_type, degree = ELEMENTS[element]
    t1 = time.perf_counter()
    basis = Basis(mesh, element_type())
    if element_type.facet_dofs > 1:
        _check_dof_locations(basis, element)
    t2 = time.perf_counter()
    A, b, x, boundary = _assemble(problem, basis)
    t3 = time.perf_counter()

    use_amg = solver == "amg" or (solver == "auto" and basis.N > AUTO_DIRECT_LIMIT)
    if use_amg:
        _warn_if_loose(rtol, element, degree)
    linear = _AMGConjugateGradient(rtol) if use_amg else None
    x, residual = _solve_checked(A, b, x, boundary, linear, degree)
    t4 = time.perf_counter()

    nodal = x[basis.nodal_dofs[0]]
    points = mesh.p.T
    l2 = h1 = l2_nodal = max_nodal = float("nan")
    if errors:
        quad = ErrorQuadrature(mesh, order)
        # same mesh and rule as quad, hence the same quadrature points in the same order
        field = Basis(mesh, element_type(), intorder=order).interpolate(x)
        l2 = quad.l2_error(np.asarray(field).ravel(), problem)
        h1 = quad.h1_seminorm_error(field.grad.reshape(2, -1).T, problem)
        exact = evaluate_field(problem.exact, *points.T, "exact")
        l2_nodal = sspheat.l2_error_percent(nodal, exact)
        max_nodal = sspheat.max_error(nodal, exact)
    t5 = time.perf_counter()

    timings = {"mesh": mesh_seconds, "basis": t2 - t1, "assembly": t3 - t2, "solve": t4 - t3,
               "errors": t5 - t4}
    return FEMResult(element, points, nodal, l2, h1, l2_nodal, max_nodal, int(basis.N), timings,
                     "amg" if use_amg else "direct", linear.iterations if use_amg else 0,
                     residual, basis, x)
