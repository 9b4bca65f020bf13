"""Strong-form (collocation) SSPH solution of the Poisson equation Txx + Tyy = p.

Every interior particle gives a PDE row, the SSPH Laplacian estimate equal to
the source there; every Dirichlet boundary particle gives a Dirichlet row, either
the nodal value (``T_i = T_bar_i``, the default) or the SSPH value estimate
(``sum_j K_1j T_j = T_bar_i``); every Neumann or Robin particle gives a row
``n . grad T + alpha T = g`` (:mod:`sspheat.equations.boundary_rows`).

A solve refuses to return numbers it cannot vouch for: it checks up front that
the boundary nodes can carry a Dirichlet problem (:func:`check_dirichlet_problem`),
works in the node set's normalised coordinates (so the units of the points do
not matter), and checks the linear solve's residual and condition number
(:mod:`sspheat.equations.solvers`), raising :class:`sspheat.SolveError` when they are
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
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from .._validation import as_points, one_of, warn_caller
from ..approximation.basis import (SSPHSettings, _evaluation_points, _operators,
                    _resolve_derivatives, settings_from)
from . import _csr
from .boundary_rows import (FLUX_ROWS, boundary_parts, constrained_gradient, flux_matrix,
                            ghost_particles, node_rows, normal_derivative)
from .forcing import forcing_values
from ..geometry._bounds import bounding_box
from ..geometry.nodes import MIN_SEPARATION, NodeSet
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
MIN_OWN_WEIGHT = 0.45
"""Smallest own-node weight of an SSPH boundary (value) row without a warning. Measured on
uniform 17x33 and 33x65 grids of [0, 1] x [0, 2] with SSPH boundary rows, exp_xy, spacing rule
'neighbours': 0.53-0.73 for rsgf, rgf, gaussian and wendland_c2, whose errors fell fourfold
per refinement, and 0.33 for the constant kernel, whose error grew from 2.0 to 3.8 %; with the
'nearest' rule the constant kernel's rows give 0.47 and converge (0.18, 0.054, 0.0053 %)."""
MIN_ALPHA_L = 1e-3
"""Smallest mean ``alpha L`` (the Robin coefficients over the boundary nodes times the node
set's extent L) of a problem without a Dirichlet part that is solved. There only the Robin
terms fix the temperature level, and collocation's error in the heat balance shifts the
level by about 1 / (alpha L) times the discretisation error. Measured (Eq. (15) error, %, of
T = e^(xy), scattered nodes of spacing 0.05 / 0.025, every edge Robin): the unit square at
alpha L = 1, 0.1, 0.01, 0.001, 1e-4: 0.144 / 0.035, 1.38 / 0.34, 13.8 / 3.4, 138 / 34,
1380 / 338; the unit disc (L = 2) at alpha L = 2 ... 2e-4: 0.116 / 0.030, 1.35 / 0.35,
13.7 / 3.6, 137 / 36, 1370 / 356 (FEM P1 on the same nodes: 0.048 % at 1e-3). Below this
the level cannot be vouched for: the solve refuses."""
WARN_ALPHA_L = 1.0
"""Mean ``alpha L`` below which a problem without a Dirichlet part warns. At alpha L = 1 the
error is already about 3 times FEM P1's on the same nodes (0.144 % against 0.048 % above),
and it grows like 1 / (alpha L): a re-run of the hostile probe measured 10 to 20 times FEM
P1's at alpha L = 0.15-0.3, and 18 times with three Neumann edges and a Robin one (mean
alpha L 0.25) on the unit square (see :data:`MIN_ALPHA_L`)."""
MAX_ALPHA_L = 1e10
"""Largest ``alpha L`` of a Robin condition that is solved: at larger values the condition
number (about 0.1 alpha L on the unit square, spacing 0.05, every edge Robin, with an
unchanged error of 0.0118 % from alpha L = 1e3 to 1e12) approaches :data:`MAX_CONDITION
<sspheat.equations.solvers.MAX_CONDITION>`, and 1e300 overflowed to NaN residuals. Such a
condition is a Dirichlet one, T = g / alpha."""
MAXITER = 200
"""Largest number of AMG-preconditioned BiCGStab iterations of a solve."""
DEFAULT_RTOL = 1e-10
"""AMG tolerance of a solve up to order 3 (whose errors fall as h^2)."""
HIGH_ORDER_RTOL = 1e-12
"""AMG tolerance of a solve at order 4 and above. Measured at order 4 on T = e^(xy) sin y
(Eq. (15) %, against SuperLU's): 129x257 grid, 1.47e-8 direct, AMG to 1e-10 3.39e-8, 1e-11
1.457e-8, 1e-12 1.462e-8 (12, 13, 14 iterations); scattered nodes of spacing 0.00625 (51,329
nodes), 2.75e-8 direct, 1.30e-7, 2.95e-8, 2.69e-8 (14, 17, 18 iterations). Not measured
at orders 5 and 6."""


