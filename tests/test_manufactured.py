"""Manufactured solutions from a formula, and the classic exact benchmarks (issue 10)."""

import re

import numpy as np
import pytest

import sspheat
from sspheat import domains, problems
from sspheat.verification import manufactured as manufactured_module
from sspheat.verification.manufactured import (FUNCTIONS, MAX_DEPTH, check_expression,
                                               manufactured, to_sympy)

HOSTILE = [
    ("__import__('os')", "double underscores"),
    ("__import__('os').system('true')", "calls of anything but a listed function"),
    ("x.__class__", "attribute access"),
    ("().__class__", "attribute access"),
    ("().__class__.__bases__[0].__subclasses__()", "calls of anything but a listed function"),
    ("lambda: 1", "lambdas"),
    ("[x for x in y]", "comprehensions"),
    ("{x for x in y}", "comprehensions"),
    ("(x for x in y)", "comprehensions"),
    ("'a'", "str constant"),
    ("b'a'", "bytes constant"),
    ("f'{x}'", "strings"),
    ("f(x)", "function 'f'"),
    ("eval('1')", "function 'eval'"),
    ("exec", "the name 'exec'"),
    ("z + 1", "the name 'z'"),
    ("__builtins__", "double underscores"),
    ("x" + "**y" * 10 ** 4, "characters, more than"),
    ("(" * 10 ** 4 + "x" + ")" * 10 ** 4, "characters, more than"),
    ("-" * 200 + "x", "nested more than"),
    ("sin(" * 40 + "x" + ")" * 40, "nested more than"),
    ("x[0]", "indexing"),
    ("x if y else 1", "conditional expressions"),
    ("x < y", "comparisons"),
    ("x and y", "and/or"),
    ("x // y", "the operator FloorDiv"),
    ("x % y", "the operator Mod"),
    ("x @ y", "the operator MatMult"),
    ("~x", "the operator Invert"),
    ("not x", "the operator Not"),
    ("1j * x", "complex constant"),
    ("True * x", "bool constant"),
    ("sin(x, y)", "other than one positional argument"),
    ("sin(x=1)", "other than one positional argument"),
    ("sin(*x)", "starred"),
    ("(x := 1)", "assignments"),
    ("x; y", "is not a valid formula"),
    ("import os", "is not a valid formula"),
    ("x = 1", "is not a valid formula"),
    ("", "empty"),
    ("   ", "empty"),
    ("9**9**9", "cannot be computed"),
    ("1e400 * x", "non-finite numbers"),
    ("100000000000000000000 * x", "integers above"),
    ("x / 0", "divides by zero"),
    ("log(0*x)", "infinite or undefined"),
    ("(-8)**(1/3) * x", "not a finite real number"),
]


@pytest.mark.parametrize("text, words", HOSTILE, ids=range(len(HOSTILE)))
def test_hostile_and_invalid_expressions_are_refused_naming_what_is_wrong(text, words, monkeypatch):
    import sympy.parsing.sympy_parser as parser

    def never(*args, **kwargs):
        raise AssertionError("sympy's parser (which calls eval) was reached")

    monkeypatch.setattr(parser, "parse_expr", never)
    monkeypatch.setattr("builtins.eval", never)
    with pytest.raises(ValueError) as info:
        manufactured(text)
    assert words in str(info.value)


def test_non_strings_are_a_type_error():
    with pytest.raises(TypeError, match="must be a string"):
        check_expression(lambda x, y: x)


ALLOWED = ["x", "y", "x + y", "x - y", "2*x*y", "x / (1 + y)", "x**2", "-x + +y", "pi*x",
           "e**x", "2.5e-1*x", "1E3*x*y"] + [f"{f}(0.3*x + 0.2*y + 0.1)" for f in FUNCTIONS]


@pytest.mark.parametrize("text", ALLOWED)
def test_allowed_expressions_are_accepted_without_eval(text, monkeypatch):
    import sympy.parsing.sympy_parser as parser

    def never(*args, **kwargs):
        raise AssertionError("eval was called")

    monkeypatch.setattr(parser, "parse_expr", never)
    monkeypatch.setattr("builtins.eval", never)
    p = manufactured(text)
    assert p.name == f"mms:{text}" and np.all(np.isfinite(p.exact(np.array([0.5]), np.array([1.0]))))


def test_depth_limit_is_the_documented_one():
    check_expression("-" * (MAX_DEPTH - 1) + "x")
    with pytest.raises(ValueError, match="nested more than"):
        check_expression("-" * (MAX_DEPTH + 1) + "x")


