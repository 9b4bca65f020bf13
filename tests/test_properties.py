"""Property-based tests (hypothesis): invariants that must hold on every input, not on a few.

- every SSPH operator reproduces quadratics on random node sets;
- solve_poisson's temperatures do not depend on where the nodes are, on their scale, or on
  the order in which they are given;
- random bad input is refused with a ValueError or TypeError that says what is wrong.

The examples are derandomised (the "ci" profile in conftest.py), so CI sees the same ones on
every run.
"""

import functools
import math

import numpy as np
import pytest
from hypothesis import assume, given, reject
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import sspheat
from sspheat import kernels, problems

NAMES = ("value", "dx", "dy", "dxx", "dyy", "dxy", "laplacian")
ORDER = {"value": 0, "dx": 1, "dy": 1, "dxx": 2, "dyy": 2, "dxy": 2, "laplacian": 2}
KERNELS = st.sampled_from(sorted(kernels.BUILTIN))
SEEDS = st.integers(0, 2**32 - 1)
PROBLEM = problems.exp_xy()   # smooth and not separable


@st.composite
def perturbed_grids(draw, max_fraction=0.35, paper_aspect=False):
    """The arguments of a :func:`sspheat.perturbed_grid` on a random rectangle.

    ``paper_aspect`` keeps the grid spacing nearly square (dy / dx in [0.8, 1.25]), as on the
    paper's grids; otherwise the spacings are independent, up to 1:14. (Arguments, not the
    NodeSet, so that a failing example prints what rebuilds it.)
    """
    nx = draw(st.integers(5, 17))
    if paper_aspect:
        ny = round(2 * (nx - 1) * draw(st.floats(0.8, 1.25))) + 1
        a, b = 1.0, 2.0
    else:
        ny = draw(st.integers(5, 29))
        a, b = draw(st.floats(0.5, 2.0)), draw(st.floats(0.5, 2.0))
    fraction = draw(st.floats(0.0, max_fraction, exclude_max=True))
    return dict(nx=nx, ny=ny, a=a, b=b, fraction=fraction, seed=draw(SEEDS))


# ---------------------------------------------------------------------------------------------
# (a) quadratic exactness of every operator

@st.composite
def quadratics(draw):
    """Coefficients of c0 + c1 X + c2 Y + c3 X^2 + c4 Y^2 + c5 X Y, X = x - x0, Y = y - y0."""
    magnitude = 10.0 ** draw(st.floats(-3, 3))
    c = np.array(draw(st.lists(st.floats(-1, 1), min_size=6, max_size=6))) * magnitude
    centre = np.array(draw(st.lists(st.floats(-3, 3), min_size=2, max_size=2)))
    return c, centre


def quadratic_and_derivatives(c, centre, points):
    X, Y = (points - centre).T
    return {"value": c[0] + c[1] * X + c[2] * Y + c[3] * X**2 + c[4] * Y**2 + c[5] * X * Y,
            "dx": c[1] + 2 * c[3] * X + c[5] * Y, "dy": c[2] + 2 * c[4] * Y + c[5] * X,
            "dxx": np.full(len(X), 2 * c[3]), "dyy": np.full(len(X), 2 * c[4]),
            "dxy": np.full(len(X), c[5]), "laplacian": np.full(len(X), 2 * (c[3] + c[4]))}


# Round-off in a row's estimate is relative to the size of its weights times the size of f on
# its stencil, sum_j |w_ij| max_j |f_j|, amplified by the condition of the row's C, which
# ssph_operators accepts up to 1 / min_rcond = 1e10: at most about 1e10 x 2.2e-16 = 2.2e-6.
# Against the polynomial's size over the derivative's length scale, max |f| / h_i^k, the
# errors measured over 400 random draws like these (2026-12-13) were at most 2.4e-7 (grown
# boundary stencils; interior ones 1.3e-8).
ROW_RTOL, SCALE_RTOL = 1e-5, 1e-5


def row_sizes(matrix, f):
    """Per row i, sum_j |w_ij| times max |f_j| over the row's columns."""
    starts = matrix.indptr[:-1]
    return (np.add.reduceat(np.abs(matrix.data), starts)
            * np.maximum.reduceat(np.abs(f)[matrix.indices], starts))


