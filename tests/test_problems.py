import numpy as np
import pytest

from sspheat import problems


def laplacian_fd(f, x, y, step=1e-3):
    return (f(x + step, y) + f(x - step, y) + f(x, y + step) + f(x, y - step) - 4 * f(x, y)) / step**2


def test_example1_boundary_values_and_corners():
    p = problems.example1(a=1.0, b=2.0, T0=100.0)
    x = np.linspace(0, 1, 11)
    assert np.all(p.exact(x, 0 * x) == 0) and np.all(p.exact(0 * x, 2 * x) == 0)
    assert np.all(p.exact(1 + 0 * x, 2 * x) == 0)
    top = p.exact(x, 2 + 0 * x)
    assert top[0] == 0 and top[-1] == 0 and np.all(top[1:-1] == 100.0)
    assert np.array_equal(p.dirichlet(x, 2 + 0 * x), top)


def test_example1_series_is_harmonic_in_the_interior(rng):
    # tight tail tolerance: the 5-point difference divides the series error by step^2
    p = problems.example1(tol=1e-14)
    x, y = rng.uniform([0.1, 0.1], [0.9, 1.8], size=(50, 2)).T
    # FD truncation, step^2/12 times the fourth derivative, is below about 7e-4 here at step 3e-4
    assert np.max(np.abs(laplacian_fd(p.exact, x, y, step=3e-4))) < 2e-3   # FD truncation ~ step^2 T''''


def test_example1_series_approaches_boundary_values():
    p = problems.example1()
    eps = 1e-4
    assert p.exact(np.array([0.5]), np.array([2 - eps]))[0] == pytest.approx(100.0, abs=0.05)
    assert abs(p.exact(np.array([eps]), np.array([1.0]))[0]) < 0.05


@pytest.mark.parametrize("tol", [1e-6, 1e-10])
def test_example1_tail_bound_holds_against_many_more_terms(tol):
    x = np.array([0.3, 0.5, 0.9, 0.01])
    y = np.array([1.9, 1.99, 1.0, 1.999])
    truncated = problems.example1_series(x, y, 1.0, 2.0, tol=tol)
    reference = problems.example1_series(x, y, 1.0, 2.0, tol=1e-15)
    assert np.max(np.abs(truncated - reference)) <= tol
    # and the reference is not just the same truncation
    n = np.arange(1, 400001, 2)[:, None]
    brute = np.sum(4 / (n * np.pi) * np.sin(n * np.pi * x) * np.exp(n * np.pi * (y - 2))
                   * (1 - np.exp(-2 * n * np.pi * y)) / (1 - np.exp(-4 * n * np.pi)), axis=0)
    np.testing.assert_allclose(reference, brute, atol=1e-12)


@pytest.mark.parametrize("distance", [1e-3, 1e-7, 1e-12])
def test_example1_near_the_hot_edge_approaches_its_value(distance):
    # (2/pi) atan(2q / (1 - q^2)) with 1 - q ~ pi d: T/T0 = 1 - 2 d + O(d^2) at x = a/2; the
    # remainder series adds 8 e^(-4 pi) d = 3e-5 d
    value = problems.example1_series(np.array([0.5]), np.array([2 - distance]), 1.0, 2.0)[0]
    assert value < 1 and value == pytest.approx(1 - 2 * distance, abs=1e-4 * distance + 10 * distance**2 + 1e-15)


@pytest.mark.parametrize("a, b", [(1.0, 1.0), (10.0, 1.0)])
def test_example1_series_on_wide_domains_matches_many_terms(a, b):
    x, y = np.array([0.3 * a, 0.5 * a]), np.array([0.5 * b, 0.9 * b])
    n = np.arange(1, 200001, 2)[:, None]
    brute = np.sum(4 / (n * np.pi) * np.sin(n * np.pi * x / a) * np.exp(n * np.pi * (y - b) / a)
                   * -np.expm1(-2 * n * np.pi * y / a) / -np.expm1(-2 * n * np.pi * b / a), axis=0)
    np.testing.assert_allclose(problems.example1_series(x, y, a, b, tol=1e-13), brute, atol=1e-12)


@pytest.mark.parametrize("tol", [-1e-6, 0.0, float("nan"), float("inf"), 1e-300, 0.5, "1e-6"])
def test_example1_refuses_tolerances_it_cannot_meet(tol):
    with pytest.raises(ValueError, match="tol must be a number in"):
        problems.example1(tol=tol)


def sample(problem, rng, count, margin):
    """Points inside the problem's domain, at least ``margin`` from its boundary (and from the
    circle where disc_source's source is not smooth, the L-shape's corner and the convective
    plate's corner (a, 0))."""
    x0, y0, x1, y1 = problem.domain.bounding_box
    x, y = rng.uniform([x0, y0], [x1, y1], size=(20 * count, 2)).T
    keep = np.ones(x.size, bool)
    for dx, dy in ((0, 0), (margin, 0), (-margin, 0), (0, margin), (0, -margin)):
        keep &= problem.domain.contains(np.column_stack([x + dx, y + dy]))
    if problem.name.startswith("disc_") and problem.name != "disc_exp_xy":
        keep &= np.abs(np.hypot(x - 0.5, y - 1.0) - 0.3) > 0.01
    if problem.name == "l_shape_corner":
        keep &= np.hypot(x, y) > 0.1
    if problem.name == "convective_plate":   # hot base meets cooled edge: T is not smooth there
        keep &= np.hypot(x - x1, y - y0) > 0.1
    return x[keep][:count], y[keep][:count]


