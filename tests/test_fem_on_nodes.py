"""The FEM reference on the same scattered nodes as SSPH, on domains other than the rectangle."""

import numpy as np
import pytest

import fem_reference
import sspheat
from sspheat import domains, problems

DOMAINS = {"annulus": domains.annulus(0.5, 1.0), "l_shape": domains.l_shape(),
           "plate": domains.plate_with_hole(1.0, 1.0, 0.25), "disc": domains.disc(1.0)}


def quadratic(x, y):
    return 1.0 + x - 2 * y + x**2 + 2 * y**2 + 0.5 * x * y


def quadratic_problem(domain):
    # Txx + Tyy = 2 + 4
    return problems.Problem("quadratic", lambda x, y: np.full(np.shape(x), 6.0), quadratic,
                            domain=domain)


@pytest.mark.parametrize("name", sorted(DOMAINS))
def test_node_mesh_has_the_nodes_as_vertices_and_fills_the_domain(name):
    domain = DOMAINS[name]
    nodes = sspheat.scattered_nodes(domain, 0.1, seed=2)
    mesh = fem_reference.node_mesh(nodes, domain)
    np.testing.assert_array_equal(mesh.p.T, nodes.points)
    assert np.all(domain.contains(mesh.p[:, mesh.t].mean(axis=1).T))
    on_boundary = np.zeros(len(nodes), bool)
    on_boundary[mesh.boundary_nodes()] = True
    np.testing.assert_array_equal(on_boundary, nodes.boundary)
    p, t = mesh.p, mesh.t
    area = 0.5 * np.abs((p[0, t[1]] - p[0, t[0]]) * (p[1, t[2]] - p[1, t[0]])
                        - (p[1, t[1]] - p[1, t[0]]) * (p[0, t[2]] - p[0, t[0]])).sum()
    # polygonal boundaries are exact; a circle of n nodes is an inscribed n-gon, which misses
    # about 2 pi^2 / (3 n^2) of its area (the plate's hole, 16 nodes: 0.6 % of the plate)
    assert area == pytest.approx(domain.area, rel=1e-2)


@pytest.mark.parametrize("name", ["annulus", "l_shape"])
def test_a_quadratic_is_solved_exactly_on_the_same_nodes(name):
    problem = quadratic_problem(DOMAINS[name])
    nodes = sspheat.scattered_nodes(problem.domain, 0.08, seed=1)
    exact = quadratic(*nodes.points.T)
    sol = sspheat.solve_poisson(nodes, problem.source, problem.dirichlet)
    np.testing.assert_allclose(sol.temperature, exact, atol=1e-9)
    fem = fem_reference.solve_on_nodes(problem, nodes, element="P2")
    np.testing.assert_allclose(fem.nodal_temperature, exact, atol=1e-9)
    assert fem.l2_error < 1e-10


def test_fem_on_nodes_converges_at_its_orders_on_the_annulus():
    """Measured on annulus_smooth, h = 0.1, 0.05, 0.025 (279 to 3,949 nodes): continuous L2
    rates in N^(-1/2) of 2.14 (P1) and 3.20 (P2); SSPH's Eq. (15) rate 2.78."""
    p = problems.annulus_smooth()
    sizes, errors = [], {"P1": [], "P2": [], "ssph": []}
    for h in (0.1, 0.05, 0.025):
        nodes = sspheat.scattered_nodes(p.domain, h, seed=0)
        sizes.append(len(nodes))
        for element in ("P1", "P2"):
            errors[element].append(fem_reference.solve_on_nodes(p, nodes, element).l2_error)
        sol = sspheat.solve_poisson(nodes, p.source, p.dirichlet)
        errors["ssph"].append(sspheat.l2_error_percent(sol.temperature, p.exact(*nodes.points.T)))
    for method, low in (("P1", 1.9), ("P2", 2.9), ("ssph", 1.8)):
        rate = -np.polyfit(0.5 * np.log(sizes), np.log(errors[method]), 1)[0]
        assert rate > low, (method, rate)


def test_a_node_set_whose_boundary_is_not_the_domains_is_refused():
    domain = DOMAINS["disc"]
    nodes = sspheat.scattered_nodes(domain, 0.1, seed=0)
    wrong = sspheat.NodeSet(nodes.points, nodes.boundary & (nodes.points[:, 0] > 0))
    with pytest.raises(ValueError, match="does not match the node set"):
        fem_reference.node_mesh(wrong, domain)
    with pytest.raises(ValueError, match="unknown element 'Q1'"):
        fem_reference.solve_on_nodes(quadratic_problem(domain), nodes, element="Q1")


def test_nodes_that_fill_only_part_of_the_domain_are_refused():
    nodes = sspheat.scattered_nodes(domains.disc(1.0), 0.1, seed=0)
    with pytest.raises(ValueError, match="the nodes do not fill the domain"):
        fem_reference.solve_on_nodes(problems.disc_exp_xy(radius=1.1), nodes)


