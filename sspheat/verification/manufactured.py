"""Manufactured solutions: a formula T(x, y) becomes a problem with its source and boundary data.

The method of manufactured solutions picks an exact solution and derives the
rest: the source ``p = Txx + Tyy``, the gradient, and on every tag of the
domain the datum of its condition (``T`` for Dirichlet, ``dT/dn`` for
Neumann, ``dT/dn + alpha T`` for Robin), all symbolically with sympy.

Safety: the formula is never given to ``eval`` or to sympy's parser (which
calls ``eval``). :func:`check_expression` parses it with Python's :mod:`ast`
and accepts only numbers, the names ``x`` and ``y``, the constants of
:data:`CONSTANTS`, the operators ``+ - * / **`` and one-argument calls of the
functions in :data:`FUNCTIONS`, within :data:`MAX_LENGTH` characters and
:data:`MAX_DEPTH` levels of nesting; :func:`to_sympy` then builds the sympy
expression from that tree itself. Constant powers are folded in floating
point, so that ``9**9**9`` cannot make sympy compute a huge integer.

Normals: ``dT/dn`` uses the outward normal of the domain's own geometry at the
point where the datum is asked (see :mod:`sspheat.geometry._boundary_pieces`): the
edge's normal on a polygon edge, the radial direction on a circle (also at
points just off it, such as the quadrature points on a mesh's chords), the
normal of the tag's own edge at a corner between two tags (the normal the
SSPH flux rows use there), the bisector at a corner within one tag. Points
farther from the boundary than
:data:`sspheat.geometry._boundary_pieces.OFF_BOUNDARY_LIMIT` of the domain's size are
refused.

Examples
--------
>>> import numpy as np
>>> from sspheat import domains
>>> from sspheat.verification.manufactured import manufactured
>>> p = manufactured("exp(x*y)*sin(y)", domain=domains.annulus(0.5, 1.0),
...                  boundary={"inner": "dirichlet", "outer": ("robin", 2.0)})
>>> p.name, sorted(p.boundary), p.boundary["outer"].alpha
('mms:exp(x*y)*sin(y)', ['inner', 'outer'], 2.0)
>>> x, y = np.array([1.0]), np.array([0.0])          # on the outer circle, n = (1, 0)
>>> float(p.boundary["outer"].data(x, y)[0])         # dT/dx + 2 T = y e^(xy) sin(y) + 0 = 0
0.0
>>> manufactured("x.__class__")
Traceback (most recent call last):
...
ValueError: the expression may not use attribute access ('x.__class__'); use only numbers, x, y, + - * / **, the constants pi, e and the functions sin, cos, tan, exp, log, sqrt, sinh, cosh, tanh, asin, acos, atan
"""

import ast
import numbers

import numpy as np

from .._validation import positive_number

FUNCTIONS = ("sin", "cos", "tan", "exp", "log", "sqrt", "sinh", "cosh", "tanh", "asin", "acos",
             "atan")