def default_rtol(order):
    """The AMG tolerance of ``solve_poisson`` at Taylor ``order`` when none is given.

    >>> default_rtol(2), default_rtol(4)
    (1e-10, 1e-12)
    """
    return DEFAULT_RTOL if order <= 3 else HIGH_ORDER_RTOL


@dataclass(frozen=True, eq=False)
class Solution:
    """An SSPH solution of a Poisson problem.

    Attributes
    ----------
    nodes : NodeSet
    temperature : ndarray, shape (M,)
        Nodal temperatures.
    matrix : scipy.sparse.csr_matrix
        The linear system that was solved,
        ``matrix @ [temperature[unknowns], ghost_temperature] = rhs``, in the
        node set's normalised coordinates (k-th derivatives times
        ``nodes.scale ** k``). With nodal Dirichlet rows the Dirichlet values
        are eliminated and the PDE rows negated: for a Dirichlet problem it is
        the interior block of the negated PDE rows. With SSPH boundary rows
        every node is an unknown. Rows are sorted by their node (a node with a
        ghost has its PDE row, then its boundary row).
    rhs : ndarray
    unknowns : ndarray of int
        The nodes whose temperatures are the unknowns of ``matrix``: the
        interior, Neumann and Robin nodes (and the Dirichlet ones with SSPH
        boundary rows).
    grown : ndarray of int
        Nodes whose support ``stencil_policy="grow"`` enlarged.
    solve_info : sspheat.equations.solvers.SolveInfo
        The solver, its residual and the condition number of ``matrix``.
    timings : dict
        Seconds spent in ``"operators"`` (stencils and weights), ``"assembly"``
        and ``"solve"``; ``"operators"`` splits into ``"search"``, ``"weights"``
        and ``"matrices"`` (see :class:`SSPHOperators`).
    settings : SSPHSettings
    normalised_laplacian : scipy.sparse.csr_matrix
        The PDE rows of the interior nodes in normalised coordinates; with
        ghost nodes, their columns follow the M nodes'.
    ghosts, ghost_temperature : ndarray, shapes (K, 2) and (K,)
        The ghost nodes of ``flux_rows="ghost"`` and their values (K = 0 otherwise).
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
    ghosts: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)), repr=False)
    ghost_temperature: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)

    @property
    def laplacian(self):
        """SSPH Laplacian at the interior nodes in the points' units, shape (n_interior, M + K)."""
        return self.normalised_laplacian * (1.0 / self.nodes.scale / self.nodes.scale)

    def operators(self, points, derivatives=("value",), stencil_policy=None):
        """SSPH operators of this solution's kind at ``points`` (see :func:`ssph_operators`)."""
        settings = self.settings
        if stencil_policy is not None:
            settings = settings.replace(stencil_policy=stencil_policy)
        points = as_points(points, "xy")
        self._refuse_outside(points, self.nodes.to_unit(points))
        points, spacing = _evaluation_points(self.nodes, points, None)
        return _operators(self.nodes, points, spacing,
                          _resolve_derivatives(derivatives, settings.order), settings, "points")

    def _refuse_outside(self, points, unit):
        """Raise if a point lies outside the node set's domain by more than half the spacing
        of its nearest node, or, without a domain, outside the nodes' bounding box or farther
        from its nearest node than that node's :data:`~sspheat.geometry.nodes.NEIGHBOUR_RANK`-th
        nearest other node.

        With a domain, its rule alone decides: a point on a circle, where no node need
        sit, lies outside the nodes' bounding box but in the domain.

        Half a spacing admits the quadrature points of a mesh on the nodes, whose chords
        cut into a hole or outside a circle by about spacing^2 / (8 radius). Inside the
        node cloud a point is within about one spacing of a node (at most 1.6 times the
        nearest-neighbour distance at the centre of a 1:3 grid cell, 3.2 times it to the
        8th neighbour); farther out it lies outside the region the nodes fill.
        """
        from scipy.spatial import cKDTree

        from ..geometry.nodes import NEIGHBOUR_RANK

        tree = cKDTree(self.nodes.search.points)
        distance, nearest = tree.query(unit)
        if self.nodes.domain is not None:
            margin = 0.5 * self.nodes.spacing[nearest]
            outside = np.flatnonzero(~self.nodes.domain.covers(points, margin))
            if outside.size:
                i = int(outside[0])
                raise ValueError(f"point {i} at ({points[i, 0]:.6g}, {points[i, 1]:.6g}) lies "
                                 f"outside the node set's domain by more than half a spacing "
                                 f"({margin[i]:.3g}; {outside.size} point(s) in all): SSPH "
                                 "would extrapolate there; evaluate inside the domain")
            return
        outside = np.flatnonzero(np.any((unit < -1e-9)
                                        | (unit > bounding_box(self.nodes.search.points)[1]
                                           + 1e-9),
                                        axis=1))
        if outside.size:
            i = int(outside[0])
            raise ValueError(f"point {i} at ({points[i, 0]:.6g}, {points[i, 1]:.6g}) lies outside "
                             f"the node set's bounding box ({outside.size} point(s) in all): "
                             "SSPH would extrapolate there")
        rank = min(NEIGHBOUR_RANK, len(self.nodes) - 1)
        reach = tree.query(self.nodes.search.points[nearest], k=rank + 1)[0][:, rank]
        far = np.flatnonzero(distance > reach)
        if far.size:
            i = int(far[0])
            raise ValueError(f"point {i} at ({points[i, 0]:.6g}, {points[i, 1]:.6g}) is "
                             f"{distance[i] * self.nodes.scale:.3g} from its nearest node, "
                             f"farther than that node's {rank}th neighbour "
                             f"({reach[i] * self.nodes.scale:.3g}; {far.size} point(s) in all): "
                             "it lies outside the region the nodes fill, where SSPH would "
                             "extrapolate; evaluate inside the domain")

    def evaluate(self, xy, stencil_policy=None):
        """The SSPH field, the kernel estimate Q1, at arbitrary points ``xy`` of shape (K, 2).

        Points on or next to the boundary may have too few particles in their
        support (at d = 2 on a grid edge, all of them lie on two lines); they
        raise :class:`StencilError` unless ``stencil_policy="grow"``. Where the
        node set has a ``domain`` (:func:`sspheat.scattered_nodes`, the grids),
        points outside it by more than half the spacing of their nearest node
        raise ValueError (SSPH would extrapolate there); points on its boundary
        or within that of it are evaluated. Without one (the node sets of
        :func:`sspheat.mesh_nodes`, or a NodeSet built without ``domain``), the
        nearest-node rule decides: points outside the nodes' bounding box, or
        farther from their nearest node than that node's 8th neighbour (outside
        a disc, in a corner of its bounding box), raise ValueError; points just
        outside the region the nodes fill, closer to a node than that, are
        evaluated, such as (0.1, 0.1) in the notch of skfem's
        ``MeshTri.init_lshaped().refined(3)``. Give a mesh's node set its
        domain to have them refused:
        ``nodes.replace(domain=sspheat.domains.from_mesh(mesh))``.
        """
        return self.operators(xy, ("value",), stencil_policy)["value"] @ self.temperature

    def gradient(self, xy, stencil_policy=None):
        """SSPH estimates (Q2, Q3) of (dT/dx, dT/dy) at ``xy``; shape (K, 2)."""
        ops = self.operators(xy, ("dx", "dy"), stencil_policy)
        return np.column_stack([ops["dx"] @ self.temperature, ops["dy"] @ self.temperature])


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
    # one direction at a time: an (N, 8) array of projections took 64 MB at 10^6 nodes; no
    # boundary node lies beyond its own reach, so every node found is an interior one
    beyond = np.zeros(len(unit), dtype=bool)
    for direction, farthest in zip(directions, reach):
        beyond |= unit @ direction - farthest > 1e-9
    if beyond.any():
        node = int(np.flatnonzero(beyond)[0])
        k = int(np.argmax(unit[node] @ directions.T - reach > 1e-9))
        count = int(np.count_nonzero(unit[interior] @ directions[k] - reach[k] > 1e-9))
        raise ValueError(f"interior node {node} at ({nodes.points[node, 0]:.6g}, "
                         f"{nodes.points[node, 1]:.6g}) lies beyond every boundary node in the "
                         f"direction ({directions[k, 0]:.3g}, {directions[k, 1]:.3g}), as do "
                         f"{count} interior node(s) in all: the boundary nodes "
                         "must surround the interior ones for a Dirichlet problem; mark the "
                         "nodes on the domain's boundary")


