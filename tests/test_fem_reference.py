"""The scikit-fem reference: convergence rates, exactness, the nodal-norm trap, export, bad input."""

import warnings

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
    it is why the reports give continuous norms and non-separable problems (docs/paper.md).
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


def test_amg_solves_give_the_same_digits_from_run_to_run():
    # pyamg's spectral-radius estimates draw from numpy's global generator, which each solve
    # moves on: unseeded, two runs of the work-precision study gave FEM P3 errors 2e-4 of
    # themselves apart
    p = problems.exp_xy()
    first, second = (fem_reference.solve_poisson(p, 33, 65, element="P2", solver="amg")
                     for _ in range(2))
    assert np.array_equal(first.solution, second.solution)
    # and the caller's generator is left where it was
    np.random.seed(7)
    fem_reference.solve_poisson(p, 17, 33, element="P1", solver="amg")
    after = np.random.random(3)
    np.random.seed(7)
    assert np.array_equal(np.random.random(3), after)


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


def test_the_quadrature_and_the_point_cloud_export_are_sspheat_s():
    # fem_reference serves them from sspheat, which SSPH uses too: one implementation, no copy
    from sspheat.verification import export, quadrature

    assert fem_reference.ErrorQuadrature is quadrature.ErrorQuadrature
    assert fem_reference.export_point_cloud is export.export_point_cloud


def test_export_rejects_bad_paths(tmp_path):
    res = fem_reference.solve_poisson(problems.example3(), 5, 9)
    with pytest.raises(ValueError, match="ending in .vtu or .xdmf"):
        fem_reference.export_fem(res, tmp_path / "out.txt")
    with pytest.raises(FileNotFoundError, match="does not exist"):
        fem_reference.export_fem(res, tmp_path / "missing" / "out.vtu")
    (tmp_path / "folder.vtu").mkdir()
    (tmp_path / "file").write_text("")
    points = sspheat.uniform_grid(3, 3).points
    for export in (lambda path: fem_reference.export_fem(res, path),
                   lambda path: fem_reference.export_point_cloud(points, np.ones(9), path)):
        with pytest.raises(IsADirectoryError, match="it is a folder; give the name of a file"):
            export(tmp_path / "folder.vtu")
        with pytest.raises(NotADirectoryError, match="file is a file, not a folder"):
            export(tmp_path / "file" / "out.vtu")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file", "folder.vtu"]


def test_export_to_a_path_without_write_permission_says_so(tmp_path, monkeypatch):
    # the tests may run as root, whom file modes do not stop: the system's answers are faked
    from sspheat.verification import export

    res = fem_reference.solve_poisson(problems.example3(), 5, 9)
    with monkeypatch.context() as patch:
        patch.setattr(export.os, "access", lambda path, mode: False)
        with pytest.raises(PermissionError, match="no permission to write in folder"):
            fem_reference.export_fem(res, tmp_path / "out.vtu")
        (tmp_path / "old.vtu").write_text("")
        with pytest.raises(PermissionError, match="no permission to write that file"):
            fem_reference.export_fem(res, tmp_path / "old.vtu")

    def refuse(mesh, path):
        raise PermissionError(13, "Read-only file system")

    monkeypatch.setattr(meshio.Mesh, "write", refuse)
    with pytest.raises(PermissionError, match="could not write .*out.vtu: Read-only file system"):
        fem_reference.export_point_cloud(sspheat.uniform_grid(3, 3).points, np.ones(9),
                                         tmp_path / "out.vtu")