"""The functions a formula may call, each with one argument (all analytic where finite)."""
CONSTANTS = ("pi", "e")
"""The named constants a formula may use."""
VARIABLES = ("x", "y")
MAX_LENGTH = 400
"""Longest formula, in characters."""
MAX_DEPTH = 30
"""Deepest nesting of the formula's syntax tree (operators and calls)."""
MAX_INTEGER = 10 ** 15
"""Largest integer literal; larger numbers are written as floats (1e20)."""
SAMPLES = 48
"""Grid points per side of the domain's bounding box at which a formula is checked, with the
boundary nodes at 1/SAMPLES of the domain's size."""
FLAT_TOLERANCE = 1e-12
"""A formula whose values on the domain vary by at most this fraction of their largest
magnitude counts as constant."""
MAX_EXPONENT = 100
"""Largest magnitude of a constant power of x and y (``x**100``): ``x**10**10`` is 0 on the
domain but for a layer at x = 1 that no node set resolves."""
RESOLUTION_COARSE = 256
"""Grid points per side of the coarser sample set of the resolution check; the two finer ones
have ``2 RESOLUTION_COARSE - 1`` (one holds the coarser grid, the other is shifted by
:data:`FINE_SHIFT` of its spacing). A formula that varies on a scale below about 1/500 of the
domain is refused: no study resolves it."""
RESOLUTION_TOLERANCE = 0.15
"""Largest relative change of the root mean square of the solution or the source over the
domain between the two sample sets of the resolution check (see :func:`_check_resolved`).
Measured changes (the larger of T's and p's), on [0, 1] x [0, 2] unless named: at most 0.02
for exp(10x), exp(20x), x**20, exp(xy) sin y, a Gaussian of width 0.1, sin(10x) sin(10y),
1/(x+1.1) and atan(100(x-0.5)); 0.045 for x**50, 0.085 for x**100, 0.089 for sqrt(x+0.01),
0.106 for 1/(sin(23x)**2+1e-3) (refused by the length check of
:func:`_check_length_scales`), 0.123 for log(x+0.01) and 0.085 for 1/(r**2-0.25+0.03) on
the annulus (accepted); 0.15 for 1/(x+1.01) on the unit disc, 0.29 for 1/(x+0.001),
0.29 for log(1.0000001-r**2) and 1.0 for 1/(x+1+1e-9) on the disc, 0.29 for
1/(r**2-0.25+1e-4) on the annulus, and 0.29 for the issue's expanded products (refused).
These are against the finer set that holds the coarser one; against the shifted one the
accepted formulas change by at most 0.09 and the refused ones above by 0.21-1.0 (one of the
expanded products by 0.14: the guard's steepness refuses it, see :data:`GUARD_STEEPNESS`)."""
FINE_SHIFT = (np.sqrt(2.0) - 1.0, (np.sqrt(5.0) - 1.0) / 2.0)
"""Fractions of its spacing by which the finer sample set of the resolution check is shifted
in x and y. Irrational, so that the two sets are not nested: a spike cannot sit at the same
place relative to the samples of both (midway between two lines of each, for example)."""
GUARD_STEEPNESS = 20.0
"""Largest factor by which a guard's magnitude may grow from a minimum within the resolution
scale (the finer sample spacing, about 1/500 of the domain) of it (see :func:`_steep_minimum`).
Measured factors, on [0, 1] x [0, 2] unless named: at most 1.4 for log(x+0.01), sqrt(x+0.01),
atan(100(x-0.5)), 1/(x+1.1) and 1/(x+1.01) on the unit disc and 1/(r**2-0.25+0.03) on the
annulus, 9.1 for 1/(sin(23x)**2+1e-3) (accepted: the bound is twice the largest); 16-19 for
1/(r**2+1e-6) and 1/(x+1+1e-9) on the disc (refused by the resolution check), 3.9e3-7.8e3 for
the issue's expanded products, 7.8e4 for log(1.0000001-r**2) on the disc and 1.5e4 for
x**2+1e-6/((x-0.499019607843)**2+1e-9), a spike placed midway between two sample lines of
nested sample sets (refused)."""
STEEPNESS_DIRECTIONS = 16
"""Points around a guard's minimum at which its growth is measured."""
ZERO_TOLERANCE = 1e-10
"""A guard (a denominator, the argument of a log, sqrt, Abs, the cosine under a tan) whose
magnitude, minimised around its smallest sample, falls to this fraction of its largest sample
vanishes on the domain: the formula has a pole, branch point or kink there."""
ZOOM_LEVELS = 12
"""Levels of the search for a guard's minimum, each in a window a quarter of the last one's."""
ZOOM_POINTS = 9
"""Points per side of each level's window."""
ZOOM_STARTS = 8
"""Local minima of a guard's samples from which the search starts."""
BOUNDARY_SAMPLES = 2049
"""Samples along each circle or polygon edge where a guard's zeros on the boundary are sought."""
KINDS = ("dirichlet", "neumann", "robin")

_ALLOWED = (f"use only numbers, x, y, + - * / **, the constants {', '.join(CONSTANTS)} and the "
            f"functions {', '.join(FUNCTIONS)}")
_OPERATORS = {ast.Add: "__add__", ast.Sub: "__sub__", ast.Mult: "__mul__",
              ast.Div: "__truediv__", ast.Pow: "__pow__"}
_UNARY = (ast.UAdd, ast.USub)
_DESCRIPTIONS = {
    ast.Attribute: "attribute access", ast.Subscript: "indexing", ast.Lambda: "lambdas",
    ast.ListComp: "comprehensions", ast.SetComp: "comprehensions",
    ast.DictComp: "comprehensions", ast.GeneratorExp: "comprehensions",
    ast.Compare: "comparisons", ast.BoolOp: "and/or", ast.IfExp: "conditional expressions",
    ast.List: "lists", ast.Tuple: "tuples", ast.Set: "sets", ast.Dict: "dicts",
    ast.JoinedStr: "strings", ast.NamedExpr: "assignments", ast.Starred: "starred arguments",
    ast.Await: "await", ast.Yield: "yield", ast.YieldFrom: "yield",
}


def _refuse(what, node, text):
    segment = ast.get_source_segment(text, node) if hasattr(node, "lineno") else None
    where = f" ({segment!r})" if segment else ""
    return ValueError(f"the expression may not use {what}{where}; {_ALLOWED}")


