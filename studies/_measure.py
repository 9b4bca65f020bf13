"""One result shape for every method, one registry of methods, one measuring step.

A study solves a problem on a :class:`sspheat.NodeSet` with any method of :data:`METHODS`
(``solve(name, problem, nodes)``) and gets a :class:`MethodResult`: nodal temperatures, a
field and a gradient evaluator at any points, solver information and timings with the keys
of :data:`TIMING_COLUMNS`. :func:`measure` turns a result into the error columns of
:data:`ERROR_COLUMNS`, computed the same way for every method: Eq. (15) and the largest
error at the nodes, and the continuous L2 and H1-seminorm errors by quadrature on one
triangulation of the nodes (:func:`quadrature_on`), where each method is evaluated with its
own approximant (SSPH: its kernel estimate and derivative estimates; FEM: its basis).

Examples
--------
>>> import sspheat
>>> p = sspheat.problems.disc_exp_xy()
>>> nodes = sspheat.scattered_nodes(p.domain, 0.2, seed=0)
>>> quad = quadrature_on(nodes, p.domain)
>>> rows = {m: measure(p, nodes, solve(m, p, nodes), quad) for m in ("ssph-rsgf", "fem-P2")}
>>> bool(rows["fem-P2"]["l2_continuous"] < rows["ssph-rsgf"]["l2_continuous"] < 0.01)
True
>>> sorted(rows["ssph-rsgf"]) == sorted(rows["fem-P2"]) == sorted(ROW_COLUMNS)
True
"""

import functools
import time
from dataclasses import dataclass

import numpy as np

import fem_reference
import sspheat
from fem_reference import node_mesh
from sspheat._validation import evaluate_field
from sspheat.quadrature import ErrorQuadrature

from ._common import SUPPORT_FACTOR

ERROR_INTORDER = 6
"""Degree of the quadrature rule of the continuous errors, the same for every method: at
least 2 p + 2 for FEM of degree p <= 2 (see :func:`fem_reference.solve_poisson`)."""
ERROR_COLUMNS = ("l2_nodal_percent", "max_error", "l2_continuous", "h1_seminorm")
"""Eq. (15) in percent, max |T_h - T| at the nodes, ||T_h - T||_L2, ||grad(T_h - T)||_L2."""
TIMING_COLUMNS = ("setup_seconds", "solve_seconds", "total_seconds")
"""Setup (SSPH: stencils, weights, assembly; FEM: mesh, basis, assembly), the linear
solve, and their sum: the same keys for every method."""
INFO_COLUMNS = ("dofs", "solver", "iterations", "condition", "grown_nodes")
"""Unknowns, linear solver, its iterations, the condition number estimate of the system
(NaN where the method does not estimate one), nodes whose SSPH support was grown."""
ROW_COLUMNS = ERROR_COLUMNS + TIMING_COLUMNS + INFO_COLUMNS + ("measure_seconds",)
"""The columns :func:`measure` returns."""


@dataclass(frozen=True, eq=False)
class MethodResult:
    """What every method returns for one problem on one node set.

    Attributes
    ----------
    method : str
        Its name in :data:`METHODS`.
    temperature : ndarray, shape (M,)
        The temperatures at the nodes, in the node set's order.
    evaluate : callable
        ``evaluate(xy)`` with xy of shape (K, 2): the method's field there, shape (K,).
    gradient : callable
        ``gradient(xy)``: its (dT/dx, dT/dy) there, shape (K, 2).
    info : dict
        The keys of :data:`INFO_COLUMNS`.
    timings : dict
        The keys of :data:`TIMING_COLUMNS`, in seconds.
    """

    method: str
    temperature: np.ndarray
    evaluate: object
    gradient: object
    info: dict
    timings: dict


def _timings(setup, solve_seconds):
    return dict(setup_seconds=setup, solve_seconds=solve_seconds,
                total_seconds=setup + solve_seconds)


def _solve_ssph(kernel, problem, nodes):
    sol = sspheat.solve_poisson(nodes, problem.source, problem.dirichlet, kernel=kernel,
                                support_factor=SUPPORT_FACTOR)
    t = sol.timings
    field = SSPHField(sol)
    return MethodResult(
        f"ssph-{kernel}", sol.temperature, field, field.gradient,
        dict(dofs=len(nodes), solver=sol.solve_info.solver, iterations=sol.solve_info.iterations,
             condition=sol.solve_info.condition, grown_nodes=int(sol.grown.size)),
        _timings(t["operators"] + t["assembly"], t["solve"]))


class SSPHField:
    """An SSPH solution's kernel estimate Q1 and derivative estimates (Q2, Q3) at any points.

    Points next to the boundary can have too few particles in a support of the nodes'
    size: theirs are grown (``stencil_policy="grow"``; the solve itself refuses grown
    stencils). The operators of the last points asked for are kept, so a value and a
    gradient at the same points cost one operator build.
    """

    def __init__(self, solution):
        self.solution, self._last = solution, None

    def _operators(self, xy):
        xy = np.asarray(xy, float)
        if self._last is None or not np.array_equal(self._last[0], xy):
            ops = self.solution.operators(xy, ("value", "dx", "dy"), stencil_policy="grow")
            self._last = xy.copy(), ops
        return self._last[1]

    def __call__(self, xy):
        return self._operators(xy)["value"] @ self.solution.temperature

    def gradient(self, xy):
        ops = self._operators(xy)
        t = self.solution.temperature
        return np.column_stack([ops["dx"] @ t, ops["dy"] @ t])


