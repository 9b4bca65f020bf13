"""SSPH collocation on the paper's examples: exactness, error thresholds, convergence rates."""

import time

import numpy as np
import pandas as pd
import pytest
from conftest import fitted_rate

import sspheat
from sspheat import problems
from studies import convergence, thresholds

QUADRATIC = problems.Problem("quadratic", source=lambda x, y: 2.0 - 6.0 + 0 * x,
                             exact=lambda x, y: 1 + x - 2 * y + x**2 - 3 * y**2 + 0.5 * x * y,
                             a=1.0, b=2.0)


def solve(problem, nx, ny, **kw):
    nodes = sspheat.uniform_grid(nx, ny, problem.a, problem.b)
    sol = sspheat.solve_poisson(nodes, problem.source, problem.dirichlet, **kw)
    return nodes, sol, sspheat.l2_error_percent(sol.temperature, problem.exact(*nodes.points.T))


@pytest.mark.parametrize("fraction", [0.0, 0.1])
@pytest.mark.parametrize("boundary_rows", ["nodal", "ssph"])
def test_quadratic_solution_is_exact(fraction, boundary_rows):
    nodes = sspheat.perturbed_grid(9, 18, 1.0, 2.0, fraction=fraction, seed=11)
    sol = sspheat.solve_poisson(nodes, QUADRATIC.source, QUADRATIC.dirichlet,
                                boundary_rows=boundary_rows, stencil_policy="grow")
    exact = QUADRATIC.exact(*nodes.points.T)
    assert np.max(np.abs(sol.temperature - exact)) <= 1e-9 * np.max(np.abs(exact))
    xy = np.array([[0.31, 0.77], [0.5, 1.5]])
    np.testing.assert_allclose(sol.evaluate(xy), QUADRATIC.exact(*xy.T), rtol=1e-9)


# The paper's examples on the paper's grids, against the measured Eq. (15) errors of
# tests/regression_thresholds.csv (derived by studies/thresholds.py from the quick convergence
# study, whose SSPH cases are these: uniform grids, d = 2, nodal Dirichlet rows, SuperLU). That
# file allows 5 % above the measured value; these cases, the paper's own, get a tighter band of
# 2 % each way: not worse, and not suspiciously better either (a big drop means the method
# changed, not improved).
PAPER_GRIDS = tuple(convergence.PAPER_GRIDS)
PAPER_CASES = [(name, kernel) for name in ("example1", "example2", "example3")
               for kernel in ("rsgf", "rgf")]
BAND = 1.02


def measured_paper_errors():
    table = pd.read_csv(thresholds.THRESHOLDS)
    rows = table[(table.method == "ssph") & (table.kind == "max_error")
                 & (table.error == "l2_nodal_percent")]
    return {(r.problem, r.variant, r.nx, r.ny): r.measured for r in rows.itertuples()}


def test_regression_thresholds_cover_the_paper_cases():
    measured = measured_paper_errors()
    missing = [(name, kernel, nx, ny) for name, kernel in PAPER_CASES for nx, ny in PAPER_GRIDS
               if (name, kernel, nx, ny) not in measured]
    assert not missing, f"tests/regression_thresholds.csv lacks {missing}"


@pytest.mark.parametrize("case", PAPER_CASES, ids="/".join)
def test_paper_examples_on_paper_grids_match_measured_errors(case):
    name, kernel = case
    problem = problems.get_problem(name)
    measured = measured_paper_errors()
    for nx, ny in PAPER_GRIDS:
        expected = measured[(name, kernel, nx, ny)]
        _, _, err = solve(problem, nx, ny, kernel=kernel, support_factor=2.0)
        assert err <= BAND * expected, f"{name}/{kernel} {nx}x{ny}: {err:.6e} % > {BAND} x {expected:.6e} %"
        assert err >= expected / BAND, f"{name}/{kernel} {nx}x{ny}: {err:.6e} % far below {expected:.6e} %"


RATE_GRIDS = ((9, 18), (17, 37), (33, 73))
# What theory allows, whatever the golden file says: second order for the smooth examples,
# first order for example1 (corner singularities of its discontinuous data). The measured
# rates, and the tighter floors derived from them, are in tests/regression_thresholds.csv.
MIN_RATE = {"example1": 0.9, "example2": 1.8, "example3": 1.8}


