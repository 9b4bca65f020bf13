"""The scikit-fem reference: convergence rates, exactness, the nodal-norm trap, export, bad input."""

import meshio
import numpy as np
import pytest
from conftest import fitted_rate

import fem_reference
import sspheat
from sspheat import problems

GRIDS = ((9, 17), (17, 33), (33, 65))   # h halves exactly: 1/8, 1/16, 1/32
EXPECTED = {"P1": (2, 1), "Q1": (2, 1), "P2": (3, 2), "Q2": (3, 2)}


@pytest.mark.parametrize("element", sorted(EXPECTED))
def test_convergence_on_a_smooth_non_separable_problem(element):
    problem = problems.exp_xy()
    results = [fem_reference.solve_poisson(problem, nx, ny, element=element) for nx, ny in GRIDS]
    h = [1.0 / (nx - 1) for nx, _ in GRIDS]
    l2_rate = fitted_rate(h, [r.l2_error for r in results])
    h1_rate = fitted_rate(h, [r.h1_seminorm_error for r in results])
    expected_l2, expected_h1 = EXPECTED[element]
    assert l2_rate == pytest.approx(expected_l2, abs=0.1)
    assert h1_rate == pytest.approx(expected_h1, abs=0.1)


@pytest.mark.parametrize("element", ["P2", "Q2"])
def test_quadratic_solution_is_reproduced_to_round_off(element):
    problem = problems.Problem("quadratic", source=lambda x, y: 2.0 - 6.0 + 0 * x,
                               exact=lambda x, y: 1 + x - 2 * y + x**2 - 3 * y**2 + 0.5 * x * y,
                               gradient=lambda x, y: (1 + 2 * x + 0.5 * y, -2 - 6 * y + 0.5 * x),
                               a=1.0, b=2.0)
    res = fem_reference.solve_poisson(problem, 5, 9, element=element)
    assert res.l2_error < 1e-12 and res.h1_seminorm_error < 1e-11 and res.max_nodal_error < 1e-12


def test_example1_converges_at_its_singularity_limited_rate():
    # measured 2026-12-13: L2 rates 1.002/1.001 (P1) and 1.000/1.000 (P2) on these grids;
    # the jump of the boundary data at the top corners caps every element at first order
    problem = problems.example1()
    h = [1.0 / (nx - 1) for nx, _ in GRIDS]
    for element in ("P1", "P2"):
        errors = [fem_reference.solve_poisson(problem, nx, ny, element=element).l2_error
                  for nx, ny in GRIDS]
        assert fitted_rate(h, errors) == pytest.approx(1.0, abs=0.05)
    assert np.isnan(fem_reference.solve_poisson(problem, 9, 17).h1_seminorm_error)


def test_nodal_norm_trap_on_separable_problems():
    """Examples 2 and 3 are separable, so Q1 (and almost P1) is nodally exact on tensor meshes.

    Measured 2026-12-13 on 17x33, Example 3: Eq. (15) at the vertices is 7.98e-13 % for Q1
    and 4.36e-8 % for P1, yet the continuous L2 error is 2.56e-3 for both. This is not a bug;
    it is why the reports give continuous norms and non-separable problems (NOTES.md).
    """
    problem = problems.example3()
    q1 = fem_reference.solve_poisson(problem, 17, 33, element="Q1")
    p1 = fem_reference.solve_poisson(problem, 17, 33, element="P1")
    assert q1.l2_nodal_percent < 1e-10
    assert p1.l2_nodal_percent < 1e-6
    for res in (q1, p1):
        assert 2.4e-3 < res.l2_error < 2.7e-3
    # a non-separable problem shows no such effect
    assert fem_reference.solve_poisson(problems.exp_xy(), 17, 33, element="Q1").l2_nodal_percent > 1e-3


def test_points_are_the_sspheat_grid_nodes():
    res = fem_reference.solve_poisson(problems.example3(), 9, 18, element="P2")
    np.testing.assert_array_equal(res.points, sspheat.uniform_grid(9, 18, 1.0, 2.0).points)
    np.testing.assert_allclose(res.nodal_temperature, problems.example3().exact(*res.points.T),
                               rtol=1e-4)


def test_example1_boundary_data_follows_the_corner_convention():
    res = fem_reference.solve_poisson(problems.example1(), 5, 9, element="P2")
    top = res.basis.doflocs[1] == 2.0
    values = res.solution[top]
    x = res.basis.doflocs[0, top]
    assert np.all(values[(x > 0) & (x < 1)] == 100.0) and np.all(values[(x == 0) | (x == 1)] == 0)