@pytest.mark.parametrize("name", sorted(set(problems.CATALOGUE) - {"example1"}))
def test_exact_solutions_solve_the_equation(name, rng):
    p = problems.get_problem(name)
    x, y = sample(p, rng, 200, 0.01)
    assert x.size == 200
    np.testing.assert_allclose(laplacian_fd(p.exact, x, y), p.source(x, y), atol=2e-3)


@pytest.mark.parametrize("kind", ["jump", "kink"])
def test_disc_source_solution_is_continuously_differentiable_across_the_circle(kind):
    p = problems.disc_source(kind=kind)
    r = np.array([0.3 - 1e-7, 0.3 + 1e-7])
    x, y = 0.5 + r, np.full(2, 1.0)
    t = p.exact(x, y)
    assert abs(t[1] - t[0]) < 1e-6
    slope = (p.exact(x + 1e-6, y) - p.exact(x - 1e-6, y)) / 2e-6
    assert abs(slope[1] - slope[0]) < 1e-5


def test_problem_without_dirichlet_or_exact_is_rejected():
    with pytest.raises(ValueError, match="needs dirichlet data"):
        problems.Problem("p", source=lambda x, y: x)


@pytest.mark.parametrize("a, b", [(0.0, 1.0), (1.0, -2.0), (float("nan"), 1.0)])
def test_problem_domain_must_be_positive(a, b):
    with pytest.raises(ValueError, match="must be a finite number > 0"):
        problems.example3(a=a, b=b)


def test_unknown_problem_name():
    with pytest.raises(ValueError, match="unknown problem 'example4'.*example1"):
        problems.get_problem("example4")


@pytest.mark.parametrize("name", sorted(set(problems.CATALOGUE) - {"example1"}))
def test_gradients_match_finite_differences_of_exact(name, rng):
    p = problems.get_problem(name)
    x, y = sample(p, rng, 100, 1e-3)
    step = 1e-6
    gx, gy = p.gradient(x, y)
    np.testing.assert_allclose(gx, (p.exact(x + step, y) - p.exact(x - step, y)) / (2 * step), atol=1e-6)
    np.testing.assert_allclose(gy, (p.exact(x, y + step) - p.exact(x, y - step)) / (2 * step), atol=1e-6)


def test_grid_problems_lie_on_their_rectangle_and_domain_problems_on_their_domain():
    from sspheat import domains

    p = problems.example3(a=1.0, b=3.0)
    assert p.domain.bounding_box == (0.0, 0.0, 1.0, 3.0) and p.domain.tags == domains.rectangle().tags
    assert problems.get_problem("annulus_smooth").domain.tags == ("outer", "inner")
    with pytest.raises(TypeError, match="domain must be a sspheat.domains.Domain"):
        problems.Problem("p", source=lambda x, y: x, exact=lambda x, y: x, domain="disc")
    with pytest.raises(TypeError, match="problem 'l_shape_corner' takes other parameters"):
        problems.get_problem("l_shape_corner", a=2.0)


def test_l_shape_solution_vanishes_on_the_reentrant_edges_and_is_singular_at_the_corner():
    p = problems.l_shape_corner()
    t = np.linspace(0.01, 1.0, 50)
    np.testing.assert_allclose(p.exact(t, 0 * t), 0.0, atol=1e-15)    # theta = 0
    np.testing.assert_allclose(p.exact(0 * t, -t), 0.0, atol=1e-12)   # theta = 3 pi / 2
    gx, gy = p.gradient(np.array([1e-6]), np.array([1e-6]))
    assert np.hypot(gx, gy)[0] == pytest.approx(2 / 3 * (np.sqrt(2) * 1e-6) ** (-1 / 3), rel=1e-9)


def test_example1_refuses_points_outside_its_rectangle_and_strings():
    p = problems.example1()
    for x, y in (([0.5], [3.0]), ([1.5], [1.0]), ([-0.5], [1.0])):
        with pytest.raises(ValueError, match="lies outside it"):
            p.exact(np.array(x), np.array(y))
    with pytest.raises(TypeError, match="array of real numbers"):
        p.exact(np.array(["0.5"]), np.array([1.0]))


def test_sin_sinh_does_not_overflow_on_tall_domains():
    p = problems.sin_sinh(a=1.0, b=1000.0)
    # sinh(999 pi) / sinh(1000 pi) = e^-pi to round-off
    assert p.exact(np.array([0.5]), np.array([999.0]))[0] == pytest.approx(np.exp(-np.pi), rel=1e-12)