@pytest.mark.parametrize("kw, error, match", [
    (dict(element="P4"), ValueError, "unknown element 'P4'"),
    (dict(nx=1), ValueError, "nx must be at least 2"),
    (dict(ny=0), ValueError, "ny must be at least 2"),
    (dict(nx=5.0), TypeError, "nx must be an integer"),
    (dict(nx=100000, ny=100000), ValueError, "10,000,000,000 vertices, more than MAX_MESH"),
    (dict(solver="lu"), ValueError, "unknown solver 'lu'"),
    (dict(intorder=-3), ValueError, "intorder must be at least 1"),
    (dict(intorder=0), ValueError, "intorder must be at least 1"),
    (dict(intorder=6.0), TypeError, "intorder must be an integer"),
    (dict(intorder=3), ValueError, r"intorder=3 is too low for P1.*at least 4"),
    (dict(element="Q2", intorder=5), ValueError, r"intorder=5 is too low for Q2.*at least 6"),
    (dict(intorder=20), ValueError, "no quadrature rule of degree 20 on RefTri"),
    (dict(rtol=0.0), ValueError, "rtol must be a finite number > 0"),
    (dict(rtol=-1e-8), ValueError, "rtol must be a finite number > 0"),
    (dict(rtol=float("nan")), ValueError, "rtol must be a finite number > 0"),
    (dict(rtol=1.0), ValueError, "rtol must be a relative tolerance between 0 and 1"),
    (dict(rtol=10, solver="amg"), ValueError, "rtol must be a relative tolerance between 0 and 1"),
    (dict(rtol="1e-8"), TypeError, "rtol must be a positive number"),
    (dict(errors="yes"), TypeError, "errors must be True, False or None"),
])
def test_bad_arguments(kw, error, match):
    args = dict(nx=5, ny=9) | kw
    with pytest.raises(error, match=match):
        fem_reference.solve_poisson(problems.example3(), **args)


def _problem(**callables):
    """Example 3 with some of its callables replaced."""
    p = problems.example3()
    fields = dict(source=p.source, exact=p.exact, dirichlet=p.dirichlet, gradient=p.gradient)
    return problems.Problem("modified", **(fields | callables), a=p.a, b=p.b)


@pytest.mark.parametrize("source", [
    lambda x, y: np.exp(x[:, None]) + np.exp(y[:, None]),   # (K, 1): would broadcast
    lambda x, y: np.exp(x[:1]) + np.exp(y[:1]),              # one value for every point
    lambda x, y: np.ones((x.size, 2)),
])
def test_wrong_shape_source_is_refused_naming_the_source(source):
    with pytest.raises(ValueError, match=r"source\(x, y\) must have shape \(\d+,\)"):
        fem_reference.solve_poisson(_problem(source=source), 5, 9)


def test_source_is_called_with_1d_arrays_and_a_scalar_means_a_constant():
    calls = []

    def source(x, y):
        calls.append((x.shape, y.shape))
        return -2.0

    exact = lambda x, y: 1 - x**2 + 0 * y   # noqa: E731  (Txx + Tyy = -2)
    res = fem_reference.solve_poisson(problems.Problem("scalar", source=source, exact=exact),
                                      5, 5, element="P2")
    assert all(len(sx) == 1 and sx == sy for sx, sy in calls)
    assert res.max_nodal_error < 1e-12


@pytest.mark.parametrize("name, function, error, match", [
    ("source", lambda x, y: np.exp(x) + 0j, TypeError, r"source\(x, y\) must be real numbers"),
    ("source", lambda x, y: np.where(x > 0.5, np.nan, 1.0), ValueError,
     r"source\(x, y\) contains \d+ NaN"),
    ("source", lambda x, y: np.full(x.shape, "1.0"), TypeError,
     r"source\(x, y\) must be an array"),
    ("dirichlet", lambda x, y: np.where(x == 0, np.nan, np.exp(x) + np.exp(y)), ValueError,
     r"dirichlet\(x, y\) contains \d+ NaN"),
    ("dirichlet", lambda x, y: np.full(x.shape, np.inf), ValueError,
     r"dirichlet\(x, y\) contains \d+ NaN or infinite"),
    ("dirichlet", lambda x, y: (np.exp(x) + np.exp(y)) * (1 + 1e-3j), TypeError,
     r"dirichlet\(x, y\) must be real numbers"),
    ("dirichlet", lambda x, y: np.zeros(3), ValueError, r"dirichlet\(x, y\) must have shape"),
    ("source", lambda x, y: x > 0.5, TypeError, r"source\(x, y\) returned booleans"),
    ("dirichlet", lambda x, y: y > 1.0, TypeError, r"dirichlet\(x, y\) returned booleans"),
    ("exact", lambda x, y: (np.exp(x) + np.exp(y)).astype(complex), TypeError,
     r"exact\(x, y\) must be real numbers"),
    ("exact", lambda x, y: np.exp(x[:, None]), ValueError, r"exact\(x, y\) must have shape"),
    ("gradient", lambda x, y: np.exp(x), ValueError, r"gradient\(x, y\) must return a pair"),
    ("gradient", lambda x, y: (np.exp(x), np.exp(y)[:, None]), ValueError,
     r"gradient\(x, y\)\[1\] must have shape"),
    ("gradient", lambda x, y: (np.exp(x), np.exp(y) * np.nan), ValueError,
     r"gradient\(x, y\)\[1\] contains"),
])
def test_bad_problem_data_are_refused_naming_the_function(name, function, error, match):
    with pytest.raises(error, match=match):
        fem_reference.solve_poisson(_problem(**{name: function}), 5, 9)


