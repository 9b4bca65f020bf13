"""Higher-order SSPH end to end (issue 11) and the FEM P3 reference.

Order 4 (15 Taylor terms) must reproduce quartics in every operator and every row kind, on
uniform and scattered nodes; its rate on a smooth problem and P3's rates are asserted from
measured values with the margins stated beside them.
"""

from math import factorial

import numpy as np
import pytest
from skfem import MeshTri

import fem_reference
import sspheat
from conftest import fitted_rate
from sspheat import domains, problems
from sspheat.approximation.basis import (DEFAULT_SUPPORT_FACTORS, MAX_ORDER, SSPHSettings,
                                         default_stencil_policy, default_support_factor,
                                         taylor_exponents)
from sspheat.equations.boundary_rows import boundary_parts, constrained_gradient
from sspheat.equations.collocation import HIGH_ORDER_RTOL, default_rtol

QUARTIC = ("x**4 - 2*x**3*y + 0.5*x**2*y**2 + 3*x*y**3 - y**4 + x**3 - y**3 + 2*x*y + x - y "
           "+ 1")
DERIVATIVES = {"value": [(0, 0)], "dx": [(1, 0)], "dy": [(0, 1)], "dxx": [(2, 0)],
               "dyy": [(0, 2)], "dxy": [(1, 1)], "laplacian": [(2, 0), (0, 2)],
               (3, 1): [(3, 1)], (4, 0): [(4, 0)], (2, 2): [(2, 2)]}
OPERATOR_RTOL = 1e-6
"""Relative error (to max(|exact|, 1)) of order-4 operators applied to a quartic. Measured
worst over 3 random quartics: 3.3e-8 (compiled) and 3.6e-8 (numpy) on the 9x17 grid, with
its edge supports grown, 8.5e-8 and 3.9e-8 on scattered nodes of the disc, both kernels
(the fourth derivatives in the points' units dominate; each error stays within 1.2e4 eps
times sum |w_j f_j|)."""
SOLVE_RTOL = 1e-9
"""Largest nodal error of a solve of a quartic, relative to max |T|. Measured: 2.1e-14
(nodal Dirichlet rows) to 6.6e-11 (ghost flux rows) on the 11x11 grid, 1.7e-14 to 8.5e-12 on
scattered nodes of the square, 3.3e-14 to 5.4e-11 on the disc."""
MIXED = {"right": "neumann", "top": ("robin", 1.0)}


def quartic(rng):
    """A random quartic f and its derivatives d(x, y, a, b) = d^(a+b) f / dx^a dy^b."""
    exponents, c = taylor_exponents(4), rng.normal(size=15)

    def f(x, y):
        return sum(ci * x ** a * y ** b for ci, (a, b) in zip(c, exponents))

    def d(x, y, p, q):
        return sum(ci * factorial(a) / factorial(a - p) * factorial(b) / factorial(b - q)
                   * x ** (a - p) * y ** (b - q)
                   for ci, (a, b) in zip(c, exponents) if a >= p and b >= q) + 0 * x

    return f, d


NODE_SETS = {"grid": lambda: sspheat.uniform_grid(9, 17, 1.0, 2.0),
             "scattered": lambda: sspheat.scattered_nodes(domains.disc(1.0), 0.15, seed=2)}


@pytest.mark.parametrize("engine", ["compiled", "numpy"])
@pytest.mark.parametrize("kernel", ["rsgf", "rgf"])
@pytest.mark.parametrize("node_set", sorted(NODE_SETS))
def test_order4_operators_reproduce_quartics(node_set, kernel, engine, rng):
    nodes = NODE_SETS[node_set]()
    ops = sspheat.ssph_operators(nodes, derivatives=tuple(DERIVATIVES), order=4, kernel=kernel,
                                 engine=engine)
    for _ in range(3):
        f, d = quartic(rng)
        values = f(*nodes.points.T)
        for name, terms in DERIVATIVES.items():
            exact = sum(d(*ops.points.T, *term) for term in terms)
            scale = max(np.abs(exact).max(), 1.0)
            np.testing.assert_allclose(ops[name] @ values, exact, rtol=0,
                                       atol=OPERATOR_RTOL * scale, err_msg=str(name))


