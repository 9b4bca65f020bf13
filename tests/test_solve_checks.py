"""The solve checks what it returns, refuses ill-posed node sets, and works at any scale."""

import warnings

import numpy as np
import pytest
import scipy.sparse as sp

import sspheat
from sspheat import problems
from sspheat.equations.solvers import MAX_CONDITION, solve_linear


def test_singular_collocation_is_refused_not_returned():
    # the paper's spacing rule on 30 %-jittered nodes: grown supports, a numerically singular
    # matrix (its error was ~1e10 % when returned without a word)
    nodes = sspheat.perturbed_grid(33, 73, 1.0, 2.0, fraction=0.3, seed=0, spacing_rule="nearest")
    p = problems.example3()
    with pytest.raises(sspheat.SolveError, match="singular|condition number") as caught:
        sspheat.solve_poisson(nodes, p.source, p.dirichlet, stencil_policy="grow")
    info = caught.value.info
    assert info.residual > 1e-9 or info.condition > MAX_CONDITION
    # and it names the nodes to look at
    assert "546 node(s) had their supports grown (first: node 38 at" in str(caught.value)
    assert "non-negative own weight" in str(caught.value)


def test_robust_spacing_rule_solves_the_same_nodes():
    nodes = sspheat.perturbed_grid(33, 73, 1.0, 2.0, fraction=0.3, seed=0)
    p = problems.example3()
    sol = sspheat.solve_poisson(nodes, p.source, p.dirichlet, stencil_policy="grow")
    assert sol.grown.size == 0
    # measured 1.09e-3 %; a 5 % margin
    assert sspheat.l2_error_percent(sol.temperature, p.exact(*nodes.points.T)) < 1.15e-3
    assert sol.solve_info.condition_kind == "estimate"
    assert 1e2 < sol.solve_info.condition < 1e5   # measured 1.7e3


def test_solve_info_reports_residual_and_condition_on_both_paths():
    p = problems.exp_xy()
    nodes = sspheat.uniform_grid(33, 65, 1.0, 2.0)
    direct = sspheat.solve_poisson(nodes, p.source, p.dirichlet, solver="direct").solve_info
    amg = sspheat.solve_poisson(nodes, p.source, p.dirichlet, solver="amg").solve_info
    assert direct.residual < 1e-13 and amg.residual <= 1e-9
    assert direct.condition_kind == "estimate" and amg.condition_kind == "lower bound"
    # the lower bound is below the estimate, and both are far from the limit
    assert 1 < amg.condition <= direct.condition < 1e5


def test_exactly_singular_and_non_finite_systems_raise():
    singular = sp.csr_matrix(np.array([[1.0, 1.0], [1.0, 1.0]]))
    with pytest.raises(sspheat.SolveError, match="singular"):
        solve_linear(singular, np.array([1.0, 2.0]), solver="direct")
    nearly = sp.csr_matrix(np.array([[1.0, 1.0], [1.0, 1.0 + 1e-14]]))
    with pytest.raises(sspheat.SolveError, match="condition number of about"):
        solve_linear(nearly, np.array([1.0, 2.0]), solver="direct")


@pytest.mark.parametrize("rtol, match", [(10.0, "between 0 and 1"), (0.0, "> 0"), (float("nan"), "> 0"),
                                         ("1e-8", "positive number")])
def test_bad_rtol_is_refused_before_any_work(rtol, match):
    p = problems.example3()
    with pytest.raises((ValueError, TypeError), match=match):
        sspheat.solve_poisson(sspheat.uniform_grid(5, 5), p.source, p.dirichlet, rtol=rtol)


def test_loose_amg_tolerance_warns():
    # 33 x 33 has 961 unknowns, above AMG's coarsest level: AMG is used
    p = problems.example3()
    with pytest.warns(UserWarning, match="may then limit the accuracy"):
        sspheat.solve_poisson(sspheat.uniform_grid(33, 33), p.source, p.dirichlet,
                              solver="amg", rtol=1e-4)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sspheat.solve_poisson(sspheat.uniform_grid(33, 33), p.source, p.dirichlet, solver="amg")


@pytest.mark.parametrize("solver", ["auto", "amg", "direct"])
def test_loose_tolerance_does_not_warn_when_the_direct_solver_is_used(solver):
    # 9 x 9: 49 unknowns, solved directly by every solver setting; rtol is not used
    p = problems.example3()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sol = sspheat.solve_poisson(sspheat.uniform_grid(9, 9), p.source, p.dirichlet,
                                    solver=solver, rtol=0.5)
    assert sol.solve_info.solver == "direct"


def _grid_points(n=9):
    return sspheat.uniform_grid(n, n).points


