"""Strong-form (collocation) SSPH solution of the Poisson equation Txx + Tyy = p.

Every interior particle gives a PDE row, the SSPH Laplacian estimate equal to
the source there; every boundary particle gives a Dirichlet row, either the
nodal value (``T_i = T_bar_i``, the default) or the SSPH value estimate
(``sum_j K_1j T_j = T_bar_i``).

Examples
--------
>>> import numpy as np, sspheat
>>> nodes = sspheat.uniform_grid(9, 18, a=1.0, b=2.0)
>>> problem = sspheat.problems.example3()
>>> sol = sspheat.solve_poisson(nodes, problem.source, problem.dirichlet)
>>> err = sspheat.l2_error_percent(sol.temperature, problem.exact(*nodes.points.T))
>>> bool(err < 0.01)
True
"""

import time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from ._validation import as_points, evaluate_field, one_of
from .basis import StencilError, ssph_operators
from .nodes import NodeSet
from .solvers import solve_linear

BOUNDARY_ROWS = ("nodal", "ssph")


@dataclass(frozen=True, eq=False)
class Solution:
    """An SSPH solution of a Poisson problem.

    Attributes
    ----------
    nodes : NodeSet
    temperature : ndarray, shape (M,)
        Nodal temperatures.
    matrix : scipy.sparse.csr_matrix
        The linear system that was solved, ``matrix @ temperature[unknowns] = rhs``.
        With nodal Dirichlet rows the boundary values are eliminated: it is the
        interior block of the negated PDE rows. With SSPH boundary rows it is the
        full (M, M) collocation matrix, one row per node.
    unknowns : ndarray of int
        The nodes whose temperatures are the unknowns of ``matrix``.
    laplacian : scipy.sparse.csr_matrix
        SSPH Laplacian at the interior nodes, shape (n_interior, M).
    grown : ndarray of int
        Nodes whose support ``stencil_policy="grow"`` enlarged.
    solve_info : SolveInfo
    timings : dict
        Seconds spent in ``"operators"`` (stencils and weights), ``"assembly"``
        and ``"solve"``; ``"operators"`` splits into ``"search"``, ``"weights"``
        and ``"matrices"`` (see :class:`SSPHOperators`).
    """

    nodes: NodeSet
    temperature: np.ndarray
    matrix: sp.csr_matrix
    rhs: np.ndarray
    unknowns: np.ndarray
    laplacian: sp.csr_matrix
    grown: np.ndarray
    solve_info: object
    timings: dict
    settings: dict = field(repr=False)

    def operators(self, points, derivatives=("value",), stencil_policy=None):
        """SSPH operators of this solution's kind at ``points`` (see :func:`ssph_operators`)."""
        settings = dict(self.settings)
        if stencil_policy is not None:
            settings["stencil_policy"] = stencil_policy
        return ssph_operators(self.nodes, as_points(points, "xy"), derivatives=derivatives,
                              **settings)

    def evaluate(self, xy, stencil_policy=None):
        """The SSPH field, the kernel estimate Q1, at arbitrary points ``xy`` of shape (K, 2).

        Points on or next to the boundary may have too few particles in their
        support (at d = 2 on a grid edge, all of them lie on two lines); they
        raise :class:`StencilError` unless ``stencil_policy="grow"``.
        """
        return self.operators(xy, ("value",), stencil_policy)["value"] @ self.temperature

    def gradient(self, xy, stencil_policy=None):
        """SSPH estimates (Q2, Q3) of (dT/dx, dT/dy) at ``xy``; shape (K, 2)."""
        ops = self.operators(xy, ("dx", "dy"), stencil_policy)
        return np.column_stack([ops["dx"] @ self.temperature, ops["dy"] @ self.temperature])


def _node_operators(nodes, index, derivative, settings):
    """SSPH operator rows at the nodes ``index``; a StencilError names the node."""
    try:
        return ssph_operators(nodes, at_nodes=index, derivatives=(derivative,), **settings)
    except StencilError as error:
        raise error.relabel(int(index[error.index]), "node") from None


def solve_poisson(nodes, source, dirichlet, *, kernel="rsgf", support_factor=2.0, order=2,
                  boundary_rows="nodal", stencil_policy="raise", solver="auto", rtol=1e-10):
    """Solve ``Txx + Tyy = source`` with ``T = dirichlet`` on the boundary nodes by SSPH collocation.

    Parameters
    ----------
    nodes : NodeSet
    source, dirichlet : callable
        ``f(x, y)`` vectorised over arrays; ``source`` is evaluated at the
        interior nodes, ``dirichlet`` at the boundary nodes.
    kernel, support_factor, order, stencil_policy
        See :func:`sspheat.ssph_operators`.
    boundary_rows : {"nodal", "ssph"}
        Dirichlet rows as nodal values or as SSPH value estimates.
    solver : {"auto", "direct", "amg"}
        See :func:`sspheat.solvers.solve_linear`; ``rtol`` is the AMG tolerance.

    Returns
    -------
    Solution
    """
    if not isinstance(nodes, NodeSet):
        raise TypeError(f"nodes must be a sspheat.NodeSet, got {type(nodes).__name__}")
    one_of(boundary_rows, BOUNDARY_ROWS, "boundary_rows")
    interior = nodes.interior
    edge = np.flatnonzero(nodes.boundary)
    p = evaluate_field(source, *nodes.points[interior].T, "source")
    t_bar = evaluate_field(dirichlet, *nodes.points[edge].T, "dirichlet")
    settings = dict(kernel=kernel, support_factor=support_factor, order=order,
                    stencil_policy=stencil_policy)

    start = time.perf_counter()
    laplacian = _node_operators(nodes, interior, "laplacian", settings)
    built = [(interior, laplacian)]
    if boundary_rows == "ssph":
        edge_rows = _node_operators(nodes, edge, "value", settings)
        built.append((edge, edge_rows))
    operators_done = time.perf_counter()

    L = laplacian["laplacian"]
    if boundary_rows == "nodal":
        # the boundary values are known: move them to the right-hand side and solve for
        # the interior; negated, the rows have a positive diagonal (an M-matrix on grids)
        unknowns = interior
        known = np.zeros(len(nodes))
        known[edge] = t_bar
        matrix = L[:, interior]
        matrix.data *= -1.0   # in place: scipy's negation copies slowly
        rhs = L @ known - p
    else:
        unknowns = np.arange(len(nodes))
        order_rows = np.concatenate([interior, edge])
        permutation = np.empty_like(order_rows)
        permutation[order_rows] = np.arange(order_rows.size)
        matrix = sp.vstack([L, edge_rows["value"]], format="csr")[permutation]
        rhs = np.concatenate([p, t_bar])[permutation]
    assembly_done = time.perf_counter()

    solved, info = solve_linear(matrix, rhs, solver=solver, rtol=rtol)
    temperature = np.empty(len(nodes))
    temperature[edge] = t_bar
    temperature[unknowns] = solved
    solve_done = time.perf_counter()

    timings = {"operators": operators_done - start, "assembly": assembly_done - operators_done,
               "solve": solve_done - assembly_done}
    for step in ("search", "weights", "matrices"):
        timings[step] = sum(ops.timings[step] for _, ops in built)
    grown = np.sort(np.concatenate([rows[ops.grown] for rows, ops in built]))
    settings["kernel"] = laplacian.kernel
    return Solution(nodes, temperature, matrix, rhs, unknowns, L, grown, info, timings, settings)