@given(perturbed_grids(), quadratics(), KERNELS, st.sampled_from(["compiled", "numpy"]))
def test_every_operator_reproduces_quadratics_on_random_nodes(grid, quadratic, kernel, engine):
    nodes = sspheat.perturbed_grid(**grid)
    try:
        ops = sspheat.ssph_operators(nodes, derivatives=NAMES, kernel=kernel,
                                     stencil_policy="grow", engine=engine)
    except sspheat.StencilError as error:
        # an honest refusal: on a 1:14 grid a corner's particles can lie on two lines out to
        # ten times its support, and a quadratic fit needs three
        assert "grown 10-fold" in str(error)
        reject()
    values = quadratic_and_derivatives(*quadratic, nodes.points)
    f = values["value"]
    h = ops.support_radius / kernels.CUTOFF
    for name in NAMES:
        error = np.abs(ops[name] @ f - values[name])
        size = row_sizes(ops[name], f)
        worst = int(np.argmax(error - ROW_RTOL * size))
        assert np.all(error <= ROW_RTOL * size), (name, worst, error[worst], size[worst])
        assert np.all(error <= SCALE_RTOL * np.abs(f).max() / h ** ORDER[name]), (name, worst)


# ---------------------------------------------------------------------------------------------
# (b) invariance under translation, scaling and permutation of the nodes

def temperatures(points, boundary, source, dirichlet, settings):
    """solve_poisson's temperatures, or the type of the error by which it refused to solve."""
    try:
        return sspheat.solve_poisson(sspheat.NodeSet(points, boundary), source, dirichlet,
                                     **settings).temperature
    except (ValueError, sspheat.SolveError) as error:
        return type(error)


def assert_same(base, other, rtol):
    if isinstance(base, type) or isinstance(other, type):
        assert base is other, f"one solve raised {base}, the other {other}"
        return
    np.testing.assert_allclose(other, base, rtol=0, atol=rtol * np.abs(base).max())


def translated(shift):
    return (lambda x, y: PROBLEM.source(x - shift[0], y - shift[1]),
            lambda x, y: PROBLEM.dirichlet(x - shift[0], y - shift[1]))


def scaled(s):
    # T(x / s) solves Txx + Tyy = p(x / s) / s^2 on the scaled domain
    return (lambda x, y: PROBLEM.source(x / s, y / s) / s**2,
            lambda x, y: PROBLEM.dirichlet(x / s, y / s))


SETTINGS = st.fixed_dictionaries({"kernel": KERNELS, "stencil_policy": st.just("grow"),
                                  "boundary_rows": st.sampled_from(["nodal", "ssph"])})


@given(perturbed_grids(), st.tuples(st.integers(-2**14, 2**14), st.integers(-2**14, 2**14)),
       st.integers(-10, 10), KERNELS)
def test_exact_translation_and_scaling_change_nothing(grid, shift, power, kernel):
    nodes = sspheat.perturbed_grid(**grid)
    # On coordinates that are multiples of 2^-20, a shift by multiples of 2^-10 and a scaling by
    # a power of two are exact in floating point, so every offset, distance and ratio the
    # method computes is unchanged, and every PDE row scales by the same power of two: the
    # temperatures must be the same to round-off (measured: identical) on any node set, however
    # ill-conditioned (30 %-jittered, 1:14 grids included). Nodal Dirichlet rows only: SSPH
    # boundary rows do not scale with the PDE rows, so scaling changes the pivoting of the
    # full system, and its rounding.
    settings = {"kernel": kernel, "stencil_policy": "grow"}
    points = np.round(nodes.points * 2.0**20) / 2.0**20
    base = temperatures(points, nodes.boundary, PROBLEM.source, PROBLEM.dirichlet, settings)
    shift = np.array(shift) / 2.0**10
    assert_same(base, temperatures(points + shift, nodes.boundary, *translated(shift), settings),
                1e-12)
    s = 2.0**power
    assert_same(base, temperatures(points * s, nodes.boundary, *scaled(s), settings), 1e-12)


