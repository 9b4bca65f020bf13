"""Strong-form (collocation) SSPH solution of the Poisson equation Txx + Tyy = p.

Every interior particle gives a PDE row, the SSPH Laplacian estimate equal to
the source there; every boundary particle gives a Dirichlet row, either the
nodal value (``T_i = T_bar_i``, the default) or the SSPH value estimate
(``sum_j K_1j T_j = T_bar_i``).

A solve refuses to return numbers it cannot vouch for: it checks up front that
the boundary nodes can carry a Dirichlet problem (:func:`check_dirichlet_problem`),
works in the node set's normalised coordinates (so the units of the points do
not matter), and checks the linear solve's residual and condition number
(:mod:`sspheat.solvers`), raising :class:`sspheat.SolveError` when they are
out of bounds.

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
import warnings
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from ._validation import as_points, evaluate_field, one_of
from .basis import (SSPHSettings, StencilError, _evaluation_points, _operators,
                    _resolve_derivatives, settings_from)
from .nodes import NodeSet
from .solvers import SolveError, check_solver_options, solve_checked

BOUNDARY_ROWS = ("nodal", "ssph")
ENCLOSURE_DIRECTIONS = 8
"""Directions in which the boundary nodes must reach at least as far as the interior ones."""
EXPOSED_TOLERANCE = 1e-9
"""An interior node whose neighbours leave an angular gap of pi (1 - this) or more is exposed."""
EMPTY_REGION_GAP = 2.0 * np.pi / 3.0
"""An interior node whose stencil neighbours leave an angular gap of this (120 degrees) or
more borders an empty region: an unmarked hole, re-entrant edge or missing chunk, whose rim
nodes see their neighbours curve around it, so that the gap stays below pi. Measured with
the 'neighbours' rule at d = 2 (largest gap of any interior node, supports not grown): 72-83
degrees on scattered nodes, uniform and graded, of every domain of sspheat.domains; 99 on
perturbed grids at 45 % jitter (81 at 30 %); 60-70 on mesh vertices of the disc, L-shape and
square. Rim nodes of unmarked circular holes of radius R, spacing h: every one 163-171 at
R / h = 10-20, 124-162 at R / h = 3-6, the median 125 (the least 97) at R / h = 2; nodes
bordering a disc of removed nodes: up to 145-196. At d = 2.5-4 legitimate gaps were 65-81
and rims still reached 124 (d = 4, R / h = 5); at d = 1.6 perturbed grids (45 %) gave 167,
so the check needs d >= :data:`EMPTY_REGION_MIN_SUPPORT`."""
EMPTY_REGION_MIN_SUPPORT = 2.0
"""Smallest support_factor at which :data:`EMPTY_REGION_GAP` is checked: smaller supports
hold so few neighbours that legitimate interior nodes leave gaps as large as a hole's rim."""
MIN_SEPARATION = 0.05
"""Smallest accepted nearest-node distance in units of a node's spacing Delta ('neighbours'
rule). Measured on a 9x18 grid of [0, 1] x [0, 2] with one node added next to another,
Example 3 (0.0066 % without it): Eq. (15) errors of 0.0076, 0.011 and 0.015 % at 0.34, 0.12
and 0.07 Delta, and 0.08, 0.8 and 813 % at 1e-2, 1e-3 and 1e-6 Delta, where the condition
number stayed below the solver's limit: the error grows like Delta / separation."""
MIN_OWN_WEIGHT = 0.45
"""Smallest own-node weight of an SSPH boundary (value) row without a warning. Measured on
uniform 17x33 and 33x65 grids of [0, 1] x [0, 2] with SSPH boundary rows, exp_xy, spacing rule
'neighbours': 0.53-0.73 for rsgf, rgf, gaussian and wendland_c2, whose errors fell fourfold
per refinement, and 0.33 for the constant kernel, whose error grew from 2.0 to 3.8 %; with the
'nearest' rule the constant kernel's rows give 0.47 and converge (0.18, 0.054, 0.0053 %)."""
MAXITER = 200
"""Largest number of AMG-preconditioned BiCGStab iterations of a solve."""