def _diagnosis(nodes, laplacian, interior, grown, parts, flux_rows):
    """The causes of a singular collocation system that apply to this problem, in words."""
    # a Laplacian row whose own node has a non-negative weight barely constrains that node:
    # the usual culprit of a singular collocation matrix
    own = np.asarray(laplacian[np.arange(interior.size), interior]).ravel()
    parts_named = []
    for what, index in (("have a non-negative own weight in their Laplacian row",
                         interior[own >= 0]), ("had their supports grown", grown),
                        (f"carry Neumann or Robin rows (flux_rows={flux_rows!r})", parts.flux)):
        if index.size:
            i = int(index[0])
            parts_named.append(f"{index.size} node(s) {what} (first: node {i} at "
                               f"({nodes.points[i, 0]:.6g}, {nodes.points[i, 1]:.6g}))")
    if parts.flux.size and not parts.dirichlet.size:
        parts_named.append("no Dirichlet part: only Robin terms with a mean alpha L of "
                           f"{float(_alpha_extent(nodes, parts.alpha).mean()):.3g} fix the "
                           "temperature level")
    irregular = np.ptp(nodes.spacing) > 1e-6 * np.max(nodes.spacing)
    if nodes.spacing_rule == "nearest" and irregular:
        parts_named.append("the paper's 'nearest' spacing rule is fragile on irregular nodes: "
                           "try NodeSet(..., spacing_rule='neighbours')")
    return ("Suspect: " + "; ".join(parts_named) + ".") if parts_named else ""