def test_order4_reproduces_quartics_at_arbitrary_points_and_needs_order_4_for_them(rng):
    nodes = sspheat.scattered_nodes(domains.rectangle(1.0, 1.0), 0.1, seed=0)
    points = rng.uniform(0.0, 1.0, size=(200, 2))   # boundary neighbourhoods included
    f, d = quartic(rng)
    values = f(*nodes.points.T)
    ops = sspheat.ssph_operators(nodes, points, derivatives=("value", "dx", "laplacian"), order=4)
    for name, terms in (("value", [(0, 0)]), ("dx", [(1, 0)]), ("laplacian", [(2, 0), (0, 2)])):
        exact = sum(d(*points.T, *term) for term in terms)
        np.testing.assert_allclose(ops[name] @ values, exact, rtol=0,
                                   atol=OPERATOR_RTOL * max(np.abs(exact).max(), 1.0))
    order2 = sspheat.ssph_operators(nodes, points, derivatives=("laplacian",),
                                    stencil_policy="grow")
    exact = d(*points.T, 2, 0) + d(*points.T, 0, 2)
    assert np.abs(order2["laplacian"] @ values - exact).max() > 1e-3 * np.abs(exact).max()


ROW_KINDS = {"dirichlet nodal": (False, {}), "dirichlet ssph": (False, {"boundary_rows": "ssph"}),
             "constrained": (True, {"flux_rows": "constrained"}),
             "ghost": (True, {"flux_rows": "ghost"}), "plain": (True, {"flux_rows": "plain"})}
DOMAINS = {"grid": (domains.rectangle(1.0, 1.0), MIXED, lambda d: sspheat.uniform_grid(11, 11)),
           "square": (domains.rectangle(1.0, 1.0), MIXED,
                      lambda d: sspheat.scattered_nodes(d, 0.1, seed=0)),
           "disc": (domains.disc(1.0), {"circle": ("robin", 1.0)},
                    lambda d: sspheat.scattered_nodes(d, 0.1, seed=0))}


@pytest.mark.parametrize("rows", sorted(ROW_KINDS))
@pytest.mark.parametrize("where", sorted(DOMAINS))
def test_order4_solves_reproduce_a_quartic_with_every_kind_of_boundary_row(where, rows):
    domain, flux, make_nodes = DOMAINS[where]
    with_flux, options = ROW_KINDS[rows]
    p = problems.manufactured(QUARTIC, domain=domain, boundary=flux if with_flux else None)
    nodes = make_nodes(domain)
    sol = sspheat.solve_poisson(nodes, p.source, p.boundary, order=4, **options)
    exact = p.exact(*nodes.points.T)
    assert np.abs(sol.temperature - exact).max() <= SOLVE_RTOL * np.abs(exact).max()
    # and the field between the nodes, the gradient too, from the solution's own operators
    inner = nodes.points[nodes.interior][:40]
    np.testing.assert_allclose(sol.evaluate(inner), p.exact(*inner.T), rtol=0,
                               atol=OPERATOR_RTOL * np.abs(exact).max())
    np.testing.assert_allclose(sol.gradient(inner), np.column_stack(p.gradient(*inner.T)),
                               rtol=0, atol=OPERATOR_RTOL * np.abs(exact).max())


def test_the_constrained_gradient_rows_are_exact_for_quartics(rng):
    nodes = sspheat.scattered_nodes(domains.disc(1.0), 0.1, seed=1)
    parts = boundary_parts(nodes, {"circle": sspheat.Robin(1.0, 0.0)})
    f, d = quartic(rng)
    rows, mu = constrained_gradient(nodes, parts.flux, parts.normals, SSPHSettings(order=4))
    x, y = nodes.points[parts.flux].T
    # normalised coordinates: a k-th derivative is scale^k times the points' one
    source = (d(x, y, 2, 0) + d(x, y, 0, 2)) * nodes.scale ** 2
    exact = (parts.normals[:, 0] * d(x, y, 1, 0) + parts.normals[:, 1] * d(x, y, 0, 1))
    np.testing.assert_allclose((rows @ f(*nodes.points.T) + mu * source) / nodes.scale, exact,
                               rtol=0, atol=OPERATOR_RTOL * np.abs(exact).max())


ORDER4_RATE = 4.4
"""Least Eq. (15) rate in h of order 4 at its default support on T = e^(xy) sin y
(Dirichlet). Measured: 4.64 (rsgf) and 4.65 (rgf) on the 9x17, 17x33, 33x65 grids; 4.52 and
4.77 on scattered nodes of spacing 0.1, 0.05, 0.025 (seed 0). Margin: 5 % below the least,
and above the issue's goal of 3.8."""