# General transformations change the rounding, which the solve amplifies by the condition of
# its stencils and of its matrix. GENERAL_RTOL is far below the discretisation error of these
# grids (above 1e-4 of the solution) and far above that rounding: the largest change measured
# on paper-like grids jittered by under 15 % was 5.2e-11 of the solution in 600 random draws,
# and 1.5e-8 in a search of 500 more (SSPH boundary rows at a scale of 1e-3, where the PDE rows
# grow by 1e6 and the boundary rows do not, 2026-12-13).
#
# Where the method refuses a solve (a SolveError: on grown stencils, or with the constant kernel
# even on uniform grids, the matrix can be numerically singular), the transformed solve must
# refuse too. Before the solve checked itself, such draws returned errors of 1e9 % and more,
# which are not invariant; now every draw is kept (500 random draws per test pass).
GENERAL_RTOL = 1e-6
WELL_CONDITIONED = perturbed_grids(max_fraction=0.15, paper_aspect=True)


def trusted_base(nodes, settings):
    """The temperatures on ``nodes``, or the type of the error refusing them."""
    return temperatures(nodes.points, nodes.boundary, PROBLEM.source, PROBLEM.dirichlet, settings)


@given(WELL_CONDITIONED, st.tuples(st.floats(-10, 10), st.floats(-10, 10)), SETTINGS)
def test_translation_does_not_change_the_temperatures(grid, shift, settings):
    nodes = sspheat.perturbed_grid(**grid)
    shift = np.array(shift)
    base = trusted_base(nodes, settings)
    assert_same(base, temperatures(nodes.points + shift, nodes.boundary, *translated(shift),
                                   settings), GENERAL_RTOL)


@given(WELL_CONDITIONED, st.floats(-3, 3), SETTINGS)
def test_uniform_scaling_does_not_change_the_temperatures(grid, exponent, settings):
    nodes = sspheat.perturbed_grid(**grid)
    s = 10.0**exponent
    base = trusted_base(nodes, settings)
    assert_same(base, temperatures(nodes.points * s, nodes.boundary, *scaled(s), settings),
                GENERAL_RTOL)


@given(WELL_CONDITIONED, SEEDS, SETTINGS)
def test_permuting_the_nodes_permutes_the_temperatures(grid, seed, settings):
    nodes = sspheat.perturbed_grid(**grid)
    order = np.random.default_rng(seed).permutation(len(nodes))
    base = trusted_base(nodes, settings)
    permuted = temperatures(nodes.points[order], nodes.boundary[order], PROBLEM.source,
                            PROBLEM.dirichlet, settings)
    assert_same(base if isinstance(base, type) else base[order], permuted, GENERAL_RTOL)


# ---------------------------------------------------------------------------------------------
# (c) random bad input gets a ValueError or TypeError that names the problem

def assert_refused(call, *words):
    """``call()`` must raise ValueError or TypeError, with every one of ``words`` in its message."""
    try:
        call()
    except (ValueError, TypeError) as error:
        message = str(error)
        missing = [w for w in words if w not in message]
        assert not missing, f"message {message!r} does not mention {missing}"
        return
    except Exception as error:   # noqa: BLE001 -- the point: any other type is a failure
        pytest.fail(f"raised {type(error).__name__} instead of ValueError/TypeError: {error}")
    pytest.fail("bad input was accepted")


@functools.cache
def small_case():
    nodes = sspheat.uniform_grid(9, 18, 1.0, 2.0)
    problem = problems.example3()
    return nodes, sspheat.solve_poisson(nodes, problem.source, problem.dirichlet)


NON_FINITE = st.sampled_from([math.nan, math.inf, -math.inf])


@given(st.data(), NON_FINITE)
def test_non_finite_coordinates_are_refused(data, bad):
    nodes, sol = small_case()
    points = nodes.points.copy()
    where = data.draw(st.tuples(st.integers(0, len(points) - 1), st.integers(0, 1)))
    points[where] = bad
    assert_refused(lambda: sspheat.NodeSet(points, nodes.boundary), "points", "NaN or infinite")
    probe = points[data.draw(st.integers(0, where[0])):where[0] + 1]
    assert_refused(lambda: sspheat.ssph_operators(nodes, probe), "points", "NaN or infinite")
    assert_refused(lambda: sol.evaluate(probe), "NaN or infinite")


@given(hnp.arrays(np.float64, hnp.array_shapes(min_dims=0, max_dims=3, min_side=0, max_side=5),
                  elements=st.floats(-10, 10)))
