"""SSPH with Neumann, Robin, insulated, heat-flux and convective boundaries (issue 10)."""

import numpy as np
import pytest

import sspheat
from sspheat import domains
from sspheat.equations.boundary_rows import FLUX_ROWS


def quadratic(x, y):
    return 1.0 + 3.0 * x - 2.0 * y + x * x - x * y + 2.0 * y * y


def quadratic_gradient(x, y):
    return 3.0 + 2.0 * x - y, -2.0 - x + 4.0 * y


def six(x, y):   # the Laplacian of the quadratic
    return np.full(np.shape(x), 6.0)


def normal_derivative(gradient, normal):
    def g(x, y):
        gx, gy = gradient(x, y)
        nx, ny = normal(x, y)
        return gx * nx + gy * ny
    return g


def robin_data(alpha, exact, gradient, normal):
    dn = normal_derivative(gradient, normal)
    return lambda x, y: dn(x, y) + alpha * exact(x, y)


def radial(x, y):
    r = np.hypot(x, y)
    return x / r, y / r


def constant_normal(nx, ny):
    return lambda x, y: (np.full(np.shape(x), nx), np.full(np.shape(x), ny))


RECTANGLE = sspheat.scattered_nodes(domains.rectangle(1.0, 1.0), 0.1, seed=3)


def rectangle_conditions(exact, gradient):
    return {"left": sspheat.Dirichlet(exact), "bottom": sspheat.Dirichlet(exact),
            "right": sspheat.Neumann(normal_derivative(gradient, constant_normal(1.0, 0.0))),
            "top": sspheat.Robin(1.5, robin_data(1.5, exact, gradient, constant_normal(0.0, 1.0)))}


def split_disc(spacing=0.12, seed=2):
    """Scattered disc nodes with the circle split into 'upper' (y > 0) and 'lower'."""
    disc = sspheat.scattered_nodes(domains.disc(1.0), spacing, seed=seed)
    tags = np.where(disc.boundary, np.where(disc.points[:, 1] > 0, "upper", "lower"), "")
    return sspheat.NodeSet(disc.points, disc.boundary, tags, disc.normals)


@pytest.mark.parametrize("flux_rows", FLUX_ROWS)
def test_quadratic_with_neumann_and_robin_edges_on_the_rectangle(flux_rows):
    sol = sspheat.solve_poisson(RECTANGLE, six, rectangle_conditions(quadratic, quadratic_gradient),
                                flux_rows=flux_rows)
    np.testing.assert_allclose(sol.temperature, quadratic(*RECTANGLE.points.T), atol=1e-10)


@pytest.mark.parametrize("flux_rows", FLUX_ROWS)
def test_quadratic_with_a_neumann_edge_on_the_disc(flux_rows):
    nodes = split_disc()
    boundary = {"upper": sspheat.Dirichlet(quadratic),
                "lower": sspheat.Neumann(normal_derivative(quadratic_gradient, radial))}
    sol = sspheat.solve_poisson(nodes, six, boundary, flux_rows=flux_rows)
    np.testing.assert_allclose(sol.temperature, quadratic(*nodes.points.T), atol=1e-10)


@pytest.mark.parametrize("flux_rows", FLUX_ROWS)
def test_quadratic_with_a_robin_edge_everywhere_on_the_disc(flux_rows):
    nodes = sspheat.scattered_nodes(domains.disc(1.0), 0.12, seed=2)
    boundary = {"circle": sspheat.Robin(2.0, robin_data(2.0, quadratic, quadratic_gradient,
                                                        radial))}
    sol = sspheat.solve_poisson(nodes, six, boundary, flux_rows=flux_rows)
    np.testing.assert_allclose(sol.temperature, quadratic(*nodes.points.T), atol=1e-10)


def test_the_corner_rule_is_what_makes_mixed_corners_exact(monkeypatch):
    # with every node's own (bisector) normal at the corners, a quadratic is no longer reproduced
    from sspheat.equations import boundary_rows

    exact = sspheat.solve_poisson(RECTANGLE, six, rectangle_conditions(quadratic,
                                                                       quadratic_gradient))
    assert exact.temperature.size == len(RECTANGLE)
    none = np.zeros(0, dtype=int)
    monkeypatch.setattr(boundary_rows, "_corners", lambda *args: (
        none, np.zeros((0, 2)), none, np.zeros((0, 2), dtype=int)))
    naive = sspheat.solve_poisson(RECTANGLE, six, rectangle_conditions(quadratic,
                                                                       quadratic_gradient))
    assert np.abs(naive.temperature - quadratic(*RECTANGLE.points.T)).max() > 1e-3