def _check_enclosed(nodes, interior, laplacian, settings):
    """Raise if an interior node lies on the edge of the node cloud or borders an empty region.

    From the largest angular gap between the stencil neighbours of each interior node:

    - pi or more (all neighbours in one closed half-plane): the node is on the
      edge of the node cloud, so a part of the boundary is not marked;
    - :data:`EMPTY_REGION_GAP` or more (with support_factor at least
      :data:`EMPTY_REGION_MIN_SUPPORT`): the node borders a region without
      nodes, such as a hole whose edge nodes are not marked as boundary nodes.

    Either way the Dirichlet problem is not the one meant (an unmarked hole
    gave a 1.4 % error instead of 0.0025 %, silently). Grown supports are
    checked too: growing a support only adds neighbours, so it can only shrink
    the gap (left out, a grid with an unmarked edge was solved at order 4, whose
    default grows the supports next to a grid's edges). Node sets with the
    paper's 'nearest' spacing rule are left out: there a particle close to
    another gets a tiny support, which can be one-sided well inside the domain
    (gaps of up to 210 degrees were measured on perturbed grids); the solve's
    own checks judge those. The gaps come from the stencils already built: the
    check costs one pass over the Laplacian's entries.
    """
    if nodes.spacing_rule == "nearest":
        return
    from .._compiled import largest_angular_gaps   # compiled on first use, then cached on disk

    gaps = largest_angular_gaps(laplacian.indptr, laplacian.indices, nodes.search.points,
                                nodes.search.points[interior])
    exposed = np.flatnonzero(gaps >= np.pi * (1.0 - EXPOSED_TOLERANCE))
    if exposed.size:
        i = int(interior[exposed[0]])
        raise ValueError(f"interior node {i} at ({nodes.points[i, 0]:.6g}, "
                         f"{nodes.points[i, 1]:.6g}) has all its stencil neighbours on one side: "
                         f"it lies on the edge of the node set, as do {exposed.size} interior "
                         "node(s) in all, so part of the boundary is not marked and the "
                         "Dirichlet problem is ill-posed; mark the nodes on the domain's boundary "
                         "(or, if it is marked, the spacing may jump there by more than the "
                         "supports can bridge: grade it more gently)")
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
                         "boundary)) and give them boundary values, or fill it with nodes (a "
                         "spacing that jumps sharply there leaves such regions too: grade it "
                         "more gently)")


def _warn_if_weak(nodes, edge, value_rows):
    """Warn where an SSPH boundary row gives its own node little weight (see MIN_OWN_WEIGHT)."""
    own = np.asarray(value_rows[np.arange(edge.size), edge]).ravel()
    weak = np.flatnonzero(own < MIN_OWN_WEIGHT)
    if weak.size:
        i = int(edge[weak[0]])
        warn_caller(f"{weak.size} SSPH boundary row(s) give their own node a weight below "
                    f"{MIN_OWN_WEIGHT:g} (node {i} at ({nodes.points[i, 0]:.6g}, "
                    f"{nodes.points[i, 1]:.6g}): {own[weak[0]]:.3g}); such rows barely tie the "
                    "boundary values down and the solution may not converge: use "
                    "boundary_rows='nodal' or a peaked kernel")