def test_error_quadrature_checks_what_it_is_given():
    quad = fem_reference.ErrorQuadrature(fem_reference.tensor_mesh(5, 9, 1.0, 2.0), intorder=4)
    p = problems.example3()
    exact = p.exact(*quad.points.T)
    grad = np.column_stack(p.gradient(*quad.points.T))
    assert quad.l2_error(exact, p) == 0.0 and quad.h1_seminorm_error(grad, p) == 0.0
    with pytest.raises(ValueError, match=r"values must have shape \(\d+,\)"):
        quad.l2_error(exact[:-1], p)
    with pytest.raises(ValueError, match="values contains 1 NaN"):
        quad.l2_error(np.where(np.arange(exact.size) == 3, np.nan, exact), p)
    with pytest.raises(TypeError, match="values must be real numbers"):
        quad.l2_error(exact + 0j, p)
    with pytest.raises(ValueError, match=r"gradients must have shape \(\d+, 2\)"):
        quad.h1_seminorm_error(grad.T, p)
    with pytest.raises(ValueError, match="gradients contains"):
        quad.h1_seminorm_error(grad * np.inf, p)
    with pytest.raises(ValueError, match="has no exact solution"):
        quad.l2_error(exact, problems.Problem("no_exact", source=p.source, dirichlet=p.exact))
    with pytest.raises(TypeError, match="sspheat.problems.Problem"):
        quad.l2_error(exact, "example3")


@pytest.mark.parametrize("mesh, intorder, error, match", [
    ("tri", -1, ValueError, "intorder must be at least 1"),
    ("tri", 0, ValueError, "intorder must be at least 1"),
    ("tri", 20, ValueError, "no quadrature rule of degree 20"),
    ("tri", 2.5, TypeError, "intorder must be an integer"),
    (np.zeros((3, 2)), 6, TypeError, "mesh must be a scikit-fem triangle or quadrilateral mesh"),
])
def test_error_quadrature_bad_arguments(mesh, intorder, error, match):
    mesh = fem_reference.tensor_mesh(3, 3) if isinstance(mesh, str) else mesh
    with pytest.raises(error, match=match):
        fem_reference.ErrorQuadrature(mesh, intorder)


def test_default_tolerance_covers_every_degree():
    from fem_reference.solver import RTOL_FLOOR, default_rtol

    # the two measured tolerances, and the floor above the round-off level beyond them
    assert default_rtol(1) == 1e-10 and default_rtol(2) == 1e-12
    assert [default_rtol(p) for p in (3, 4, 10)] == [RTOL_FLOOR] * 3
    with pytest.raises(ValueError, match="degree must be at least 1"):
        default_rtol(0)


def test_loose_amg_tolerance_warns_and_the_default_does_not():
    problem = problems.exp_xy()
    with pytest.warns(UserWarning, match=r"rtol=0.001 is looser than 1e-10.*discretisation error"):
        loose = fem_reference.solve_poisson(problem, 33, 65, solver="amg", rtol=1e-3)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        tight = fem_reference.solve_poisson(problem, 33, 65, solver="amg")
        # rtol does not apply to the direct solver, so it cannot limit anything there
        fem_reference.solve_poisson(problem, 33, 65, solver="direct", rtol=1e-3)
    # the risk the warning names is real: measured 2026-12-13, 3.07 times the L2 error
    assert loose.l2_error > 2 * tight.l2_error


def test_solves_record_a_small_residual():
    # measured 2026-12-13: 5.5e-16 (P1) and 1.2e-15 (P2) on 9x17, direct; AMG stops below rtol
    for element in ("P1", "P2"):
        res = fem_reference.solve_poisson(problems.exp_xy(), 9, 17, element=element)
        assert res.solver == "direct" and 0 < res.residual < 1e-14
    res = fem_reference.solve_poisson(problems.exp_xy(), 17, 33, solver="amg")
    assert res.solver == "amg" and 0 < res.residual <= 1e-10