@pytest.mark.parametrize("name", sorted(MIN_RATE))
@pytest.mark.parametrize("kernel", ["rsgf", "rgf"])
def test_fitted_convergence_rate(name, kernel):
    problem = problems.get_problem(name)
    spacing, errors = [], []
    for nx, ny in RATE_GRIDS:
        nodes, _, err = solve(problem, nx, ny, kernel=kernel)
        spacing.append(nodes.spacing.min())
        errors.append(err)
    rate = fitted_rate(spacing, errors)
    assert rate >= MIN_RATE[name], f"{name}/{kernel}: rate {rate:.3f} < {MIN_RATE[name]}"
    if name == "example1":
        assert rate <= 1.1, "example1 is limited by its corner singularities to about first order"


def test_amg_solver_matches_direct_solver():
    problem = problems.exp_xy()
    nodes = sspheat.uniform_grid(33, 65, 1.0, 2.0)
    direct = sspheat.solve_poisson(nodes, problem.source, problem.dirichlet, solver="direct")
    amg = sspheat.solve_poisson(nodes, problem.source, problem.dirichlet, solver="amg", rtol=1e-11)
    assert amg.solve_info.solver == "amg-rs" and amg.solve_info.iterations > 0
    assert amg.solve_info.residual <= 1e-10
    np.testing.assert_allclose(amg.temperature, direct.temperature, rtol=1e-8)


def test_solution_records_timings_and_matrix():
    start = time.perf_counter()
    nodes, sol, _ = solve(problems.example3(), 9, 18)
    wall = time.perf_counter() - start
    assert set(sol.timings) == {"operators", "assembly", "solve", "search", "weights", "matrices"}
    assert all(np.isfinite(t) and t > 0 for t in sol.timings.values()), sol.timings
    parts = sol.timings["search"] + sol.timings["weights"] + sol.timings["matrices"]
    assert parts <= sol.timings["operators"]
    assert sol.timings["operators"] + sol.timings["assembly"] + sol.timings["solve"] <= wall
    assert sol.matrix.shape == (nodes.interior.size, nodes.interior.size)
    np.testing.assert_array_equal(sol.unknowns, nodes.interior)
    np.testing.assert_allclose(sol.matrix @ sol.temperature[sol.unknowns], sol.rhs, atol=1e-9)
    assert sol.laplacian.shape == (nodes.interior.size, len(nodes))


def quadratic_gradient(x, y):
    return np.column_stack([1 + 2 * x + 0.5 * y, -2 - 6 * y + 0.5 * x])


def test_gradient_of_a_quadratic_solution_is_exact_inside(rng):
    nodes = sspheat.uniform_grid(9, 18, 1.0, 2.0)
    sol = sspheat.solve_poisson(nodes, QUADRATIC.source, QUADRATIC.dirichlet)
    points = np.vstack([rng.uniform([0.2, 0.2], [0.8, 1.8], size=(50, 2)),
                        nodes.points[nodes.interior]])
    gradient = sol.gradient(points)
    assert gradient.shape == (len(points), 2)
    scale = np.abs(quadratic_gradient(*points.T)).max()
    # measured: 1.1e-13 of the scale
    np.testing.assert_allclose(gradient, quadratic_gradient(*points.T), rtol=0, atol=1e-11 * scale)


def test_gradient_on_the_boundary_needs_grown_stencils():
    nodes = sspheat.uniform_grid(9, 18, 1.0, 2.0)
    sol = sspheat.solve_poisson(nodes, QUADRATIC.source, QUADRATIC.dirichlet)
    corner = nodes.points[:1]
    with pytest.raises(sspheat.StencilError, match="stencil_policy='grow'"):
        sol.gradient(corner)
    np.testing.assert_allclose(sol.gradient(corner, stencil_policy="grow"),
                               quadratic_gradient(*corner.T), atol=1e-10)