def test_error_quadrature_refuses_a_mesh_over_the_l_shapes_notch():
    import skfem

    square = skfem.MeshTri.init_tensor(np.linspace(-1, 1, 9), np.linspace(-1, 1, 9))
    quad = fem_reference.ErrorQuadrature(square, intorder=4)
    with pytest.raises(ValueError, match="mesh the problem's domain"):
        quad.l2_error(np.zeros(len(quad.points)), problems.l_shape_corner())


def test_second_probe_inputs_are_refused_with_a_message():
    with pytest.raises(ValueError, match="seed must be at least 0"):
        sspheat.scattered_nodes(domains.disc(), 0.1, seed=-1)
    with pytest.raises(TypeError, match="spacing\\(x, y\\) must be an array of real numbers"):
        sspheat.scattered_nodes(domains.disc(), lambda x, y: np.full(x.shape, "0.1"))
    with pytest.raises(ValueError, match="rescale it"):
        domains.rectangle(1e308, 1e308)
    with pytest.raises(ValueError, match="smoothing length h must be finite and > 0"):
        sspheat.kernels.get_kernel("rgf").weight(np.array([0.1]), 0.0)


def _jittered_square_mesh():
    """A mesh of the unit square with jittered interior vertices and every cell cut along
    the same diagonal: not the Delaunay triangulation of its vertices (checked where used)."""
    import skfem

    mesh = skfem.MeshTri.init_tensor(np.linspace(0, 1, 7), np.linspace(0, 1, 7))
    p = mesh.p.copy()
    inside = (p > 0).all(axis=0) & (p < 1).all(axis=0)
    p[:, inside] += np.random.default_rng(3).uniform(-0.04, 0.04, (2, int(inside.sum())))
    return skfem.MeshTri(p, mesh.t)


def test_a_mesh_made_node_set_is_solved_on_its_own_mesh():
    from scipy.spatial import Delaunay

    mesh = _jittered_square_mesh()
    nodes = sspheat.mesh_nodes(mesh.with_defaults())
    np.testing.assert_array_equal(nodes.cells, mesh.t.T)
    problem = quadratic_problem(domains.rectangle(1.0, 1.0))
    fem = fem_reference.solve_on_nodes(problem, nodes, element="P1")
    np.testing.assert_array_equal(fem.basis.mesh.t, mesh.t)
    np.testing.assert_array_equal(fem.points, nodes.points)
    # the nodes' own triangulation differs from the mesh, so the test above can fail
    delaunay = {tuple(sorted(c)) for c in Delaunay(nodes.points).simplices.tolist()}
    assert delaunay != {tuple(sorted(c)) for c in mesh.t.T.tolist()}
    # a node set without its cells is triangulated anew
    plain = sspheat.NodeSet(nodes.points, nodes.boundary)
    assert plain.cells is None
    assert not np.array_equal(fem_reference.node_mesh(plain, problem.domain).t, mesh.t)


def test_a_quad_mesh_gives_two_triangles_a_quad_and_is_solved_on_them():
    import skfem

    quads = skfem.MeshQuad().refined(3).with_defaults()
    nodes = sspheat.mesh_nodes(quads)
    assert nodes.cells.shape == (2 * quads.t.shape[1], 3)
    problem = quadratic_problem(domains.rectangle(1.0, 1.0))
    fem = fem_reference.solve_on_nodes(problem, nodes, element="P2")
    # scikit-fem orders each triangle's vertices; the triangles themselves are the same
    np.testing.assert_array_equal(fem.basis.mesh.t.T, np.sort(nodes.cells, axis=1))
    np.testing.assert_allclose(fem.nodal_temperature, quadratic(*nodes.points.T), atol=1e-9)
    # a non-convex quad is split through its reflex vertex (1 here): both halves keep the
    # quad's orientation and cover its area
    dart = np.array([[0.0, 0.0], [0.4, 0.4], [1.0, 0.0], [0.4, 1.0]])
    split = sspheat.geometry.node_generation.mesh_triangles(dart, [np.array([[0, 1, 2, 3]])])
    np.testing.assert_array_equal(split, [[0, 1, 3], [1, 2, 3]])


def test_node_set_cells_are_checked_and_read_only():
    points = sspheat.uniform_grid(3, 3).points
    boundary = np.arange(9) != 4
    good = np.array([[0, 1, 4], [1, 2, 4]])
    nodes = sspheat.NodeSet(points, boundary, cells=good)
    with pytest.raises(ValueError, match="read-only"):
        nodes.cells[0, 0] = 5
    for cells, error, match in [
            (good[:, :2], ValueError, r"shape \(K, 3\)"),
            (np.zeros((0, 3), int), ValueError, r"shape \(K, 3\) with K >= 1"),
            (good + 0.0, TypeError, "integer vertex indices"),
            (good + 8, ValueError, "run from 0 to 8"),
            (good - 1, ValueError, r"cell 0 has vertices \[-1, 0, 3\]")]:
        with pytest.raises(error, match=match):
            sspheat.NodeSet(points, boundary, cells=cells)