@pytest.mark.parametrize("boundary, match", [
    (lambda pts: np.zeros(len(pts), bool), "0 boundary node"),
    (lambda pts: np.arange(len(pts)) == 0, "1 boundary node"),
    (lambda pts: pts[:, 1] == 0.0, "beyond every boundary node"),        # bottom edge only
    (lambda pts: (pts[:, 0] == 0.0) | (pts[:, 1] == 0.0), "beyond every boundary node"),
    (lambda pts: np.ones(len(pts), bool), "nothing to solve"),
])
def test_ill_posed_dirichlet_problems_are_refused(boundary, match):
    pts = _grid_points()
    nodes = sspheat.NodeSet(pts, boundary(pts))
    p = problems.example3()
    with pytest.raises(ValueError, match=match):
        sspheat.solve_poisson(nodes, p.source, p.dirichlet)


@pytest.mark.parametrize("scale, shift", [(1e-300, 0.0), (1e-150, 3e-150), (1.0, -7.0),
                                          (1e155, 0.0), (1e160, 1e161), (1e300, 0.0)])
def test_solution_does_not_depend_on_the_units(scale, shift):
    """T = (x'^2 - y'^2) + x' y' is harmonic in the unit coordinates x' = (x - shift) / scale."""
    base = sspheat.perturbed_grid(17, 17, fraction=0.2, seed=3)

    def harmonic(u, v):
        return u**2 - v**2 + u * v

    def exact(x, y):
        return harmonic((x - shift) / scale, (y - shift) / scale)

    def zero(x, y):
        return np.zeros_like(x)

    reference = sspheat.solve_poisson(base, zero, harmonic)
    nodes = sspheat.NodeSet(base.points * scale + shift, base.boundary)
    sol = sspheat.solve_poisson(nodes, zero, exact)
    np.testing.assert_allclose(sol.temperature, reference.temperature, rtol=0, atol=1e-9)
    # the harmonic quadratic is reproduced exactly by the order-2 operators
    np.testing.assert_allclose(sol.temperature, exact(*nodes.points.T), atol=1e-9)
    assert sol.solve_info.condition == pytest.approx(reference.solve_info.condition, rel=1e-6)


def test_operators_in_unrepresentable_units_say_so():
    nodes = sspheat.NodeSet(_grid_points() * 1e-300, sspheat.uniform_grid(9, 9).boundary)
    with pytest.raises(ValueError, match="not representable"):
        sspheat.ssph_operators(nodes, derivatives=("laplacian",), stencil_policy="grow")
    values = sspheat.ssph_operators(nodes, derivatives=("value",), stencil_policy="grow")
    np.testing.assert_allclose(values["value"] @ np.ones(len(nodes)), 1.0, atol=1e-12)


@pytest.mark.parametrize("scale", [1e-6, 1e6])
def test_operators_scale_with_the_units(scale):
    base = sspheat.perturbed_grid(9, 9, fraction=0.2, seed=1)
    nodes = sspheat.NodeSet(base.points * scale, base.boundary)
    a = sspheat.ssph_operators(base, at_nodes=base.interior, derivatives=("dx", "laplacian"))
    b = sspheat.ssph_operators(nodes, at_nodes=nodes.interior, derivatives=("dx", "laplacian"))
    for name, power in (("dx", 1), ("laplacian", 2)):
        np.testing.assert_allclose(b[name].toarray() * scale**power, a[name].toarray(),
                                   rtol=1e-12, atol=1e-12 * abs(a[name]).max())


def test_nodes_closer_than_round_off_are_duplicates_at_any_scale():
    pts = _grid_points() * 1e-300
    assert len(sspheat.NodeSet(pts, np.zeros(len(pts), bool))) == 81   # no false duplicate
    pts[1] = pts[0] * (1 + 1e-15)
    with pytest.raises(ValueError, match="duplicate nodes: points 0 and 1"):
        sspheat.NodeSet(pts, np.zeros(len(pts), bool))


def test_nodes_spanning_more_than_the_float_range_are_refused():
    with pytest.raises(ValueError, match="rescale the coordinates"):
        sspheat.NodeSet([[-1e308, 0.0], [1e308, 1.0]], [True, True])


def test_collinear_nodes_raise_instead_of_growing_forever():
    x = np.linspace(0.0, 1.0, 30)
    nodes = sspheat.NodeSet(np.column_stack([x, 2 * x]), np.isin(np.arange(30), [0, 29]))
    with pytest.raises(sspheat.StencilError, match="grown 10-fold"):
        sspheat.ssph_operators(nodes, at_nodes=nodes.interior, stencil_policy="grow")


