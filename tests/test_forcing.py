"""Forcing by averaging (sspheat.equations.forcing): cell and kernel means of the source.

The means are checked against values computed without the code under test: analytic cell
averages of piecewise-constant sources on grids, exact polygon integrals of a polynomial over
scipy.spatial.Voronoi cells, and kernel means of a step by a one-dimensional integral.
"""

import numpy as np
import pytest
import shapely
from scipy.integrate import quad
from scipy.spatial import Voronoi

import sspheat
from sspheat import domains
from sspheat.approximation.kernels import get_kernel
from sspheat.equations import triangle_quadrature
from sspheat.equations.forcing import FORCINGS, TOLERANCE, forcing_values
from sspheat.geometry.cells import node_cells, node_region
from studies import _measure
from studies._common import cached_problem, fitted_rate


def step(s, height=2.0):
    """p = height H(x - s), with H(0) = 1."""
    return lambda x, y: np.where(np.asarray(x) >= s, height, 0.0) + 0.0 * np.asarray(y)


def length_beyond(low, high, s):
    """The length of [low, high] at or beyond s."""
    return np.clip(high - np.maximum(low, s), 0.0, None)


def grid_cell_bounds(values, h):
    """Each grid coordinate's dual interval [v - h/2, v + h/2] within the grid."""
    return np.maximum(values - h / 2, values.min()), np.minimum(values + h / 2, values.max())


def piecewise_constant(x, y):
    """Jumps on the node line x = 1/2 and midway between node lines, at y = 5/16, of the
    9 x 9 grid of the unit square (spacing 1/8)."""
    return 1.0 + step(0.5, 2.0)(x, y) + step(5 / 16, 3.0)(y, x)


def piecewise_constant_cell_means(x, y, h):
    (x0, x1), (y0, y1) = grid_cell_bounds(x, h), grid_cell_bounds(y, h)
    return (1.0 + 2.0 * length_beyond(x0, x1, 0.5) / (x1 - x0)
            + 3.0 * length_beyond(y0, y1, 5 / 16) / (y1 - y0))


def test_cell_means_of_a_piecewise_constant_source_on_a_grid_are_exact():
    nodes = sspheat.uniform_grid(9, 9)
    means = forcing_values(piecewise_constant, nodes, np.arange(len(nodes)), "cell")
    exact = piecewise_constant_cell_means(*nodes.points.T, 1 / 8)
    np.testing.assert_allclose(means, exact, rtol=0.0, atol=1e-13)
    # the jump at y = 5/16 lies on cell edges: those means are the nodal values
    assert set(np.round(means, 12)) == {1.0, 2.0, 3.0, 4.0, 5.0, 6.0}


def test_cell_forcing_solves_the_nodal_problem_with_the_exact_cell_means():
    nodes = sspheat.uniform_grid(9, 9)
    zero = lambda x, y: 0.0 * x   # noqa: E731
    cell = sspheat.solve_poisson(nodes, piecewise_constant, zero, forcing="cell")
    nodal = sspheat.solve_poisson(nodes, lambda x, y: piecewise_constant_cell_means(x, y, 1 / 8),
                                  zero)
    scale = np.max(np.abs(nodal.temperature))
    assert np.max(np.abs(cell.temperature - nodal.temperature)) <= 1e-12 * scale
    sampled = sspheat.solve_poisson(nodes, piecewise_constant, zero)
    assert np.max(np.abs(sampled.temperature - nodal.temperature)) > 1e-3 * scale


def step_problem(s):
    """p = 2 H(x - s) on the unit square, T = (x - s)^2 H(x - s), Dirichlet."""
    return sspheat.Problem("step", step(s), lambda x, y: np.where(x >= s, (x - s) ** 2, 0.0) + 0 * y,
                           a=1.0, b=1.0, smooth=False)


def test_cell_forcing_is_exact_for_a_jump_on_a_node_line():
    # measured (max nodal error, 17x17 ... 129x129): cell 1.7e-15 ... 1.1e-13; nodal
    # 1.1e-2 ... 1.3e-3 (rate 1.00)
    problem = step_problem(0.5)
    nodes = sspheat.uniform_grid(17, 17)
    exact = problem.exact(*nodes.points.T)
    errors = {f: np.max(np.abs(sspheat.solve_poisson(nodes, problem.source, problem.dirichlet,
                                                      forcing=f).temperature - exact))
              for f in ("nodal", "cell")}
    assert errors["cell"] <= 1e-12
    assert errors["nodal"] > 1e-3