@dataclass(frozen=True, eq=False)
class Solution:
    """An SSPH solution of a Poisson problem.

    Attributes
    ----------
    nodes : NodeSet
    temperature : ndarray, shape (M,)
        Nodal temperatures.
    matrix : scipy.sparse.csr_matrix
        The linear system that was solved, ``matrix @ temperature[unknowns] = rhs``,
        in the node set's normalised coordinates (derivatives times
        ``nodes.scale ** 2``). With nodal Dirichlet rows the boundary values are
        eliminated: it is the interior block of the negated PDE rows. With SSPH
        boundary rows it is the full (M, M) collocation matrix, one row per node.
    rhs : ndarray
    unknowns : ndarray of int
        The nodes whose temperatures are the unknowns of ``matrix``.
    grown : ndarray of int
        Nodes whose support ``stencil_policy="grow"`` enlarged.
    solve_info : sspheat.solvers.SolveInfo
        The solver, its residual and the condition number of ``matrix``.
    timings : dict
        Seconds spent in ``"operators"`` (stencils and weights), ``"assembly"``
        and ``"solve"``; ``"operators"`` splits into ``"search"``, ``"weights"``
        and ``"matrices"`` (see :class:`SSPHOperators`).
    settings : SSPHSettings
    """

    nodes: NodeSet
    temperature: np.ndarray
    matrix: sp.csr_matrix
    rhs: np.ndarray
    unknowns: np.ndarray
    grown: np.ndarray
    solve_info: object
    timings: dict
    settings: SSPHSettings = field(repr=False)
    normalised_laplacian: sp.csr_matrix = field(repr=False)

    @property
    def laplacian(self):
        """SSPH Laplacian at the interior nodes in the points' units, shape (n_interior, M)."""
        return self.normalised_laplacian * (1.0 / self.nodes.scale / self.nodes.scale)

    def operators(self, points, derivatives=("value",), stencil_policy=None):
        """SSPH operators of this solution's kind at ``points`` (see :func:`ssph_operators`)."""
        settings = self.settings
        if stencil_policy is not None:
            settings = settings.replace(stencil_policy=stencil_policy)
        points = as_points(points, "xy")
        unit = self.nodes.to_unit(points)
        outside = np.flatnonzero(np.any((unit < -1e-9) | (unit > self.nodes.search.points.max(axis=0)
                                                          + 1e-9), axis=1))
        if outside.size:
            i = int(outside[0])
            raise ValueError(f"point {i} at ({points[i, 0]:.6g}, {points[i, 1]:.6g}) lies outside "
                             f"the node set's bounding box ({outside.size} point(s) in all): "
                             "SSPH would extrapolate there")
        points, spacing = _evaluation_points(self.nodes, points, None)
        return _operators(self.nodes, points, spacing,
                          _resolve_derivatives(derivatives, settings.order), settings, "points")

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
    """SSPH operator rows at the nodes ``index``, in normalised coordinates; a
    StencilError names the node."""
    try:
        return _operators(nodes, nodes.points[index], nodes.spacing[index],
                          _resolve_derivatives((derivative,), settings.order), settings,
                          units="normalised")
    except StencilError as error:
        raise error.relabel(int(index[error.index]), "node") from None


def check_dirichlet_problem(nodes):
    """Raise unless the boundary nodes can carry a Dirichlet problem for the interior ones.

    There must be interior nodes, at least three boundary nodes, and in each of
    :data:`ENCLOSURE_DIRECTIONS` directions the boundary nodes must reach at
    least as far as the interior ones: a necessary condition for the boundary
    to surround the domain (a node set with no boundary, or a boundary along
    one side only, gives an ill-posed problem).
    """
    interior, edge = nodes.interior, np.flatnonzero(nodes.boundary)
    if interior.size == 0:
        raise ValueError("every node is a boundary node: there is nothing to solve for")
    if edge.size < 3:
        raise ValueError(f"the node set has {edge.size} boundary node(s): a Dirichlet problem "
                         "needs boundary nodes all around the domain; mark them with "
                         "NodeSet(points, boundary)")
    angles = np.pi * np.arange(ENCLOSURE_DIRECTIONS) / (ENCLOSURE_DIRECTIONS / 2)
    directions = np.column_stack([np.cos(angles), np.sin(angles)])
    unit = nodes.search.points
    reach = (unit[edge] @ directions.T).max(axis=0)
    beyond = unit[interior] @ directions.T - reach > 1e-9
    if beyond.any():
        i, k = (int(v) for v in np.argwhere(beyond)[0])
        node = int(interior[i])
        raise ValueError(f"interior node {node} at ({nodes.points[node, 0]:.6g}, "
                         f"{nodes.points[node, 1]:.6g}) lies beyond every boundary node in the "
                         f"direction ({directions[k, 0]:.3g}, {directions[k, 1]:.3g}), as do "
                         f"{int(beyond[:, k].sum())} interior node(s) in all: the boundary nodes "
                         "must surround the interior ones for a Dirichlet problem; mark the "
                         "nodes on the domain's boundary")