def test_every_ssph_setting_reaches_the_solve():
    p = problems.example3()
    nodes = sspheat.uniform_grid(9, 17, 1.0, 2.0)
    base = sspheat.solve_poisson(nodes, p.source, p.dirichlet)
    numpy = sspheat.solve_poisson(nodes, p.source, p.dirichlet, engine="numpy", min_rcond=1e-8)
    assert numpy.settings.engine == "numpy" and numpy.settings.min_rcond == 1e-8
    np.testing.assert_allclose(numpy.temperature, base.temperature, rtol=1e-9)
    with pytest.raises(sspheat.StencilError):
        sspheat.solve_poisson(nodes, p.source, p.dirichlet, min_rcond=0.5)
    with pytest.raises(TypeError, match="unknown SSPH setting.*'kernal'.*kernel, support_factor"):
        sspheat.solve_poisson(nodes, p.source, p.dirichlet, kernal="rgf")
    with pytest.raises(ValueError, match="min_rcond must be below 1"):
        sspheat.SSPHSettings(min_rcond=2.0)


@pytest.mark.parametrize("values", [np.array([1.0, 2.0]) * 1e-160, np.array([1.0, 2.0]) * 1e160,
                                    np.array([1.0, -2.0]) * 1e307])
def test_error_norms_neither_underflow_nor_overflow(values):
    assert sspheat.l2_error_percent(values * 1.01, values) == pytest.approx(1.0, rel=1e-12)
    assert sspheat.l2_error_percent(-values, values) == pytest.approx(200.0, rel=1e-12)


@pytest.mark.parametrize("function", [sspheat.l2_error_percent, sspheat.max_error])
def test_error_norms_refuse_complex_values(function):
    with pytest.raises(TypeError, match="real numbers, got complex"):
        function(np.array([1.0 + 1e-3j, 2.0]), np.array([1.0, 2.0]))


def test_complex_source_is_refused():
    p = problems.example3()
    with pytest.raises(TypeError, match="source.*complex"):
        sspheat.solve_poisson(sspheat.uniform_grid(5, 5), lambda x, y: x + 1j, p.dirichlet)



# --- cases found by the hostile-input probe of issue 13 -------------------------------------

@pytest.mark.parametrize("separation", [1e-7, 1e-4, 1e-3])
def test_nearly_coincident_nodes_are_refused(separation):
    grid = sspheat.uniform_grid(9, 18, 1.0, 2.0)
    nodes = sspheat.NodeSet(np.vstack([grid.points, grid.points[70] + separation]),
                            np.append(grid.boundary, False))
    p = problems.example3()
    with pytest.raises(ValueError, match=r"nodes 70 and 162 .* of the local spacing apart"):
        sspheat.solve_poisson(nodes, p.source, p.dirichlet)


def test_moderately_close_nodes_still_solve():
    grid = sspheat.uniform_grid(9, 18, 1.0, 2.0)
    nodes = sspheat.NodeSet(np.vstack([grid.points, grid.points[70] + 0.01]),
                            np.append(grid.boundary, False))
    p = problems.example3()
    sol = sspheat.solve_poisson(nodes, p.source, p.dirichlet)
    # measured 0.0108 % (0.0066 % without the extra node)
    assert sspheat.l2_error_percent(sol.temperature, p.exact(*nodes.points.T)) < 0.0114


@pytest.mark.parametrize("edges", [("bottom", "top"), ("left", "right"), ("bottom", "left", "right")])
def test_boundaries_marked_on_some_edges_only_are_refused(edges):
    grid = sspheat.uniform_grid(17, 37, 1.0, 2.0)
    x, y = grid.points.T
    sides = {"bottom": y == 0, "top": y == 2, "left": x == 0, "right": x == 1}
    nodes = sspheat.NodeSet(grid.points, np.any([sides[e] for e in edges], axis=0))
    p = problems.example3()
    with pytest.raises(ValueError, match="has all its stencil neighbours on one side"):
        sspheat.solve_poisson(nodes, p.source, p.dirichlet)


def test_overflowing_data_are_named_as_such():
    p = problems.example3()
    with pytest.raises(ValueError, match="right-hand side overflows"):
        sspheat.solve_poisson(sspheat.uniform_grid(9, 9), p.source, lambda x, y: 1e308 + 0 * x)


def test_evaluating_outside_the_node_set_is_refused():
    p = problems.example3()
    grid = sspheat.uniform_grid(9, 9)
    sol = sspheat.solve_poisson(grid, p.source, p.dirichlet)
    with pytest.raises(ValueError, match="outside the node set's domain by more than half"):
        sol.evaluate([[1.5, 0.5]], stencil_policy="grow")
    assert sol.evaluate([[1.0, 1.0]], stencil_policy="grow")[0] == pytest.approx(2 * np.e)
    bare = sspheat.NodeSet(grid.points, grid.boundary, grid.tags, grid.normals)   # no domain
    sol = sspheat.solve_poisson(bare, p.source, p.dirichlet)
    with pytest.raises(ValueError, match="outside the node set's bounding box"):
        sol.evaluate([[1.05, 0.5]], stencil_policy="grow")


