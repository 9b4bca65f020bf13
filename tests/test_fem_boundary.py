"""FEM reference with Neumann, Robin, heat-flux and convective boundaries (issue 10)."""

import numpy as np
import pytest

import fem_reference
import sspheat
from fem_reference.boundary import tag_facets
from sspheat import domains, problems


def fitted_rate(sizes, errors):
    return np.polyfit(np.log(sizes), np.log(errors), 1)[0]


def test_default_boundary_is_dirichlet_with_the_problems_data_on_every_tag():
    p = problems.example3()
    assert list(p.boundary) == list(p.domain.tags)
    assert all(c == sspheat.Dirichlet(p.dirichlet) for c in p.boundary.values())
    with pytest.raises(TypeError):
        p.boundary["left"] = sspheat.Insulated()   # read-only


@pytest.mark.parametrize("element", ["P1", "Q2"])
def test_dirichlet_only_problems_give_the_same_numbers_whether_boundary_is_given_or_not(element):
    p = problems.exp_xy()
    explicit = problems.Problem("exp_xy", p.source, p.exact, None, p.gradient, 1.0, 2.0,
                                boundary={t: sspheat.Dirichlet(p.exact) for t in p.domain.tags})
    a = fem_reference.solve_poisson(p, 9, 17, element=element)
    b = fem_reference.solve_poisson(explicit, 9, 17, element=element)
    assert np.array_equal(a.solution, b.solution)


QUADRATIC = "x**2 - 0.5*y**2 + x*y + 3*x + 1"
LINEAR = "2*x - 3*y + 1"
MIXED = {"left": "neumann", "top": ("robin", 1.5), "right": ("robin", 0.7)}


@pytest.mark.parametrize("element, expression", [("P2", QUADRATIC), ("Q2", QUADRATIC),
                                                 ("P1", LINEAR), ("Q1", LINEAR)])
def test_polynomials_of_the_element_are_solved_exactly_with_neumann_and_robin_edges(element,
                                                                                   expression):
    p = problems.manufactured(expression, boundary=MIXED)
    res = fem_reference.solve_poisson(p, 5, 9, element=element)
    # measured 3.3e-14 (P2), 1.5e-14 (Q2), 8.9e-16 (P1, Q1)
    assert res.max_nodal_error < 1e-12


def test_quadratic_with_robin_on_the_disc_converges_fast_on_its_polygonal_mesh():
    # the mesh's polygon is not the disc, so P2 is not exact; its error is the geometry's, O(h^2)
    p = problems.manufactured("x**2 + x*y - 2*y + 1", domain=domains.disc(1.0),
                              boundary={"circle": ("robin", 1.0)})
    errors = [fem_reference.solve_on_nodes(p, sspheat.scattered_nodes(p.domain, s, seed=0),
                                           element="P2").l2_error for s in (0.1, 0.05)]
    assert errors[1] < errors[0] / 3.5


RECTANGLE_RATES = {"P1": (1.9, 0.93), "P2": (2.85, 1.9)}
"""Least (L2, H1-seminorm) rates in h on the rectangle; measured 1.99, 0.987 (P1) and 2.98,
1.98 (P2) on 9x17, 17x33, 33x65 (margins about 5 %)."""


@pytest.mark.parametrize("element", sorted(RECTANGLE_RATES))
def test_rates_with_neumann_and_robin_edges_on_the_rectangle(element):
    p = problems.manufactured("exp(x*y)*sin(y)",
                              boundary={"left": "neumann", "top": ("robin", 2.0),
                                        "right": ("robin", 1.0)})
    n = np.array([9, 17, 33])
    results = [fem_reference.solve_poisson(p, k, 2 * k - 1, element=element) for k in n]
    l2_rate = fitted_rate(1 / (n - 1), [r.l2_error for r in results])
    h1_rate = fitted_rate(1 / (n - 1), [r.h1_seminorm_error for r in results])
    assert l2_rate >= RECTANGLE_RATES[element][0] and h1_rate >= RECTANGLE_RATES[element][1]