def _diagnosis(nodes, laplacian, interior, grown):
    """Which nodes a singular collocation system most likely comes from, in words."""
    # a Laplacian row whose own node has a non-negative weight barely constrains that node:
    # the usual culprit of a singular collocation matrix
    own = np.asarray(laplacian[np.arange(interior.size), interior]).ravel()
    parts = []
    for what, index in (("have a non-negative own weight in their Laplacian row",
                         interior[own >= 0]), ("had their supports grown", grown)):
        if index.size:
            i = int(index[0])
            parts.append(f"{index.size} node(s) {what} (first: node {i} at "
                         f"({nodes.points[i, 0]:.6g}, {nodes.points[i, 1]:.6g}))")
    if nodes.spacing_rule == "nearest":
        parts.append("the paper's 'nearest' spacing rule is fragile on irregular nodes: try "
                     "NodeSet(..., spacing_rule='neighbours')")
    return ("Suspect: " + "; ".join(parts) + ".") if parts else ""


def _check_enclosed(nodes, interior, laplacian, grown_rows, settings):
    """Raise if an interior node lies on the edge of the node cloud or borders an empty region.

    From the largest angular gap between the stencil neighbours of each interior node:

    - pi or more (all neighbours in one closed half-plane): the node is on the
      edge of the node cloud, so a part of the boundary is not marked;
    - :data:`EMPTY_REGION_GAP` or more (with support_factor at least
      :data:`EMPTY_REGION_MIN_SUPPORT`): the node borders a region without
      nodes, such as a hole whose edge nodes are not marked as boundary nodes.

    Either way the Dirichlet problem is not the one meant (an unmarked hole
    gave a 1.4 % error instead of 0.0025 %, silently). Grown supports are left
    out, and so are node sets with the paper's 'nearest' spacing rule: there a
    particle close to another gets a tiny support, which can be one-sided well
    inside the domain (gaps of up to 210 degrees were measured on perturbed
    grids); the solve's own checks judge those. The gaps come from the stencils
    already built: the check costs one pass over the Laplacian's entries.
    """
    if nodes.spacing_rule == "nearest":
        return
    from ._compiled import largest_angular_gaps   # compiled on first use, then cached on disk

    gaps = largest_angular_gaps(laplacian.indptr, laplacian.indices, nodes.search.points,
                                nodes.search.points[interior])
    gaps[grown_rows] = 0.0
    exposed = np.flatnonzero(gaps >= np.pi * (1.0 - EXPOSED_TOLERANCE))
    if exposed.size:
        i = int(interior[exposed[0]])
        raise ValueError(f"interior node {i} at ({nodes.points[i, 0]:.6g}, "
                         f"{nodes.points[i, 1]:.6g}) has all its stencil neighbours on one side: "
                         f"it lies on the edge of the node set, as do {exposed.size} interior "
                         "node(s) in all, so part of the boundary is not marked and the "
                         "Dirichlet problem is ill-posed; mark the nodes on the domain's boundary")
    if settings.support_factor < EMPTY_REGION_MIN_SUPPORT:
        return
    bordering = np.flatnonzero(gaps >= EMPTY_REGION_GAP)
    if bordering.size:
        nodes_named = interior[bordering]
        i, gap = int(nodes_named[0]), float(np.degrees(gaps[bordering[0]]))
        listed = ", ".join(str(int(k)) for k in nodes_named[:10])
        raise ValueError(f"{bordering.size} interior node(s) border a region without nodes "
                         f"(nodes {listed}{', ...' if bordering.size > 10 else ''}; node {i} "
                         f"at ({nodes.points[i, 0]:.6g}, {nodes.points[i, 1]:.6g}) sees no "
                         f"neighbour over {gap:.0f} degrees, against at most about 100 inside "
                         "a domain): an unmarked hole, re-entrant edge or missing part of the "
                         "domain, so the Dirichlet problem is not the one meant; mark the nodes "
                         "on the edge of that region as boundary nodes (NodeSet(points, "
                         "boundary)) and give them boundary values, or fill it with nodes")


def _warn_if_weak(nodes, edge, value_rows):
    """Warn where an SSPH boundary row gives its own node little weight (see MIN_OWN_WEIGHT)."""
    own = np.asarray(value_rows[np.arange(edge.size), edge]).ravel()
    weak = np.flatnonzero(own < MIN_OWN_WEIGHT)
    if weak.size:
        i = int(edge[weak[0]])
        warnings.warn(f"{weak.size} SSPH boundary row(s) give their own node a weight below "
                      f"{MIN_OWN_WEIGHT:g} (node {i} at ({nodes.points[i, 0]:.6g}, "
                      f"{nodes.points[i, 1]:.6g}): {own[weak[0]]:.3g}); such rows barely tie the "
                      "boundary values down and the solution may not converge: use "
                      "boundary_rows='nodal' or a peaked kernel", UserWarning, stacklevel=3)