def test_sympy_expression_matches_the_formula():
    import sympy

    x, y = sympy.symbols("x y", real=True)
    assert sympy.simplify(to_sympy("exp(x*y)*sin(y) + 2**3*x") - (sympy.exp(x * y) * sympy.sin(y) + 8 * x)) == 0


@pytest.mark.parametrize("text, why", [
    ("log(x)", "solution of 'log(x)' is not finite"),
    ("sqrt(x)", "x-derivative of 'sqrt(x)' is not finite"),
    ("1/(x - 0.5)", "is not finite"),
    ("asin(2*x)", "is not finite"),
    ("exp(1000*x)", "is not finite"),
    ("1", "constant on the domain"),
    ("x - x + 2", "constant on the domain"),
    ("sin(x)**2 + cos(x)**2", "constant on the domain"),
])
def test_expressions_that_are_not_smooth_functions_of_x_and_y_on_the_domain_are_refused(text, why):
    with pytest.raises(ValueError, match=why.replace("(", r"\(").replace(")", r"\)")):
        manufactured(text)


POLES = [   # issue 13, B4: each between the sample points of the finiteness check
    ("tan(10*x)", None, "cos(10*x) vanishes"),
    ("1/(x-0.3333)", None, "x - 0.3333 vanishes"),
    ("1/(x**2+y**2)", domains.disc(1.0), "x**2 + y**2 vanishes"),
    ("1/(x**2+y**2-0.25)", domains.disc(1.0), "x**2 + y**2 - 0.25 vanishes"),
    ("exp(30*x) + 1/(x-0.3333)", None, "x - 0.3333 vanishes"),   # not the largest value
    ("sqrt((x-0.5)**2)", None, "x - 0.5 vanishes"),               # Abs: a kink
    ("x**10**10", None, "exponent is above 100"),
    ("(x**10)**20", None, "the power x**200"),
]


@pytest.mark.parametrize("text, domain, why", POLES, ids=[p[0] for p in POLES])
def test_poles_between_samples_and_huge_powers_are_refused(text, domain, why):
    with pytest.raises(ValueError, match=re.escape(why)):
        manufactured(text, domain=domain)


STEEP = [   # smooth on their domains, some steep or nearly singular just outside them
    ("exp(10*x)", None), ("exp(x*y)*sin(y)", None), ("1/(1+25*x**2)", None),
    ("tanh(50*(x-0.5))", None), ("sqrt((x+0.5)**2)", None),
    ("exp(-100*((x-0.5)**2+(y-0.5)**2))", None), ("log(x*x+y*y)", domains.annulus(0.5, 1.0)),
    ("exp(20*x)", None), ("x**20", None), ("x**50", None), ("1/(x+1.1)", domains.disc(1.0)),
    ("exp(10*x)", domains.disc(1.0)), ("exp(x*y)*sin(y)", domains.annulus(0.5, 1.0)),
    ("(x**5+y**5)/20", None), ("exp(x)+exp(y)", None), ("sin(10*x)*sin(10*y)", None),
    # vary on scales of about 1/200 of the domain: resolvable (root-mean-square changes 0.001-0.123)
    ("log(x+0.01)", None), ("sqrt(x+0.01)", None), ("atan(100*(x-0.5))", None), ("x**100", None),
    ("sin(300*x)", None), ("1/(x**2+y**2-0.25+3e-2)", domains.annulus(0.5, 1.0)),
]


@pytest.mark.parametrize("text, domain", STEEP, ids=[s[0] for s in STEEP])
def test_steep_smooth_formulas_are_accepted(text, domain):
    p = manufactured(text, domain=domain)
    x, y = np.array([0.3, 0.7]), np.array([0.6, 0.2])
    assert np.all(np.isfinite(p.source(x, y)))


def _expanded_reciprocal(product):
    import sympy
    x, y = sympy.symbols("x y")
    return "1/(" + str(sympy.expand(eval(product, {"x": x, "y": y, "sin": sympy.sin}))) + ")"


