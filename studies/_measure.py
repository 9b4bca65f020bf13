"""One result shape for every method, one registry of methods, one measuring step.

A study solves a problem on a :class:`sspheat.NodeSet` with any method of :data:`METHODS`
(``solve(name, problem, nodes)``) and gets a :class:`MethodResult`: nodal temperatures, a
field and a gradient evaluator at any points, solver information, timings with the keys of
:data:`TIMING_COLUMNS` and their steps (keys of :data:`STEP_COLUMNS`). :func:`measure`
turns a result into the columns of :data:`ROW_COLUMNS`, computed the same way for every
method: Eq. (15) and the largest error at the nodes, and the continuous L2 and H1-seminorm
errors by quadrature, where each method is evaluated with its own approximant (SSPH: its
kernel estimate and derivative estimates; FEM: its basis).

A method is added in one place, :data:`METHODS`: an :class:`SSPH` or :class:`FEM` entry
with its settings. The entries of :data:`NODE_SET_METHODS` run on any node set; the others
(FEM on the tensor mesh) on the nodes of ``sspheat.uniform_grid`` of a rectangle only.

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

import dataclasses
import inspect
import time
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

import sspheat
from sspheat._validation import evaluate_field

from sspheat.approximation.basis import default_support_factor

from ._common import SUPPORT_FACTOR

DEFAULT_FLUX_ROWS = inspect.signature(sspheat.solve_poisson).parameters["flux_rows"].default
"""The library's default rows at Neumann and Robin nodes (see :func:`sspheat.solve_poisson`)."""

# fem_reference (scikit-fem) is imported where it is used: the performance study measures
# the peak memory of SSPH cases, which must not include it

ERROR_INTORDER = 6
"""Degree of the quadrature rule of the continuous errors, the same for every method: at
least 2 p + 2 for FEM of degree p <= 2 (see :func:`fem_reference.solve_poisson`). P3 needs 8
(:func:`error_intorder`): with 6 its L2 error on a 5x9 grid of exp_xy came out 14 % low."""
ERROR_COLUMNS = ("l2_nodal_percent", "max_error", "l2_continuous", "h1_seminorm")
"""Eq. (15) in percent, max |T_h - T| at the nodes, ||T_h - T||_L2, ||grad(T_h - T)||_L2."""
TIMING_COLUMNS = ("setup_seconds", "solve_seconds", "total_seconds")
"""Setup (SSPH: stencils, weights, assembly; FEM: mesh, basis, assembly), the linear
solve, and their sum: the same keys for every method."""
INFO_COLUMNS = ("dofs", "solver", "iterations", "residual", "condition", "grown_nodes")
"""Unknowns, linear solver used, its iterations, the relative residual ``||b - A x|| / ||b||``
of the system it solved (every solve checks it before returning), the condition number
estimate of the system (NaN where the method does not estimate one), nodes whose SSPH
support was grown."""
ROW_COLUMNS = ERROR_COLUMNS + TIMING_COLUMNS + INFO_COLUMNS + ("measure_seconds",)
"""The columns :func:`measure` returns."""
STEP_COLUMNS = ("step_search", "step_weights", "step_matrices", "step_assembly", "step_mesh",
                "step_basis")