def test_cg_that_does_not_converge_raises(monkeypatch):
    monkeypatch.setattr(fem_reference.solver, "CG_MAXITER", 2)   # exp_xy on 17x33 needs 8
    with pytest.raises(RuntimeError, match=r"CG did not converge.*after 2 iterations"):
        fem_reference.solve_poisson(problems.exp_xy(), 17, 33, solver="amg")


def test_cg_below_round_off_restarts_twice_then_raises(monkeypatch):
    import scipy.sparse.linalg as spla

    calls, cg = [], spla.cg

    def counting_cg(*args, **kw):
        calls.append(kw["maxiter"])
        return cg(*args, **kw)

    monkeypatch.setattr(spla, "cg", counting_cg)
    # measured 2026-12-13: the true residual stops at 4.5e-16 on this mesh
    with pytest.raises(RuntimeError, match=r"did not converge.*above rtol=1e-16"):
        fem_reference.solve_poisson(problems.exp_xy(), 17, 33, solver="amg", rtol=1e-16)
    assert len(calls) == 3 and calls[0] == fem_reference.solver.CG_MAXITER > calls[1] > calls[2]


@pytest.mark.parametrize("damage, match", [
    (lambda x: x * (1 + 1e-6), "direct solve's relative residual is"),
    (lambda x: x * np.nan, "FEM solution has .* NaN or infinite"),
])
def test_a_bad_direct_solve_is_caught(monkeypatch, damage, match):
    from skfem import solve

    monkeypatch.setattr(fem_reference.solver, "solve",
                        lambda *args, **kw: damage(solve(*args, **kw)))
    with pytest.raises(RuntimeError, match=match):
        fem_reference.solve_poisson(problems.exp_xy(), 9, 17)


def test_export_and_mesh_check_their_input(tmp_path):
    points = sspheat.uniform_grid(3, 3, 1.0, 1.0).points
    with pytest.raises(TypeError, match="temperature must be real numbers"):
        fem_reference.export_point_cloud(points, np.ones(9) + 1j, tmp_path / "c.vtu")
    with pytest.raises(ValueError, match=r"exact must have shape \(9,\)"):
        fem_reference.export_point_cloud(points, np.ones(9), tmp_path / "c.vtu", exact=np.ones(8))
    with pytest.raises(TypeError, match="result must be a FEMResult"):
        fem_reference.export_fem(points, tmp_path / "f.vtu")
    with pytest.raises(ValueError, match="unknown cell 'hex'"):
        fem_reference.tensor_mesh(3, 3, cell="hex")
    with pytest.raises(ValueError, match="nx must be at least 2"):
        fem_reference.tensor_mesh(1, 3)
    with pytest.raises(ValueError, match="b must be a finite number > 0"):
        fem_reference.tensor_mesh(3, 3, 1.0, -2.0)
    assert not list(tmp_path.iterdir())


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


def test_error_quadrature_refuses_a_mesh_outside_the_problems_domain():
    quad = fem_reference.ErrorQuadrature(fem_reference.tensor_mesh(9, 17, 5.0, 5.0), intorder=4)
    with pytest.raises(ValueError, match="outside problem 'example1'"):
        quad.l2_error(np.zeros(len(quad.points)), sspheat.problems.example1())


def test_error_quadrature_neither_overflows_nor_underflows():
    quad = fem_reference.ErrorQuadrature(fem_reference.tensor_mesh(5, 9, 1.0, 2.0), intorder=4)
    for size in (1e-200, 1e200):
        p = sspheat.problems.Problem("c", source=lambda x, y: 0 * x,
                                     exact=lambda x, y, s=size: np.full(np.shape(x), s), b=2.0)
        # the error of u = 0 is size * sqrt(area) = size * sqrt(2)
        assert quad.l2_error(np.zeros(len(quad.points)), p) == pytest.approx(size * np.sqrt(2))


def test_export_refuses_another_domains_problem_and_a_path_that_is_not_one(tmp_path):
    res = fem_reference.solve_poisson(problems.example3(), 5, 9)
    with pytest.raises(ValueError, match="annulus_smooth.*mesh the problem's domain"):
        fem_reference.export_fem(res, tmp_path / "x.vtu", problem=problems.annulus_smooth())
    fem_reference.export_fem(res, tmp_path / "x.vtu", problem=problems.example3())
    with pytest.raises(TypeError, match="path must be a file name .* got NoneType"):
        fem_reference.export_point_cloud(res.points, res.nodal_temperature, None)
    assert [p.name for p in tmp_path.iterdir()] == ["x.vtu"]
