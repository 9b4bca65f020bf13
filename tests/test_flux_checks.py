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
     "34 degrees from perpendicular")])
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