def test_corners_next_to_dirichlet_edges_are_dirichlet():
    parts = sspheat.equations.boundary_rows.boundary_parts(RECTANGLE,
                                                 rectangle_conditions(quadratic,
                                                                      quadratic_gradient))
    corners = RECTANGLE.points[parts.corners].tolist()
    assert sorted(corners) == [[0.0, 0.0], [0.0, 1.0], [1.0, 0.0], [1.0, 1.0]]
    fixed = RECTANGLE.points[parts.dirichlet].tolist()
    assert [1.0, 0.0] in fixed and [0.0, 1.0] in fixed   # right / top corners meet Dirichlet edges
    robin_corner = parts.flux[np.all(RECTANGLE.points[parts.flux] == [1.0, 1.0], axis=1)]
    assert robin_corner.size == 1
    np.testing.assert_allclose(parts.normals[parts.flux == robin_corner[0]], [[0.0, 1.0]])


def plate(boundary):
    nodes = sspheat.uniform_grid(11, 11)
    return nodes, sspheat.solve_poisson(nodes, lambda x, y: 0 * x, boundary,
                                        stencil_policy="grow")


def test_heat_flowing_in_warms_the_body():
    zero = sspheat.Dirichlet(0.0)
    for q, sign in ((5.0, 1.0), (-5.0, -1.0)):
        nodes, sol = plate({"left": zero, "bottom": zero, "right": zero,
                            "top": sspheat.HeatFlux(q, conductivity=2.0)})
        inside = sol.temperature[nodes.interior]
        assert np.all(sign * inside > 0)


def test_convection_to_a_colder_fluid_cools_the_body():
    wall = sspheat.Dirichlet(1.0)
    nodes, sol = plate({"left": wall, "bottom": wall, "right": sspheat.Insulated(),
                        "top": sspheat.Convection(h=3.0, T_inf=0.0)})
    assert np.all(sol.temperature[nodes.interior] < 1.0)
    assert np.all(sol.temperature > 0.0)
    # a hotter fluid warms it instead
    nodes, hot = plate({"left": wall, "bottom": wall, "right": sspheat.Insulated(),
                        "top": sspheat.Convection(h=3.0, T_inf=2.0)})
    assert np.all(hot.temperature[nodes.interior] > 1.0)


def test_insulated_edges_leave_a_uniform_temperature():
    wall = sspheat.Dirichlet(0.7)
    ins = sspheat.Insulated()
    nodes, sol = plate({"left": wall, "bottom": ins, "right": ins, "top": ins})
    np.testing.assert_allclose(sol.temperature, 0.7, atol=1e-12)


def annulus_convection_case(spacing):
    """T = e^x cos y + x^2 y on the annulus (0.5, 1): exact inner wall, outer wall convecting."""
    exact = lambda x, y: np.exp(x) * np.cos(y) + x**2 * y
    gradient = lambda x, y: (np.exp(x) * np.cos(y) + 2 * x * y, -np.exp(x) * np.sin(y) + x**2)
    h = 2.0
    # -dT/dn = h (T - T_inf)  <=>  T_inf = T + (dT/dn) / h
    t_inf = lambda x, y: exact(x, y) + normal_derivative(gradient, radial)(x, y) / h
    nodes = sspheat.scattered_nodes(domains.annulus(0.5, 1.0), spacing, seed=0)
    sol = sspheat.solve_poisson(nodes, lambda x, y: 2.0 * y,
                                {"inner": sspheat.Dirichlet(exact),
                                 "outer": sspheat.Convection(h=h, T_inf=t_inf)})
    return len(nodes), sspheat.l2_error_percent(sol.temperature, exact(*nodes.points.T))


def test_convergence_rate_with_a_convective_edge():
    # measured (default rows): 1.03e-1, 2.57e-2, 6.59e-3 % at N = 279, 1034, 3949: rate 2.09
    # in N^(-1/2); threshold 1.9 (margin 0.2) and each error at most 30 % of the previous
    cases = [annulus_convection_case(s) for s in (0.1, 0.05, 0.025)]
    n, err = (np.array(v) for v in zip(*cases))
    rate = np.polyfit(np.log(n ** -0.5), np.log(err), 1)[0]
    assert rate >= 1.9, (n, err, rate)
    assert np.all(err[1:] <= 0.3 * err[:-1]), err


