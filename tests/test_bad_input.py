"""Every public entry point rejects bad input with a message that says what is wrong."""

import numpy as np
import scipy.sparse as sp
import pytest

import sspheat

NODES = sspheat.uniform_grid(5, 10, 1.0, 2.0)
EX3 = sspheat.problems.example3()


@pytest.mark.parametrize("points, match", [
    ([[0.0, 0.0], [np.nan, 1.0]], "NaN or infinite"),
    ([[0.0, 0.0], [np.inf, 1.0]], "NaN or infinite"),
    (np.zeros((4, 3)), r"shape \(K, 2\)"),
    (np.zeros(4), r"shape \(K, 2\)"),
    ([[0.0, 0.0]], "at least two points"),
    ([["a", "b"], [1, 2]], "array of real numbers"),
])
def test_nodeset_rejects_bad_points(points, match):
    n = len(points) if np.ndim(points) else 1
    with pytest.raises((ValueError, TypeError), match=match):
        sspheat.NodeSet(points, np.zeros(n, bool))


def test_nodeset_rejects_duplicate_nodes_naming_them():
    pts = [[0.0, 0.0], [1.0, 0.0], [0.5, 0.5], [1.0, 0.0]]
    with pytest.raises(ValueError, match=r"duplicate nodes: points 1 and 3 are both at \(1, 0\)"):
        sspheat.NodeSet(pts, [True, True, False, True])


def test_nodeset_rejects_boundary_mask_of_wrong_length():
    with pytest.raises(ValueError, match=r"one entry per point, shape \(3,\)"):
        sspheat.NodeSet([[0, 0], [1, 0], [0, 1]], [True, False])


def test_nodeset_is_immutable():
    with pytest.raises(ValueError):
        NODES.points[0, 0] = 5.0
    with pytest.raises(AttributeError):
        NODES.points = np.zeros((2, 2))


@pytest.mark.parametrize("kw, error, match", [
    (dict(nx=2, ny=10), ValueError, "nx must be at least 3"),
    (dict(nx=5, ny=1), ValueError, "ny must be at least 3"),
    (dict(nx=5.5, ny=10), TypeError, "nx must be an integer"),
    (dict(nx=5, ny=10, a=0.0), ValueError, "a must be a finite number > 0"),
    (dict(nx=5, ny=10, b=-1.0), ValueError, "b must be a finite number > 0"),
])
def test_uniform_grid_rejects_bad_sizes(kw, error, match):
    with pytest.raises(error, match=match):
        sspheat.uniform_grid(**kw)


@pytest.mark.parametrize("kw, match", [
    (dict(kernel="gauss"), "unknown kernel 'gauss'"),
    (dict(support_factor=0.0), "support_factor must be a finite number > 0"),
    (dict(support_factor=-2.0), "support_factor must be a finite number > 0"),
    (dict(stencil_policy="shrink"), "unknown stencil_policy 'shrink'"),
    (dict(solver="cholesky"), "unknown solver 'cholesky'"),
    (dict(boundary_rows="weak"), "unknown boundary_rows 'weak'"),
])
def test_solve_poisson_rejects_bad_options(kw, match):
    with pytest.raises(ValueError, match=match):
        sspheat.solve_poisson(NODES, EX3.source, EX3.dirichlet, **kw)


@pytest.mark.parametrize("source, match", [
    (lambda x, y: np.full_like(x, np.nan), r"source\(x, y\) contains"),
    (lambda x, y: np.zeros(3), r"source\(x, y\) must have shape \(24,\)"),
    (3.0, "source must be a callable"),
    (lambda x, y: x > 0.5, r"source\(x, y\) returned booleans \(a mask\?\)"),   # W5
])
def test_solve_poisson_rejects_bad_source(source, match):
    with pytest.raises((ValueError, TypeError), match=match):
        sspheat.solve_poisson(NODES, source, EX3.dirichlet)


def test_solve_poisson_needs_a_nodeset():
    with pytest.raises(TypeError, match="sspheat.NodeSet"):
        sspheat.solve_poisson(NODES.points, EX3.source, EX3.dirichlet)


def test_operators_reject_unknown_derivative_and_too_high_order():
    with pytest.raises(ValueError, match="unknown derivative 'dz'"):
        sspheat.ssph_operators(NODES, derivatives=("dz",))
    with pytest.raises(ValueError, match="needs Taylor order 3"):
        sspheat.ssph_operators(NODES, derivatives=((3, 0),))