def _alpha_extent(nodes, alpha):
    """``alpha L`` with L the node set's extent (the larger side of its bounding box)."""
    low, high = bounding_box(nodes.search.points)
    extent = float(np.max(high - low))
    with np.errstate(over="ignore"):
        return alpha * nodes.scale * extent


def _check_robin_coupling(nodes, parts):
    """Refuse Robin coefficients too large to solve, and warn or refuse where only weak
    Robin terms fix the temperature level (see :data:`MIN_ALPHA_L`, :data:`MAX_ALPHA_L`)."""
    if parts.flux.size == 0:
        return
    coupling = _alpha_extent(nodes, parts.alpha)
    strong = np.flatnonzero(~(coupling <= MAX_ALPHA_L))
    if strong.size:
        i = int(parts.flux[strong[0]])
        raise ValueError(f"the Robin condition of tag {str(nodes.tags[i])!r} has alpha L = "
                         f"{coupling[strong[0]]:.3g} (alpha times the node set's extent), above "
                         f"{MAX_ALPHA_L:g}: the collocation matrix would be near singular or "
                         "overflow; such a condition fixes the temperature, so give that tag "
                         "Dirichlet(g / alpha) instead")
    if parts.dirichlet.size:
        return
    mean = float(coupling.mean())
    effect = (f"with no Dirichlet part, only the Robin terms fix the temperature level, and "
              f"their mean alpha L (alpha times the node set's extent) is {mean:.3g}; the "
              "collocation error in the heat balance then shifts the level by about "
              f"1 / (alpha L) = {1.0 / mean:.3g} times the discretisation error (on the unit "
              "square at spacing 0.05: 1.4 % at alpha L = 0.1, 138 % at 1e-3)")
    if not mean >= MIN_ALPHA_L:
        raise ValueError(f"{effect}: below {MIN_ALPHA_L:g} the result cannot be vouched for; "
                         "give part of the boundary a Dirichlet condition, or solve the "
                         "problem with the finite element reference")
    if mean < WARN_ALPHA_L:
        warn_caller(f"{effect}: expect errors about {1.0 / mean:.3g} times those of a "
                    f"well-coupled problem (warned below alpha L = {WARN_ALPHA_L:g}); refine "
                    "the nodes or fix the temperature on part of the boundary")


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