NEAR_SINGULAR = [   # issue 13, N4 and N6: nothing vanishes, but a factor is near zero
    (_expanded_reciprocal("((x-.75)**2+(y-.1)**2)*(x**2+y**2-.25+1e-6)"),
     domains.annulus(0.5, 1.0), "steep"),                            # 153 % before
    (_expanded_reciprocal("((x-.3)**2+(y-.2)**2)*(1.000001-x**2-y**2)"), domains.disc(1.0),
     "steep"),
    (_expanded_reciprocal("((x-.31234)**2+(y-1.1234)**2)*(sin(20*x)**2+1e-6)"), None, "steep"),
    ("1/(x+1+1e-9)", domains.disc(1.0), "rms"), ("log(1.0000001-x**2-y**2)", domains.disc(1.0),
                                                 "steep"),
    ("1/(x**2+y**2-0.25+1e-3)", domains.annulus(0.5, 1.0), "rms"),
    # vary on scales of 1e-3 of the domain and below
    ("1/(x+0.001)", None, "rms"), ("1/(x**2+y**2+1e-6)", domains.disc(1.0), "rms"),
    # re-probe 4, NB1: a spike midway between two lines of nested sample sets (2e7 % before)
    ("x**2+1e-6/((x-0.499019607843)**2+1e-9)", None, "steep"),
    # re-probe 5, NB2: oscillations have the same root mean square on any samples (4e6 % before)
    ("sin(1e4*x)", None, "length"), ("x**2+1e-3*sin(1e4*x)", None, "length"),
    ("sin(3000*x)*sin(3000*y)", None, "length"), ("1/(sin(23*x)**2+1e-3)", None, "length"),
]
REFUSALS = {
    # measured root-mean-square changes between the sample levels: 0.26-1.0 (at most 0.123 for
    # the accepted STEEP ones)
    "rms": "is not resolvable on the domain: the root mean square of its .* varies on a scale "
           "below about",
    # measured growth of a guard within the resolution scale of its minimum: 3.8e3-7.8e4 (at
    # most 9.1 for the accepted STEEP ones)
    # measured lengths (rms over that of the derivative): 1e-4-7.3e-4 (at least 0.0033 for the
    # accepted STEEP ones, 0.00196 allowed)
    "length": r"is not resolvable on the domain: (the solution|its gradient) varies on a length "
              r"of about .* below 0.00196, about 1/1000 of the domain",
    "steep": r"is near-singular in the domain: .* has a minimum near \(.*\) and grows by a "
             r"factor of .* within 0.00\d+ of it \(at most 20 allowed\)",
}


@pytest.mark.parametrize("text, domain, how", NEAR_SINGULAR, ids=range(len(NEAR_SINGULAR)))
def test_formulas_that_vary_below_the_sample_scale_are_refused(text, domain, how):
    with pytest.raises(ValueError, match=REFUSALS[how]):
        manufactured(text, domain=domain)


def test_the_shifted_sample_set_sees_a_spike_the_nested_ones_see_alike(monkeypatch):
    # NB1 without the guard's steepness test: the nested sets of 256 and 511 points a side see
    # the spike at x0 = 127/255 + 1/1020 alike (root mean squares within 0.1 %); the set
    # shifted by an irrational fraction of its spacing does not (a change of 100 %)
    monkeypatch.setattr(manufactured_module, "GUARD_STEEPNESS", np.inf)
    with pytest.raises(ValueError, match=r"is not resolvable .* on one of 511, shifted by"):
        manufactured("x**2+1e-6/((x-0.499019607843)**2+1e-9)")


def test_the_nested_sample_set_sees_a_spike_on_a_round_coordinate():
    # no guard, width 3e-5 at x = 0.3, where an 11 x 21 grid has nodes (SSPH 3e9 %): the finer
    # set that holds the coarser one has samples on x = 0.3, the shifted one has none
    with pytest.raises(ValueError, match=r"is not resolvable .* on one of 511 \("):
        manufactured("x**2+exp(-1e9*(x-0.3)**2)")


def test_a_guardless_spike_between_all_samples_is_accepted_as_documented():
    # documented limit of sampling: no sample lies within the width of the spike (3e-5), so
    # the nodes of an 11 x 21 grid miss it as well and SSPH is at round-off on it
    p = manufactured("x**2+exp(-1e9*(x-0.05)**2)")
    g = sspheat.uniform_grid(11, 21, 1.0, 2.0)
    error = sspheat.l2_error_percent(sspheat.solve_poisson(g, p.source, p.boundary).temperature,
                                     p.exact(*g.points.T))
    assert error < 1e-9