@pytest.mark.parametrize("kernel", ["rsgf", "rgf"])
def test_order4_converges_at_fourth_order_on_grids_and_scattered_nodes(kernel):
    p = problems.manufactured("exp(x*y)*sin(y)")
    spacing = np.array([1 / 8, 1 / 16, 1 / 32])
    for node_sets in ([sspheat.uniform_grid(int(1 / h) + 1, int(2 / h) + 1, 1.0, 2.0)
                       for h in spacing],
                      [sspheat.scattered_nodes(p.domain, 0.8 * h, seed=0) for h in spacing]):
        errors = []
        for nodes in node_sets:
            sol = sspheat.solve_poisson(nodes, p.source, p.dirichlet, order=4, kernel=kernel)
            errors.append(sspheat.l2_error_percent(sol.temperature, p.exact(*nodes.points.T)))
        assert fitted_rate(spacing, errors) >= ORDER4_RATE, errors


def test_each_order_uses_its_default_support_and_stencil_policy_when_none_is_given():
    p = problems.example3()
    nodes = sspheat.uniform_grid(9, 17, 1.0, 2.0)
    two = sspheat.solve_poisson(nodes, p.source, p.dirichlet)
    four = sspheat.solve_poisson(nodes, p.source, p.dirichlet, order=4)
    assert (two.settings.support_factor, two.settings.stencil_policy) == (2.0, "raise")
    assert (four.settings.support_factor, four.settings.stencil_policy) == (2.5, "grow")
    assert four.grown.size > 0 and two.grown.size == 0   # the grid's edge supports at order 4
    assert np.all(sspheat.ssph_operators(nodes, at_nodes=nodes.interior, order=4).support_radius
                  >= DEFAULT_SUPPORT_FACTORS[4] * nodes.spacing[nodes.interior])
    given = sspheat.solve_poisson(nodes, p.source, p.dirichlet, order=4, support_factor=3.5,
                                  stencil_policy="raise")
    assert (given.settings.support_factor, given.grown.size) == (3.5, 0)
    assert [default_support_factor(k) for k in range(1, MAX_ORDER + 1)] == [
        DEFAULT_SUPPORT_FACTORS[k] for k in range(1, MAX_ORDER + 1)]
    assert [default_stencil_policy(k) for k in (2, 3, 4)] == ["raise", "grow", "grow"]
    # a setting at the old order's default follows a new order; a chosen one stays
    assert SSPHSettings().replace(order=4).support_factor == 2.5
    assert SSPHSettings(support_factor=3.0).replace(order=4).support_factor == 3.0


def test_order4_amg_solves_to_its_tighter_default_tolerance():
    p = problems.manufactured("exp(x*y)*sin(y)")
    nodes = sspheat.uniform_grid(33, 65, 1.0, 2.0)
    exact = p.exact(*nodes.points.T)
    amg, direct = (sspheat.solve_poisson(nodes, p.source, p.dirichlet, order=4, solver=s)
                   for s in ("amg", "direct"))
    assert (default_rtol(2), default_rtol(4)) == (1e-10, HIGH_ORDER_RTOL)
    assert amg.solve_info.solver.startswith("amg")
    # measured 6.6e-13 (9 iterations); rtol=1e-10 stopped at 4.6e-11, and at 129x257 left
    # 2.3 times the direct solver's error
    assert amg.solve_info.residual <= 10 * HIGH_ORDER_RTOL
    # measured: the direct solver's Eq. (15) error to 2e-6 relative
    errors = [sspheat.l2_error_percent(s.temperature, exact) for s in (amg, direct)]
    assert abs(errors[0] / errors[1] - 1.0) < 0.01


def test_order4_with_raise_names_the_support_that_suffices():
    p = problems.example3()
    nodes = sspheat.uniform_grid(9, 17, 1.0, 2.0)
    with pytest.raises(sspheat.StencilError, match="stencil_policy='grow'") as info:
        sspheat.solve_poisson(nodes, p.source, p.dirichlet, order=4, stencil_policy="raise")
    sufficient = info.value.sufficient_support_factor
    assert 3.0 < sufficient < 3.5   # a quartic needs five distinct x and y: beyond 3 spacings
    sspheat.ssph_operators(nodes, nodes.points[[info.value.index]], order=4,
                           support_factor=sufficient, stencil_policy="raise")