ANNULUS = dict(domain=domains.annulus(0.5, 1.0), boundary={"inner": "dirichlet",
                                                           "outer": ("robin", 2.0)})
DISC = dict(domain=domains.disc(1.0), boundary={"circle": ("robin", 1.0)})
SPACINGS = np.array([0.1, 0.05, 0.025])
NODE_RATES = {"P1": (1.88, 0.93), "P2": (1.9, 1.9)}
"""Least (L2, H1-seminorm) rates in the spacing on scattered nodes of the annulus and the disc.
Measured: P1 1.989, 0.993 (annulus) and 1.977, 0.992 (disc); P2 2.06, 2.02 and 2.005, 2.02,
second order because the mesh's polygon stands for the circles."""


@pytest.mark.parametrize("element", sorted(NODE_RATES))
@pytest.mark.parametrize("expression, setup", [("exp(x*y)*sin(y)", ANNULUS),
                                               ("exp(x*y)*sin(y) + x", DISC)],
                         ids=["annulus", "disc"])
def test_rates_with_robin_boundaries_on_the_same_nodes(expression, setup, element):
    p = problems.manufactured(expression, **setup)
    results = [fem_reference.solve_on_nodes(p, sspheat.scattered_nodes(p.domain, s, seed=0),
                                            element=element) for s in SPACINGS]
    assert fitted_rate(SPACINGS, [r.l2_error for r in results]) >= NODE_RATES[element][0]
    assert fitted_rate(SPACINGS, [r.h1_seminorm_error for r in results]) >= NODE_RATES[element][1]


def test_annulus_with_inner_exact_and_outer_robin_on_scattered_nodes_p1_errors():
    """The issue's case (FEM P1, Eq. (15)): measured 0.116, 0.0281, 0.00647 % at spacings 0.1,
    0.05, 0.025 (seed 0); each refinement must divide the error by at least 3.5."""
    p = problems.manufactured("exp(x*y)*sin(y)", **ANNULUS)
    errors = [fem_reference.solve_on_nodes(p, sspheat.scattered_nodes(p.domain, s, seed=0)
                                           ).l2_nodal_percent for s in SPACINGS]
    assert errors[0] < 0.13 and all(e1 < e0 / 3.5 for e0, e1 in zip(errors, errors[1:]))


def _slab(top):
    """[0, 1] x [0, 2]: bottom T = 1, left and right insulated, ``top`` on y = 2."""
    return problems.Problem("slab", lambda x, y: 0 * x, b=2.0,
                            boundary={"bottom": sspheat.Dirichlet(1.0), "left": sspheat.Insulated(),
                                      "right": sspheat.Insulated(), "top": top})


def test_heat_flowing_in_warms_the_body():
    # k dT/dy = q at the top: T = 1 + (q / k) y, linear, so P1 is exact
    res = fem_reference.solve_poisson(_slab(sspheat.HeatFlux(q=3.0, conductivity=2.0)), 5, 9)
    y = res.points[:, 1]
    np.testing.assert_allclose(res.nodal_temperature, 1 + 1.5 * y, atol=1e-12)
    assert res.nodal_temperature.max() > 1


def test_convection_to_a_colder_fluid_cools_the_body():
    # -k T'(2) = h (T(2) - T_inf): T = 1 + c y with c = -h (1 - T_inf) / (k + 2 h)
    h, k, T_inf = 2.0, 4.0, 0.5
    res = fem_reference.solve_poisson(_slab(sspheat.Convection(h, T_inf, k)), 5, 9)
    c = -h * (1 - T_inf) / (k + 2 * h)
    np.testing.assert_allclose(res.nodal_temperature, 1 + c * res.points[:, 1], atol=1e-12)
    assert c < 0 and res.nodal_temperature.min() > T_inf