def test_a_variation_at_the_round_off_of_the_values_is_named():
    square = domains.polygon(np.array([[0, 0], [1, 0], [1, 1], [0, 1]]) + 1e15)
    with pytest.raises(ValueError, match="at the round-off of its values.*translate the domain"):
        manufactured("x", domain=square)
    with pytest.raises(ValueError, match="constant on the domain"):
        manufactured("sin(x)**2 + cos(x)**2", domain=square)


def test_log_is_fine_on_a_domain_away_from_its_singularity():
    p = manufactured("log(x*x + y*y)", domain=domains.annulus(0.5, 1.0))
    assert np.allclose(p.source(np.array([0.7]), np.array([0.1])), 0.0)   # harmonic


def laplacian_fd(f, x, y, step=1e-3):
    return (f(x + step, y) + f(x - step, y) + f(x, y + step) + f(x, y - step) - 4 * f(x, y)) / step**2


def test_source_and_gradient_are_those_of_the_formula(rng):
    p = manufactured("exp(x*y)*sin(y) + cosh(x - y)")
    x, y = rng.uniform([0.1, 0.1], [0.9, 1.9], size=(100, 2)).T
    np.testing.assert_allclose(p.source(x, y), laplacian_fd(p.exact, x, y), atol=1e-4)
    step = 1e-6
    gx, gy = p.gradient(x, y)
    np.testing.assert_allclose(gx, (p.exact(x + step, y) - p.exact(x - step, y)) / (2 * step), atol=1e-7)
    np.testing.assert_allclose(gy, (p.exact(x, y + step) - p.exact(x, y - step)) / (2 * step), atol=1e-7)


EDGE_NORMALS = {"bottom": (0.0, -1.0), "right": (1.0, 0.0), "top": (0.0, 1.0), "left": (-1.0, 0.0)}


def own_edge_normals(nodes):
    """Each boundary node's normal along its own tag's edge (the bisector at the L-shape's
    re-entrant corner, which lies within one tag), as the SSPH flux rows use."""
    normals = nodes.normals.copy()
    for tag, n in EDGE_NORMALS.items():
        normals[nodes.tags == tag] = n
    x, y = nodes.points.T
    reentrant = nodes.tags == "reentrant"
    normals[reentrant & (x == 0) & (y < 0)] = (1.0, 0.0)
    normals[reentrant & (y == 0) & (x > 0)] = (0.0, -1.0)
    return normals


@pytest.mark.parametrize("domain", [domains.rectangle(1.0, 2.0), domains.annulus(0.5, 1.0),
                                    domains.l_shape(), domains.plate_with_hole()],
                         ids=lambda d: d.name)
def test_boundary_data_use_each_tags_own_normal_corners_included(domain):
    spec = {tag: ("neumann" if k % 2 else ("robin", 1.5)) for k, tag in enumerate(domain.tags)}
    spec[domain.tags[0]] = "dirichlet"
    p = manufactured("exp(x*y)*sin(y) + x", domain=domain, boundary=spec)
    nodes = domain.boundary_nodes(0.1)
    x, y = nodes.points.T
    gx, gy = p.gradient(x, y)
    normals = own_edge_normals(nodes)
    dTdn = normals[:, 0] * gx + normals[:, 1] * gy
    for tag, condition in p.boundary.items():
        on = nodes.tags == tag
        expected = {"dirichlet": p.exact(x, y), "neumann": dTdn,
                    "robin": dTdn + 1.5 * p.exact(x, y)}[condition.kind]
        np.testing.assert_allclose(condition.data(x[on], y[on]), expected[on], atol=1e-12)
        assert condition.alpha == (1.5 if condition.kind == "robin" else 0.0)
    if domain.name == "l_shape":   # the re-entrant corner keeps the bisector, as its nodes do
        origin = np.flatnonzero((x == 0) & (y == 0))
        np.testing.assert_allclose(normals[origin], [[2 ** -0.5, -2 ** -0.5]])


def test_normal_derivative_on_chords_uses_the_radial_normal_and_refuses_inner_points():
    p = manufactured("x + 2*y", domain=domains.disc(1.0), boundary={"circle": ("robin", 1.0)})
    g = p.boundary["circle"].data
    r = 0.99   # a chord point just inside the circle at angle 0: n = (1, 0), dT/dn = 1
    assert g(np.array([r]), np.array([0.0]))[0] == pytest.approx(1.0 + r)
    with pytest.raises(ValueError, match="the outward normal is only defined on the boundary"):
        g(np.array([0.2]), np.array([0.0]))