"""The steps of a setup, in seconds: SSPH neighbour search, weights, sparse matrices and
assembly; FEM mesh, basis and assembly (a method has the steps it takes)."""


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
    steps : dict
        Some keys of :data:`STEP_COLUMNS`: the steps of the setup this method takes.
    mesh : skfem.Mesh or None
        The mesh the field is piecewise polynomial on (FEM), None for a meshless field.
    """

    method: str
    temperature: np.ndarray
    evaluate: object
    gradient: object
    info: dict
    timings: dict
    steps: dict = field(default_factory=dict)
    mesh: object = None


def _timings(setup, solve_seconds):
    return dict(setup_seconds=setup, solve_seconds=solve_seconds,
                total_seconds=setup + solve_seconds)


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
    of its mesh, triangles or quadrilaterals: the containing cell, the reference
    coordinates, then the basis there. The cell finder is built at the first call; the basis
    at the last points asked for is kept, so a value and a gradient there cost one search."""

    def __init__(self, basis, dofs):
        self.basis, self.dofs, self._finder, self._last = basis, np.asarray(dofs), None, None

    def _cells(self, x, y):
        if self._finder is None:
            from matplotlib.tri import Triangulation

            t = self.basis.mesh.t
            # a quadrilateral is found as either of its two triangles
            triangles = t if len(t) == 3 else np.hstack([t[[0, 1, 2]], t[[0, 2, 3]]])
            self._cell_of = np.tile(np.arange(t.shape[1]), len(triangles.T) // t.shape[1])
            # matplotlib's trapezoid map finds cells 70 times faster than scikit-fem's
            # element_finder (measured: 0.03 s against 2.3 s for 24,000 points)
            mesh = self.basis.mesh
            self._finder = Triangulation(mesh.p[0], mesh.p[1], triangles.T).get_trifinder()
        found = self._finder(x, y)
        return np.where(found < 0, -1, self._cell_of[found])

    def _basis_at(self, xy):
        xy = np.asarray(xy, float)
        if self._last is None or not np.array_equal(self._last[0], xy):
            self._last = xy.copy(), *self._search(xy)
        return self._last[1:]

    def _search(self, xy):
        x = np.ascontiguousarray(xy.T)
        cells = self._cells(x[0], x[1])
        if np.any(cells < 0):
            i = int(np.flatnonzero(cells < 0)[0])
            raise ValueError(f"{int((cells < 0).sum())} point(s) lie outside the FEM mesh (the "
                             f"first: ({x[0, i]:.6g}, {x[1, i]:.6g})); a FEM field is defined on "
                             "its mesh only")
        local = self.basis.mapping.invF(x[:, :, np.newaxis], tind=cells)
        coefficients = self.dofs[self.basis.element_dofs[:, cells]]   # (Nbfun, K)
        return [self.basis.elem.gbasis(self.basis.mapping, local, k, tind=cells)[0]
                for k in range(self.basis.Nbfun)], coefficients

    def at_quadrature(self, quadrature):
        """Values and gradients at the points of a quadrature on this field's own mesh.

        The same numbers as ``self(quadrature.points)`` and ``self.gradient(...)``, from
        scikit-fem's interpolation cell by cell, without locating the points (which cost
        3-5 s a case at 129x289).
        """
        from skfem import Basis

        if quadrature.mesh is not self.basis.mesh:
            raise ValueError("the quadrature is not on this field's mesh; evaluate at its points")
        field = Basis(self.basis.mesh, self.basis.elem,
                      intorder=quadrature.intorder).interpolate(self.dofs)
        return np.asarray(field).ravel(), np.column_stack([g.ravel() for g in field.grad])

    def __call__(self, xy):
        fields, c = self._basis_at(xy)
        return sum(c[k] * np.asarray(f)[:, 0] for k, f in enumerate(fields))

    def gradient(self, xy):
        fields, c = self._basis_at(xy)
        return sum(c[k][:, None] * f.grad[:, :, 0].T for k, f in enumerate(fields))


def grid_shape(nodes, domain):
    """``(nx, ny)`` if ``nodes`` are exactly ``sspheat.uniform_grid(nx, ny, a, b)`` and
    ``domain`` is the rectangle [0, a] x [0, b]; None otherwise.

    >>> import sspheat
    >>> grid_shape(sspheat.uniform_grid(5, 9, 1.0, 2.0), sspheat.domains.rectangle(1.0, 2.0))
    (5, 9)
    >>> print(grid_shape(sspheat.uniform_grid(5, 9), sspheat.domains.rectangle(1.0, 2.0)))
    None
    """
    x0, y0, a, b = domain.bounding_box
    if (x0, y0) != (0.0, 0.0) or not np.isclose(domain.area, a * b, rtol=1e-12, atol=0.0):
        return None
    points = nodes.points
    nx, ny = np.unique(points[:, 0]).size, np.unique(points[:, 1]).size
    if nx < 3 or ny < 3 or nx * ny != len(points):
        return None
    x, y = np.meshgrid(np.linspace(0.0, a, nx), np.linspace(0.0, b, ny))
    grid = np.array_equal(points[:, 0], x.ravel()) and np.array_equal(points[:, 1], y.ravel())
    return (nx, ny) if grid else None


def boundary_data(problem, nodes):
    """What the SSPH solve of ``problem`` on ``nodes`` is given: ``problem.boundary``, the
    condition of each tag, where the nodes carry the problem's tags; else, for a problem
    whose conditions are all Dirichlet, its Dirichlet callable (the vertices of a mesh,
    ``sspheat.mesh_nodes``, are all tagged ``"boundary"``, not by the domain's pieces).

    Raises ValueError for nodes without the problem's tags and conditions other than
    Dirichlet: which tag is insulated, say, cannot be told.
    """
    tags = set(nodes.tags[nodes.boundary])
    if tags <= set(problem.boundary):
        return dict(problem.boundary)
    if problem.dirichlet is not None and all(c.kind == "dirichlet"
                                             for c in problem.boundary.values()):
        return problem.dirichlet
    raise ValueError(f"the nodes' boundary tags {sorted(map(str, tags))} are not those of "
                     f"problem {problem.name!r} ({', '.join(problem.boundary)}), and its "
                     "conditions are not all Dirichlet: make the nodes from its domain "
                     "(sspheat.scattered_nodes) so that they carry its tags")


@dataclass(frozen=True)
class SSPH:
    """SSPH collocation (:func:`sspheat.solve_poisson`) with these settings, on any nodes.

    ``name`` is its key in :data:`METHODS`; the other fields are passed to the solve, with
    the problem's boundary conditions (``problem.boundary``). ``flux_rows`` (one of
    ``sspheat.equations.boundary_rows.FLUX_ROWS``) only acts on Neumann and Robin nodes: on a
    Dirichlet-only problem every entry that differs in it alone gives the same numbers.
    ``order`` is the Taylor order; the stencil policy is the order's default ("raise" at
    order 2, "grow" above: see :class:`sspheat.SSPHSettings`).
    ``forcing`` (one of ``sspheat.equations.forcing.FORCINGS``) other than ``"nodal"``
    averages the source over cells or supports clipped to the node set's domain.
    """

    name: str
    kernel: str
    support_factor: float = SUPPORT_FACTOR
    boundary_rows: str = "nodal"
    flux_rows: str = DEFAULT_FLUX_ROWS
    solver: str = "auto"
    order: int = 2
    forcing: str = "nodal"
    kind: ClassVar[str] = "ssph"
    any_nodes: ClassVar[bool] = True

    @property
    def variant(self):
        order = "" if self.order == 2 else f"-order{self.order}"
        forcing = "" if self.forcing == "nodal" else f"-{self.forcing}"
        return f"{self.kernel}{order}{forcing}"

    @property
    def label(self):
        rows = "" if self.flux_rows == DEFAULT_FLUX_ROWS else f", {self.flux_rows} flux rows"
        order = "" if self.order == 2 else f" order {self.order}"
        forcing = "" if self.forcing == "nodal" else f", {self.forcing} forcing"
        return f"SSPH {self.kernel.upper()}{order}{rows}{forcing}"

    def __call__(self, problem, nodes):
        sol = sspheat.solve_poisson(nodes, problem.source, boundary_data(problem, nodes),
                                    kernel=self.kernel, support_factor=self.support_factor,
                                    boundary_rows=self.boundary_rows, flux_rows=self.flux_rows,
                                    forcing=self.forcing, solver=self.solver, order=self.order)
        t = sol.timings
        ssph_field = SSPHField(sol)
        info = sol.solve_info
        return MethodResult(
            self.name, sol.temperature, ssph_field, ssph_field.gradient,
            dict(dofs=len(nodes), solver=info.solver, iterations=info.iterations,
                 residual=info.residual, condition=info.condition,
                 grown_nodes=int(sol.grown.size)),
            _timings(t["operators"] + t["assembly"], t["solve"]),
            {f"step_{s}": t[s] for s in ("search", "weights", "matrices", "assembly")})


@dataclass(frozen=True)
class FEM:
    """scikit-fem with ``element`` on a mesh whose vertices are the nodes: ``mesh="nodes"``
    their triangulation (:func:`fem_reference.solve_on_nodes`, any node set, P1, P2 and P3),
    ``mesh="tensor"`` the tensor mesh of a uniform grid of the rectangle
    (:func:`fem_reference.solve_poisson`: P1, P2 and P3 on triangles, Q1 and Q2). P3's
    continuous errors need a quadrature of degree 8 (``quadrature_on(..., intorder=8)``):
    :data:`ERROR_INTORDER` is 6."""

    name: str
    element: str
    mesh: str = "nodes"
    solver: str = "auto"
    kind: ClassVar[str] = "fem"

    @property
    def variant(self):
        return self.element

    @property
    def label(self):
        return f"FEM {self.element}"

    @property
    def any_nodes(self):
        return self.mesh == "nodes"

    def __call__(self, problem, nodes):
        import fem_reference

        if self.mesh == "nodes":
            res = fem_reference.solve_on_nodes(problem, nodes, element=self.element,
                                               solver=self.solver, errors=False)
        else:
            res = fem_reference.solve_poisson(problem, *self._grid(problem, nodes),
                                              element=self.element, solver=self.solver,
                                              errors=False)
            if not np.array_equal(res.points, nodes.points):
                raise RuntimeError(f"{self.name}: the tensor mesh's vertices are not the nodes")
        t = res.timings
        fem_field = FEMField(res.basis, res.solution)
        return MethodResult(
            self.name, res.nodal_temperature, fem_field, fem_field.gradient,
            dict(dofs=res.dofs, solver=res.solver, iterations=res.iterations,
                 residual=res.residual, condition=np.nan, grown_nodes=0),
            _timings(t["mesh"] + t["basis"] + t["assembly"], t["solve"]),
            {f"step_{s}": t[s] for s in ("mesh", "basis", "assembly")}, res.basis.mesh)

    def _grid(self, problem, nodes):
        shape = grid_shape(nodes, problem.domain)
        if shape is None:
            raise ValueError(f"{self.name} solves on the tensor mesh of a rectangle: give the "
                             "nodes of sspheat.uniform_grid(nx, ny, a, b) of the problem's "
                             f"rectangle [0, a] x [0, b], or use one of "
                             f"{', '.join(NODE_SET_METHODS)}")
        return shape


FLUX_ROW_ABLATION = tuple(r for r in sspheat.equations.boundary_rows.FLUX_ROWS
                          if r != DEFAULT_FLUX_ROWS)
"""The flux rows of the ablation entries ``ssph-rsgf-<rows>``, beside the default rows of
``ssph-rsgf`` (the boundary-conditions study compares them)."""
AVERAGED_FORCINGS = tuple(f for f in sspheat.equations.forcing.FORCINGS if f != "nodal")
"""The forcings of the entries ``ssph-<kernel>-<forcing>``, beside the nodal forcing of
``ssph-<kernel>`` (for sources that jump, see :mod:`sspheat.equations.forcing`)."""
METHODS = {entry.name: entry for entry in (
    SSPH("ssph-rsgf", "rsgf"),
    SSPH("ssph-rgf", "rgf"),
    SSPH("ssph-rsgf-direct", "rsgf", solver="direct"),
    SSPH("ssph-rsgf-amg", "rsgf", solver="amg"),
    *(SSPH(f"ssph-rsgf-{rows}", "rsgf", flux_rows=rows) for rows in FLUX_ROW_ABLATION),
    *(SSPH(f"ssph-{kernel}-{forcing}", kernel, forcing=forcing)
      for forcing in AVERAGED_FORCINGS for kernel in ("rsgf", "rgf")),
    FEM("fem-P1", "P1"),
    FEM("fem-P2", "P2"),
    FEM("fem-tensor-P1", "P1", "tensor"),
    FEM("fem-tensor-P2", "P2", "tensor"),
    FEM("fem-tensor-Q1", "Q1", "tensor"),
    FEM("fem-tensor-Q2", "Q2", "tensor"),
    FEM("fem-tensor-P1-direct", "P1", "tensor", "direct"),
    FEM("fem-tensor-P1-amg", "P1", "tensor", "amg"),
    *(SSPH(f"ssph4-{kernel}", kernel, default_support_factor(4), order=4)
      for kernel in ("rsgf", "rgf")),
    FEM("fem-P3", "P3"),
    FEM("fem-tensor-P3", "P3", "tensor"),
)}
"""Every method a study can run: name -> its entry, called as ``entry(problem, nodes)``.
SSPH at the paper's d = 2 with nodal Dirichlet rows and the library's flux rows
(:data:`DEFAULT_FLUX_ROWS`) unless the entry says otherwise; linear
solvers ``"auto"`` unless named (see :func:`sspheat.solve_poisson`,
:func:`fem_reference.solve_poisson`). The higher-order entries, ``ssph4-<kernel>`` (order 4
at its default support, :func:`sspheat.approximation.basis.default_support_factor`) and
``fem-P3``, ``fem-tensor-P3``, are for the studies that ask for them by name."""
HIGHER_ORDER_METHODS = tuple(name for name, entry in METHODS.items()
                             if getattr(entry, "order", 2) > 2 or entry.variant == "P3")
"""The SSPH entries above order 2 and the FEM P3 ones."""
NODE_SET_METHODS = tuple(name for name, entry in METHODS.items()
                         if entry.any_nodes and entry.solver == "auto"
                         and getattr(entry, "flux_rows", DEFAULT_FLUX_ROWS) == DEFAULT_FLUX_ROWS
                         and name not in HIGHER_ORDER_METHODS
                         and getattr(entry, "forcing", "nodal") == "nodal")
"""The methods that run on any node set (not only on a uniform grid of a rectangle), each
with the automatic choice of its linear solver, the default flux rows and nodal forcing: what
a study of node sets runs (the entries that name a solver are the performance study's, those
that name flux rows the boundary-conditions study's ablation, those that name a forcing are
for sources that jump; the :data:`HIGHER_ORDER_METHODS` are asked for by name)."""
FLUX_ROW_METHODS = ("ssph-rsgf", *(f"ssph-rsgf-{rows}" for rows in FLUX_ROW_ABLATION))
"""The SSPH entries that differ only in their flux rows, the default's first."""


def solve(method, problem, nodes, **settings):
    """``problem`` solved on ``nodes`` by the method named ``method``: a :class:`MethodResult`.

    ``settings`` replace fields of the entry for this solve (a study that sweeps one,
    such as the support sweep's ``support_factor``). Raises ValueError for an unknown name
    or setting, and whatever the method raises when it cannot vouch for a result
    (:class:`sspheat.StencilError`, :class:`sspheat.SolveError`, ...).
    """
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; choose from {', '.join(METHODS)}")
    entry = METHODS[method]
    if settings:
        known = {f.name for f in dataclasses.fields(entry)} - {"name"}
        unknown = sorted(set(settings) - known)
        if unknown:
            raise ValueError(f"method {method!r} has no setting {unknown[0]!r}; its settings "
                             f"are {', '.join(sorted(known))}")
        entry = dataclasses.replace(entry, **settings)
    return entry(problem, nodes)


def triangulation(nodes, domain):
    """The triangle mesh whose vertices are the nodes: the tensor mesh (diagonals from
    lower left to upper right) for a uniform grid of a rectangle, whose Delaunay
    triangulation has no unique diagonals; :func:`fem_reference.node_mesh` otherwise."""
    from fem_reference import node_mesh, tensor_mesh

    shape = grid_shape(nodes, domain)
    if shape is None:
        return node_mesh(nodes, domain)
    _, _, a, b = domain.bounding_box
    return tensor_mesh(*shape, a, b, "tri")


def quadrature_on(nodes, domain, intorder=ERROR_INTORDER):
    """The error quadrature on the :func:`triangulation` of the nodes, the mesh of the FEM
    methods on these nodes."""
    from sspheat.verification.quadrature import ErrorQuadrature

    return ErrorQuadrature(triangulation(nodes, domain), intorder)


def error_intorder(method):
    """The least quadrature degree that measures ``method``'s errors: 2 p + 2 for FEM of
    degree p (lower rules misstate the norms, see :func:`fem_reference.solve_poisson`), 1
    for the others (whose fields are not piecewise polynomials: any rule is an estimate)."""
    from fem_reference import ELEMENTS

    entry = METHODS.get(method)
    return 2 * ELEMENTS[entry.element][2] + 2 if isinstance(entry, FEM) else 1


def quadrature_of(result, nodes, domain, intorder=ERROR_INTORDER):
    """The quadrature a result is measured on by itself: its own mesh if it has one (a FEM
    field is piecewise polynomial there, so the rule integrates it cell by cell), else
    :func:`quadrature_on` its nodes (on the FEM P1/P2 methods' mesh of these nodes). Its
    degree is at least :func:`error_intorder` of the result's method (8 for P3)."""
    from sspheat.verification.quadrature import ErrorQuadrature

    intorder = max(intorder, error_intorder(result.method))
    if result.mesh is None:
        return quadrature_on(nodes, domain, intorder)
    return ErrorQuadrature(result.mesh, intorder)


def measure(problem, nodes, result, quadrature):
    """The error, timing and info columns (:data:`ROW_COLUMNS`) of one solved case.

    Parameters
    ----------
    problem : sspheat.problems.Problem
        With an exact solution (and its gradient, else the H1 column is NaN).
    nodes : sspheat.NodeSet
        The nodes ``result.temperature`` belongs to.
    result : MethodResult
    quadrature : sspheat.verification.quadrature.ErrorQuadrature or None
        Usually :func:`quadrature_on` the nodes, or :func:`quadrature_of` the result; the
        continuous errors are its integrals of ``result.evaluate`` and ``result.gradient``
        at its points. None measures at the nodes only: the continuous columns are NaN
        (fair for problems that are not separable, see the project's notes on the paper).
    """
    if problem.exact is None:
        raise ValueError(f"problem {problem.name!r} has no exact solution: there is no error "
                         "to measure")
    if quadrature is not None and quadrature.intorder < error_intorder(result.method):
        raise ValueError(f"{result.method} needs an error quadrature of degree at least "
                         f"{error_intorder(result.method)}, got {quadrature.intorder}: lower "
                         "rules misstate its norms; pass intorder to quadrature_on")
    temperature = np.asarray(result.temperature, float)
    if temperature.shape != (len(nodes),):
        raise ValueError(f"{result.method} gave {temperature.shape} nodal temperatures for "
                         f"{len(nodes)} nodes; give one per node")
    start = time.perf_counter()
    exact = evaluate_field(problem.exact, *nodes.points.T, "exact")
    row = dict(l2_nodal_percent=sspheat.l2_error_percent(temperature, exact),
               max_error=sspheat.max_error(temperature, exact),
               l2_continuous=np.nan, h1_seminorm=np.nan)
    if quadrature is not None:
        values, gradients = _fields_at(result, quadrature, problem.gradient is not None)
        row["l2_continuous"] = quadrature.l2_error(values, problem)
        if gradients is not None:   # else no H1 error (Example 1 is not in H1)
            row["h1_seminorm"] = quadrature.h1_seminorm_error(gradients, problem)
    row.update({k: result.timings[k] for k in TIMING_COLUMNS})
    row.update({k: result.info[k] for k in INFO_COLUMNS})
    row["measure_seconds"] = time.perf_counter() - start
    return row


def _fields_at(result, quadrature, with_gradient):
    """A result's values (and gradients) at a quadrature's points; a FEM field on its own
    mesh is interpolated there cell by cell instead of locating the points."""
    field = result.evaluate
    if isinstance(field, FEMField) and quadrature.mesh is field.basis.mesh:
        values, gradients = field.at_quadrature(quadrature)
        return values, gradients if with_gradient else None
    points = quadrature.points
    return field(points), result.gradient(points) if with_gradient else None