def test_insulated_pipe_on_the_same_nodes_converges_to_its_exact_solution():
    """Measured (P1, Eq. (15)): 0.152, 0.0376, 0.00954 % at spacings 0.1, 0.05, 0.025, rate 2.0."""
    p = problems.insulated_pipe()
    errors = [fem_reference.solve_on_nodes(p, sspheat.scattered_nodes(p.domain, s, seed=0)
                                           ).l2_nodal_percent for s in SPACINGS]
    assert errors[0] < 0.17 and fitted_rate(SPACINGS, errors) >= 1.9


def test_convective_plate_by_fem_converges_to_its_series():
    """Measured (P2, L2): 4.5e-4, 1.2e-4, 3.0e-5 on 9x17 .. 33x65, rate 1.96 (the corner where
    the hot base meets the cooled edge is not smooth)."""
    p = problems.convective_plate()
    n = np.array([9, 17, 33])
    errors = [fem_reference.solve_poisson(p, k, 2 * k - 1, element="P2").l2_error for k in n]
    assert errors[0] < 5e-4 and fitted_rate(1 / (n - 1), errors) >= 1.85


def test_tensor_mesh_facets_are_tagged_by_edge():
    mesh = fem_reference.tensor_mesh(4, 5, 1.0, 2.0)
    tags = tag_facets(mesh, domains.rectangle(1.0, 2.0))
    sides = {"bottom": (1, 0.0), "top": (1, 2.0), "left": (0, 0.0), "right": (0, 1.0)}
    for tag, (axis, value) in sides.items():
        ends = mesh.p[axis, mesh.facets[:, tags[tag]]]
        assert np.all(ends == value)
    assert sorted(np.concatenate(list(tags.values()))) == sorted(mesh.boundary_facets())
    assert {t: len(f) for t, f in tags.items()} == {"bottom": 3, "right": 4, "top": 3, "left": 4}


def test_node_mesh_facets_carry_their_nodes_tags():
    ring = domains.annulus(0.5, 1.0)
    nodes = sspheat.scattered_nodes(ring, 0.1, seed=2)
    mesh = fem_reference.node_mesh(nodes, ring)
    tags = tag_facets(mesh, ring, nodes)
    for tag, facets in tags.items():
        assert np.all(nodes.tags[mesh.facets[:, facets]] == tag)
    retagged = sspheat.NodeSet(nodes.points, nodes.boundary,
                               np.where(nodes.tags == "inner", "outer",
                                        np.where(nodes.tags == "outer", "inner", "")),
                               nodes.normals)
    with pytest.raises(ValueError, match="the node set's tags do not match its domain"):
        tag_facets(mesh, ring, retagged)


def test_a_mesh_of_another_domain_is_refused():
    p = problems.manufactured("x + y", domain=domains.disc(0.5, center=(0.5, 0.5)))
    with pytest.raises(ValueError, match=r"has the end \(0, 0\) off the boundary of domain 'disc'"):
        fem_reference.solve_poisson(p, 5, 5)


def test_corner_between_two_dirichlet_data_takes_the_tag_of_the_edge_leaving_it():
    p = problems.Problem("corners", lambda x, y: 0 * x,
                         boundary={"bottom": sspheat.Dirichlet(1.0), "right": sspheat.Dirichlet(2.0),
                                   "top": sspheat.Dirichlet(3.0), "left": sspheat.Dirichlet(4.0)})
    res = fem_reference.solve_poisson(p, 3, 3, element="P1")
    T = dict(zip(map(tuple, res.points.tolist()), res.nodal_temperature))
    # counterclockwise, (0, 0) starts the bottom, (1, 0) the right edge, (1, 1) the top ...
    assert (T[(0.0, 0.0)], T[(1.0, 0.0)], T[(1.0, 1.0)], T[(0.0, 1.0)]) == (1.0, 2.0, 3.0, 4.0)
    nodes = sspheat.uniform_grid(3, 3)
    corners = [int(np.flatnonzero((nodes.points == c).all(axis=1))[0]) for c in T if 0.5 not in c]
    assert [str(nodes.tags[i]) for i in corners] == ["bottom", "right", "left", "top"]