def _check_separation(nodes):
    """Raise if two nodes are much closer than their spacing (with the 'neighbours' rule)."""
    if nodes.spacing_rule == "nearest":
        return   # there Delta is the nearest distance itself: close pairs get tiny supports
    ratio = nodes.nearest_distance / nodes.spacing
    close = np.flatnonzero(ratio < MIN_SEPARATION)
    if close.size:
        i = int(close[np.argmin(ratio[close])])
        j = int(nodes.search.nearest_other()[1][i])
        raise ValueError(f"nodes {min(i, j)} and {max(i, j)} at ({nodes.points[i, 0]:.6g}, "
                         f"{nodes.points[i, 1]:.6g}) are {ratio[i]:.2g} of the local spacing apart "
                         f"(below {MIN_SEPARATION:g}; {close.size} node(s) in all): collocation at "
                         "nearly coincident nodes amplifies the error by about spacing / "
                         "separation; remove one of them or move them apart")


def solve_poisson(nodes, source, dirichlet, *, boundary_rows="nodal", solver="auto", rtol=1e-10,
                  **settings):
    """Solve ``Txx + Tyy = source`` with ``T = dirichlet`` on the boundary nodes by SSPH collocation.

    Parameters
    ----------
    nodes : NodeSet
    source, dirichlet : callable
        ``f(x, y)`` vectorised over arrays; ``source`` is evaluated at the
        interior nodes, ``dirichlet`` at the boundary nodes.
    boundary_rows : {"nodal", "ssph"}
        Dirichlet rows as nodal values or as SSPH value estimates.
    solver : {"auto", "direct", "amg"}
        See :func:`sspheat.solvers.solve_linear`; ``rtol`` is the AMG tolerance.
    **settings
        The fields of :class:`SSPHSettings` (kernel, support_factor, order,
        stencil_policy, min_rcond, engine); see :func:`sspheat.ssph_operators`.

    Returns
    -------
    Solution

    Raises
    ------
    ValueError
        On bad input, or a node set whose boundary cannot carry a Dirichlet
        problem (see :func:`check_dirichlet_problem`).
    StencilError
        If a node has no sound SSPH stencil.
    sspheat.solvers.SolveError
        If the linear solve cannot be vouched for: non-finite values, a
        residual or a condition number above the limits of :mod:`sspheat.solvers`.
    """
    if not isinstance(nodes, NodeSet):
        raise TypeError(f"nodes must be a sspheat.NodeSet, got {type(nodes).__name__}")
    settings = settings_from(settings)
    one_of(boundary_rows, BOUNDARY_ROWS, "boundary_rows")
    solver, rtol, maxiter = check_solver_options(solver, rtol, MAXITER)
    check_dirichlet_problem(nodes)
    _check_separation(nodes)
    interior = nodes.interior
    edge = np.flatnonzero(nodes.boundary)
    # the PDE rows are in normalised coordinates, where the Laplacian is scale^2 times larger
    p = evaluate_field(source, *nodes.points[interior].T, "source")
    with np.errstate(over="ignore"):
        p = p * nodes.scale * nodes.scale
    if not np.all(np.isfinite(p)):
        raise ValueError(f"the source times the node set's squared extent ({nodes.scale:.3g}^2) "
                         "overflows: rescale the problem")
    t_bar = evaluate_field(dirichlet, *nodes.points[edge].T, "dirichlet")
    start = time.perf_counter()
    laplacian = _node_operators(nodes, interior, "laplacian", settings)
    built = [(interior, laplacian)]
    if boundary_rows == "ssph":
        edge_rows = _node_operators(nodes, edge, "value", settings)
        built.append((edge, edge_rows))
    operators_done = time.perf_counter()

    L = laplacian["laplacian"]
    _check_enclosed(nodes, interior, L, laplacian.grown, settings)
    if boundary_rows == "ssph":
        _warn_if_weak(nodes, edge, edge_rows["value"])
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

    grown = np.sort(np.concatenate([rows[ops.grown] for rows, ops in built]))
    try:
        solved, info = solve_checked(matrix, rhs, solver, rtol, maxiter)
    except SolveError as error:
        raise SolveError(f"{error}. {_diagnosis(nodes, L, interior, grown)}",
                         error.info) from None
    temperature = np.empty(len(nodes))
    temperature[edge] = t_bar
    temperature[unknowns] = solved
    solve_done = time.perf_counter()

    timings = {"operators": operators_done - start, "assembly": assembly_done - operators_done,
               "solve": solve_done - assembly_done}
    for step in ("search", "weights", "matrices"):
        timings[step] = sum(ops.timings[step] for _, ops in built)
    return Solution(nodes, temperature, matrix, rhs, unknowns, grown, info, timings, settings, L)