def _check_node(node, text):
    """Raise unless ``node`` (one node of the tree, not its children) is allowed."""
    if isinstance(node, ast.Expression):
        return
    if isinstance(node, ast.BinOp):
        if type(node.op) not in _OPERATORS:
            raise _refuse(f"the operator {type(node.op).__name__}", node, text)
    elif isinstance(node, ast.UnaryOp):
        if not isinstance(node.op, _UNARY):
            raise _refuse(f"the operator {type(node.op).__name__}", node, text)
    elif isinstance(node, ast.Constant):
        value = node.value
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise _refuse(f"the {type(value).__name__} constant {value!r}", node, text)
        if isinstance(value, int) and abs(value) > MAX_INTEGER:
            raise _refuse(f"integers above {MAX_INTEGER:.0e} (write a float)", node, text)
        if not np.isfinite(value):
            raise _refuse("non-finite numbers", node, text)
    elif isinstance(node, ast.Name):
        if "__" in node.id:
            raise _refuse(f"double underscores (name {node.id!r})", node, text)
        if node.id not in VARIABLES + CONSTANTS:
            hint = " without calling it" if node.id in FUNCTIONS else ""
            raise _refuse(f"the name {node.id!r}{hint}", node, text)
    elif isinstance(node, ast.Call):
        if not isinstance(node.func, ast.Name):
            raise _refuse("calls of anything but a listed function", node, text)
        if node.func.id not in FUNCTIONS:
            what = ("double underscores" if "__" in node.func.id
                    else "calls of functions not listed")
            raise _refuse(f"{what} (function {node.func.id!r})", node, text)
        if len(node.args) != 1 or node.keywords:
            raise _refuse(f"{node.func.id} with other than one positional argument", node, text)
    else:
        what = _DESCRIPTIONS.get(type(node), type(node).__name__)
        raise _refuse(what, node, text)


def check_expression(text):
    """Parse a formula and check every node of it against the allow-list.

    Parameters
    ----------
    text : str
        A formula in x and y, such as ``"exp(x*y)*sin(y)"`` (``**`` is the power).

    Returns
    -------
    ast.Expression
        The checked syntax tree.

    Raises
    ------
    TypeError
        If ``text`` is not a string.
    ValueError
        If it is empty, longer than :data:`MAX_LENGTH`, not one expression,
        nested deeper than :data:`MAX_DEPTH`, or uses anything off the list;
        the message names the offending part.

    Examples
    --------
    >>> type(check_expression("x**2 + sin(pi*y)")).__name__
    'Expression'
    >>> check_expression("__import__('os')")
    Traceback (most recent call last):
    ...
    ValueError: the expression may not use double underscores (function '__import__') ("__import__('os')"); use only numbers, x, y, + - * / **, the constants pi, e and the functions sin, cos, tan, exp, log, sqrt, sinh, cosh, tanh, asin, acos, atan
    """
    if not isinstance(text, str):
        raise TypeError(f"the expression must be a string, got {type(text).__name__}")
    if not text.strip():
        raise ValueError("the expression is empty; give a formula in x and y, e.g. 'exp(x*y)'")
    if len(text) > MAX_LENGTH:
        raise ValueError(f"the expression has {len(text)} characters, more than {MAX_LENGTH}; "
                         "give a shorter formula")
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as exc:
        where = "" if exc.offset is None else f" (at character {exc.offset})"
        raise ValueError(f"the expression {text!r} is not a valid formula: {exc.msg}{where}") from None
    except (RecursionError, MemoryError):
        raise ValueError(f"the expression is nested too deeply (at most {MAX_DEPTH} "
                         "levels)") from None
    # depth first, without recursion, before anything walks the tree recursively
    stack = [(tree, 0)]
    while stack:
        node, depth = stack.pop()
        if depth > MAX_DEPTH:
            raise ValueError(f"the expression is nested more than {MAX_DEPTH} levels deep; "
                             "give a simpler formula")
        _check_node(node, text.strip())
        # operators, contexts and a call's function name are checked with their node; the
        # depth counts the subexpressions
        children = node.args if isinstance(node, ast.Call) else ast.iter_child_nodes(node)
        stack.extend((child, depth + 1) for child in children if isinstance(child, ast.expr))
    return tree


def _power(base, exponent):
    """``base ** exponent``, with a power of two numbers folded in floating point."""
    import sympy

    if not (base.is_Number and exponent.is_Number):
        return base ** exponent
    try:
        value = float(base) ** float(exponent)
    except (OverflowError, ZeroDivisionError) as exc:
        raise ValueError(f"the constant ({base})**({exponent}) cannot be computed "
                         f"({exc})") from None
    if isinstance(value, complex) or not np.isfinite(value):
        raise ValueError(f"the constant ({base})**({exponent}) is not a finite real number")
    if base.is_Integer and exponent.is_Integer and exponent >= 0 and abs(value) < 2.0 ** 53:
        return sympy.Integer(int(base) ** int(exponent))
    return sympy.Float(value)


def _symbols():
    """The sympy symbols x and y (real) of every formula."""
    import sympy

    return sympy.Symbol("x", real=True), sympy.Symbol("y", real=True)


def to_sympy(text):
    """The sympy expression of a formula, built from its checked syntax tree (no ``eval``).

    Examples
    --------
    >>> to_sympy("x**2 + 2**3*y")
    x**2 + 8*y
    """
    import sympy

    tree = check_expression(text)
    x, y = _symbols()
    names = {"x": x, "y": y, "pi": sympy.pi, "e": sympy.E}

    def build(node):
        # depth is bounded by MAX_DEPTH, so this recursion is too
        if isinstance(node, ast.Expression):
            return build(node.body)
        if isinstance(node, ast.Constant):
            value = node.value
            return sympy.Integer(value) if isinstance(value, int) else sympy.Float(value)
        if isinstance(node, ast.Name):
            return names[node.id]
        if isinstance(node, ast.UnaryOp):
            operand = build(node.operand)
            return -operand if isinstance(node.op, ast.USub) else operand
        if isinstance(node, ast.Call):
            return getattr(sympy, node.func.id)(build(node.args[0]))
        left, right = build(node.left), build(node.right)
        if isinstance(node.op, ast.Pow):
            return _power(left, right)
        if isinstance(node.op, ast.Div) and right.is_zero:
            segment = ast.get_source_segment(text.strip(), node)
            raise ValueError(f"the expression divides by zero ({segment!r})")
        return getattr(left, _OPERATORS[type(node.op)])(right)

    return _bounded_powers(_finite(build(tree), text), text)