def test_dirichlet_wins_over_neumann_at_a_shared_vertex():
    p = _slab(sspheat.HeatFlux(q=3.0))
    res = fem_reference.solve_poisson(p, 3, 3, element="P2")
    bottom = np.isclose(res.basis.doflocs[1], 0.0)
    assert np.all(res.solution[bottom] == 1.0) and bottom.sum() == 5   # corners included


@pytest.mark.parametrize("boundary, match", [
    ({"left": sspheat.Dirichlet(0.0)}, r"tag\(s\) \['bottom', 'right', 'top'\] have no condition"),
    ({t: sspheat.Dirichlet(0.0) for t in ("left", "right", "top", "bottom", "hole")},
     r"conditions given for tag\(s\) \['hole'\]"),
    ({t: sspheat.Insulated() for t in ("left", "right", "top", "bottom")},
     "no boundary condition fixes the temperature level"),
])
def test_problems_with_conditions_that_do_not_fit_the_domain_are_refused(boundary, match):
    with pytest.raises(ValueError, match=match):
        problems.Problem("p", lambda x, y: 0 * x, boundary=boundary)


def test_problem_boundary_must_hold_conditions():
    with pytest.raises(TypeError, match="wrap it as sspheat.Dirichlet"):
        problems.Problem("p", lambda x, y: 0 * x, boundary={t: 1.0 for t in domains.rectangle().tags})


def test_bad_neumann_data_are_named():
    p = _slab(sspheat.Neumann(lambda x, y: np.where(x > 0.5, np.nan, 0.0)))
    with pytest.raises(ValueError, match=r"Neumann g\(x, y\) contains \d+ NaN"):
        fem_reference.solve_poisson(p, 5, 9)


def _triangle_mesh(points, triangles):
    from skfem import MeshTri

    return MeshTri(np.array(points, float).T, np.array(triangles).T)


def test_a_mesh_that_misses_a_corner_is_refused_naming_the_corner():
    # the whole boundary has one tag: its facets all lie on pieces of that tag, but the facet
    # from (0.5, 0) to (1, 0.5) cuts the corner (1, 0) off
    square = domains.polygon([(0, 0), (1, 0), (1, 1), (0, 1)], tags=["wall"] * 4)
    mesh = _triangle_mesh([(0, 0), (0.5, 0), (1, 0.5), (1, 1), (0, 1)],
                          [(0, 1, 4), (1, 2, 4), (2, 3, 4)])
    with pytest.raises(ValueError, match=r"from \(0.5, 0\) to \(1, 0.5\) spans a corner of "
                                         r"domain 'polygon'.*with a vertex at every corner"):
        tag_facets(mesh, square)


def test_a_facet_across_a_finely_divided_curve_is_refused():
    # a 2000-gon has no corners: one smooth part; a mesh of two triangles across it has a
    # facet along a diameter, which lies on no boundary
    angle = np.linspace(0.0, 2 * np.pi, 2001)[:-1]
    circle = domains.polygon(np.column_stack([np.cos(angle), np.sin(angle)]), tags=["rim"] * 2000)
    mesh = _triangle_mesh([(1, 0), (0, 1), (-1, 0), (0, -1)], [(0, 1, 2), (0, 2, 3)])
    assert {t: len(f) for t, f in tag_facets(mesh, circle).items()} == {"rim": 4}
    half = _triangle_mesh([(1, 0), (0, 1), (-1, 0)], [(0, 1, 2)])
    with pytest.raises(ValueError, match=r"from \(1, 0\) to \(-1, 0\) cuts across .* its "
                                         r"midpoint lies farther than 0.3 of its length"):
        tag_facets(half, circle)
