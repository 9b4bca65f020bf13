"""Flux (Neumann / Robin) boundaries give no silent wrong answers (issue 13, probe B1-B3, W1-W4, W20)."""

import numpy as np
import pytest

import sspheat
from sspheat import domains, problems
from sspheat.equations import boundary_rows

L_TAGS = ["bottom", "left", "reentrant", "right", "top"]


def _error(nodes, problem, **options):
    sol = sspheat.solve_poisson(nodes, problem.source, problem.boundary, **options)
    return sspheat.l2_error_percent(sol.temperature, problem.exact(*nodes.points.T))


@pytest.mark.parametrize("seed", [0, 1])
def test_neumann_at_the_reentrant_corner_is_accurate(seed):
    # the corner row used one edge's normal with the bisector's datum: 6.5 % (seed 0) and
    # 92 % (seed 1); summing both edges' conditions gives 0.0040 and 0.0056 % (FEM P1 0.011 %)
    L = problems.l_shape_corner().domain
    nodes = sspheat.scattered_nodes(L, 0.05, seed=seed)
    p = problems.manufactured("exp(x)*cos(y)", domain=L, boundary={"reentrant": "neumann"})
    assert _error(nodes, p) < 0.02


def test_neumann_on_every_edge_but_one_of_the_l_shape():
    # was 10, 185, 58 % at spacings 0.1, 0.05, 0.025; now 0.16, 0.027, 0.036 %
    L = problems.l_shape_corner().domain
    p = problems.manufactured("exp(x)*cos(y)", domain=L,
                              boundary={t: "neumann" for t in L_TAGS if t != "bottom"})
    assert _error(sspheat.scattered_nodes(L, 0.05, seed=0), p) < 0.1


def test_a_constant_flux_around_a_corner_within_one_tag_is_exact():
    # T = x - y on the L-shape: dT/dn = 1 on both edges of the re-entrant corner
    L = problems.l_shape_corner().domain
    nodes = sspheat.scattered_nodes(L, 0.1, seed=0)
    exact = lambda x, y: x - y
    bc = {t: sspheat.Dirichlet(exact) for t in L_TAGS if t != "reentrant"}
    bc["reentrant"] = sspheat.HeatFlux(2.0, conductivity=2.0)
    sol = sspheat.solve_poisson(nodes, lambda x, y: 0 * x, bc)
    np.testing.assert_allclose(sol.temperature, exact(*nodes.points.T), atol=1e-10)


def _grid_with(normals):
    g = sspheat.uniform_grid(17, 17)
    return sspheat.NodeSet(g.points, g.boundary, tags=g.tags, normals=normals)


QUADRATIC = {"left": sspheat.Dirichlet(lambda x, y: x**2 + y**2),
             "bottom": sspheat.Dirichlet(lambda x, y: x**2 + y**2),
             "right": sspheat.Dirichlet(lambda x, y: x**2 + y**2),
             "top": sspheat.Neumann(lambda x, y: 2 * y)}


@pytest.mark.parametrize("change, message", [
    (lambda n: -n, "points into the domain"),
    (lambda n: n[:, ::-1] * [1, -1], "degrees from perpendicular"),   # tangents
    (lambda n: n @ np.array([[np.cos(0.6), np.sin(0.6)], [-np.sin(0.6), np.cos(0.6)]]),
     "34.4 degrees from perpendicular")])
def test_wrong_normals_on_flux_nodes_are_refused(change, message):
    # inward normals gave 57 % silently, tangents "Factor is exactly singular"
    g = sspheat.uniform_grid(17, 17)
    nodes = _grid_with(change(g.normals))
    with pytest.raises(ValueError, match=message):
        sspheat.solve_poisson(nodes, lambda x, y: 4 + 0 * x, QUADRATIC, stencil_policy="grow")


