"""SSPH collocation on the paper's examples: exactness, error thresholds, convergence rates."""

import numpy as np
import pytest
from conftest import fitted_rate

import sspheat
from sspheat import problems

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


# Eq. (15) errors in percent, measured on 2026-12-13 (uniform grids, d = 2, nodal
# Dirichlet rows, SuperLU); each test allows 2 % above the measured value.
MEASURED_L2 = {
    ("example1", "rsgf"): (4.924238e+00, 2.893248e+00, 1.383735e+00),
    ("example1", "rgf"): (6.557220e+00, 3.814294e+00, 1.853254e+00),
    ("example2", "rsgf"): (3.855301e-01, 1.224665e-01, 3.155705e-02),
    ("example2", "rgf"): (3.892727e-01, 1.227591e-01, 3.157565e-02),
    ("example3", "rsgf"): (2.228427e-02, 6.550423e-03, 1.609159e-03),
    ("example3", "rgf"): (2.250303e-02, 6.566256e-03, 1.610118e-03),
}
PAPER_GRIDS = ((5, 10), (9, 18), (17, 37))
MARGIN = 1.02


@pytest.mark.parametrize("case", sorted(MEASURED_L2))
def test_paper_examples_on_paper_grids_stay_below_measured_errors(case):
    name, kernel = case
    problem = problems.get_problem(name)
    for (nx, ny), measured in zip(PAPER_GRIDS, MEASURED_L2[case]):
        _, _, err = solve(problem, nx, ny, kernel=kernel, support_factor=2.0)
        assert err <= MARGIN * measured, f"{name}/{kernel} {nx}x{ny}: {err:.6e} % > {MARGIN} x {measured:.6e} %"
        # and not suspiciously better: a big drop means the method changed, not improved
        assert err >= measured / MARGIN, f"{name}/{kernel} {nx}x{ny}: {err:.6e} % far below {measured:.6e} %"


RATE_GRIDS = ((9, 18), (17, 37), (33, 73))
# Measured fitted rates (log L2 against log Delta): example2 1.864, example3 1.914 for
# both kernels; example1 (corner singularities of the discontinuous data) 0.952-0.963.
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
    nodes, sol, _ = solve(problems.example3(), 9, 18)
    assert set(sol.timings) == {"operators", "assembly", "solve", "search", "weights", "matrices"}
    parts = sol.timings["search"] + sol.timings["weights"] + sol.timings["matrices"]
    assert parts <= sol.timings["operators"]
    assert sol.matrix.shape == (nodes.interior.size, nodes.interior.size)
    np.testing.assert_array_equal(sol.unknowns, nodes.interior)
    np.testing.assert_allclose(sol.matrix @ sol.temperature[sol.unknowns], sol.rhs, atol=1e-9)
    assert sol.laplacian.shape == (nodes.interior.size, len(nodes))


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
    from sspheat.solvers import solve_linear

    nodes = sspheat.uniform_grid(65, 129, 1.0, 2.0)
    problem = problems.exp_xy()
    sol = sspheat.solve_poisson(nodes, problem.source, problem.dirichlet, solver="direct")
    with pytest.raises(sspheat.SolveError, match="relative residual of .* above 1e-13"):
        solve_linear(sol.matrix, sol.rhs, solver="amg", rtol=1e-14, maxiter=1)