def test_insulated_pipe():
    # T = T_in + B ln(r / r_in), B from -dT/dr = h (T - T_inf) at r_out
    r_in, r_out, t_in, t_inf, h = 0.5, 1.0, 1.0, 0.0, 2.0
    B = -h * (t_in - t_inf) / (1.0 / r_out + h * np.log(r_out / r_in))
    nodes = sspheat.scattered_nodes(domains.annulus(r_in, r_out), 0.05, seed=0)
    sol = sspheat.solve_poisson(nodes, lambda x, y: 0 * x,
                                {"inner": sspheat.Dirichlet(t_in),
                                 "outer": sspheat.Convection(h=h, T_inf=t_inf)})
    exact = t_in + B * np.log(np.hypot(*nodes.points.T) / r_in)
    # measured 2.93e-2 %; the plain rows give 6.91e-2 %
    assert sspheat.l2_error_percent(sol.temperature, exact) < 3.2e-2


GRID = sspheat.uniform_grid(6, 6)
ZERO = sspheat.Dirichlet(0.0)


@pytest.mark.parametrize("boundary, error, match", [
    ({"left": ZERO, "bottom": ZERO, "right": ZERO}, ValueError, r"\['top'\] have no condition"),
    ({"left": ZERO, "bottom": ZERO, "right": ZERO, "top": ZERO, "hole": ZERO}, ValueError,
     r"\['hole'\] that no boundary node carries"),
    ({t: sspheat.Insulated() for t in ("left", "bottom", "right", "top")}, ValueError,
     "fixes the temperature level"),
    ({"left": ZERO, "bottom": ZERO, "right": ZERO,
      "top": sspheat.Neumann(lambda x, y: np.where(x > 0.5, np.nan, 0.0))}, ValueError, "NaN"),
    ({"left": ZERO, "bottom": ZERO, "right": ZERO, "top": lambda x, y: x}, TypeError,
     "wrap it as sspheat.Dirichlet"),
])
def test_bad_boundary_conditions_are_refused(boundary, error, match):
    with pytest.raises(error, match=match):
        sspheat.solve_poisson(GRID, six, boundary)


def test_flux_nodes_without_normals_are_refused():
    nodes = sspheat.NodeSet(GRID.points, GRID.boundary, GRID.tags)   # no normals
    with pytest.raises(ValueError, match="Neumann or Robin condition but no normal"):
        sspheat.solve_poisson(nodes, six, {"left": ZERO, "bottom": ZERO, "right": ZERO,
                                           "top": sspheat.Insulated()})
    # Dirichlet problems need no normals
    sspheat.solve_poisson(nodes, six, {t: ZERO for t in ("left", "bottom", "right", "top")})


def test_unknown_flux_rows_are_refused():
    with pytest.raises(ValueError, match="unknown flux_rows 'ghosts'"):
        sspheat.solve_poisson(GRID, six, quadratic, flux_rows="ghosts")


def test_a_mapping_of_dirichlet_conditions_equals_the_callable():
    by_tag = {t: sspheat.Dirichlet(quadratic) for t in ("left", "bottom", "right", "top")}
    a = sspheat.solve_poisson(GRID, six, quadratic).temperature
    b = sspheat.solve_poisson(GRID, six, boundary=by_tag).temperature
    np.testing.assert_array_equal(a, b)


def test_ghost_solution_exposes_its_ghosts():
    sol = sspheat.solve_poisson(RECTANGLE, six, rectangle_conditions(quadratic,
                                                                     quadratic_gradient),
                                flux_rows="ghost")
    assert sol.ghosts.shape == (sol.ghost_temperature.size, 2) and sol.ghosts.shape[0] > 0
    np.testing.assert_allclose(sol.ghost_temperature, quadratic(*sol.ghosts.T), atol=1e-9)
    unknowns = np.concatenate([sol.temperature[sol.unknowns], sol.ghost_temperature])
    np.testing.assert_allclose(sol.matrix @ unknowns, sol.rhs, atol=1e-9)


def test_the_former_keyword_dirichlet_still_works_with_a_warning():
    with pytest.warns(DeprecationWarning, match="now 'boundary'"):
        old = sspheat.solve_poisson(GRID, six, dirichlet=quadratic).temperature
    np.testing.assert_array_equal(old, sspheat.solve_poisson(GRID, six, quadratic).temperature)
    with pytest.raises(TypeError, match="give the boundary conditions once"):
        sspheat.solve_poisson(GRID, six, quadratic, dirichlet=quadratic)
    with pytest.raises(TypeError, match="needs the boundary conditions"):
        sspheat.solve_poisson(GRID, six)