@pytest.mark.parametrize("derivative", [(1.5, 0), (-1, 0), (1,), ("a", "b")])
def test_derivative_exponents_must_be_non_negative_integer_pairs(derivative):
    nodes = sspheat.uniform_grid(9, 9)
    with pytest.raises(ValueError, match="pair \\(a, b\\) of non-negative integers"):
        sspheat.ssph_operators(nodes, at_nodes=nodes.interior, derivatives=(derivative,))


def test_solve_with_too_low_an_order_names_the_order():
    p = problems.example3()
    with pytest.raises(ValueError, match="needs Taylor order 2, but order=1"):
        sspheat.solve_poisson(sspheat.uniform_grid(9, 9), p.source, p.dirichlet, order=1)


def test_amg_on_systems_below_its_coarsest_level_is_a_direct_solve():
    x, info = solve_linear(sp.diags([1.0, 2.0]).tocsr(), np.ones(2), solver="amg")
    np.testing.assert_allclose(x, [1.0, 0.5])
    assert info.solver == "direct"


@pytest.mark.parametrize("A, rhs, match", [
    (np.eye(2), np.ones(2), "scipy sparse matrix"),
    (sp.csr_matrix((2, 3)), np.ones(2), "square"),
    (sp.eye(2, format="csr"), np.ones(3), r"shape \(2,\)"),
    (sp.eye(2, format="csr", dtype=complex), np.ones(2), "real"),
])
def test_solve_linear_checks_its_system(A, rhs, match):
    with pytest.raises((TypeError, ValueError), match=match):
        solve_linear(A, rhs)


def test_masked_arrays_are_refused():
    points = np.ma.masked_array([[0.0, 0.0], [1.0, 1.0]], mask=[[0, 0], [1, 0]])
    with pytest.raises(TypeError, match="masked array"):
        sspheat.NodeSet(points, [True, True])


@pytest.mark.parametrize("numerical, exact, expected", [
    (np.array([1.0, 1.5, 1.7]) * 1e308 * (1 + np.array([1e-3, -1e-3, 2e-3])),
     np.array([1.0, 1.5, 1.7]) * 1e308, 0.15530782714544),
    ([1.7e308] * 4, [1.6e308] * 4, 6.25),
    ([1.7e308, -1.7e308], [-1.7e308, 1.7e308], 200.0),
])
def test_error_norm_near_the_largest_float(numerical, exact, expected):
    assert sspheat.l2_error_percent(numerical, exact) == pytest.approx(expected, rel=1e-9)


def test_ssph_boundary_rows_that_barely_weight_their_node_warn():
    p = problems.exp_xy()
    uniform = sspheat.uniform_grid(17, 33, 1.0, 2.0)
    grid = sspheat.NodeSet(uniform.points, uniform.boundary)   # the 'neighbours' rule
    with pytest.warns(UserWarning, match="give their own node a weight below 0.45"):
        sspheat.solve_poisson(grid, p.source, p.dirichlet, kernel="constant", boundary_rows="ssph",
                              stencil_policy="grow")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sspheat.solve_poisson(grid, p.source, p.dirichlet, boundary_rows="ssph",
                              stencil_policy="grow")


def _without_boundary(nodes, tag):
    return sspheat.NodeSet(nodes.points, nodes.boundary & (nodes.tags != tag))


@pytest.mark.parametrize("radius, spacing", [(0.5, 0.05), (0.25, 0.05), (0.1, 0.05)])
def test_unmarked_holes_are_refused(radius, spacing):
    # an unmarked hole of the annulus gave a 1.40 % error instead of 0.0025 %, silently; its rim
    # nodes see their neighbours curve round the hole, so no half-plane is empty (gap < 180)
    nodes = sspheat.scattered_nodes(sspheat.domains.annulus(radius, 1.0), spacing)
    p = problems.annulus_smooth(radius, 1.0)
    with pytest.raises(ValueError, match=r"border a region without nodes .*mark the nodes"):
        sspheat.solve_poisson(_without_boundary(nodes, "inner"), p.source, p.dirichlet)


def test_a_missing_chunk_of_nodes_is_refused():
    nodes = sspheat.scattered_nodes(sspheat.domains.rectangle(1.0, 1.0), 0.025)
    keep = np.hypot(*(nodes.points - 0.5).T) > 0.1
    p = problems.exp_xy(1.0, 1.0)
    with pytest.raises(ValueError, match="border a region without nodes"):
        sspheat.solve_poisson(sspheat.NodeSet(nodes.points[keep], nodes.boundary[keep]),
                              p.source, p.dirichlet)