@pytest.mark.parametrize("change, error, match", [
    (lambda c: np.where(c == 4, 7, c), ValueError, r"vertices \[0, 1, 7\].* numbered 0 to 4"),
    (lambda c: np.where(c == 4, -1, c), ValueError, r"vertices \[0, 1, -1\]"),
    (lambda c: c + 0.5, TypeError, "must hold integer vertex indices, got float64"),
])
def test_a_meshio_mesh_with_bad_cell_indices_is_refused(change, error, match):
    import meshio

    points = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0.5, 0.5]])
    cells = np.array([[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]])
    mesh = meshio.Mesh(points, [("triangle", change(cells))])
    for read in (domains.from_mesh, sspheat.mesh_nodes):
        with pytest.raises(error, match=match):
            read(mesh)


@pytest.mark.parametrize("domain", [None, "disc", (1.0, 2.0)])
def test_node_mesh_needs_a_domain(domain):
    nodes = sspheat.scattered_nodes(DOMAINS["disc"], 0.2, seed=0)
    with pytest.raises(TypeError, match="domain must be a sspheat.domains.Domain .* got"):
        fem_reference.node_mesh(nodes, domain)


def _regular_polygon(sides):
    angle = np.linspace(0.0, 2 * np.pi, sides + 1)[:-1]
    return domains.polygon(np.column_stack([np.cos(angle), np.sin(angle)]),
                           tags=[f"e{k}" for k in range(sides)])


@pytest.mark.parametrize("sides", [6, 12, 30, 36, 40])
def test_node_mesh_accepts_the_packages_own_regular_polygon_nodes(sides):
    """The boundary nodes along each straight edge are collinear: Delaunay closed the hull
    with flat slivers of them, refused as "degenerate triangles" before."""
    polygon = _regular_polygon(sides)
    nodes = sspheat.scattered_nodes(polygon, 0.05, seed=0)
    mesh = fem_reference.node_mesh(nodes, polygon)
    np.testing.assert_array_equal(mesh.p.T, nodes.points)
    on_boundary = np.zeros(len(nodes), bool)
    on_boundary[mesh.boundary_nodes()] = True
    np.testing.assert_array_equal(on_boundary, nodes.boundary)


@pytest.mark.parametrize("sides", [6, 40])
def test_fem_on_regular_polygon_nodes_converges_at_second_order(sides):
    """Measured (exp(x*y)*sin(y), Neumann on all edges but one, h = 0.1, 0.05, 0.025): nodal
    errors 0.27, 0.073, 0.016 % (6-gon) and 0.60, 0.13, 0.032 % (40-gon), rates in h of
    1.88-2.24; asserted above 1.6."""
    polygon = _regular_polygon(sides)
    p = problems.manufactured("exp(x*y)*sin(y)", domain=polygon,
                              boundary={f"e{k}": "neumann" for k in range(1, sides)})
    errors = [fem_reference.solve_on_nodes(p, sspheat.scattered_nodes(polygon, h, seed=0))
              .l2_nodal_percent for h in (0.1, 0.05, 0.025)]
    rates = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(rates > 1.6), (errors, rates)


@pytest.mark.parametrize("sides, tags, spacing", [(30, 2, 0.05), (36, 2, 0.05), (40, 2, 0.1),
                                                   (40, 2, 0.05), (48, 2, 0.05), (2000, 1, 0.1),
                                                   (2000, 4, 0.05)])
def test_fem_runs_on_the_packages_own_nodes_whose_facets_span_vertices(sides, tags, spacing):
    """Re-probe 4, NW2: boundary facets between nodes spaced along a chain of edges span its
    vertices (within a tag: not corners), refused before as 'not on one piece' of the
    boundary. Measured nodal errors (exp(x*y)*sin(y), Neumann on 'a' with several tags):
    0.024-0.22 %; asserted below 0.3 %."""
    angle = np.linspace(0.0, 2 * np.pi, sides + 1)[:-1]
    polygon = domains.polygon(np.column_stack([np.cos(angle), np.sin(angle)]),
                              tags=np.repeat(list("abcd"[:tags]), sides // tags).tolist())
    p = problems.manufactured("exp(x*y)*sin(y)", domain=polygon,
                              boundary={"a": "neumann"} if tags > 1 else None)
    nodes = sspheat.scattered_nodes(polygon, spacing, seed=0)
    assert fem_reference.solve_on_nodes(p, nodes).l2_nodal_percent < 0.3