def test_a_grid_too_small_for_a_quartic_says_so():
    p = problems.example3()
    with pytest.raises(sspheat.StencilError, match="5 distinct coordinates along each axis"):
        sspheat.solve_poisson(sspheat.uniform_grid(4, 4), p.source, p.dirichlet, order=4)


def test_an_unmarked_edge_is_refused_at_order_4_although_its_supports_are_grown():
    grid = sspheat.uniform_grid(17, 17)
    x, y = grid.points.T
    boundary = grid.boundary & ~((y == 1.0) & (x > 0.0) & (x < 1.0))
    nodes = sspheat.NodeSet(grid.points, boundary)
    with pytest.raises(ValueError, match="stencil neighbours on one side"):
        sspheat.solve_poisson(nodes, lambda x, y: 2.0 + 0 * x, lambda x, y: x ** 2, order=4)


@pytest.mark.parametrize("order, error, match", [
    (0, ValueError, "order must be from 1 to 6, got 0"),
    (7, ValueError, "orders above 6 are not offered"),
    (4.0, TypeError, "order must be an integer"),
    ("4", TypeError, "order must be an integer"),
    (True, TypeError, "order must be an integer"),
    (None, TypeError, "order must be an integer"),
    (1, ValueError, "needs Taylor order 2, but order=1"),
])
def test_bad_orders_are_refused_with_a_clear_message(order, error, match):
    p = problems.example3()
    with pytest.raises(error, match=match):
        sspheat.solve_poisson(sspheat.uniform_grid(9, 9), p.source, p.dirichlet, order=order)


P3_RATES = (4.0, 3.0)
"""L2 and H1-seminorm rates in h of P3; asserted within 0.15. Measured on 9x17, 17x33,
33x65 with Neumann and Robin edges: 3.991 and 2.987 (5x9 to 17x33: 3.972, 2.966)."""


def test_p3_converges_at_its_rates_with_neumann_and_robin_edges():
    p = problems.manufactured("exp(x*y)*sin(y)", boundary={"left": "neumann",
                                                           "top": ("robin", 2.0),
                                                           "right": ("robin", 1.0)})
    n = np.array([9, 17, 33])
    results = [fem_reference.solve_poisson(p, k, 2 * k - 1, element="P3") for k in n]
    assert abs(fitted_rate(1 / (n - 1), [r.l2_error for r in results]) - P3_RATES[0]) <= 0.15
    assert abs(fitted_rate(1 / (n - 1), [r.h1_seminorm_error for r in results])
               - P3_RATES[1]) <= 0.15


def test_p3_solves_cubics_exactly_on_the_tensor_mesh_and_on_nodes():
    cubic = "x**3 - 2*x**2*y + x*y**2 + 0.5*y**3 + x*y - x + 1"
    p = problems.manufactured(cubic, boundary={"left": "neumann", "top": ("robin", 1.5)})
    res = fem_reference.solve_poisson(p, 5, 9, element="P3")
    assert res.max_nodal_error < 1e-12 and res.l2_error < 1e-12   # measured 1.1e-13, 8.7e-14
    q = problems.manufactured(cubic, domain=domains.l_shape())
    nodes = sspheat.scattered_nodes(q.domain, 0.2, seed=0)
    # measured 4.7e-15
    assert fem_reference.solve_on_nodes(q, nodes, element="P3").max_nodal_error < 1e-12


def test_p3_refuses_a_mesh_whose_cells_disagree_on_their_edge_dofs():
    mesh = fem_reference.tensor_mesh(5, 5)
    t = mesh.t.copy()
    t[:, ::2] = t[::-1, ::2]   # every other cell listed backwards: shared edges run both ways
    shuffled = MeshTri(mesh.p, t, sort_t=False)
    basis = fem_reference.solver.Basis(shuffled, fem_reference.solver.ElementTriP3())
    with pytest.raises(ValueError, match="do not list their vertices in increasing order"):
        fem_reference.solver._check_dof_locations(basis, "P3")
    fem_reference.solver._check_dof_locations(
        fem_reference.solver.Basis(mesh, fem_reference.solver.ElementTriP3()), "P3")