def test_marked_holes_and_jittered_grids_still_solve():
    # the largest gaps inside legitimate node sets: 83 degrees (scattered), 99 (45 % jitter);
    # errors measured 0.00253 % and 0.0171 % (margins of 20 % and 15 %)
    p = problems.annulus_smooth()
    nodes = sspheat.scattered_nodes(p.domain, 0.05)
    sol = sspheat.solve_poisson(nodes, p.source, p.dirichlet)
    assert sspheat.l2_error_percent(sol.temperature, p.exact(*nodes.points.T)) < 0.003
    grid = sspheat.perturbed_grid(33, 65, 1.0, 2.0, fraction=0.45, seed=1)
    p = problems.exp_xy()
    sol = sspheat.solve_poisson(grid, p.source, p.dirichlet)
    assert sspheat.l2_error_percent(sol.temperature, p.exact(*grid.points.T)) < 0.02


def _laplacian_5point(n):
    one = sp.diags([-1.0, 2.0, -1.0], [-1, 0, 1], shape=(n, n))
    return (sp.kron(sp.eye(n), one) + sp.kron(one, sp.eye(n))).tocsr()


def test_large_amg_solves_go_past_rtol_to_the_discretisation_target():
    from sspheat.equations.solvers import discretisation_target

    A = _laplacian_5point(200)   # 40,000 unknowns, an M-matrix: Ruge-Stueben
    rhs = np.ones(A.shape[0])
    x, info = solve_linear(A, rhs, solver="amg", rtol=1e-9)
    assert info.solver == "amg-rs"
    # condition lower bound about 1e4 (taken at rtol, recorded at the end): the target is
    # below 1e-9 by far
    assert info.target < 1e-11
    assert info.target == pytest.approx(discretisation_target(1e-9, A.shape[0], info.condition),
                                        rel=1e-6)
    assert info.residual <= info.target
    exact = sp.linalg.spsolve(A.tocsc(), rhs)
    assert np.linalg.norm(x - exact) <= 1e-10 * np.linalg.norm(exact)


def test_the_discretisation_target_never_loosens_rtol_and_has_a_floor():
    from sspheat.equations.solvers import TARGET_FLOOR, discretisation_target

    assert discretisation_target(1e-10, 100, 10.0) == 1e-10
    assert discretisation_target(1e-14, 10**6, 1e3) == 1e-14
    assert discretisation_target(1e-10, 10**9, 1e6) == TARGET_FLOOR


def _disc_nodes():
    """disc_exp_xy and scattered nodes of the disc at spacing 0.02."""
    p = problems.disc_exp_xy()
    return p, sspheat.scattered_nodes(p.domain, 0.02, seed=0)


def _disc_system():
    """The system of disc_exp_xy on :func:`_disc_nodes` (smoothed aggregation)."""
    p, nodes = _disc_nodes()
    sol = sspheat.solve_poisson(nodes, p.source, p.dirichlet, solver="direct")
    return sp.csr_array(sol.matrix), sol.rhs


def test_the_aggregation_hierarchy_is_pyamgs_with_less_memory():
    import pyamg

    from sspheat.equations import multigrid

    A, rhs = _disc_system()
    assert not multigrid._m_matrix_signs(A)   # scattered nodes: smoothed aggregation
    ours = multigrid._aggregation_hierarchy(A)
    theirs = pyamg.smoothed_aggregation_solver(
        A, symmetry="symmetric",
        strength=("symmetric", {"theta": multigrid.AGGREGATION_THRESHOLD}),
        smooth=("jacobi", {"weighting": "local", "omega": multigrid.JACOBI_WEIGHT}),
        improve_candidates=None,
        max_coarse=multigrid.AMG_MAX_COARSE, coarse_solver="splu", **multigrid._SWEEPS)
    assert [lv.A.shape for lv in ours.levels] == [lv.A.shape for lv in theirs.levels]
    assert len(ours.levels) >= 3
    fine = sp.csr_array(ours.levels[0].P) - sp.csr_array(theirs.levels[0].P)
    assert abs(fine).max() < 1e-12
    iterations = []
    for hierarchy in (ours, theirs):
        residuals = []
        hierarchy.solve(rhs, tol=1e-10, maxiter=100, accel="bicgstab", residuals=residuals)
        iterations.append(len(residuals) - 1)
    assert abs(iterations[0] - iterations[1]) <= 1 and iterations[0] <= 12, iterations


def test_the_prolongator_weight_keeps_the_disc_iterations_down():
    # 2 x 10^5 scattered disc nodes to the discretisation target: 7 iterations measured with
    # JACOBI_WEIGHT 1.8, 9 with pyamg's 4/3 (and 12 against 9 at 10^6, 21 against 10 at 10^7);
    # one iteration of margin
    p = problems.disc_exp_xy()
    nodes = sspheat.scattered_nodes(p.domain, np.sqrt(p.domain.area / 2e5), seed=0)
    info = sspheat.solve_poisson(nodes, p.source, p.dirichlet, solver="amg").solve_info
    assert info.solver == "amg-sa" and info.residual <= info.target
    assert info.iterations <= 8, info