def _bounded_powers(expression, text):
    """``expression``, unless it raises x or y to a constant power above :data:`MAX_EXPONENT`.

    Checked on sympy's expression, where ``(x**10)**20`` has become ``x**200``.
    """
    import sympy

    for power in expression.atoms(sympy.Pow):
        if (power.exp.is_Number and not power.base.is_number
                and abs(float(power.exp)) > MAX_EXPONENT):
            raise ValueError(f"{text!r} has the power {power}, whose exponent is above "
                             f"{MAX_EXPONENT} in magnitude: such a power is a step or a spike "
                             "that no node set resolves; use an exponent of at most "
                             f"{MAX_EXPONENT}")
    return expression


def _finite(expression, text, what="the expression"):
    """``expression``, unless sympy found it infinite or undefined (``log(0)``, ``0/0``)."""
    import sympy

    if expression.has(sympy.zoo, sympy.nan, sympy.oo, -sympy.oo):
        raise ValueError(f"{what} of {text!r} is infinite or undefined ({expression}); choose a "
                         "formula that is finite on the whole domain")
    return expression


def _field(expression, symbols):
    """A vectorised numpy function ``f(x, y)`` of a sympy expression, one value per point."""
    import sympy

    function = sympy.lambdify(symbols, expression, modules="numpy")

    def evaluate(x, y):
        x, y = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        # non-finite values are not hidden: every solver checks the data it is given
        with np.errstate(all="ignore"):
            values = np.asarray(function(x, y), dtype=float)
        return np.broadcast_to(values, x.shape).copy()

    return evaluate


def _sample_points(domain, samples=SAMPLES):
    """Points of the domain and of its boundary at which a formula must be finite.

    Returns
    -------
    points : ndarray, shape (K, 2)
        The points of a grid of ``samples`` a side of the bounding box that lie
        in the domain, then boundary nodes at ``1 / samples`` of its size.
    spacing : float
        The spacing of the grid of interior points.
    """
    points, _ = _sample_set(domain, samples)
    x0, y0, x1, y1 = domain.bounding_box
    return points, max(x1 - x0, y1 - y0) / (samples - 1)


def _sample_set(domain, samples, shift=(0.0, 0.0)):
    """The sample points of :func:`_sample_points` and quadrature weights summing to 1.

    A grid point weighs its cell's area; a boundary node the strip of half a grid
    spacing along its share of the boundary (the cells the grid loses at the
    boundary, to first order): enough to compare norms between two levels, and O(K).
    ``shift`` moves the grid by these fractions of its spacing in x and y (its
    points outside the domain are dropped).
    """
    x0, y0, x1, y1 = domain.bounding_box
    dx, dy = (x1 - x0) / (samples - 1), (y1 - y0) / (samples - 1)
    gx, gy = np.meshgrid(np.linspace(x0, x1, samples) + shift[0] * dx,
                         np.linspace(y0, y1, samples) + shift[1] * dy)
    grid = np.column_stack([gx.ravel(), gy.ravel()])
    grid = grid[domain.contains(grid)]
    spacing = min(max(x1 - x0, y1 - y0) / samples, domain.inradius)
    boundary = domain.boundary_nodes(spacing).points
    cell = (x1 - x0) / (samples - 1) * (y1 - y0) / (samples - 1)
    strip = spacing * 0.5 * max(x1 - x0, y1 - y0) / (samples - 1)    # nodes ~spacing apart
    weights = np.concatenate([np.full(len(grid), cell), np.full(len(boundary), strip)])
    return np.vstack([grid, boundary]), weights / weights.sum()


def _rms(values, weights):
    """The root mean square of ``values`` with quadrature ``weights``, scaled by the largest
    magnitude so that neither squares nor sums overflow."""
    largest = float(np.max(np.abs(values)))
    return 0.0 if largest == 0.0 else largest * float(np.sqrt(weights @ (values / largest) ** 2))


def _resolution_scale(domain):
    """The spacing of the finer sample set of :func:`_check_resolved`: about 1/500 of the
    domain's size, the smallest scale on which a formula may vary."""
    x0, y0, x1, y1 = domain.bounding_box
    return max(x1 - x0, y1 - y0) / (2 * RESOLUTION_COARSE - 2)