def test_evaluate_rejects_bad_points():
    sol = sspheat.solve_poisson(NODES, EX3.source, EX3.dirichlet)
    with pytest.raises(ValueError, match=r"xy must have shape \(K, 2\)"):
        sol.evaluate(np.zeros((3, 3)))


@pytest.mark.parametrize("num, exact, match", [
    (np.ones(3), np.ones(4), "same length"),
    (np.ones(3), np.zeros(3), "undefined"),
    (np.array([1.0, np.nan]), np.ones(2), "NaN"),
])
def test_norms_reject_bad_input(num, exact, match):
    with pytest.raises(ValueError, match=match):
        sspheat.l2_error_percent(num, exact)


GRID = sspheat.uniform_grid(5, 10, 1.0, 2.0)


@pytest.mark.parametrize("call", [
    lambda: sspheat.NodeSet(GRID.points, np.ma.masked_array(GRID.boundary)),
    lambda: sspheat.NodeSet(GRID.points, GRID.boundary, np.ma.masked_array(GRID.tags),
                            GRID.normals),
    lambda: sspheat.NodeSet(GRID.points, GRID.boundary, GRID.tags,
                            np.ma.masked_array(GRID.normals)),
    lambda: sspheat.solve_poisson(GRID, EX3.source, EX3.dirichlet,
                                  kernel=lambda q: np.ma.masked_array(np.where(q < 2, 2 - q, 0.0))),
    lambda: sspheat.scattered_nodes(sspheat.domains.disc(), lambda x, y: np.ma.masked_array(
        0.1 + 0 * x)),
])
def test_masked_arrays_are_refused_everywhere(call):
    with pytest.raises(TypeError, match="masked array"):
        call()


MASK = np.array([True, False, True])


@pytest.mark.parametrize("call", [
    lambda: sspheat.l2_error_percent(MASK, np.ones(3)),
    lambda: sspheat.l2_error_percent(np.ones(3), MASK),
    lambda: sspheat.max_error(MASK, np.ones(3)),
    lambda: sspheat.equations.solvers.solve_linear(sp.eye(3, format="csr"), MASK),
    lambda: sspheat.equations.solvers.solve_linear(sp.eye(3, format="csr", dtype=bool), np.ones(3)),
    lambda: sspheat.equations.solvers.solve_checked(sp.eye(3, format="csr"), MASK, "direct",
                                                    1e-10, 10),
])
def test_booleans_are_refused_as_values(call):
    with pytest.raises(TypeError, match="got booleans"):
        call()


def test_polygon_tags_must_be_one_per_edge_not_a_string():
    square = [[0, 0], [1, 0], [1, 1], [0, 1]]
    for tags in ("abcd", "wall"):
        with pytest.raises(TypeError, match="sequence of one tag per edge"):
            sspheat.domains.polygon(square, tags=tags)
    assert sspheat.domains.polygon(square, tags=["wall"] * 4).tags == ("wall",)


@pytest.mark.parametrize("kernel", [lambda q: np.full(np.shape(q), "x"), lambda q: "x"])
def test_kernels_returning_strings_are_named(kernel):
    def my_kernel(q):
        return kernel(q)

    with pytest.raises(TypeError, match=r"kernel my_kernel\(q\) must be an array of real"):
        sspheat.solve_poisson(GRID, EX3.source, EX3.dirichlet, kernel=my_kernel)


@pytest.mark.parametrize("make", [lambda: sspheat.domains.disc(1e300),
                                  lambda: sspheat.domains.disc(1e-300),
                                  lambda: sspheat.domains.polygon([[0, 0], [1e300, 0], [0, 1e300]])])
def test_domains_whose_area_is_not_representable_are_refused(make):
    with np.errstate(all="ignore"):
        with pytest.raises(ValueError, match="area .* is not a positive, finite"):
            make()


def test_spacings_below_the_coordinates_resolution_are_refused():
    # at x = 1e15 coordinates step by 0.125: this gave a ZeroDivisionError deep inside
    with pytest.raises(ValueError, match="too fine for coordinates of magnitude 1e"):
        sspheat.scattered_nodes(sspheat.domains.disc(1.0, (1e15, 0.0)), 0.1)
    # 2^17 units in the last place: just inside the limit, the guarantee of MIN_DISTANCE holds
    offset = 0.05 / (2 ** 17 * np.spacing(1.0))
    nodes = sspheat.scattered_nodes(sspheat.domains.disc(1.0, (offset, 0.0)), 0.05)
    beta = sspheat.geometry.node_generation.MIN_DISTANCE
    assert nodes.nearest_distance.min() >= beta * 0.05 * (1 - 1e-6)