def test_wrong_normals_on_dirichlet_nodes_do_not_matter():
    g = sspheat.uniform_grid(9, 9)
    flipped = sspheat.NodeSet(g.points, g.boundary, tags=g.tags, normals=-g.normals)
    sol = sspheat.solve_poisson(flipped, lambda x, y: 4 + 0 * x, lambda x, y: x**2 + y**2)
    np.testing.assert_allclose(sol.temperature, (g.points ** 2).sum(axis=1), atol=1e-10)


def test_rotated_normals_on_a_disc_are_refused():
    disc = sspheat.scattered_nodes(domains.disc(), 0.1, seed=0)
    angle = np.radians(34.0)
    rotation = np.array([[np.cos(angle), np.sin(angle)], [-np.sin(angle), np.cos(angle)]])
    nodes = sspheat.NodeSet(disc.points, disc.boundary, tags=disc.tags,
                            normals=disc.normals @ rotation)
    with pytest.raises(ValueError, match="boundary node .* degrees from perpendicular"):
        sspheat.solve_poisson(nodes, lambda x, y: 4 + 0 * x,
                              {t: sspheat.Robin(1.0, 0.0) for t in set(disc.tags[disc.boundary])})


@pytest.mark.parametrize("domain", [domains.rectangle(1, 2), domains.disc(), domains.annulus(),
                                    domains.l_shape(), domains.plate_with_hole()])
def test_generated_normals_pass_the_checks(domain):
    for spacing in (0.1, 0.025):
        nodes = sspheat.scattered_nodes(domain, spacing, seed=0)
        boundary_rows.check_normal_directions(nodes, np.flatnonzero(nodes.boundary))


SQUARE = domains.polygon([(0, 0), (1, 0), (1, 1), (0, 1)], tags=list("brtl"))


def _all_robin(alpha, spacing=0.05):
    nodes = sspheat.scattered_nodes(SQUARE, spacing, seed=0)
    return nodes, problems.manufactured("exp(x*y)", domain=SQUARE,
                                        boundary={t: ("robin", alpha) for t in "brtl"})


def test_weak_robin_coupling_without_dirichlet_warns():
    # all-Robin, alpha L = 0.05: between the measured 1.4 % (0.1) and 13.8 % (0.01), no word before
    nodes, p = _all_robin(0.05)
    with pytest.warns(UserWarning, match=r"alpha L .* is 0.05"):
        sspheat.solve_poisson(nodes, p.source, p.boundary)