def _grid_system():
    """The condensed system of exp_xy on a 61 x 121 grid (M-matrix signs: Ruge-Stueben)."""
    p = problems.get_problem("exp_xy")
    sol = sspheat.solve_poisson(sspheat.uniform_grid(61, 121, 1.0, 2.0), p.source, p.dirichlet,
                                solver="direct")
    return sp.csr_array(sol.matrix), sol.rhs


def _random_m_matrix(n=6000, seed=1):
    """A diagonally dominant matrix of M-matrix signs, off-diagonal magnitudes spread over
    two decades (so that strength thresholds matter)."""
    rng = np.random.default_rng(seed)
    B = sp.random(n, n, density=8 / n, random_state=seed, data_rvs=lambda k: 10 ** rng.uniform(
        -2, 0, k))
    B = sp.csr_array(B + B.T)
    B.setdiag(0)
    B.eliminate_zeros()
    return sp.csr_array(sp.diags(B.sum(axis=1) + 0.01) - B)


def _anisotropic_m_matrix():
    """An anisotropic diffusion matrix on a 90 x 90 grid: its coarse levels' RS splitting
    depends on the order of their entries (a graph left in R A P's order gave 157 unknowns
    on the coarsest level where pyamg has 160)."""
    import pyamg

    stencil = pyamg.gallery.diffusion_stencil_2d(epsilon=0.1, theta=0.0, type="FD")
    return sp.csr_array(pyamg.gallery.stencil_grid(stencil, (90, 90), format="csr"))


def _with_identity_rows():
    """The 40 x 40 Poisson matrix with every 7th row replaced by an identity row."""
    import pyamg

    A = pyamg.gallery.poisson((40, 40), format="csr").tolil()
    for i in range(0, 1600, 7):
        A[i, :] = 0
        A[i, i] = 1.0
    return sp.csr_array(A.tocsr())


@pytest.mark.parametrize("system", ["grid", "random", "anisotropic", "identity rows"])
def test_the_classical_hierarchy_is_pyamgs_ruge_stueben(system):
    import pyamg

    from sspheat.equations import multigrid

    A = {"grid": lambda: _grid_system()[0], "random": _random_m_matrix,
         "anisotropic": _anisotropic_m_matrix, "identity rows": _with_identity_rows}[system]()
    assert multigrid._m_matrix_signs(A)
    theirs = pyamg.ruge_stuben_solver(A, interpolation="direct",
                                      max_coarse=multigrid.AMG_MAX_COARSE, coarse_solver="splu",
                                      **multigrid._SWEEPS)
    pattern = pyamg.strength.classical_strength_of_connection(A, multigrid.CLASSICAL_THRESHOLD)
    strong = multigrid._entries(A, multigrid._classical_strength(
        A.indptr, A.indices, A.data, multigrid.CLASSICAL_THRESHOLD), values=False)
    assert (strong != (pattern != 0)).nnz == 0
    ours = multigrid._classical_hierarchy(A)
    assert [lv.A.shape for lv in ours.levels] == [lv.A.shape for lv in theirs.levels]
    assert len(ours.levels) >= 3
    for mine, pyamgs in zip(ours.levels[:-1], theirs.levels[:-1]):
        assert abs(mine.P - pyamgs.P).max() <= 1e-15 * abs(pyamgs.P).max()
    coarsest = [lv.levels[-1].A for lv in (ours, theirs)]
    assert abs(coarsest[0] - coarsest[1]).max() <= 1e-14 * abs(coarsest[1]).max()


def test_strong_connections_are_the_matrix_itself_only_where_all_are_strong_and_canonical():
    from sspheat.equations import multigrid

    A = _grid_system()[0]
    strong = multigrid._classical_strength(A.indptr, A.indices, A.data,
                                           multigrid.CLASSICAL_THRESHOLD)
    assert strong.all() and A.has_canonical_format   # SSPH's grid system: every entry strong
    assert multigrid._strong_connections(A, strong) is A
    # one weak entry, or entries out of order: a canonical copy of the strong ones
    weak = strong.copy()
    weak[1] = False
    some = multigrid._strong_connections(A, weak)
    assert some is not A and some.nnz == A.nnz - 1 and some.has_canonical_format
    # each row's entries reversed: the same matrix, not sorted
    unsorted = sp.csr_array((np.concatenate([A.data[a:b][::-1] for a, b in
                                             zip(A.indptr[:-1], A.indptr[1:])]),
                             np.concatenate([A.indices[a:b][::-1] for a, b in
                                             zip(A.indptr[:-1], A.indptr[1:])]),
                             A.indptr.copy()), shape=A.shape)
    copy = multigrid._strong_connections(unsorted, strong)
    assert copy is not unsorted and copy.has_canonical_format
    assert (copy != A).nnz == 0