class FEMField:
    """A finite element function (a scikit-fem basis and its DOF vector) at any points
    of its mesh: the containing cell, the reference coordinates, then the basis there."""

    def __init__(self, basis, dofs):
        from matplotlib.tri import Triangulation

        self.basis, self.dofs = basis, np.asarray(dofs)
        # matplotlib's trapezoid map finds cells 70 times faster than scikit-fem's
        # element_finder (measured: 0.03 s against 2.3 s for 24,000 points)
        mesh = basis.mesh
        self._finder = Triangulation(mesh.p[0], mesh.p[1], mesh.t.T).get_trifinder()

    def _basis_at(self, xy):
        x = np.ascontiguousarray(np.asarray(xy, float).T)
        cells = self._finder(x[0], x[1])
        if np.any(cells < 0):
            i = int(np.flatnonzero(cells < 0)[0])
            raise ValueError(f"{int((cells < 0).sum())} point(s) lie outside the FEM mesh (the "
                             f"first: ({x[0, i]:.6g}, {x[1, i]:.6g})); a FEM field is defined on "
                             "its mesh only")
        local = self.basis.mapping.invF(x[:, :, np.newaxis], tind=cells)
        coefficients = self.dofs[self.basis.element_dofs[:, cells]]   # (Nbfun, K)
        return [self.basis.elem.gbasis(self.basis.mapping, local, k, tind=cells)[0]
                for k in range(self.basis.Nbfun)], coefficients

    def __call__(self, xy):
        fields, c = self._basis_at(xy)
        return sum(c[k] * np.asarray(f)[:, 0] for k, f in enumerate(fields))

    def gradient(self, xy):
        fields, c = self._basis_at(xy)
        return sum(c[k][:, None] * f.grad[:, :, 0].T for k, f in enumerate(fields))


def _solve_fem(element, problem, nodes):
    res = fem_reference.solve_on_nodes(problem, nodes, element=element, errors=False)
    t = res.timings
    field = FEMField(res.basis, res.solution)
    return MethodResult(
        f"fem-{element}", res.nodal_temperature, field, field.gradient,
        dict(dofs=res.dofs, solver=res.solver, iterations=res.iterations, condition=np.nan,
             grown_nodes=0),
        _timings(t["mesh"] + t["basis"] + t["assembly"], t["solve"]))


METHODS = {
    "ssph-rsgf": functools.partial(_solve_ssph, "rsgf"),
    "ssph-rgf": functools.partial(_solve_ssph, "rgf"),
    "fem-P1": functools.partial(_solve_fem, "P1"),
    "fem-P2": functools.partial(_solve_fem, "P2"),
}
"""Every method a study can run on a node set: name -> ``solve(problem, nodes)``.
SSPH at the paper's d = 2 with nodal Dirichlet rows; FEM on the Delaunay triangulation of
exactly the nodes (:func:`fem_reference.solve_on_nodes`)."""


def solve(method, problem, nodes):
    """``problem`` solved on ``nodes`` by the method named ``method``: a :class:`MethodResult`.

    Raises ValueError for an unknown name, and whatever the method raises when it cannot
    vouch for a result (:class:`sspheat.StencilError`, :class:`sspheat.SolveError`, ...).
    """
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; choose from {', '.join(METHODS)}")
    return METHODS[method](problem, nodes)


def quadrature_on(nodes, domain, intorder=ERROR_INTORDER):
    """The error quadrature on the triangulation of the nodes (:func:`fem_reference.node_mesh`),
    the mesh of the FEM methods on these nodes: every method is measured on it."""
    return ErrorQuadrature(node_mesh(nodes, domain), intorder)


def measure(problem, nodes, result, quadrature):
    """The error, timing and info columns (:data:`ROW_COLUMNS`) of one solved case.

    Parameters
    ----------
    problem : sspheat.problems.Problem
        With an exact solution (and its gradient, else the H1 column is NaN).
    nodes : sspheat.NodeSet
        The nodes ``result.temperature`` belongs to.
    result : MethodResult
    quadrature : fem_reference.ErrorQuadrature
        Usually :func:`quadrature_on` the nodes; the continuous errors are its integrals of
        ``result.evaluate`` and ``result.gradient`` at its points.
    """
    if problem.exact is None:
        raise ValueError(f"problem {problem.name!r} has no exact solution: there is no error "
                         "to measure")
    temperature = np.asarray(result.temperature, float)
    if temperature.shape != (len(nodes),):
        raise ValueError(f"{result.method} gave {temperature.shape} nodal temperatures for "
                         f"{len(nodes)} nodes; give one per node")
    start = time.perf_counter()
    exact = evaluate_field(problem.exact, *nodes.points.T, "exact")
    points = quadrature.points
    row = dict(l2_nodal_percent=sspheat.l2_error_percent(temperature, exact),
               max_error=sspheat.max_error(temperature, exact),
               l2_continuous=quadrature.l2_error(result.evaluate(points), problem),
               h1_seminorm=quadrature.h1_seminorm_error(result.gradient(points), problem))
    row.update({k: result.timings[k] for k in TIMING_COLUMNS})
    row.update({k: result.info[k] for k in INFO_COLUMNS})
    row["measure_seconds"] = time.perf_counter() - start
    return row