@pytest.mark.parametrize("boundary, error, match", [
    ({"hole": "neumann"}, ValueError, r"tag\(s\) \['hole'\] that the domain does not have"),
    ({"left": "robin"}, ValueError, "must be 'dirichlet', 'neumann' or"),
    ({"left": ("robin", "2")}, ValueError, "must be 'dirichlet', 'neumann' or"),
    ({"left": ("robin", -1.0)}, ValueError, "Robin alpha must be a finite number >= 0"),
    ({t: "neumann" for t in ("left", "right", "top", "bottom")}, ValueError,
     "no boundary condition fixes the temperature level"),
    ([("left", "neumann")], TypeError, "boundary must be a dict"),
])
def test_bad_boundary_specifications_are_refused(boundary, error, match):
    with pytest.raises(error, match=match):
        manufactured("exp(x*y)", boundary=boundary)


def test_mms_names_in_get_problem():
    p = problems.get_problem("mms:exp(x*y)*sin(y)")
    assert p.domain.bounding_box == (0.0, 0.0, 1.0, 2.0) and (p.a, p.b) == (1.0, 2.0)
    assert all(c.kind == "dirichlet" for c in p.boundary.values())
    ring = problems.get_problem("mms:x*y", domain=domains.annulus(), boundary={"outer": "neumann"})
    assert ring.boundary["outer"].kind == "neumann" and ring.boundary["inner"].kind == "dirichlet"
    with pytest.raises(ValueError, match="the name 'z'"):
        problems.get_problem("mms:z")
    with pytest.raises(ValueError, match="or mms:EXPR"):
        problems.get_problem("example4")


def test_manufactured_problem_solved_by_ssph_with_dirichlet_data():
    p = problems.get_problem("mms:exp(x*y)*sin(y)")
    nodes = sspheat.uniform_grid(17, 33, 1.0, 2.0)
    sol = sspheat.solve_poisson(nodes, p.source, p.dirichlet)
    # measured 0.038 %
    assert sspheat.l2_error_percent(sol.temperature, p.exact(*nodes.points.T)) < 0.05


# --- the insulated pipe ---------------------------------------------------------------------

def test_insulated_pipe_satisfies_its_equation_and_boundary_conditions(rng):
    h, k, T_in, T_inf = 3.0, 0.5, 2.0, -1.0
    p = problems.insulated_pipe(0.4, 1.2, T_in, T_inf, h, k)
    angle = rng.uniform(0, 2 * np.pi, 50)
    r = rng.uniform(0.45, 1.15, 50)
    x, y = r * np.cos(angle), r * np.sin(angle)
    # the difference's truncation, step^2/12 times the fourth derivative, is about 1e-6 here
    assert np.max(np.abs(laplacian_fd(p.exact, x, y, step=2e-4))) < 1e-5
    c, s = np.cos(angle), np.sin(angle)
    np.testing.assert_allclose(p.exact(0.4 * c, 0.4 * s), T_in, atol=1e-14)
    step = 1e-6
    dTdr = (p.exact((1.2 + step) * c, (1.2 + step) * s) - p.exact((1.2 - step) * c, (1.2 - step) * s)) / (2 * step)
    np.testing.assert_allclose(-k * dTdr, h * (p.exact(1.2 * c, 1.2 * s) - T_inf), atol=1e-8)
    assert p.boundary["outer"] == sspheat.Convection(h, T_inf, k)
    assert p.boundary["inner"] == sspheat.Dirichlet(T_in)
    # losing heat to a colder fluid: T falls outward
    assert np.all(np.diff(p.exact(np.linspace(0.4, 1.2, 9), np.zeros(9))) < 0)


# --- the convective plate -------------------------------------------------------------------

def test_plate_eigenvalues_match_the_textbook_table():
    # Incropera, Table 5.1 (plane wall): Bi = 0.1 -> 0.3111, Bi = 2.0 -> 1.0769, 3.6436
    assert problems.plate_eigenvalues(0.1, 1)[0] == pytest.approx(0.3111, abs=1e-4)
    np.testing.assert_allclose(problems.plate_eigenvalues(2.0, 2), [1.0769, 3.6436], atol=1e-4)
    roots = problems.plate_eigenvalues(2.0, 1000)
    assert np.all(np.diff(roots) > 0)
    np.testing.assert_allclose(roots * np.tan(roots), 2.0, rtol=1e-9)