@pytest.mark.parametrize("system", ["grid", "disc", "one level"])
def test_the_single_precision_cycle_is_one_pyamg_v_cycle(system):
    from pyamg.multilevel import MultilevelSolver

    from sspheat.equations import multigrid

    if system == "grid":
        A, rhs = _grid_system()
    elif system == "one level":   # all F points: the hierarchy is its coarsest level
        rng = np.random.default_rng(0)
        A, rhs = sp.csr_array(sp.diags(rng.uniform(1, 2, 600))), rng.standard_normal(600)
    else:
        A, rhs = _disc_system()
    hierarchy, kind = multigrid.amg_hierarchy(A)
    assert kind == {"grid": "amg-rs", "disc": "amg-sa", "one level": "amg-rs"}[system]
    assert (len(hierarchy.levels) == 1) == (system == "one level")
    levels = []
    for level in hierarchy.levels:
        single = MultilevelSolver.Level()
        single.A = multigrid._in_single_precision(level.A)
        if hasattr(level, "P"):
            single.P = multigrid._in_single_precision(level.P)
            single.R = multigrid._in_single_precision(level.R)
        levels.append(single)
    pyamgs = multigrid._multilevel(levels)
    scale = multigrid._unit_scale(rhs)
    expected = pyamgs.solve((scale * rhs).astype(np.float32), maxiter=1, cycle="V",
                            tol=1e-30).astype(float) / scale
    assert np.array_equal(multigrid.single_precision_cycle(hierarchy).matvec(rhs), expected)


def _bytes_left_to_the_cyclic_collector(run):
    """Bytes of the numpy arrays that, after ``run()``, only Python's cyclic collector would
    free: those referred to by unreachable objects (arrays themselves are not tracked by gc).
    For tests with the ``without_cyclic_collector`` fixture."""
    import gc

    gc.set_debug(gc.DEBUG_SAVEALL)
    try:
        run()
        gc.collect()
        # type(), not isinstance: numba compiling on first use leaves weak proxies, whose
        # referents may be gone (isinstance would raise ReferenceError)
        arrays = {id(r): r.nbytes for o in gc.garbage for r in gc.get_referents(o)
                  if issubclass(type(r), np.ndarray)}
    finally:
        gc.set_debug(0)
        gc.garbage.clear()
    return sum(arrays.values())


@pytest.mark.parametrize("system", ["grid", "disc", "solve_poisson on the disc"])
def test_an_amg_solve_frees_its_preconditioner_without_the_cyclic_collector(
        system, without_cyclic_collector):
    # a V-cycle written as a nested function that called itself held itself in its closure
    # cell: each solve's single-precision hierarchy stayed alive until the cyclic collector
    # ran, and a 3-repeat case at 10^6 disc nodes peaked 40 % higher (docs/scale.md)
    if system == "solve_poisson on the disc":
        p, nodes = _disc_nodes()
        solutions = []
        assert _bytes_left_to_the_cyclic_collector(lambda: solutions.append(
            sspheat.solve_poisson(nodes, p.source, p.dirichlet, solver="amg"))) == 0
        info = solutions[0].solve_info
    else:
        A, rhs = _grid_system() if system == "grid" else _disc_system()
        infos = []
        assert _bytes_left_to_the_cyclic_collector(
            lambda: infos.append(solve_linear(A, rhs, solver="amg")[1])) == 0
        info = infos[0]
    assert info.solver.startswith("amg") and info.iterations > 0


def _random_system():
    # a matrix whose unseeded onenormest estimates of ||A^-1|| differ with numpy's global
    # seed (281, 284 and 291 over seeds 0-5)
    return (sp.random(300, 300, density=0.02, random_state=4) + sp.eye(300)).tocsr()


def test_the_direct_condition_estimate_is_reproducible_and_leaves_numpy_random_alone():
    A, b = _random_system(), np.ones(300)
    estimates = []
    for seed in range(6):
        np.random.seed(seed)
        estimates.append(solve_linear(A, b, "direct")[1].condition)
        after = np.random.random()
        np.random.seed(seed)
        assert after == np.random.random()   # the global generator went on as if untouched
    assert len(set(estimates)) == 1


@pytest.mark.parametrize("scale", [1e-300, 1e-36, 1e35, 1e300])
def test_amg_solves_data_of_any_magnitude_as_the_direct_solver(scale):
    # the V-cycle runs in float32 (range 1e-38..3e38) and norms square the entries
    nodes = sspheat.uniform_grid(41, 41)
    solutions = [sspheat.solve_poisson(nodes, lambda x, y: scale * (x * x + y * y) * np.exp(x * y),
                                       lambda x, y: scale * np.exp(x * y), solver=solver)
                 for solver in ("direct", "amg")]
    direct, amg = (s.temperature / scale for s in solutions)
    assert np.all(np.isfinite(amg)) and np.max(np.abs(amg - direct)) < 1e-9 * np.abs(direct).max()