def test_amg_solver_matches_direct_and_reports_iterations():
    problem = problems.exp_xy()
    direct = fem_reference.solve_poisson(problem, 65, 129, element="P1", solver="direct")
    amg = fem_reference.solve_poisson(problem, 65, 129, element="P1", solver="amg", rtol=1e-12)
    assert amg.solver == "amg" and 0 < amg.iterations < 50
    np.testing.assert_allclose(amg.nodal_temperature, direct.nodal_temperature, rtol=1e-9)


def test_timings_are_recorded():
    res = fem_reference.solve_poisson(problems.example3(), 9, 17)
    assert set(res.timings) == {"mesh", "basis", "assembly", "solve", "errors"}
    assert all(t >= 0 for t in res.timings.values())


def test_vtu_round_trip_for_fem_and_ssph(tmp_path):
    problem = problems.exp_xy()
    res = fem_reference.solve_poisson(problem, 9, 17, element="Q2")
    path = fem_reference.export_fem(res, tmp_path / "fem.vtu", problem)
    back = meshio.read(path)
    np.testing.assert_allclose(back.points[:, :2], res.points)
    np.testing.assert_allclose(back.point_data["temperature"], res.nodal_temperature)
    np.testing.assert_allclose(back.point_data["error"],
                               res.nodal_temperature - problem.exact(*res.points.T))
    assert back.cells[0].type == "quad"

    nodes = sspheat.uniform_grid(9, 17, 1.0, 2.0)
    sol = sspheat.solve_poisson(nodes, problem.source, problem.dirichlet)
    path = fem_reference.export_point_cloud(nodes.points, sol.temperature, tmp_path / "ssph.vtu",
                                            exact=problem.exact(*nodes.points.T))
    back = meshio.read(path)
    np.testing.assert_allclose(back.point_data["temperature"], sol.temperature)
    assert back.cells[0].type == "vertex"


def test_export_rejects_bad_paths(tmp_path):
    res = fem_reference.solve_poisson(problems.example3(), 5, 9)
    with pytest.raises(ValueError, match="ending in .vtu or .xdmf"):
        fem_reference.export_fem(res, tmp_path / "out.txt")
    with pytest.raises(FileNotFoundError, match="does not exist"):
        fem_reference.export_fem(res, tmp_path / "missing" / "out.vtu")


@pytest.mark.parametrize("kw, error, match", [
    (dict(element="P3"), ValueError, "unknown element 'P3'"),
    (dict(nx=1), ValueError, "nx must be an integer >= 2"),
    (dict(ny=0), ValueError, "ny must be an integer >= 2"),
    (dict(solver="lu"), ValueError, "unknown solver 'lu'"),
])
def test_bad_arguments(kw, error, match):
    args = dict(nx=5, ny=9) | kw
    with pytest.raises(error, match=match):
        fem_reference.solve_poisson(problems.example3(), **args)


def test_errors_without_exact_solution_are_refused():
    problem = problems.Problem("no_exact", source=lambda x, y: 1 + 0 * x,
                               dirichlet=lambda x, y: 0 * x)
    with pytest.raises(ValueError, match="has no exact solution"):
        fem_reference.solve_poisson(problem, 5, 5, errors=True)
    res = fem_reference.solve_poisson(problem, 5, 5)
    assert np.isnan(res.l2_error) and res.nodal_temperature.max() == 0 < -res.nodal_temperature.min()


def test_problem_must_be_a_problem():
    with pytest.raises(TypeError, match="sspheat.problems.Problem"):
        fem_reference.solve_poisson("example3", 5, 5)


def test_xdmf_export_needs_h5py_and_says_so(tmp_path):
    import importlib.util

    res = fem_reference.solve_poisson(problems.example3(), 5, 9)
    if importlib.util.find_spec("h5py") is None:
        with pytest.raises(ImportError, match=r"needs the h5py package \(pip install h5py\)"):
            fem_reference.export_fem(res, tmp_path / "fem.xdmf")
    else:
        path = fem_reference.export_fem(res, tmp_path / "fem.xdmf")
        np.testing.assert_allclose(meshio.read(path).point_data["temperature"],
                                   res.nodal_temperature)