def test_support_factors_far_above_the_measured_range_are_refused():
    with pytest.raises(ValueError, match=r"support_factor 1e\+09 is above 10"):
        sspheat.SSPHSettings(support_factor=1e9)


def test_support_factors_above_the_measured_range_warn_at_the_callers_line():
    nodes, p = sspheat.uniform_grid(9, 18, 1.0, 2.0), sspheat.problems.example3()
    with pytest.warns(UserWarning, match="above the measured range") as record:
        sspheat.solve_poisson(nodes, p.source, p.dirichlet, support_factor=6.0)
    assert record[0].filename == __file__   # the user's line, not the library's


def test_a_dirichlet_callable_returning_booleans_is_refused():
    with pytest.raises(TypeError, match=r"dirichlet\(x, y\) returned booleans"):
        sspheat.solve_poisson(NODES, EX3.source, lambda x, y: y > 0.5)


@pytest.mark.parametrize("make", [lambda: sspheat.domains.rectangle(1e-200, 1e-200),
                                  lambda: sspheat.domains.polygon(np.eye(3)[:, :2] * 1e-170),
                                  lambda: sspheat.domains.disc(1e-200)])
def test_a_tiny_domain_is_refused_as_an_area_underflow_not_as_collinear(make):
    with pytest.raises(ValueError, match="it underflows to 0 at the domain's size .*rescale"):
        make()


def test_a_domain_far_from_the_origin_keeps_its_area_and_nodes_say_translate():
    # the vertices are exact at 1e15; the shoelace sum of their coordinates cancelled to 0
    square = sspheat.domains.polygon(np.array([[0, 0], [1, 0], [1, 1], [0, 1]]) + 1e15)
    assert square.area == 1.0
    with pytest.raises(ValueError, match="shift the domain toward the origin"):
        sspheat.scattered_nodes(square, 0.1)


def test_an_elongated_grid_is_refused_naming_its_aspect_ratio_not_duplicates():
    with pytest.raises(ValueError, match=r"aspect ratio \(longest side over node spacing\) of "
                                         r"4e\+300"):
        sspheat.uniform_grid(5, 5, 1.0, 1e300)
    with pytest.raises(ValueError, match=r"at \(0, 0\) and \(1e-13, 0\) are 1e-13 apart"):
        sspheat.NodeSet([[0, 0], [1e-13, 0], [1, 1]], [True] * 3)


def test_boolean_points_and_degenerate_cells_are_refused():
    rng = np.random.default_rng(0)
    with pytest.raises(TypeError, match="points must be numbers, got booleans"):
        sspheat.NodeSet(rng.random((10, 2)) > 0.5, np.zeros(10, bool))
    points = np.array([[0, 0], [1, 0], [0, 1], [2, 0]], float)
    for cells in ([[0, 1, 2], [0, 0, 1]], [[0, 1, 3]]):    # a repeated vertex; collinear
        with pytest.raises(ValueError, match=r"cell \d \(vertices .*\) is degenerate"):
            sspheat.NodeSet(points, np.ones(4, bool), cells=np.array(cells))


def test_a_folder_given_as_a_mesh_file_is_named_a_folder(tmp_path):
    with pytest.raises(IsADirectoryError, match="is a folder; give the path of a mesh file"):
        sspheat.domains.from_mesh(tmp_path)


def test_boolean_points_are_refused_where_a_field_is_evaluated():
    nodes, p = sspheat.uniform_grid(9, 18, 1.0, 2.0), sspheat.problems.example3()
    sol = sspheat.solve_poisson(nodes, p.source, p.dirichlet)
    with pytest.raises(TypeError, match="got booleans"):
        sol.evaluate(np.array([[True, False]]))


def _disc_solution(with_domain=True):
    nodes = sspheat.scattered_nodes(sspheat.domains.disc(1.0), 0.1, seed=0)
    if not with_domain:
        nodes = sspheat.NodeSet(nodes.points, nodes.boundary, nodes.tags, nodes.normals)
    return sspheat.solve_poisson(nodes, lambda x, y: 0 * x, lambda x, y: x)


def test_evaluating_outside_the_node_sets_domain_is_refused():
    # W22: (0.8, 0.8) is inside the bounding box, 0.13 outside the disc: extrapolated before
    sol = _disc_solution()
    with pytest.raises(ValueError, match="outside the node set.s domain by more than half a spacing"):
        sol.evaluate([[0.8, 0.8]])
    assert sol.evaluate([[0.3, 0.2], [1.0, 0.0]]).shape == (2,)   # inside, on the boundary