def solve_poisson(nodes, source, boundary=None, *, boundary_rows="nodal",
                  flux_rows="constrained", forcing="nodal", solver="auto", rtol=None,
                  dirichlet=None, **settings):
    """Solve ``Txx + Tyy = source`` with boundary conditions by SSPH collocation.

    Parameters
    ----------
    nodes : NodeSet
    source : callable
        ``p(x, y)``, vectorised over arrays; evaluated at the interior nodes
        and the Neumann and Robin nodes (where constrained or ghost rows take it), or
        averaged around them (``forcing``).
    boundary : callable or mapping
        A callable ``T_bar(x, y)`` prescribes the temperature on every
        boundary node (the paper's problems); a mapping ``{tag: condition}``
        gives each tag of ``nodes.tags`` a condition of :mod:`sspheat.conditions`
        (``Dirichlet``, ``Neumann``, ``Robin``, ``Insulated``, ``HeatFlux``,
        ``Convection``), see :func:`sspheat.conditions.conditions_for`.
        Corners between edges of different conditions follow the rule of
        :mod:`sspheat.equations.boundary_rows`: a corner next to a Dirichlet part is
        Dirichlet; a Neumann or Robin corner uses the normal of its own edge, and
        one within a single tag the sum of both edges' conditions.
    boundary_rows : {"nodal", "ssph"}
        Dirichlet rows as nodal values or as SSPH value estimates.
    flux_rows : {"constrained", "ghost", "plain"}
        The rows of the Neumann and Robin nodes, ``n . grad T + alpha T = g``
        with n from ``nodes.normals``. Measured Eq. (15) errors (%) on
        scattered nodes of spacing 0.1, 0.05, 0.025, 0.0125 (seed 0; rate in
        N^(-1/2)): the insulated pipe (annulus 0.5-1, inner T = 1, outer
        convecting, h = 2, T_inf = 0), the annulus with T = e^x cos y + x^2 y
        (inner Dirichlet, outer Robin alpha = 2), the unit square with
        T = e^(xy) (left and bottom Dirichlet, right Neumann, top Robin 1),
        the unit disc with T = e^(xy) and a Robin edge (alpha = 1):

        - ``"constrained"`` (default): the SSPH gradient from a Taylor fit
          constrained by the PDE at the node
          (:func:`sspheat.equations.boundary_rows.constrained_gradient`). Pipe 1.8e-1,
          2.9e-2, 5.9e-3, 1.05e-3 (rate 2.54); annulus 1.0e-1, 2.6e-2,
          6.6e-3, 1.5e-3 (2.09); square 5.6e-1, 1.5e-1, 3.7e-2, 8.7e-3
          (2.09); disc 4.8e-1, 1.2e-1, 3.0e-2, 6.9e-3 (2.06). Monotone on
          every case and seed tried, condition numbers as for Dirichlet
          problems (up to 7e5), AMG works.
        - ``"ghost"``: one ghost (fictitious) node outside each such node,
          at ``x_b + 0.5 Delta_b n_b``, and the node carries both a PDE row
          and the boundary row (the approach of the Medusa library). Pipe
          2.1e-1, 4.0e-2, 2.9e-3, 4.5e-4 (3.16); annulus 1.8e-1, 6.7e-2,
          4.6e-3, 1.1e-3 (2.68); square 3.7e-1, 8.8e-2, 1.8e-2, 3.6e-3
          (2.33); disc 2.5e-1, 5.3e-2, 1.3e-2, then AMG fails to converge at
          20,000 nodes. Best at the finest levels, but erratic: a sawtooth of
          ghost values is nearly invisible to the rows (at ghost distance
          0.6 Delta, seed 1: 11.5 % at spacing 0.05, condition 5e8).
        - ``"plain"``: the gradient of the SSPH fit on the one-sided
          support. Pipe 3.0e-1, 6.9e-2, 2.4e-2, 1.2e-2 (1.59); annulus
          7.0e-2, 1.6e-2, 1.2e-2, 7.7e-3 (1.03, stalling); square 5.6e-1,
          8.7e-2, 1.4e-1, 3.6e-3 (not monotone); disc 6.2e-1, 1.2e-1,
          3.2e-2, 8.1e-3 (2.10).

        Also measured, not offered: supports of d = 3 at the flux nodes (pipe
        1.1e-2 plain, 5.0e-3 constrained at the finest level) and order 3 with
        d = 3 (plain: 1.64 % at spacing 0.025 on the square; constrained:
        annulus 4.4e-4 but the square's rate 1.71). Every kind of row honours
        ``order``; at order 4 the constrained rows converge at about fourth
        order and the ghost and plain ones defeat AMG on the disc at 20,000
        nodes (docs/orders.md).
    forcing : {"nodal", "cell", "kernel"}
        The source value of each row (:mod:`sspheat.equations.forcing`): ``"nodal"`` (the
        paper's) samples it at the node, ``"cell"`` averages it over the node's cell (a
        grid's dual cell, else its Voronoi cell) and ``"kernel"`` over its support, weighted
        by the kernel, both clipped to ``nodes.domain`` (a tensor grid's
        bounding rectangle if the node set has no domain). The means are for sources that jump:
        on ``disc_jump`` (uniform grids 9x18 ... 129x289 of [0, 1] x [0, 2], RSGF) the
        continuous L2 error was 1.3e-3 ... 1.74e-5 nodal (rate 1.57), 4.2e-4 ... 1.63e-6
        cell (1.97), 5.1e-4 ... 1.61e-6 kernel (2.03), against 7.6e-4 ... 4.68e-6 for
        FEM P1 on the same nodes (1.83). They cost quadrature (at 129x289, with the cores
        shared: 1.3 s for the cells and 25 s for the kernel, against 2.8 s for the whole
        nodal solve) and, on smooth sources at flux nodes, a one-sided mean (see
        :mod:`sspheat.equations.forcing`).
    solver : {"auto", "direct", "amg"}
        See :func:`sspheat.equations.solvers.solve_linear`; ``rtol`` is the AMG
        tolerance, by default that of the order (:func:`default_rtol`).
    dirichlet : callable, optional
        The former name of ``boundary``, still accepted as a keyword (with a
        DeprecationWarning).
    **settings
        The fields of :class:`SSPHSettings` (kernel, support_factor, order,
        stencil_policy, min_rcond, engine); see :func:`sspheat.ssph_operators`.
        ``order=4`` converges at about fourth order with its default support
        (d = 2.5, grown where a node needs more: docs/orders.md).

    Returns
    -------
    Solution
        ``temperature`` at the nodes, in their order; the ghosts' positions
        and values are ``Solution.ghosts`` and ``Solution.ghost_temperature``.

    Raises
    ------
    ValueError
        On bad input: a node set whose boundary cannot carry the problem (see
        :func:`check_dirichlet_problem`), a tag without a condition or a
        condition for a tag the nodes do not carry, no condition fixing the
        temperature level (pure Neumann), non-finite data, Neumann or Robin
        nodes without normals or with normals that point inward or along the
        boundary (:func:`sspheat.equations.boundary_rows.check_normal_directions`),
        a Robin coefficient with ``alpha L`` above :data:`MAX_ALPHA_L`, or a
        problem without a Dirichlet part whose mean ``alpha L`` is below
        :data:`MIN_ALPHA_L` (L the node set's extent; it warns below
        :data:`WARN_ALPHA_L`: the error grows like 1 / (alpha L) there).
    StencilError
        If a node has no sound SSPH stencil.
    sspheat.equations.solvers.SolveError
        If the linear solve cannot be vouched for: non-finite values, a
        residual or a condition number above the limits of :mod:`sspheat.equations.solvers`.

    Examples
    --------
    A plate with an insulated right edge and a convective top (T = 1 at the left
    and bottom, fluid at 0): the top is cooled below the wall temperature.

    >>> import numpy as np, sspheat
    >>> nodes = sspheat.uniform_grid(9, 9)
    >>> one = sspheat.Dirichlet(1.0)
    >>> sol = sspheat.solve_poisson(nodes, lambda x, y: 0 * x,
    ...                             {"left": one, "bottom": one, "right": sspheat.Insulated(),
    ...                              "top": sspheat.Convection(h=2.0, T_inf=0.0)},
    ...                             stencil_policy="grow")   # the grid's corner (1, 1)
    >>> top = nodes.tags == "top"
    >>> bool(np.all(sol.temperature[top] < 1.0)), bool(np.all(sol.temperature > 0.0))
    (True, True)
    """
    if not isinstance(nodes, NodeSet):
        raise TypeError(f"nodes must be a sspheat.NodeSet, got {type(nodes).__name__}")
    boundary = _boundary_argument(boundary, dirichlet)
    settings = settings_from(settings)
    one_of(boundary_rows, BOUNDARY_ROWS, "boundary_rows")
    one_of(flux_rows, FLUX_ROWS, "flux_rows")
    solver, rtol, maxiter = check_solver_options(
        solver, default_rtol(settings.order) if rtol is None else rtol, MAXITER)
    check_dirichlet_problem(nodes)
    _check_separation(nodes)
    parts = boundary_parts(nodes, boundary)
    _check_robin_coupling(nodes, parts)
    interior, flux, fixed = nodes.interior, parts.flux, parts.dirichlet
    start = time.perf_counter()
    particles, with_ghost = (ghost_particles(nodes, flux) if flux_rows == "ghost" and flux.size
                             else (nodes, flux[:0]))
    pde = np.sort(np.concatenate([interior, with_ghost])) if with_ghost.size else interior
    # the constrained flux rows need the source at their nodes too (a sort: np.union1d's
    # hashing took 0.3 s at 10^6 nodes even with no flux node)
    sourced = (np.sort(np.concatenate([pde, flux])) if flux_rows == "constrained" and flux.size
               else pde)
    p_sourced = forcing_values(source, nodes, sourced, forcing, settings)
    # the rows are in normalised coordinates, where a k-th derivative is scale^k times larger
    p = _scaled(p_sourced[np.searchsorted(sourced, pde)], nodes.scale, 2, "the source")
    g = _scaled(parts.g, nodes.scale, 1, "the Neumann / Robin data")
    laplacian, (L,) = node_rows(particles, nodes, pde, ("laplacian",), settings)
    built = [(pde, laplacian)]
    blocks = []   # (rows' nodes, sparse rows over the particles, right-hand side)
    if flux_rows == "constrained" and flux.size:
        normal_rows, source_weight = constrained_gradient(nodes, flux, parts.normals, settings)
        g = g - source_weight * _scaled(p_sourced[np.searchsorted(sourced, flux)],
                                        nodes.scale, 2, "the source")
    elif flux.size:
        gradient, dxdy = node_rows(particles, nodes, flux, ("dx", "dy"), settings)
        built.append((flux, gradient))
        normal_rows = normal_derivative(dxdy, parts.normals)
    if flux.size:
        blocks.append((flux, flux_matrix(normal_rows, flux, parts.alpha, nodes.scale), g))
    if boundary_rows == "ssph":
        value_ops, (V,) = node_rows(particles, nodes, fixed, ("value",), settings)
        built.append((fixed, value_ops))
        blocks.append((fixed, V, parts.t_bar))
    operators_done = time.perf_counter()

    at_interior = np.searchsorted(pde, interior) if with_ghost.size else slice(None)
    L_interior = L[at_interior] if with_ghost.size else L
    _check_enclosed(particles, interior, L_interior, settings)
    if boundary_rows == "ssph":
        _warn_if_weak(nodes, fixed, V)
    matrix, rhs, unknowns = _assemble(nodes, particles, (pde, L, p), blocks, parts,
                                      boundary_rows == "nodal")
    assembly_done = time.perf_counter()

    grown = np.sort(np.concatenate([rows[ops.grown] for rows, ops in built]))
    try:
        solved, info = solve_checked(matrix, rhs, solver, rtol, maxiter)
    except SolveError as error:
        suspects = _diagnosis(nodes, L_interior, interior, grown, parts, flux_rows)
        raise SolveError(f"{error}. {suspects}", error.info) from None
    temperature = np.empty(len(nodes))
    temperature[fixed] = parts.t_bar
    temperature[unknowns] = solved[:unknowns.size]
    solve_done = time.perf_counter()

    timings = {"operators": operators_done - start, "assembly": assembly_done - operators_done,
               "solve": solve_done - assembly_done}
    for step in ("search", "weights", "matrices"):
        timings[step] = sum(ops.timings[step] for _, ops in built)
    return Solution(nodes, temperature, matrix, rhs, unknowns, grown, info, timings, settings,
                    L_interior, particles.points[len(nodes):], solved[unknowns.size:])