def _check_resolved(text, fields, domain):
    """Raise unless the root mean squares of the solution and the source over the domain
    agree between the sample set of :data:`RESOLUTION_COARSE` points a side and each of two of
    ``2 RESOLUTION_COARSE - 1``: one that holds the coarser set, one shifted by
    :data:`FINE_SHIFT` of its spacing.

    A formula with a near-zero factor along a curve or at a point (a pole just
    outside the domain, ``1/(x + 1 + 1e-9)`` on the unit disc) passes the guards
    (nothing vanishes) but varies on a scale below any sample spacing: its norms
    then depend on where the samples fall, and the measured errors of a solver
    on it mean nothing. The shifted set sees a spike that sits at the same place
    relative to both nested sets (midway between two of their lines); the nested
    one sees a spike on a line of round coordinates (x = 0.3), where node sets
    put nodes too.

    What sampling cannot see: a spike with no guard (nothing that vanishes nearly)
    narrower than the samples' spacing and away from every sample, such as
    ``x**2 + exp(-1e9*(x - 0.05)**2)`` (width 3e-5) on [0, 1] x [0, 2]. It is
    accepted. Node sets that have no node within its width give the errors of
    ``x**2`` alone, since neither the solvers nor the measurement sample the
    spike; a node set with a node on it (a 21 x 41 grid, with x = 0.05) gives
    errors of 4.2e8 % (SSPH) and 41 % (FEM P1) there (measured).
    """
    coarse_samples, fine_samples = RESOLUTION_COARSE, 2 * RESOLUTION_COARSE - 1
    scale = _resolution_scale(domain)
    sets = [_sample_set(domain, coarse_samples), _sample_set(domain, fine_samples),
            _sample_set(domain, fine_samples, shift=FINE_SHIFT)]
    labels = ["", f", shifted by ({FINE_SHIFT[0]:.3f}, {FINE_SHIFT[1]:.3f}) of its spacing"]
    rms = {name: [_rms(fields[name](*p.T), w) for p, w in sets]
           for name in ("solution", "Laplacian (the source)")}
    for name, (coarse, *finer) in rms.items():
        for fine, label in zip(finer, labels):
            change = abs(fine - coarse) / max(fine, coarse, np.finfo(float).tiny)
            # a source at round-off (a harmonic T whose Laplacian sympy did not cancel) is 0
            negligible = max(fine, coarse) <= FLAT_TOLERANCE * rms["solution"][1] / scale ** 2
            if change > RESOLUTION_TOLERANCE and not negligible:
                raise ValueError(
                    f"{text!r} is not resolvable on the domain: the root mean square of its "
                    f"{name} is {coarse:.3g} on a grid of {coarse_samples} points a side and "
                    f"{fine:.3g} on one of {fine_samples}{label} (a change of {change:.0%}, at "
                    f"most {RESOLUTION_TOLERANCE:.0%} allowed): it varies on a scale below "
                    f"about {scale:.3g}, as near a pole or a near-zero factor just outside the "
                    "domain or along a curve in it, so its measured errors would be wrong "
                    "without a warning; choose a formula that is smooth on the scale of the "
                    "domain")
    _check_length_scales(text, fields, *sets[1], scale)


def _check_length_scales(text, fields, points, weights, scale):
    """Raise if the solution or its gradient varies on a length below half of ``scale``.

    An oscillation (``sin(1e4*x)``) has the same root mean square on any sample set,
    so :func:`_check_resolved`'s comparison cannot see it; its lengths can:
    ``rms(T - mean T) / rms(|grad T|)`` and ``rms(|grad T|) / rms(p)`` are 1/k for
    a wave of number k, and below half the sample spacing the samples alias the wave
    (fewer than pi of them a wavelength). Measured on [0, 1] x [0, 2] (``scale``
    0.0039): at least 0.0058 for the accepted formulas of the tests (atan(100(x-0.5)),
    a Gaussian of width 0.01, log(x+0.01), x**100), 0.0033 for sin(300 x) (accepted);
    7.3e-4 for 1/(sin(23x)**2+1e-3), 2.4e-4 for sin(3000x) sin(3000y), 1e-4 for
    sin(1e4 x) and x**2 + 1e-3 sin(1e4 x) (refused).
    """
    values = {name: fields[name](*points.T) for name in fields}
    solution = values["solution"] - weights @ values["solution"]
    slope = np.hypot(values["x-derivative"], values["y-derivative"])
    ratios = {"the solution": (_rms(solution, weights), _rms(slope, weights)),
              "its gradient": (_rms(slope, weights), _rms(values["Laplacian (the source)"],
                                                           weights))}
    for name, (size, change) in ratios.items():
        if change > 0.0 and size < 0.5 * scale * change:
            raise ValueError(
                f"{text!r} is not resolvable on the domain: {name} varies on a length of "
                f"about {size / change:.3g} (its root mean square over that of its "
                f"derivative), below {0.5 * scale:.3g}, about 1/1000 of the domain, as an "
                "oscillation "
                "or a layer too fine for any node set here, so its measured errors would be "
                "wrong without a warning; choose a formula that is smooth on the scale of the "
                "domain")