@pytest.mark.parametrize("domain", [sspheat.domains.disc(1.0), sspheat.domains.annulus(0.5, 1.0)])
def test_points_on_and_just_off_a_circle_are_evaluated_alike_at_every_angle(domain):
    # re-probe 4, NW3: (0, 1), where no node sits, was refused as outside the nodes' bounding
    # box, as was r = 1.02 at angle 0, while (0.72, 0.72) at r = 1.018 was accepted
    nodes = sspheat.scattered_nodes(domain, 0.05, seed=0)
    p = sspheat.problems.manufactured("exp(x*y)*sin(y)", domain=domain)
    sol = sspheat.solve_poisson(nodes, p.source, p.boundary)
    t = np.linspace(0, 2 * np.pi, 200, endpoint=False)
    circle = np.column_stack([np.cos(t), np.sin(t)])
    values = sol.evaluate(circle, stencil_policy="grow")
    # measured 6.1e-5 on the disc
    assert np.abs(values - p.exact(*circle.T)).max() < 2e-4
    assert sol.evaluate(1.02 * circle, stencil_policy="grow").shape == (200,)
    for point in ([1.1, 0.0], [0.0, 1.1], [0.78, 0.78]):
        with pytest.raises(ValueError, match="outside the node set.s domain by more than half"):
            sol.evaluate([point], stencil_policy="grow")


def test_evaluating_far_from_a_node_set_without_domain_is_refused():
    # (0.9, 0.9) is 0.27 from the nearest node, whose 8th neighbour is 0.20 away
    sol = _disc_solution(with_domain=False)
    with pytest.raises(ValueError, match="farther than that node's 8th neighbour"):
        sol.evaluate([[0.9, 0.9]], stencil_policy="grow")


def test_object_arrays_of_booleans_and_boolean_normals_are_refused():
    sol = _disc_solution()
    with pytest.raises(TypeError, match="got booleans"):
        sol.evaluate(np.array([[True, False]], dtype=object))
    grid = sspheat.uniform_grid(4, 4)
    with pytest.raises(TypeError, match="normals must be numbers, got booleans"):
        sspheat.NodeSet(grid.points, grid.boundary, grid.tags, np.zeros((16, 2), dtype=bool))


def test_a_mesh_node_set_knows_its_domain_and_refuses_points_in_a_notch():
    # re-probe 4, NW7: without the mesh's domain the nearest-node rule evaluated (0.1, 0.1)
    # in the L-shape's notch; mesh_nodes gives the domain, so it is refused
    import skfem

    mesh = skfem.MeshTri.init_lshaped().refined(3)
    nodes = sspheat.mesh_nodes(mesh)
    assert nodes.domain is not None and nodes.domain.area == pytest.approx(3.0)
    sol = sspheat.solve_poisson(nodes, lambda x, y: 0 * x, lambda x, y: x)
    with pytest.raises(ValueError, match="outside the node set.s domain by more than half"):
        sol.evaluate([[0.1, 0.1]], stencil_policy="grow")
    assert sol.evaluate([[-0.5, -0.5]], stencil_policy="grow")[0] == pytest.approx(-0.5)
    bare = sspheat.solve_poisson(nodes.replace(domain=None), lambda x, y: 0 * x, lambda x, y: x)
    assert bare.evaluate([[0.1, 0.1]], stencil_policy="grow")[0] == pytest.approx(0.1)


def test_a_node_set_rounded_to_six_decimals_keeps_its_domain():
    # re-probe 5, NW9: a CSV round trip moved a node 8.4e-8 off the unit circle (1.7e-6 of its
    # spacing) and the node set was refused against its own domain; 1 % of the radius is not
    disc = sspheat.domains.disc()
    nodes = sspheat.scattered_nodes(disc, 0.05, seed=0)
    rounded = sspheat.NodeSet(np.round(nodes.points, 6), nodes.boundary, nodes.tags,
                              nodes.normals, domain=disc, corners=nodes.corners)
    assert np.abs(rounded.points - nodes.points).max() <= 5e-7
    with pytest.raises(ValueError, match="off the boundary of the node set's domain"):
        sspheat.NodeSet(1.01 * nodes.points, nodes.boundary, nodes.tags, nodes.normals,
                        domain=disc)