def test_an_amg_solve_that_ends_far_above_its_target_warns():
    # a nearly singular Laplacian (Neumann-like ends, one stray entry): residual 5e-10 at the
    # end against a target of 1e-13; returned (below 10 rtol), with a warning
    n = 40
    one = sp.diags([-1.0, 2.0, -1.0], [-1, 0, 1], shape=(n, n)).tolil()
    one[0, 0] = one[-1, -1] = 1
    A = (sp.kron(sp.eye(n), one) + sp.kron(one, sp.eye(n))
         + sp.csr_matrix(([1e-3], ([0], [3])), shape=(n * n, n * n))).tocsr()
    with pytest.warns(UserWarning, match="above 100 times the 1e-13"):
        x, info = solve_linear(A, np.ones(n * n), "amg")
    assert info.target == 1e-13 and 1e-11 < info.residual <= 1e-9


def test_amg_solves_a_matrix_of_integers():
    import pyamg

    A = sp.csr_array(pyamg.gallery.poisson((30, 30), format="csr").astype(np.int64))
    x, info = solve_linear(A, np.ones(900), solver="amg")
    assert info.solver == "amg-rs" and info.residual < 1e-9
    assert np.allclose(x, solve_linear(A.astype(float), np.ones(900), solver="direct")[0])


@pytest.mark.parametrize("system", ["grid", "disc"])
@pytest.mark.parametrize("start", ["zero", "iterate"])
def test_the_bicgstab_is_pyamgs_digit_for_digit(system, start):
    from pyamg.krylov import bicgstab as pyamg_bicgstab

    from sspheat.equations import _bicgstab, multigrid

    A, rhs = _grid_system() if system == "grid" else _disc_system()
    cycle = multigrid.single_precision_cycle(multigrid.amg_hierarchy(A)[0])
    x0 = None if start == "zero" else np.linspace(-1.0, 1.0, rhs.size)
    residuals = []
    expected, _ = pyamg_bicgstab(A, rhs, x0=x0, tol=1e-11, maxiter=30, M=cycle,
                                 residuals=residuals)
    x, norms = _bicgstab.bicgstab(A, rhs, x0, 1e-11, 30, cycle)
    assert len(residuals) >= 4   # several iterations compared, not a start that converged
    assert norms == residuals
    assert np.array_equal(x, expected)


def _random_csr(rng, index, precision=np.float64):
    """A random 300 x 200 CSR matrix with ``index`` indices and ``precision`` values."""
    A = sp.random_array((300, 200), density=0.05, format="csr", rng=rng, dtype=precision)
    return sp.csr_array((A.data, A.indices.astype(index), A.indptr.astype(index)),
                        shape=A.shape)


@pytest.mark.parametrize("precision", [np.float32, np.float64])
@pytest.mark.parametrize("index", [np.int32, np.int64])
def test_the_products_into_given_vectors_are_scipys(precision, index):
    from sspheat.equations import _csr

    rng = np.random.default_rng(3)
    A = _random_csr(rng, index, precision)
    x, b = rng.standard_normal(200).astype(precision), rng.standard_normal(300).astype(precision)
    out = np.empty(300, dtype=precision)
    assert np.array_equal(_csr.product(A, x, out), A @ x)
    assert np.array_equal(_csr.residual(A, x, b, out), b - A @ x)
    assert out.dtype == precision
    expected = b + 0   # out += A @ x, as scipy computes it
    expected += A @ x
    added = b.copy()
    assert np.array_equal(_csr.add_product(A, x, added, np.empty_like(b)), expected)


@pytest.mark.parametrize("index", [np.int32, np.int64])
def test_the_column_selection_in_one_pass_is_scipys(index):
    from sspheat.equations import _csr

    rng = np.random.default_rng(4)
    A = _random_csr(rng, index)
    columns = np.sort(rng.choice(200, 120, replace=False))
    mine, scipys = _csr.column_selection(A, columns), A[:, columns]
    assert mine.shape == scipys.shape == (300, 120)
    for part in ("indptr", "indices", "data"):
        assert np.array_equal(getattr(mine, part), getattr(scipys, part))
    assert mine.indices.dtype == index
    assert type(_csr.column_selection(sp.csr_matrix(A), columns)) is sp.csr_matrix


def test_the_condensed_matrix_keeps_its_documented_class():
    import sspheat

    problem = sspheat.problems.get_problem("example3")
    nodes = sspheat.uniform_grid(9, 17, problem.a, problem.b)
    # nodal rows: the condensed matrix, a column selection; SSPH rows: the full system
    for rows, settings in (("nodal", {}), ("ssph", {"support_factor": 2.2})):
        solution = sspheat.solve_poisson(nodes, problem.source, problem.dirichlet,
                                         boundary_rows=rows, **settings)
        assert type(solution.matrix) is sp.csr_matrix   # Solution documents csr_matrix