def _guards(expressions):
    """The subexpressions that must not vanish on the domain for the fields to be smooth there.

    The base of a negative or fractional power (a pole or branch point where it
    is 0), the argument of a log, Abs or sign (a singularity or a kink), the
    cosine under a tan (its poles). Samples alone miss a pole between them
    (``tan(10*x)``); the zeros of these few smooth functions are found instead.

    Examples
    --------
    >>> _guards([to_sympy("tan(10*x) + 1/(x**2 + y**2) + x**3")])
    [x**2 + y**2, cos(10*x)]
    """
    import sympy

    guards = set()
    for expression in expressions:
        guards.update(p.base for p in expression.atoms(sympy.Pow)
                      if not p.base.is_number and not (p.exp.is_Integer and p.exp >= 0))
        guards.update(sympy.cos(t.args[0]) for t in expression.atoms(sympy.tan))
        guards.update(f.args[0] for f in expression.atoms(sympy.log, sympy.Abs, sympy.sign))
    return sorted(guards, key=sympy.default_sort_key)


def _guard_minima(guard, values, points, domain, spacing):
    """The refined local minima of ``|guard|`` (a function, ``values`` at ``points``).

    Each of the :data:`ZOOM_STARTS` smallest local minima among the samples is
    refined in :data:`ZOOM_LEVELS` shrinking windows inside the domain, which
    finds a double zero such as that of ``x**2 + y**2`` at a point between the
    samples, also where the guard is small elsewhere too (a product of a pole's
    factor and a small one).

    Returns
    -------
    list of (ndarray of shape (2,), float)
        Each minimum's point and ``|guard|`` there (0 where the guard itself is
        not finite), best start first.
    """
    magnitude = np.abs(values)
    threshold = ZERO_TOLERANCE * magnitude.max()
    return [_zoom(guard, points[start], magnitude[start], threshold, domain, spacing)
            for start in _local_minima(magnitude, points, spacing)]


def _vanishing_point(guard, values, minima, domain):
    """A point of the domain at which ``guard`` (``values`` at the samples) is 0, or None.

    A change of sign between samples (the domain is connected) finds a simple
    zero; otherwise a refined minimum (:func:`_guard_minima`) at most
    :data:`ZERO_TOLERANCE` of the largest sample, or a zero on the boundary.
    """
    magnitude = np.abs(values)
    threshold = ZERO_TOLERANCE * magnitude.max()
    if (values > 0).any() and (values < 0).any():
        return minima[0][0]
    for where, smallest in minima:
        if smallest <= threshold:
            return where
    return _boundary_zero(guard, domain, threshold)


def _steep_minimum(guard, minima, domain, scale):
    """A refined minimum of ``guard`` near which it grows by over :data:`GUARD_STEEPNESS`, or None.

    ``|guard|`` is compared between the minimum and :data:`STEEPNESS_DIRECTIONS`
    points of the closed domain at distance ``scale`` (the resolution scale of
    :func:`_check_resolved`) from it. A guard that grows that fast from a
    minimum that is not 0 is a pole or branch point just off the domain's plane
    or between samples (``1/((x - x0)**2 + 1e-9)``): a spike whose width is
    below the scale that any sample set, and any node set of a study, resolves.

    Returns
    -------
    (ndarray of shape (2,), float) or None
        The minimum's point and the factor of growth.
    """
    angles = np.linspace(0.0, 2.0 * np.pi, STEEPNESS_DIRECTIONS, endpoint=False)
    ring = scale * np.column_stack([np.cos(angles), np.sin(angles)])
    for where, smallest in minima:
        around = where + ring
        around = around[domain.covers(around)]
        if smallest == 0.0 or len(around) == 0:
            continue
        factor = float(np.max(np.abs(guard(*around.T)))) / smallest
        if factor > GUARD_STEEPNESS:
            return where, factor
    return None


def _boundary_zero(guard, domain, threshold):
    """A point of the boundary where ``guard`` falls to ``threshold``, or None.

    The zoom windows keep to the open domain, so they cannot reach a zero on a
    curved boundary (``sqrt(x + 1)`` on the unit disc, at (-1, 0)). Each loop is
    searched as a curve instead: :data:`BOUNDARY_SAMPLES` points along it, then
    a bounded 1-D minimisation around the smallest.
    """
    from scipy.optimize import minimize_scalar

    from ..geometry.domains import CircleLoop

    for loop in domain.loops:
        if isinstance(loop, CircleLoop):
            (cx, cy), r = loop.center, loop.radius
            curve = [lambda t, cx=cx, cy=cy, r=r: (cx + r * np.cos(2 * np.pi * t),
                                                   cy + r * np.sin(2 * np.pi * t))]
        else:
            v = np.asarray(loop.vertices, float)
            curve = [lambda t, a=a, b=b: (a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]))
                     for a, b in zip(v, np.roll(v, -1, axis=0))]
        for piece in curve:
            t = np.linspace(0.0, 1.0, BOUNDARY_SAMPLES)
            values = np.abs(guard(*piece(t)))
            k = int(np.argmin(values))
            step = 1.0 / (BOUNDARY_SAMPLES - 1)
            best = minimize_scalar(lambda u: float(np.abs(guard(*piece(np.array([u]))))[0]),
                                   bounds=(max(t[k] - step, 0.0), min(t[k] + step, 1.0)),
                                   method="bounded", options={"xatol": 1e-15})
            if min(values[k], best.fun) <= threshold:
                u = t[k] if values[k] <= best.fun else best.x
                return np.array(piece(np.array([u]))).ravel()
    return None