# exp_xy (not separable): largest gradient error at a lattice of 91 interior points that are
# nodes of none of these grids, measured on 2026-12-13: 2.033e-2, 5.122e-3, 1.272e-3, a fitted
# rate of 1.999 (the 9x18 grid is not yet asymptotic). Margins as in the regression thresholds.
GRADIENT_GRIDS = ((17, 37), (33, 73), (65, 145))
GRADIENT_FINEST_ERROR, GRADIENT_RATE = 1.2716e-3, 1.999


def test_gradient_converges_at_second_order():
    problem = problems.exp_xy()
    x, y = np.meshgrid(np.linspace(0.2, 0.8, 7), np.linspace(0.2, 1.8, 13))
    points = np.column_stack([x.ravel(), y.ravel()]) + 0.013
    exact = np.column_stack(problem.gradient(*points.T))
    spacing, errors = [], []
    for nx, ny in GRADIENT_GRIDS:
        nodes, sol, _ = solve(problem, nx, ny)
        spacing.append(nodes.spacing.min())
        errors.append(np.abs(sol.gradient(points) - exact).max())
    assert errors[-1] <= thresholds.ERROR_MARGIN * GRADIENT_FINEST_ERROR, errors
    assert fitted_rate(spacing, errors) >= GRADIENT_RATE - thresholds.RATE_MARGIN, errors


def test_amg_on_the_full_system_with_ssph_boundary_rows():
    problem = problems.exp_xy()
    nodes = sspheat.uniform_grid(33, 65, 1.0, 2.0)
    kw = dict(boundary_rows="ssph", stencil_policy="grow")
    direct = sspheat.solve_poisson(nodes, problem.source, problem.dirichlet, solver="direct", **kw)
    amg = sspheat.solve_poisson(nodes, problem.source, problem.dirichlet, solver="amg",
                                rtol=1e-11, **kw)
    assert direct.matrix.shape == (len(nodes), len(nodes))
    assert amg.solve_info.solver == "amg-sa" and amg.solve_info.residual <= 1e-10
    np.testing.assert_allclose(amg.temperature, direct.temperature, rtol=1e-8)


def test_stencil_error_from_solve_names_the_node():
    nodes = sspheat.perturbed_grid(17, 37, 1.0, 2.0, fraction=0.3, seed=1, spacing_rule="nearest")
    problem = problems.example3()
    with pytest.raises(sspheat.StencilError, match=r"^node 20 at \(0.1928, 0.0673"):
        sspheat.solve_poisson(nodes, problem.source, problem.dirichlet)
    sol = sspheat.solve_poisson(nodes, problem.source, problem.dirichlet, stencil_policy="grow")
    assert 20 in sol.grown
    assert sspheat.l2_error_percent(sol.temperature, problem.exact(*nodes.points.T)) < 0.01


def test_auto_solver_switches_to_amg_and_reaches_the_requested_tolerance():
    problem = problems.exp_xy()
    nodes = sspheat.uniform_grid(105, 209, 1.0, 2.0)   # 21,945 nodes: above the direct limit
    sol = sspheat.solve_poisson(nodes, problem.source, problem.dirichlet, rtol=1e-9)
    assert sol.solve_info.solver == "amg-rs"
    assert sol.solve_info.residual <= 1e-9
    residual = np.linalg.norm(sol.matrix @ sol.temperature[sol.unknowns] - sol.rhs)
    assert residual <= 1e-9 * np.linalg.norm(sol.rhs)
    small = sspheat.solve_poisson(sspheat.uniform_grid(17, 37, 1.0, 2.0), problem.source,
                                  problem.dirichlet)
    assert small.solve_info.solver == "direct" and small.solve_info.residual < 1e-12


def test_amg_that_misses_its_tolerance_raises():
    from sspheat.equations.solvers import solve_linear

    nodes = sspheat.uniform_grid(65, 129, 1.0, 2.0)
    problem = problems.exp_xy()
    sol = sspheat.solve_poisson(nodes, problem.source, problem.dirichlet, solver="direct")
    with pytest.raises(sspheat.SolveError, match="relative residual of .* above 1e-13"):
        solve_linear(sol.matrix, sol.rhs, solver="amg", rtol=1e-14, maxiter=1)