def test_convective_plate_satisfies_its_equation_and_boundary_conditions(rng):
    a, b, h, k, T_base, T_inf = 1.5, 1.0, 4.0, 2.0, 3.0, 1.0
    p = problems.convective_plate(a, b, h, k, T_base, T_inf, tol=1e-13)
    x, y = rng.uniform([0.05, 0.05], [a - 0.05, b - 0.05], size=(100, 2)).T
    keep = np.hypot(x - a, y) > 0.1
    assert np.max(np.abs(laplacian_fd(p.exact, x[keep], y[keep], step=3e-4))) < 2e-3
    t = np.linspace(0.01, 1.0, 40)
    assert np.max(np.abs(p.gradient(0 * t, b * t)[0])) < 1e-12                 # left insulated
    assert np.max(np.abs(p.gradient(a * t, b + 0 * t)[1])) < 1e-12             # top insulated
    T_right = p.exact(a + 0 * t, b * t)
    np.testing.assert_allclose(-k * p.gradient(a + 0 * t, b * t)[0], h * (T_right - T_inf), atol=1e-10)
    assert np.all(p.exact(a * t, 0 * t) == T_base)                               # base prescribed
    near = p.exact(np.array([0.3 * a]), np.array([1e-3]))[0]
    assert near == pytest.approx(T_base, abs=0.01)
    # finite differences agree with the gradient series
    step = 1e-6
    gx, gy = p.gradient(x, y)
    np.testing.assert_allclose(gy, (p.exact(x, y + step) - p.exact(x, y - step)) / (2 * step), atol=1e-6)


@pytest.mark.parametrize("tol", [1e-6, 1e-10])
def test_plate_tail_bound_holds_against_many_more_terms(tol):
    x = np.array([0.0, 0.5, 1.0, 0.9])
    y = np.array([0.01, 0.05, 0.5, 2.0])
    truncated = problems.plate_series(x, y, 1.0, 2.0, 2.0, tol=tol)
    roots = problems.plate_eigenvalues(2.0, 100_000)[:, None]
    c = 4 * np.sin(roots) / (2 * roots + np.sin(2 * roots))
    ratio = np.exp(-roots * y) * (1 + np.exp(-2 * roots * (2.0 - y))) / (1 + np.exp(-4.0 * roots))
    brute = np.sum(c * np.cos(roots * x) * ratio, axis=0)   # tail beyond 1e5 terms < 1e-13 here
    assert np.max(np.abs(truncated[0] - brute)) <= tol


def test_plate_refuses_points_it_cannot_sum_and_bad_parameters():
    p = problems.convective_plate()
    with pytest.raises(ValueError, match="too close to the base"):
        p.exact(np.array([0.5]), np.array([1e-9]))
    with pytest.raises(ValueError, match="lies outside it"):
        p.exact(np.array([1.5]), np.array([0.5]))
    with pytest.raises(ValueError, match="T_base equals T_inf"):
        problems.convective_plate(T_base=1.0, T_inf=1.0)
    with pytest.raises(ValueError, match="h must be a finite number > 0"):
        problems.convective_plate(h=0.0)


def test_boundary_problems_are_in_the_catalogue():
    assert {"insulated_pipe", "convective_plate"} <= set(problems.CATALOGUE)
    assert problems.get_problem("convective_plate").boundary["right"].kind == "robin"


def test_a_pole_hidden_in_an_expanded_product_is_found():
    # the guard is smallest near (0, 0), where the factor x**2 + y**2 + 1e-6 is small, not at
    # the pole (0.31234, 1.1234): the search starts from several local minima
    formula = ("1/(x**4 - 0.62468*x**3 + 2*x**2*y**2 - 2.2468*x**2*y + 1.3595848356*x**2"
               " - 0.62468*x*y**2 - 6.2468e-7*x + y**4 - 2.2468*y**3 + 1.3595848356*y**2"
               " - 2.2468e-6*y + 1.3595838356e-6)")
    with pytest.raises(ValueError, match="singular or not smooth"):
        manufactured(formula)


@pytest.mark.parametrize("formula", ["sqrt(x+1)", "1/(x+1)", "log(x+1)", "(x+1)**1.5"])
def test_a_zero_of_a_guard_on_a_curved_boundary_is_found(formula):
    # x + 1 vanishes at (-1, 0) on the unit circle only: the zoom windows, which keep to the
    # open domain, never reach it; the search along each loop does
    with pytest.raises(ValueError, match=r"x \+ 1 vanishes near \(-1, "):
        manufactured(formula, domain=domains.disc(1.0))