def voronoi_cells(nodes, polygon):
    """Each node's Voronoi cell (scipy) clipped to ``polygon``, as shapely polygons."""
    far = 10.0 * np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]])   # bounds every node's cell
    voronoi = Voronoi(np.vstack([nodes.points, far]))
    cells = [shapely.Polygon(voronoi.vertices[voronoi.regions[voronoi.point_region[i]]])
             for i in range(len(nodes))]
    return shapely.intersection(np.array(cells), polygon)


def monomial_integral(polygon, a, b):
    """The integral of x^a y^b over a polygon, by Green's theorem: the line integral of
    x^(a+1) y^b / (a+1) dy along its edges, exact by Gauss-Legendre."""
    ring = np.asarray(shapely.geometry.polygon.orient(polygon).exterior.coords)
    t, w = np.polynomial.legendre.leggauss(8)
    t, w = (t + 1) / 2, w / 2
    start, end = ring[:-1, None, :], ring[1:, None, :]
    point = start + t[None, :, None] * (end - start)
    dy = (end - start)[..., 1]
    return float(np.sum(w * point[..., 0] ** (a + 1) * point[..., 1] ** b / (a + 1) * dy))


def test_cell_mean_of_a_polynomial_over_voronoi_cells_is_its_integral_over_the_area():
    domain = domains.l_shape()
    nodes = sspheat.scattered_nodes(domain, 0.2, seed=3)
    terms = {(0, 0): 1.0, (1, 0): 2.0, (0, 1): -1.0, (2, 0): 3.0, (1, 1): -2.0, (2, 1): 1.5,
             (0, 3): 0.5, (3, 1): -1.0}

    def polynomial(x, y):
        return sum(c * x**a * y**b for (a, b), c in terms.items())

    at = np.flatnonzero(~nodes.boundary | (np.arange(len(nodes)) % 3 == 0))
    means = forcing_values(polynomial, nodes, at, "cell")
    cells = voronoi_cells(nodes, shapely.Polygon(domain.outer.vertices))[at]
    exact = [sum(c * monomial_integral(cell, a, b) for (a, b), c in terms.items()) / cell.area
             for cell in cells]
    np.testing.assert_allclose(means, exact, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("domain, spacing", [(domains.disc(), 0.1),
                                             (domains.plate_with_hole(), 0.06)])
def test_voronoi_cells_are_scipys_clipped_to_the_domain(domain, spacing):
    nodes = sspheat.scattered_nodes(domain, spacing, seed=1)
    region = node_region(nodes)
    cells = node_cells(nodes, region)
    physical = shapely.affinity.affine_transform(
        region.polygon, [nodes.scale, 0, 0, nodes.scale, *nodes.origin])
    reference = shapely.area(voronoi_cells(nodes, physical))
    np.testing.assert_allclose(cells.area * nodes.scale**2, reference, rtol=1e-12)
    assert abs(cells.area.sum() - region.polygon.area) <= 1e-12 * region.polygon.area


def kernel_step_mean(distance, radius, kernel):
    """The kernel mean of H(x - x_i - distance) on a support of ``radius`` inside the
    domain: at radius r the step takes the arc |theta| < arccos(distance / r)."""
    h = radius / 2

    def arc(r):
        return 2.0 * np.arccos(np.clip(distance / r, -1.0, 1.0)) if r > 0 else 0.0

    weight = lambda r: kernel.shape(r / h) * r   # noqa: E731
    num = quad(lambda r: weight(r) * arc(r), 0, radius, points=[abs(distance)], limit=200)[0]
    return num / (2 * np.pi * quad(weight, 0, radius, limit=200)[0])


@pytest.mark.parametrize("kernel", ["rsgf", "wendland_c2"])
def test_kernel_mean_of_a_step_matches_its_radial_integral(kernel):
    nodes = sspheat.uniform_grid(9, 9)
    centre = np.flatnonzero(np.all(np.isclose(nodes.points, 0.5), axis=1))
    settings = sspheat.SSPHSettings(kernel=kernel)
    radius = settings.support_factor / 8
    for offset in (0.0, 0.03, 0.1, -0.17):
        mean = forcing_values(step(0.5 + offset, 1.0), nodes, centre, "kernel",
                              settings=settings)[0]
        expected = kernel_step_mean(offset, radius, get_kernel(kernel))
        # the budget: TOLERANCE of the jump
        assert abs(mean - expected) <= TOLERANCE, (offset, mean, expected)


def test_kernel_mean_is_clipped_to_the_domain():
    # at the corner (0, 0) the support keeps its quarter 0 < theta < pi / 2, over which
    # x + y = r (cos theta + sin theta) has the mean 2 int W r^2 dr / (pi / 2 int W r dr)
    nodes = sspheat.uniform_grid(9, 9)
    corner = np.flatnonzero(np.all(nodes.points == 0.0, axis=1))
    radius, shape = 2.0 / 8, get_kernel("rsgf").shape
    moment = [quad(lambda r: shape(2 * r / radius) * r ** k, 0, radius)[0] for k in (1, 2)]
    expected = 2.0 * moment[1] / (np.pi / 2 * moment[0])
    mean = forcing_values(lambda x, y: x + y, nodes, corner, "kernel")[0]
    assert abs(mean - expected) <= 1e-5 * expected   # measured 2.1e-6 of it


def test_disc_jump_converges_at_second_order_with_cell_forcing():
    # measured continuous L2 errors at 17x37, 33x73, 65x145 (RSGF): nodal 5.42e-4, 1.77e-4,
    # 4.79e-5; cell 1.10e-4, 3.07e-5, 6.58e-6 (FEM P1 on the same nodes: 1.57e-4 at 33x73,
    # 1.14e-5 at 65x145)
    problem = cached_problem("disc_jump")
    errors, spacing = [], []
    for nx, ny in ((17, 37), (33, 73), (65, 145)):
        nodes = sspheat.uniform_grid(nx, ny, problem.a, problem.b)
        result = _measure.solve("ssph-rsgf-cell", problem, nodes)
        errors.append(_measure.measure(problem, nodes, result,
                                       _measure.quadrature_on(nodes, problem.domain))
                      ["l2_continuous"])
        spacing.append(2.0 / (ny - 1))
    assert errors[-1] <= 1.2 * 6.58e-6
    assert fitted_rate(spacing, errors) >= 1.9   # measured 2.03


def test_unknown_forcing_is_refused_naming_the_choices():
    nodes = sspheat.uniform_grid(5, 5)
    with pytest.raises(ValueError, match="'nodal', 'cell', 'kernel'"):
        sspheat.solve_poisson(nodes, lambda x, y: 0 * x, lambda x, y: 0 * x, forcing="mean")
    assert FORCINGS == ("nodal", "cell", "kernel")


@pytest.mark.parametrize("forcing", ["cell", "kernel"])
def test_means_on_scattered_nodes_need_their_domain(forcing):
    domain = domains.disc()
    nodes = sspheat.scattered_nodes(domain, 0.25, seed=0)
    source = lambda x, y: x + y   # noqa: E731
    with pytest.raises(ValueError, match="give the node set the sspheat.domains.Domain"):
        forcing_values(source, nodes.replace(domain=None), nodes.interior, forcing)
    for wrong in (domains.disc(0.5), domains.disc(1.5)):   # the node set checks its domain
        with pytest.raises(ValueError):
            nodes.replace(domain=wrong)


def test_means_on_a_grid_default_to_its_bounding_rectangle():
    nodes = sspheat.uniform_grid(9, 5, a=2.0, b=1.0)
    source = lambda x, y: np.sin(3 * x) * np.exp(y)   # noqa: E731
    for forcing in ("cell", "kernel"):
        np.testing.assert_array_equal(
            forcing_values(source, nodes.replace(domain=None), nodes.interior, forcing),
            forcing_values(source, nodes, nodes.interior, forcing))


@pytest.mark.parametrize("forcing", ["cell", "kernel"])
def test_a_source_that_is_not_finite_bounded_or_piecewise_smooth_is_refused(forcing,
                                                                           monkeypatch):
    nodes = sspheat.uniform_grid(9, 9)
    gap = lambda x, y: np.where(np.abs(x - 0.3) < 0.03, np.nan, 1.0)   # noqa: E731
    with pytest.raises(ValueError, match=r"source\(x, y\) is not finite at \(0\.[23]"):
        forcing_values(gap, nodes, nodes.interior, forcing)
    with pytest.raises(ValueError, match="looks unbounded"):
        forcing_values(lambda x, y: 1.0 / (x - 0.3), nodes, nodes.interior, forcing)
    monkeypatch.setattr(triangle_quadrature, "MAX_ACTIVE", 10_000)
    noise = lambda x, y: np.sin(1e4 * x) * np.cos(1e4 * y)   # noqa: E731
    with pytest.raises(ValueError, match="not only along curves of jumps"):
        forcing_values(noise, nodes, nodes.interior, forcing)


def test_adaptive_quadrature_resolves_a_jump_to_its_tolerance():
    square = np.array([[[0, 0], [1, 0], [1, 1]], [[0, 0], [1, 1], [0, 1]]], float)
    disc = lambda points, owner: np.where(   # noqa: E731
        np.hypot(points[:, 0] - 0.4, points[:, 1] - 0.55) < 0.3, 1.0, 0.0)
    for tolerance in (1e-2, 1e-3):
        area = triangle_quadrature.integrate(square, np.zeros(2, int), 1, disc, tolerance)
        assert abs(area[0, 0] - np.pi * 0.09) <= tolerance