def test_well_coupled_robin_problem_does_not_warn():
    import warnings
    nodes, p = _all_robin(1.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert _error(nodes, p) < 0.2   # measured 0.144 %


@pytest.mark.parametrize("alpha", [1e-3 / 2, 1e-8])   # 69 % and silent; W3: 9.5e11 condition
def test_too_weak_robin_coupling_without_dirichlet_is_refused(alpha):
    nodes, p = _all_robin(alpha)
    with pytest.raises(ValueError, match="cannot be vouched for"):
        sspheat.solve_poisson(nodes, p.source, p.boundary)


def test_weak_robin_next_to_a_dirichlet_part_is_solved_quietly():
    import warnings
    nodes = sspheat.scattered_nodes(SQUARE, 0.05, seed=0)
    p = problems.manufactured("exp(x*y)", domain=SQUARE,
                              boundary={"b": "dirichlet", "r": ("robin", 1e-6),
                                        "t": ("robin", 1e-6), "l": ("robin", 1e-6)})
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert _error(nodes, p) < 0.5


@pytest.mark.parametrize("condition", [sspheat.Robin(1e300, 0.0), sspheat.Robin(1e11, 0.0),
                                       sspheat.Convection(1.0, 0.0, conductivity=1e-300)])
def test_huge_robin_coefficients_are_refused(condition):
    # Robin(1e300) gave NaN residuals and a numpy RuntimeWarning
    g = sspheat.uniform_grid(9, 9)
    bc = {"left": sspheat.Dirichlet(0.0), "bottom": sspheat.Dirichlet(0.0),
          "right": sspheat.Dirichlet(0.0), "top": condition}
    with pytest.raises(ValueError, match=r"Dirichlet\(g / alpha\)"):
        sspheat.solve_poisson(g, lambda x, y: 0 * x, bc, stencil_policy="grow")


def test_unsound_flux_corner_names_a_sufficient_support_factor():
    g = sspheat.uniform_grid(17, 17)
    zero = sspheat.Dirichlet(0.0)
    bc = {"left": zero, "bottom": zero, "top": sspheat.Insulated(), "right": sspheat.HeatFlux(1.0)}
    with pytest.raises(sspheat.StencilError, match=r"support_factor >= (\S+) would suffice") as e:
        sspheat.solve_poisson(g, lambda x, y: 0 * x, bc)
    factor = float(str(e.value).split("support_factor >= ")[1].split()[0])
    sspheat.solve_poisson(g, lambda x, y: 0 * x, bc, support_factor=factor)   # measured 2.2


def test_condition_message_names_no_spacing_rule():
    import scipy.sparse as sp
    from sspheat.equations.solvers import SolveError, solve_linear
    with pytest.raises(SolveError) as e:
        solve_linear(sp.diags([1.0, 1e-14]).tocsr(), np.array([1.0, 1.0]))
    assert "spacing" not in str(e.value) and "nearly singular" in str(e.value)


def test_diagnosis_names_the_nearest_rule_on_irregular_nodes_only():
    from sspheat.equations.boundary_rows import boundary_parts
    from sspheat.equations.collocation import _diagnosis
    for nodes, named in ((sspheat.NodeSet(sspheat.uniform_grid(9, 9).points,
                                          sspheat.uniform_grid(9, 9).boundary,
                                          spacing_rule="nearest"), False),
                         (sspheat.perturbed_grid(9, 9, fraction=0.3, spacing_rule="nearest"), True)):
        parts = boundary_parts(nodes, lambda x, y: 0 * x)
        empty = _interior_rows(nodes)
        text = _diagnosis(nodes, empty, nodes.interior, nodes.interior[:0], parts, "constrained")
        assert ("'nearest' spacing rule" in text) == named


def _interior_rows(nodes):
    import scipy.sparse as sp
    return sp.identity(len(nodes), format="csr")[nodes.interior]


@pytest.mark.parametrize("sides", [6, 8, 12])
def test_obtuse_vertices_between_flux_tags_are_corners(sides):
    # their interior angles (120-150 degrees) pass the angle test: the tag change marks them
    t = np.linspace(0, 2 * np.pi, sides, endpoint=False)
    polygon = sspheat.domains.polygon(np.column_stack([np.cos(t), np.sin(t)]),
                                      tags=[f"e{i}" for i in range(sides)])
    p = sspheat.problems.manufactured(
        "x**2+3*y**2+x*y+x", domain=polygon,
        boundary={f"e{i}": "neumann" if i else "dirichlet" for i in range(sides)})
    nodes = sspheat.scattered_nodes(polygon, 0.1, seed=0)
    sol = sspheat.solve_poisson(nodes, p.source, p.boundary)
    # measured 1e-12 %; with the bisector at these vertices 4.5-7.3 %
    assert sspheat.l2_error_percent(sol.temperature, p.exact(*nodes.points.T)) < 1e-8


@pytest.mark.parametrize("sides", [24, 64])
def test_generated_normals_of_many_sided_polygons_pass(sides):
    # most vertices get no node there: the chords bend across them, and the edge's normal is
    # then up to half that bend from the chords' perpendicular (refused at a flat 2 degrees)
    t = np.linspace(0, 2 * np.pi, sides, endpoint=False)
    polygon = domains.polygon(np.column_stack([np.cos(t), np.sin(t)]),
                              tags=["a"] * (sides // 2) + ["b"] * (sides - sides // 2))
    p = problems.manufactured("exp(x*y)*sin(y)", domain=polygon,
                              boundary={"a": "dirichlet", "b": "neumann"})
    nodes = sspheat.scattered_nodes(polygon, 0.05, seed=0)
    sol = sspheat.solve_poisson(nodes, p.source, p.boundary)
    # measured 0.255 % (24 sides), 0.245 % (64)
    assert sspheat.l2_error_percent(sol.temperature, p.exact(*nodes.points.T)) < 0.3


def _tag_per_edge_polygon(sides):
    t = np.linspace(0, 2 * np.pi, sides, endpoint=False)
    return domains.polygon(np.column_stack([np.cos(t), np.sin(t)]),
                           tags=[f"e{i}" for i in range(sides)])


@pytest.mark.parametrize("sides, spacing", [(36, 0.05), (40, 0.05), (64, 0.05), (64, 0.1),
                                            (40, 0.2)])
def test_the_node_sets_own_corners_make_many_sided_flux_polygons_exact(sides, spacing):
    # vertices of 170-178 degrees: the geometric rule (TAG_CORNER_ANGLE) missed them, 1.2-3.3 %
    # silently; a node per vertex only (64-gon at 0.1, 40-gon at 0.2) kept the bisector with
    # its edge's data, 4-8 %; measured with the node set's corners: 7e-13 to 4e-11 %
    polygon = _tag_per_edge_polygon(sides)
    p = problems.manufactured("x**2+3*y**2+x*y+x", domain=polygon,
                              boundary={f"e{i}": "neumann" for i in range(1, sides)})
    nodes = sspheat.scattered_nodes(polygon, spacing, seed=0)
    assert nodes.corners.sum() == sides
    assert _error(nodes, p) < 1e-8


@pytest.mark.parametrize("angle", [170, 172, 175, 178])
def test_a_tag_change_at_a_nearly_straight_vertex_is_exact(angle):
    # 0.02-0.11 % on the quadratic before; measured 7e-13 to 3e-12 %
    dip = 0.5 * np.tan(np.radians((180 - angle) / 2))
    polygon = domains.polygon([(0, 0), (0.5, -dip), (1, 0), (1, 1), (0, 1)],
                              tags=["b1", "b2", "r", "t", "l"])
    p = problems.manufactured("x**2+3*y**2+x*y+x", domain=polygon,
                              boundary={"b1": "neumann", "b2": "neumann", "r": "neumann"})
    assert _error(sspheat.scattered_nodes(polygon, 0.05, seed=0), p) < 1e-8


def test_a_40_gon_with_flux_edges_converges_near_fem():
    """exp(x*y)*sin(y), Neumann on 39 of the 40 edges, h = 0.1, 0.05, 0.025: SSPH 3.43, 0.59,
    0.093 % (rates 2.5, 2.7; before 14.7, 6.1, 2.6 %), FEM P1 on the same nodes 0.60, 0.13,
    0.032 %. Asserted: rates above 1.8 and within 5 x FEM at the two finer spacings."""
    import fem_reference

    polygon = _tag_per_edge_polygon(40)
    p = problems.manufactured("exp(x*y)*sin(y)", domain=polygon,
                              boundary={f"e{i}": "neumann" for i in range(1, 40)})
    ssph, fem = [], []
    for h in (0.1, 0.05, 0.025):
        nodes = sspheat.scattered_nodes(polygon, h, seed=0)
        ssph.append(_error(nodes, p))
        fem.append(fem_reference.solve_on_nodes(p, nodes).l2_nodal_percent)
    assert np.all(np.log2(np.array(ssph[:-1]) / ssph[1:]) > 1.8), ssph
    assert np.all(np.array(ssph[1:]) < 5 * np.array(fem[1:])), (ssph, fem)


def test_the_corners_of_a_node_set_are_validated():
    grid = sspheat.uniform_grid(4, 4)
    assert np.flatnonzero(grid.corners).tolist() == [0, 3, 12, 15]
    with pytest.raises(ValueError, match="not a boundary node"):
        sspheat.NodeSet(grid.points, grid.boundary, grid.tags, grid.normals,
                        corners=np.arange(16) == 5)
    with pytest.raises(ValueError, match="boolean mask with one entry per point"):
        sspheat.NodeSet(grid.points, grid.boundary, corners=[0, 3])


@pytest.mark.parametrize("degrees", [0.3, 1.0, 1.9])
def test_normals_off_the_domains_are_refused_where_the_node_set_knows_its_domain(degrees):
    # on the disc the chord test allows half the bend between nodes (1.9 degrees at spacing
    # 0.05): 1-1.9 degrees cost 2.3-4.2 times the correct normals' error, silently
    disc = domains.disc(1.0)
    nodes = sspheat.scattered_nodes(disc, 0.05, seed=0)
    c, s = np.cos(np.radians(degrees)), np.sin(np.radians(degrees))
    tilted = sspheat.NodeSet(nodes.points, nodes.boundary, nodes.tags,
                             nodes.normals @ np.array([[c, s], [-s, c]]), domain=disc)
    p = problems.manufactured("exp(x*y)", domain=disc, boundary={"circle": ("robin", 1.0)})
    with pytest.raises(ValueError, match="from the outward normal of the node set's domain"):
        _error(tilted, p)
    assert _error(nodes, p) < 0.12   # measured 0.1165 %


def _two_tag_polygon(sides):
    t = np.linspace(0, 2 * np.pi, sides, endpoint=False)
    return domains.polygon(np.column_stack([np.cos(t), np.sin(t)]),
                           tags=["a"] * (sides // 2) + ["b"] * (sides - sides // 2))


@pytest.mark.parametrize("sides", [30, 36, 48])
def test_many_sided_polygons_with_two_flux_tags_solve_and_converge(sides):
    """Re-probe 4, NW1: a node the spacing puts on a vertex within a tag carried one edge's
    normal, 3.75-6 degrees from the domain's bisector there: refused as a user's wrong
    normal. Measured (exp(x*y)*sin(y), Neumann on 'a', h = 0.1, 0.05): SSPH 0.77, 0.25 %
    (30 sides), 1.08, 0.26 % (36), 1.06, 0.27 % (48); FEM P1 on the 0.05 nodes 0.113, 0.071,
    0.064 %. Asserted: error ratios above 2.5 (measured 3.0-4.2), below 0.4 % and within 6 x
    FEM at 0.05 (measured 2.2-4.2 x)."""
    import fem_reference

    polygon = _two_tag_polygon(sides)
    p = problems.manufactured("exp(x*y)*sin(y)", domain=polygon, boundary={"a": "neumann"})
    coarse, fine = (sspheat.scattered_nodes(polygon, h, seed=0) for h in (0.1, 0.05))
    errors = [_error(coarse, p), _error(fine, p)]
    fem = fem_reference.solve_on_nodes(p, fine).l2_nodal_percent
    assert errors[0] / errors[1] > 2.5 and errors[1] < 0.4, errors
    assert errors[1] < 6 * fem, (errors, fem)


def test_a_node_on_a_vertex_within_a_tag_gets_the_domains_bisector():
    from sspheat.geometry._boundary_pieces import BoundaryPieces

    polygon = _two_tag_polygon(36)
    nodes = sspheat.scattered_nodes(polygon, 0.05, seed=0)
    edge = nodes.boundary
    vertex = np.isclose(np.hypot(*(nodes.points[edge][:, None] - polygon.outer.vertices).T
                                 ).min(axis=0), 0.0, atol=1e-12)
    assert vertex.sum() > polygon.corners.shape[0]   # vertices that are not corners got nodes
    exact = BoundaryPieces(polygon).outward_normals(nodes.points[edge])
    np.testing.assert_allclose(nodes.normals[edge], exact, atol=1e-12)