def _local_minima(magnitude, points, spacing):
    """Up to :data:`ZOOM_STARTS` samples, smallest first, at least 2 spacings apart."""
    chosen = []
    for i in np.argsort(magnitude):
        if all(np.hypot(*(points[i] - points[j])) >= 2 * spacing for j in chosen):
            chosen.append(i)
            if len(chosen) == ZOOM_STARTS:
                break
    return chosen


def _zoom(guard, centre, smallest, threshold, domain, spacing):
    """The refinement of one start (see :func:`_guard_minima`): ``(point, |guard| there)``."""
    offsets, width = np.linspace(-1.0, 1.0, ZOOM_POINTS), spacing
    for _ in range(ZOOM_LEVELS):
        if smallest <= threshold:
            break
        wx, wy = np.meshgrid(centre[0] + width * offsets, centre[1] + width * offsets)
        window = np.column_stack([wx.ravel(), wy.ravel()])
        window = window[domain.contains(window)]
        near = np.abs(guard(*window.T))
        if not np.isfinite(near).all():    # the guard itself is singular there
            return window[np.argmin(np.isfinite(near))], 0.0
        if near.size and near.min() < smallest:
            centre, smallest = window[np.argmin(near)], float(near.min())
        width /= 4.0
    return centre, float(smallest)


def _check_on_domain(text, fields, guards, domain):
    """Raise unless every field is finite on the domain, no guard vanishes and T is not constant."""
    points, spacing = _sample_points(domain)
    for name, function in fields.items():
        values = function(*points.T)
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            x, y = points[bad[0]]
            raise ValueError(f"the {name} of {text!r} is not finite at ({x:.6g}, {y:.6g}) in the "
                             f"domain ({bad.size} of {len(points)} sample points): choose a "
                             "formula that is smooth on the whole domain, boundary included")
    for guard in guards:
        function = _field(guard, _symbols())
        values = function(*points.T)
        minima = _guard_minima(function, values, points, domain, spacing)
        where = _vanishing_point(function, values, minima, domain)
        if where is not None:
            raise ValueError(f"{text!r} is singular or not smooth in the domain: {guard} "
                             f"vanishes near ({where[0]:.6g}, {where[1]:.6g}), a pole, branch "
                             "point or kink of the formula or of its derivatives (between the "
                             "points a solver samples, so its numbers would be wrong without a "
                             "warning); choose a formula that is smooth on the whole domain, "
                             "boundary included, or a domain away from that point")
        steep = _steep_minimum(function, minima, domain, _resolution_scale(domain))
        if steep is not None:
            (x, y), factor = steep
            raise ValueError(f"{text!r} is near-singular in the domain: {guard} has a minimum "
                             f"near ({x:.6g}, {y:.6g}) and grows by a factor of {factor:.3g} "
                             f"within {_resolution_scale(domain):.3g} of it (at most "
                             f"{GUARD_STEEPNESS:g} allowed), so the formula has a spike or "
                             "layer narrower than any node set of a study resolves, and its "
                             "measured errors would be wrong without a warning; choose a "
                             "formula that is smooth on the scale of the domain")
    values = fields["solution"](*points.T)
    largest = float(np.max(np.abs(values)))
    if not np.ptp(values) > FLAT_TOLERANCE * largest:
        # a varying T changes by about its gradient times the domain's size; the round-off
        # of a constant (sin(x)**2 + cos(x)**2) has no gradient
        x0, y0, x1, y1 = domain.bounding_box
        slope = np.hypot(fields["x-derivative"](*points.T), fields["y-derivative"](*points.T))
        if not float(np.max(slope)) * max(x1 - x0, y1 - y0) > 0.5 * np.ptp(values):
            raise ValueError(f"{text!r} is constant on the domain (it does not depend on x and "
                             "y there): a manufactured solution must vary")
        raise ValueError(f"{text!r} varies on the domain by {np.ptp(values):.3g}, only "
                         f"{np.ptp(values) / largest:.1e} of its magnitude ({largest:.3g}), "
                         f"at most {FLAT_TOLERANCE:g} of it: that variation is at the "
                         "round-off of its values, so no solver's error relative to it can "
                         "be measured; translate the domain toward the origin or subtract "
                         "the constant part from the formula")
    _check_resolved(text, fields, domain)