def test_points_of_the_wrong_shape_are_refused(points):
    assume(not (points.ndim == 2 and points.shape[1] == 2 and points.shape[0] >= 2))
    assert_refused(lambda: sspheat.NodeSet(points, np.zeros(points.shape[:1], dtype=bool)))
    nodes, sol = small_case()
    if not (points.ndim == 2 and points.shape[1] == 2 and points.shape[0] == 1):   # (1, 2) is fine
        assert_refused(lambda: sspheat.ssph_operators(nodes, points), "points")
        assert_refused(lambda: sol.evaluate(points), "xy")


@given(st.integers(0, 12).filter(lambda n: n != 9 * 18))
def test_boundary_mask_of_the_wrong_length_is_refused(length):
    nodes, _ = small_case()
    assert_refused(lambda: sspheat.NodeSet(nodes.points, np.zeros(length, dtype=bool)), "boundary")


@given(st.lists(st.tuples(st.integers(-800, 800), st.integers(-800, 800)), min_size=1,
                max_size=40, unique=True), st.data())
def test_duplicate_nodes_are_refused(lattice, data):
    # lattice points / 8: exact, and of one scale (extreme scales are issue 13, section 2)
    points = np.array(lattice, dtype=float) / 8.0
    copy = data.draw(st.integers(0, len(points) - 1))
    at = data.draw(st.integers(0, len(points)))
    points = np.insert(points, at, points[copy], axis=0)
    assert_refused(lambda: sspheat.NodeSet(points, np.zeros(len(points), dtype=bool)),
                   "duplicate nodes")


@given(st.text(max_size=12).filter(lambda name: name not in kernels.BUILTIN))
def test_unknown_kernel_names_are_refused(name):
    nodes, _ = small_case()
    problem = problems.example3()
    assert_refused(lambda: kernels.get_kernel(name), "unknown kernel")
    assert_refused(lambda: sspheat.ssph_operators(nodes, kernel=name), "unknown kernel")
    assert_refused(lambda: sspheat.solve_poisson(nodes, problem.source, problem.dirichlet,
                                                 kernel=name), "unknown kernel")


BAD_SUPPORT_FACTORS = st.one_of(st.floats(max_value=0.0), NON_FINITE,   # wrong values
                                st.text(max_size=5), st.none(), st.booleans(),   # wrong types
                                st.complex_numbers(), st.lists(st.floats(), max_size=2))


@given(BAD_SUPPORT_FACTORS)
def test_bad_support_factors_are_refused(factor):
    nodes, _ = small_case()
    problem = problems.example3()
    assert_refused(lambda: sspheat.ssph_operators(nodes, support_factor=factor), "support_factor")
    assert_refused(lambda: sspheat.solve_poisson(nodes, problem.source, problem.dirichlet,
                                                 support_factor=factor), "support_factor")


@given(st.data(), NON_FINITE, st.sampled_from(["source", "dirichlet"]))
def test_non_finite_source_or_boundary_values_are_refused(data, bad, which):
    nodes, _ = small_case()
    problem = problems.example3()

    def spoilt(x, y):
        values = problem.exact(x, y)
        values[data.draw(st.integers(0, len(values) - 1))] = bad
        return values

    fields = {"source": problem.source, "dirichlet": problem.dirichlet, which: spoilt}
    assert_refused(lambda: sspheat.solve_poisson(nodes, fields["source"], fields["dirichlet"]), f"{which}(x, y)",
                   "NaN or infinite")


@given(hnp.array_shapes(min_dims=1, max_dims=2, max_side=4),
       st.sampled_from(["source", "dirichlet"]))
def test_fields_of_the_wrong_shape_are_refused(shape, which):
    # a field is evaluated at the 112 interior or the 50 boundary nodes: no shape drawn here
    # fits (a scalar would, and is broadcast by design)
    nodes, _ = small_case()
    problem = problems.example3()
    fields = {"source": problem.source, "dirichlet": problem.dirichlet,
              which: lambda x, y: np.ones(shape)}
    assert_refused(lambda: sspheat.solve_poisson(nodes, fields["source"], fields["dirichlet"]), f"{which}(x, y)", "shape")