def _boundary_argument(boundary, dirichlet):
    """``boundary``, or the deprecated keyword ``dirichlet`` in its place."""
    if dirichlet is None:
        if boundary is None:
            raise TypeError("solve_poisson needs the boundary conditions: a callable T_bar(x, y) "
                            "or a mapping {tag: condition} as its third argument")
        return boundary
    if boundary is not None:
        raise TypeError("give the boundary conditions once: as boundary (the third argument), "
                        "not also as dirichlet")
    warn_caller("solve_poisson's keyword 'dirichlet' is now 'boundary' (or pass it as the "
                "third argument)", DeprecationWarning)
    return dirichlet


def _scaled(values, scale, power, what):
    """``values * scale ** power``, refusing an overflow (the rows are in normalised
    coordinates, where a derivative of order ``power`` is ``scale ** power`` times larger)."""
    with np.errstate(over="ignore"):
        for _ in range(power):
            values = values * scale
    if not np.all(np.isfinite(values)):
        raise ValueError(f"{what} times the node set's extent ({scale:.3g}) to the power "
                         f"{power} overflows: rescale the problem")
    return values


def _assemble(nodes, particles, pde_rows, blocks, parts, nodal):
    """The collocation system ``matrix @ [T(unknowns), T(ghosts)] = rhs`` and ``unknowns``.

    With nodal Dirichlet rows the known temperatures move to the right-hand
    side and the PDE rows are negated (a positive diagonal, an M-matrix on
    grids, as for Dirichlet problems); the rows are then sorted by their node,
    a node's PDE row before its boundary row.
    """
    pde, L, p = pde_rows
    if nodal:
        unknowns = np.sort(np.concatenate([nodes.interior, parts.flux]))
        known = np.zeros(len(particles))
        known[parts.dirichlet] = parts.t_bar
        columns = np.concatenate([unknowns, np.arange(len(nodes), len(particles))])
        pde_block = _csr.column_selection(L, columns)
        pde_block.data *= -1.0   # in place: scipy's negation copies slowly
        stacked = [(pde, pde_block, L @ known - p)]
        stacked += [(at, _csr.column_selection(rows, columns), data - rows @ known)
                    for at, rows, data in blocks]
    else:
        unknowns = np.arange(len(nodes))
        stacked = [(pde, L, p)] + list(blocks)
    if len(stacked) == 1:
        return pde_block, stacked[0][2], unknowns
    at = np.concatenate([b[0] for b in stacked])
    order = np.argsort(at, kind="stable")
    matrix = sp.vstack([b[1] for b in stacked], format="csr")[order]
    return matrix, np.concatenate([b[2] for b in stacked])[order], unknowns