def _boundary_kinds(boundary, tags):
    """``{tag: (kind, alpha)}`` for every tag: the given ones, Dirichlet for the rest."""
    if boundary is None:
        boundary = {}
    if not isinstance(boundary, dict):
        raise TypeError("boundary must be a dict {tag: 'dirichlet' | 'neumann' | ('robin', "
                        f"alpha)}}, got {type(boundary).__name__}")
    extra = sorted(str(t) for t in boundary if t not in tags)
    if extra:
        raise ValueError(f"boundary names tag(s) {extra} that the domain does not have; its "
                         f"tags are {list(tags)}")
    kinds = {}
    for tag in tags:
        spec = boundary.get(tag, "dirichlet")
        if isinstance(spec, str) and spec in ("dirichlet", "neumann"):
            kinds[tag] = (spec, 0.0)
        elif (isinstance(spec, tuple) and len(spec) == 2 and spec[0] == "robin"
              and isinstance(spec[1], numbers.Real) and not isinstance(spec[1], bool)):
            kinds[tag] = ("robin", float(spec[1]))   # its sign is checked by Robin
        else:
            raise ValueError(f"the condition of tag {tag!r} must be 'dirichlet', 'neumann' or "
                             f"('robin', alpha) with a number alpha >= 0, got {spec!r}")
    return kinds


def manufactured(expression, domain=None, boundary=None, a=1.0, b=2.0):
    """The problem whose exact solution is ``expression``, with derived source and boundary data.

    Parameters
    ----------
    expression : str
        T(x, y) as a formula (see :func:`check_expression` for what it may use).
    domain : sspheat.domains.Domain, optional
        By default the rectangle [0, a] x [0, b], the domain of the grid
        problems (so that the rectangle solvers and grid studies can run it).
    boundary : dict, optional
        ``{tag: kind}`` with kind ``"dirichlet"``, ``"neumann"`` or
        ``("robin", alpha)``; tags not named are Dirichlet (all of them by
        default). The problem's :attr:`~sspheat.problems.Problem.boundary`
        holds the filled-in conditions: ``Dirichlet(T)``, ``Neumann(dT/dn)``,
        ``Robin(alpha, dT/dn + alpha T)``.
    a, b : float
        The rectangle's sides, when no domain is given.

    Returns
    -------
    sspheat.problems.Problem
        Named ``"mms:" + expression``, with ``exact``, ``gradient``,
        ``source`` and ``boundary``.

    Raises
    ------
    ValueError
        An expression that is not allowed, raises x or y to a power above
        :data:`MAX_EXPONENT`, is not finite somewhere on the domain (checked
        on a grid of :data:`SAMPLES` points a side and on boundary nodes), has
        a pole, branch point or kink between those points (a denominator, the
        argument of a log, sqrt or Abs, or the cosine under a tan that
        vanishes in the domain: see :func:`_guards`), varies on a scale the samples do not
        resolve (a near-zero factor: see :func:`_check_resolved`), or is constant there
        (or varies only at the round-off of its values); a tag the domain lacks; a
        condition that is none of the three kinds; no condition that fixes
        the temperature level (all Neumann).
    """
    import sympy

    from ..geometry import domains as domain_module
    from ..geometry._boundary_pieces import BoundaryPieces
    from ..equations.conditions import Dirichlet, Neumann, Robin
    from .problems import Problem

    T = to_sympy(expression)
    a, b = positive_number(a, "a"), positive_number(b, "b")
    if domain is None:
        domain = domain_module.rectangle(a, b)
    elif not isinstance(domain, domain_module.Domain):
        raise TypeError(f"domain must be a sspheat.domains.Domain, got {type(domain).__name__}")
    kinds = _boundary_kinds(boundary, domain.tags)
    X, Y = _symbols()
    derived = {"solution": T, "x-derivative": sympy.diff(T, X), "y-derivative": sympy.diff(T, Y)}
    # the second derivative of Abs(u) is a DiracDelta(u): 0 wherever u != 0, which the guards
    # of Abs check
    derived["Laplacian (the source)"] = (sympy.diff(derived["x-derivative"], X)
                                         + sympy.diff(derived["y-derivative"], Y)
                                         ).replace(sympy.DiracDelta, lambda *args: sympy.S.Zero)
    fields = {name: _field(_finite(f, expression, f"the {name}"), (X, Y))
              for name, f in derived.items()}
    _check_on_domain(expression, fields, _guards(derived.values()), domain)
    exact, gx, gy = fields["solution"], fields["x-derivative"], fields["y-derivative"]
    pieces = BoundaryPieces(domain)

    def flux_data(tag, alpha):
        """``dT/dn + alpha T`` with the normal of the tag's own boundary pieces."""
        def data(x, y):
            x, y = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
            n = pieces.outward_normals(np.column_stack([x.ravel(), y.ravel()]), tag)
            dTdn = (n[:, 0] * gx(x, y).ravel() + n[:, 1] * gy(x, y).ravel()).reshape(x.shape)
            return dTdn + alpha * exact(x, y) if alpha else dTdn
        return data

    conditions = {}
    for tag, (kind, alpha) in kinds.items():
        if kind == "dirichlet":
            conditions[tag] = Dirichlet(exact)
        elif kind == "neumann":
            conditions[tag] = Neumann(flux_data(tag, 0.0))
        else:
            conditions[tag] = Robin(alpha, flux_data(tag, alpha))
    return Problem(f"mms:{expression.strip()}", fields["Laplacian (the source)"], exact, None,
                   lambda x, y: (gx(x, y), gy(x, y)), a, b, smooth=True, domain=domain,
                   boundary=conditions)
