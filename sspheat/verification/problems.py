"""Problems for the Poisson equation Txx + Tyy = p, on [0, a] x [0, b] or another domain.

The paper's three examples, read as in ``docs/paper.md``, and
problems it never tried: smooth ones that are not separable (so that finite
elements on tensor grids are not nodally exact) and ones with a non-smooth
source, to test the paper's claim 5. Each is a :class:`Problem`; users build
their own the same way.

Inputs: every solver, norm and export calls a problem's callables with 1-D
float arrays of the coordinates, which it has checked. The callables of the
built-in problems are plain numpy formulas and do not check their arguments
again (issue 13 keeps them fast): called directly with complex numbers they
return complex values, and with strings numpy raises its own TypeError. Pass
real float arrays (``np.asarray(x, dtype=float)``).

Examples
--------
>>> import numpy as np
>>> from sspheat import problems
>>> p = problems.example3()
>>> x, y = np.array([0.5]), np.array([1.0])
>>> bool(np.allclose(p.source(x, y), p.exact(x, y)))   # T = p = e^x + e^y
True
>>> mine = problems.Problem(name="mine", source=lambda x, y: 4.0 + 0 * x,
...                         exact=lambda x, y: x**2 + y**2, a=1.0, b=1.0)
>>> float(mine.dirichlet(np.array([1.0]), np.array([0.0]))[0])   # defaults to exact
1.0
"""

import numbers
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Callable, Optional

import numpy as np

from .._validation import integer_at_least, positive_number, real_array
from ..equations.conditions import Convection, Dirichlet, Insulated, conditions_for
from .manufactured import manufactured


@dataclass(frozen=True)
class Problem:
    """A problem ``Txx + Tyy = source`` on a domain (by default the rectangle [0, a] x [0, b]),
    with boundary conditions (by default Dirichlet).

    Parameters
    ----------
    name : str
    source : callable
        ``source(x, y)`` -> p, vectorised over arrays.
    exact : callable, optional
        The exact solution, if known (needed for error norms).
    dirichlet : callable, optional
        Boundary temperature ``T_bar(x, y)``; the exact solution by default.
    gradient : callable, optional
        ``gradient(x, y)`` -> (dT/dx, dT/dy) of the exact solution, for
        H1-seminorm errors; None where unknown or where T is not in H1.
    a, b : float
        Width and height of the rectangle, when no ``domain`` is given.
    smooth : bool
        Whether source and solution are smooth (C-infinity) in the closed domain.
    domain : sspheat.domains.Domain, optional
        Where the problem is posed; ``domains.rectangle(a, b)`` by default.
        Problems on other domains are solved on node sets of that domain
        (``sspheat.scattered_nodes``), not on grids.
    boundary : mapping or callable, optional
        The boundary conditions, ``{tag: condition}`` with one
        :mod:`sspheat.conditions` condition for every tag of ``domain`` (or a
        callable: Dirichlet with it everywhere). By default
        ``Dirichlet(dirichlet)`` on every tag. Checked by
        :func:`sspheat.conditions.conditions_for` and stored read-only, one
        entry per tag. ``dirichlet`` stays what it is (the exact solution by
        default), so solvers that take only Dirichlet data still can.
        With a ``boundary``, ``dirichlet`` and ``exact`` may both be omitted
        (``dirichlet`` is then None).
    """

    name: str
    source: Callable
    exact: Optional[Callable] = None
    dirichlet: Optional[Callable] = None
    gradient: Optional[Callable] = None
    a: float = 1.0
    b: float = 1.0
    smooth: bool = True
    domain: object = None
    boundary: object = field(default=None, hash=False)

    def __post_init__(self):
        # domains import node generation, which imports problems' peers
        from ..geometry import domains

        positive_number(self.a, "a")
        positive_number(self.b, "b")
        if self.domain is None:
            object.__setattr__(self, "domain", domains.rectangle(self.a, self.b))
        elif not isinstance(self.domain, domains.Domain):
            raise TypeError(f"domain must be a sspheat.domains.Domain, got "
                            f"{type(self.domain).__name__}")
        for name in ("source", "exact", "dirichlet", "gradient"):
            value = getattr(self, name)
            if value is not None and not callable(value):
                raise TypeError(f"{name} must be a callable f(x, y), got {type(value).__name__}")
        if self.dirichlet is None and self.exact is not None:
            object.__setattr__(self, "dirichlet", self.exact)
        if self.boundary is None:
            if self.dirichlet is None:
                raise ValueError(f"problem {self.name!r} needs dirichlet data, or an exact "
                                 "solution to take it from, or boundary conditions")
            everywhere = Dirichlet(self.dirichlet)   # one condition: evaluated once on all tags
            chosen = {tag: everywhere for tag in self.domain.tags}
        else:
            chosen = conditions_for(self.boundary, self.domain.tags)
        object.__setattr__(self, "boundary", MappingProxyType(chosen))


EXAMPLE1_TOL_RANGE = (1e-15, 1e-1)
"""Accepted tail tolerances of Example 1's series (relative to T0): below 1e-15 round-off
dominates, above 0.1 the "exact" solution would not be one."""
MAX_SERIES_TERMS = 1_000_000
"""Most terms Example 1's remainder series may need at a point (it needs a handful for b = 2a;
the count grows like a / b)."""


def example1(a=1.0, b=2.0, T0=100.0, tol=1e-10):
    """Example 1: Laplace's equation, T = 0 on three edges and T0 on y = b.

    The exact solution, Eq. (17), is the Fourier series ::

        T / T0 = sum over odd n of 4/(n pi) sin(n pi x/a) sinh(n pi y/a) / sinh(n pi b/a)

    evaluated as in :func:`example1_series`, to within ``tol * T0``. On the
    boundary the exact value is the prescribed one, not the (Gibbs-oscillating)
    series; the corners (0, b) and (a, b) take the side edges' value 0. The
    exact solution is not in H1 (the boundary data jump at the two top
    corners), so the problem has no ``gradient``.
    """
    a = positive_number(a, "a")
    b = positive_number(b, "b")
    T0 = _finite_number(T0, "T0")
    tol = _series_tolerance(tol)
    edge = 1e-12 * max(a, b)

    def coordinates(x, y):
        return _on_rectangle(x, y, a, b, "Example 1")

    def dirichlet(x, y):
        x, y = coordinates(x, y)
        hot = (np.abs(y - b) <= edge) & (x > edge) & (x < a - edge)
        return np.where(hot, T0, 0.0)

    def exact(x, y):
        x, y = coordinates(x, y)
        on_boundary = (x <= edge) | (x >= a - edge) | (y <= edge) | (y >= b - edge)
        inner = ~on_boundary
        T = dirichlet(x, y).astype(float)
        T[inner] = T0 * example1_series(x[inner], y[inner], a, b, tol)
        return T

    return Problem("example1", _zero, exact, dirichlet, None, a, b, smooth=False)


def _on_rectangle(x, y, a, b, what):
    """``x, y`` as broadcast float arrays, raising unless every point is in [0, a] x [0, b]
    (to 1e-12 of its size)."""
    edge = 1e-12 * max(a, b)
    x, y = np.broadcast_arrays(real_array(x, "x"), real_array(y, "y"))
    outside = ~((x >= -edge) & (x <= a + edge) & (y >= -edge) & (y <= b + edge))
    if outside.any():
        i = np.flatnonzero(outside.ravel())[0]
        raise ValueError(f"{what} is posed on [0, {a:g}] x [0, {b:g}]; point "
                         f"({x.ravel()[i]:.6g}, {y.ravel()[i]:.6g}) lies outside it "
                         f"({int(outside.sum())} point(s) in all)")
    return x, y


def _finite_number(value, name):
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not np.isfinite(value):
        raise ValueError(f"{name} must be a finite real number, got {value!r}")
    return float(value)


def _series_tolerance(tol):
    low, high = EXAMPLE1_TOL_RANGE
    if isinstance(tol, bool) or not isinstance(tol, numbers.Real) or not low <= tol <= high:
        raise ValueError(f"tol must be a number in [{low:g}, {high:g}] (the series' tail bound "
                         f"relative to T0), got {tol!r}")
    return float(tol)


def example1_series(x, y, a, b, tol=1e-10, block=64):
    """T / T0 of Example 1 at points with 0 <= y <= b, to within ``tol``.

    On y = b it gives the series' limit (1 for 0 < x < a); the exact solution
    there is the prescribed value, which :func:`example1` uses on the boundary.

    The slowly converging part of the series has a closed form: with
    ``theta = pi x / a`` and ``q = exp(-pi (b - y) / a)``, the odd-n sum of
    ``4/(n pi) q^n sin(n theta)`` is ``(2/pi) atan2(2 q sin(theta), 1 - q^2)``.
    What remains is ::

        - sum over odd n of 4/(n pi) sin(n theta) r^n (1 - s^n) / (1 - u^n),

    with ``r = exp(-pi (b + y) / a)``, ``s = exp(-2 pi (b - y) / a)`` and
    ``u = exp(-2 pi b / a)``. Its terms are bounded by ``4 r^n / (n pi (1 - u))``,
    so the tail from the odd index N on is at most
    ``4 r^N / (N pi (1 - r^2) (1 - u))``; each point sums terms until that bound
    is below ``tol``. Since ``r <= exp(-pi b / a)``, a few terms do on b = 2a,
    near the hot edge as anywhere, and no term overflows.

    Examples
    --------
    >>> import numpy as np
    >>> v = example1_series(np.array([0.5]), np.array([2 - 1e-7]), 1.0, 2.0)
    >>> bool(abs(v[0] - 1) < 1e-6)   # the hot edge's value 1 (times T0) in the limit
    True
    """
    x, y = real_array(x, "x"), real_array(y, "y")
    a, b = positive_number(a, "a"), positive_number(b, "b")
    tol = _series_tolerance(tol)
    block = integer_at_least(block, 1, "block")
    if y.size == 0:
        return np.zeros_like(y)
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))) or np.any((y > b) | (y < 0)):
        raise ValueError("example1_series is for finite points with 0 <= y <= b")
    theta = np.pi * x / a
    q = np.exp(-np.pi * (b - y) / a)
    total = (2.0 / np.pi) * np.arctan2(2.0 * q * np.sin(theta), -np.expm1(-2.0 * np.pi * (b - y) / a))
    r = np.exp(-np.pi * (b + y) / a)
    u = np.exp(-2.0 * np.pi * b / a)
    # smallest N with r^N <= tol pi (1 - r^2) (1 - u) / 4 (the 1/N of the bound only helps)
    needed = np.log(tol * np.pi * (1.0 - r**2) * (1.0 - u) / 4.0) / np.log(r)
    n_terms = 2 * np.floor(np.maximum(needed, 1.0) / 2) + 1
    if n_terms.max() > MAX_SERIES_TERMS:
        raise ValueError(f"Example 1's series needs {n_terms.max():.3g} terms at some point, more "
                         f"than {MAX_SERIES_TERMS:,}: the domain is too wide (a/b = {a / b:.3g}) "
                         "for this evaluation; use a larger tol")
    width = min(block, int(n_terms.max() + 1) // 2)   # odd terms summed at once
    for start in range(1, int(n_terms.max()) + 1, 2 * width):
        active = np.flatnonzero(n_terms >= start)
        n = np.arange(start, start + 2 * width, 2)[None, :]
        ta, ya = theta[active, None], y[active, None]
        decay = np.exp(-n * np.pi * (b + ya) / a) * -np.expm1(-2 * n * np.pi * (b - ya) / a) \
            / -np.expm1(-2 * n * np.pi * b / a)
        terms = 4.0 / (n * np.pi) * np.sin(n * ta) * decay
        terms[n > n_terms[active, None]] = 0.0
        total[active] -= terms.sum(axis=1)
    return total


def example2(a=1.0, b=2.0):
    """Example 2: p = x^3 + y^3, T = (x^5 + y^5) / 20 (separable)."""
    return Problem("example2", lambda x, y: x**3 + y**3, lambda x, y: (x**5 + y**5) / 20.0,
                   None, lambda x, y: (x**4 / 4.0, y**4 / 4.0), a, b)


def example3(a=1.0, b=2.0):
    """Example 3: p = e^x + e^y, T = e^x + e^y (separable)."""
    return Problem("example3", lambda x, y: np.exp(x) + np.exp(y),
                   lambda x, y: np.exp(x) + np.exp(y), None, lambda x, y: (np.exp(x), np.exp(y)),
                   a, b)


def exp_xy(a=1.0, b=2.0):
    """A smooth, non-separable problem: T = e^(xy), p = (x^2 + y^2) e^(xy)."""
    return Problem("exp_xy", lambda x, y: (x**2 + y**2) * np.exp(x * y),
                   lambda x, y: np.exp(x * y), None,
                   lambda x, y: (y * np.exp(x * y), x * np.exp(x * y)), a, b)


def sin_sinh(a=1.0, b=2.0):
    """A smooth, non-separable harmonic problem: T = sin(pi x/a) sinh(pi y/a) / sinh(pi b/a).

    The ratios of hyperbolic functions are evaluated in exponential form, so
    that they do not overflow on wide or tall domains.
    """
    a, b = positive_number(a, "a"), positive_number(b, "b")
    k = np.pi / a

    def ratio(y, sign):
        # (e^(ky) - sign e^(-ky)) / (e^(kb) - e^(-kb)), i.e. sinh(ky)/sinh(kb) or cosh(ky)/sinh(kb)
        return (np.exp(k * (y - b)) * (1 - sign * np.exp(-2 * k * y))) / -np.expm1(-2 * k * b)

    return Problem("sin_sinh", _zero, lambda x, y: np.sin(k * x) * ratio(y, 1), None,
                   lambda x, y: (k * np.cos(k * x) * ratio(y, 1), k * np.sin(k * x) * ratio(y, -1)),
                   a, b)


def disc_source(a=1.0, b=2.0, radius=0.3, kind="jump"):
    """A non-smooth source on a disc centred in the domain, with a closed-form solution.

    With ``r`` the distance to the centre (a/2, b/2) and ``rho = radius``:

    - ``kind="jump"``: p = 1 for r < rho, 0 outside (p jumps across the circle);
      T = r^2/4 inside, ``rho^2/4 + rho^2/2 ln(r/rho)`` outside.
    - ``kind="kink"``: p = max(rho - r, 0) (p is continuous with a kink);
      T = rho r^2/4 - r^3/9 inside, ``5 rho^3/36 + rho^3/6 ln(r/rho)`` outside.

    Both T are C1 across the circle and solve (r T')'/r = p exactly.
    """
    a, b = positive_number(a, "a"), positive_number(b, "b")
    rho = positive_number(radius, "radius")
    if rho >= min(a, b) / 2:
        raise ValueError(f"radius must be below min(a, b)/2 = {min(a, b) / 2:g} so the disc "
                         f"stays inside the domain, got {rho:g}")

    def r_of(x, y):
        return np.hypot(np.asarray(x, float) - a / 2, np.asarray(y, float) - b / 2)

    def gradient_from(dT_over_r):
        # grad T = T'(r) (x - xc, y - yc) / r
        def gradient(x, y):
            g = dT_over_r(r_of(x, y))
            return g * (np.asarray(x, float) - a / 2), g * (np.asarray(y, float) - b / 2)
        return gradient

    if kind == "jump":
        def source(x, y):
            return np.where(r_of(x, y) < rho, 1.0, 0.0)

        def exact(x, y):
            r = r_of(x, y)
            outside = rho**2 / 4 + rho**2 / 2 * np.log(np.maximum(r, rho) / rho)
            return np.where(r < rho, r**2 / 4, outside)

        gradient = gradient_from(lambda r: np.where(r < rho, 0.5, rho**2 / (2 * np.maximum(r, rho)**2)))
    elif kind == "kink":
        def source(x, y):
            return np.maximum(rho - r_of(x, y), 0.0)

        def exact(x, y):
            r = r_of(x, y)
            outside = 5 * rho**3 / 36 + rho**3 / 6 * np.log(np.maximum(r, rho) / rho)
            return np.where(r < rho, rho * r**2 / 4 - r**3 / 9, outside)

        gradient = gradient_from(lambda r: np.where(r < rho, rho / 2 - r / 3,
                                                    rho**3 / (6 * np.maximum(r, rho)**2)))
    else:
        raise ValueError(f"unknown kind {kind!r}; choose 'jump' or 'kink'")
    return Problem(f"disc_{kind}", source, exact, None, gradient, a, b, smooth=False)


def _power_sine(alpha):
    """r^alpha sin(alpha theta) with theta in [0, 2 pi) and its gradient: harmonic off r = 0."""
    def angle(x, y):
        return np.mod(np.arctan2(y, x), 2 * np.pi)

    def exact(x, y):
        x, y = np.asarray(x, float), np.asarray(y, float)
        return np.hypot(x, y) ** alpha * np.sin(alpha * angle(x, y))

    def gradient(x, y):
        # T = Im(z^alpha): (T_x, T_y) = (Im, Re) of alpha z^(alpha - 1), on the same branch
        x, y = np.asarray(x, float), np.asarray(y, float)
        r = np.maximum(np.hypot(x, y), np.finfo(float).tiny)
        d = alpha * r ** (alpha - 1) * np.exp(1j * (alpha - 1) * angle(x, y))
        return d.imag, d.real

    return exact, gradient


def l_shape_corner():
    """The L-shape with T = r^(2/3) sin(2 theta / 3), p = 0: the re-entrant corner singularity.

    T vanishes on the two edges that meet at the re-entrant corner (the origin);
    its gradient grows like r^(-1/3) there, so T is in H1 but not H2, and
    uniform nodes converge at about r^(4/3) in the L2 norm of FEM.
    """
    from ..geometry import domains

    exact, gradient = _power_sine(2.0 / 3.0)
    return Problem("l_shape_corner", _zero, exact, None, gradient, smooth=False,
                   domain=domains.l_shape())


def annulus_smooth(r_inner=0.5, r_outer=1.0):
    """A smooth, non-radial problem on an annulus: T = e^x cos y + x^2 y, p = 2y."""
    from ..geometry import domains

    return Problem("annulus_smooth", lambda x, y: 2.0 * y,
                   lambda x, y: np.exp(x) * np.cos(y) + x**2 * y, None,
                   lambda x, y: (np.exp(x) * np.cos(y) + 2 * x * y, -np.exp(x) * np.sin(y) + x**2),
                   domain=domains.annulus(r_inner, r_outer))


def disc_exp_xy(radius=1.0):
    """The smooth, non-separable T = e^(xy) of :func:`exp_xy`, on a disc centred at the origin."""
    from ..geometry import domains

    p = exp_xy()
    return Problem("disc_exp_xy", p.source, p.exact, None, p.gradient,
                   domain=domains.disc(radius))


def plate_hole_smooth():
    """A smooth, non-separable problem on the unit square with a hole of radius 0.25 at its
    centre: T = sin(2x) cosh(y) + x y, p = -3 sin(2x) cosh(y)."""
    from ..geometry import domains

    return Problem("plate_hole_smooth", lambda x, y: -3.0 * np.sin(2 * x) * np.cosh(y),
                   lambda x, y: np.sin(2 * x) * np.cosh(y) + x * y, None,
                   lambda x, y: (2 * np.cos(2 * x) * np.cosh(y) + y, np.sin(2 * x) * np.sinh(y) + x),
                   domain=domains.plate_with_hole(1.0, 1.0, 0.25))


def insulated_pipe(r_inner=0.5, r_outer=1.0, T_in=1.0, T_inf=0.0, h=2.0, conductivity=1.0):
    """Radial conduction through a pipe's insulation: inner wall at T_in, outer wall convecting.

    The annulus ``r_inner < r < r_outer`` (centred at the origin) has its
    inner wall (tag ``"inner"``) held at ``T_in`` and its outer wall
    (``"outer"``) losing heat to a fluid at ``T_inf`` through the film
    coefficient ``h``: ``-k dT/dr = h (T - T_inf)``, ``k = conductivity``. No
    heat is generated (p = 0). The exact solution is radial ::

        T = T_in + B ln(r / r_inner),   B = -h (T_in - T_inf) / (k / r_outer + h ln(r_outer / r_inner)),

    from the outer condition with dT/dr = B / r (Incropera, Sec. 3.3.1: the
    conduction resistance ln(r2/r1) / (2 pi k) in series with the convection
    one 1 / (2 pi r2 h)).

    Examples
    --------
    >>> import numpy as np
    >>> p = insulated_pipe()          # B = -2 / (1 + 2 ln 2), T(r_outer) = 1 / (1 + 2 ln 2)
    >>> float(np.round(p.exact(np.array([1.0]), np.array([0.0]))[0], 6))
    0.41906
    """
    from ..geometry import domains

    ring = domains.annulus(r_inner, r_outer)
    T_in, T_inf = _finite_number(T_in, "T_in"), _finite_number(T_inf, "T_inf")
    outer = Convection(h, T_inf, conductivity)
    r_inner, r_outer = ring.holes[0].radius, ring.outer.radius   # validated by annulus
    B = -outer.h * (T_in - T_inf) / (outer.conductivity / r_outer
                                     + outer.h * np.log(r_outer / r_inner))

    def exact(x, y):
        return T_in + 0.5 * B * np.log((np.asarray(x, float)**2 + np.asarray(y, float)**2)
                                       / r_inner**2)

    def gradient(x, y):
        x, y = np.asarray(x, float), np.asarray(y, float)
        r2 = x**2 + y**2
        return B * x / r2, B * y / r2

    return Problem("insulated_pipe", _zero, exact, None, gradient, domain=ring,
                   boundary={"inner": Dirichlet(T_in), "outer": outer})


MAX_PLATE_TERMS = 200_000
"""Most terms the convective plate's series may need at a point (about 4000 at 1e-3 of the
width from the base, 0.1 of that at 1e-2; the count grows like 1 / distance)."""


def plate_eigenvalues(biot, count):
    """The first ``count`` positive roots of ``lambda tan(lambda) = biot``, in increasing order.

    Root n (from 1) is the zero of ``lambda sin(lambda) - biot cos(lambda)``
    (the same equation without the poles of tan) in the bracket
    ``[(n - 1) pi, (n - 1) pi + pi / 2]``, where that function changes sign
    (for biot > 0); scipy's bracketing root finder (Chandrupatla's method)
    solves all brackets at once, to machine precision.

    Examples
    --------
    >>> import numpy as np
    >>> roots = plate_eigenvalues(1.0, 3)
    >>> np.round(roots, 4).tolist()     # Incropera, Table 5.1: Bi = 1.0, zeta_1 = 0.8603
    [0.8603, 3.4256, 6.4373]
    >>> bool(np.allclose(roots * np.tan(roots), 1.0))
    True
    """
    from scipy.optimize import elementwise

    biot = positive_number(biot, "biot")
    count = integer_at_least(count, 1, "count")
    low = np.pi * np.arange(count)
    result = elementwise.find_root(lambda lam: lam * np.sin(lam) - biot * np.cos(lam),
                                   (low, low + 0.5 * np.pi))
    if not np.all(result.success):
        raise RuntimeError(f"the root finder failed on {int((~result.success).sum())} of the "
                           f"{count} brackets of lambda tan(lambda) = {biot:g}")
    return result.x


def plate_series(x, y, a, b, biot, tol=1e-10, block=64):
    """theta and its gradient for the convective plate at points with 0 < y <= b, to ``tol``.

    ``theta = sum_n C_n cos(l_n x / a) cosh(l_n (b - y) / a) / cosh(l_n b / a)`` with
    ``l_n tan(l_n) = biot`` (:func:`plate_eigenvalues`) and
    ``C_n = 4 sin(l_n) / (2 l_n + sin(2 l_n))``.

    Truncation: since ``sin(l)^2 = biot^2 / (l^2 + biot^2)`` and
    ``sin(2 l) > 0`` at every root, ``|C_n| <= 2 biot / l_n^2``; the ratio of
    hyperbolic functions is at most ``2 exp(-l_n s)`` with ``s = y / a``; and
    ``l_n >= (n - 1) pi``. So the terms from n = M + 1 on add at most
    ``(4 biot / pi^2) exp(-M pi s) / (M^2 (1 - exp(-pi s)))`` to theta, and at
    most ``(4 biot / (pi a)) exp(-M pi s) / (M (1 - exp(-pi s)))`` to each
    component of its gradient. Each point sums the first M terms, M the
    smallest with ``(4 biot / pi) exp(-M pi s) / (1 - exp(-pi s)) <= tol``,
    which bounds both tails (theta's, and a times the gradient's) by ``tol``.

    Returns
    -------
    theta, theta_x, theta_y : ndarray
        Arrays of the points' shape.

    Raises
    ------
    ValueError
        At points with y = 0 (the base, where the series converges only
        algebraically), or where more than :data:`MAX_PLATE_TERMS` terms are needed.
    """
    x, y = np.broadcast_arrays(real_array(x, "x"), real_array(y, "y"))
    shape = x.shape
    x, y = x.ravel(), y.ravel()
    a, b, biot = positive_number(a, "a"), positive_number(b, "b"), positive_number(biot, "biot")
    tol = _series_tolerance(tol)
    block = integer_at_least(block, 1, "block")
    if x.size == 0:
        return tuple(np.zeros(shape) for _ in range(3))
    if np.any(~np.isfinite(x) | ~np.isfinite(y) | (y <= 0) | (y > b)):
        raise ValueError("plate_series is for finite points with 0 < y <= b (on the base y = 0 "
                         "the temperature is the prescribed one)")
    s = y / a
    with np.errstate(divide="ignore"):
        needed = np.log(4 * biot / (np.pi * tol * -np.expm1(-np.pi * s))) / (np.pi * s)
    terms = np.maximum(np.ceil(needed), 1)
    if terms.max() > MAX_PLATE_TERMS:
        i = int(np.argmax(terms))
        raise ValueError(f"the convective plate's series needs {terms[i]:.3g} terms at "
                         f"({x[i]:.6g}, {y[i]:.6g}), more than {MAX_PLATE_TERMS:,}: the point "
                         f"is too close to the base y = 0 for this tolerance; use a larger tol")
    roots = plate_eigenvalues(biot, int(terms.max()))
    coefficients = 4 * np.sin(roots) / (2 * roots + np.sin(2 * roots))
    theta, theta_x, theta_y = (np.zeros_like(x) for _ in range(3))
    for start in range(0, int(terms.max()), block):
        active = np.flatnonzero(terms > start)
        lam = roots[start:start + block][None, :] / a
        c = np.where(np.arange(start, start + lam.size)[None, :] < terms[active, None],
                     coefficients[start:start + block][None, :], 0.0)
        xa, ya = x[active, None], y[active, None]
        # cosh(l (b - y)) / cosh(l b) and sinh(...) / cosh(l b), in exponential form
        decay = np.exp(-lam * ya) / (1 + np.exp(-2 * lam * b))
        rest = np.exp(-2 * lam * (b - ya))
        cos, sin = np.cos(lam * xa), np.sin(lam * xa)
        theta[active] += np.sum(c * cos * decay * (1 + rest), axis=1)
        theta_x[active] -= np.sum(c * lam * sin * decay * (1 + rest), axis=1)
        theta_y[active] -= np.sum(c * lam * cos * decay * (1 - rest), axis=1)
    return theta.reshape(shape), theta_x.reshape(shape), theta_y.reshape(shape)


def convective_plate(a=1.0, b=2.0, h=2.0, conductivity=1.0, T_base=1.0, T_inf=0.0, tol=1e-10):
    """A plate with its base held hot, one edge convecting and the other two insulated.

    On [0, a] x [0, b], p = 0: the base y = 0 (tag ``"bottom"``) is held at
    ``T_base``; the edge x = a (``"right"``) convects to a fluid at ``T_inf``,
    ``-k dT/dx = h (T - T_inf)``; the edges x = 0 (``"left"``, a symmetry
    line) and y = b (``"top"``) are insulated. Separation of variables (as for
    the plane wall with convection, Incropera Sec. 5.5; Carslaw & Jaeger
    Sec. 5.5) gives ::

        (T - T_inf) / (T_base - T_inf) = sum_n C_n cos(l_n x/a) cosh(l_n (b - y)/a) / cosh(l_n b/a),

    with ``l_n tan(l_n) = Bi = h a / k`` and
    ``C_n = 4 sin(l_n) / (2 l_n + sin(2 l_n))``, summed to within ``tol``
    (relative to ``T_base - T_inf``; the gradient to ``tol / a`` of it) as in
    :func:`plate_series`. On the base the exact value is the prescribed
    ``T_base`` (corners included); the gradient is not evaluated there (it is
    discontinuous at the corner (a, 0), where the hot base meets the cooled
    edge, so the solution is not smooth).

    Examples
    --------
    >>> import numpy as np
    >>> p = convective_plate()
    >>> T = p.exact(np.array([0.0, 1.0]), np.array([0.5, 0.5]))
    >>> bool(0 < T[1] < T[0] < 1)     # cooler at the convecting edge than on the symmetry line
    True
    """
    from ..geometry import domains

    a, b = positive_number(a, "a"), positive_number(b, "b")
    right = Convection(positive_number(h, "h"), _finite_number(T_inf, "T_inf"), conductivity)
    T_base = _finite_number(T_base, "T_base")
    if T_base == right.T_inf:
        raise ValueError(f"T_base equals T_inf ({T_base:g}): no heat would flow and T would be "
                         "constant; make them differ")
    biot, rise = right.h * a / right.conductivity, T_base - right.T_inf
    tol = _series_tolerance(tol)

    def exact(x, y):
        x, y = _on_rectangle(x, y, a, b, "The convective plate")
        T = np.full(x.shape, T_base)
        inside = y > 0
        T[inside] = right.T_inf + rise * plate_series(x[inside], y[inside], a, b, biot, tol)[0]
        return T

    def gradient(x, y):
        x, y = _on_rectangle(x, y, a, b, "The convective plate")
        _, theta_x, theta_y = plate_series(x, y, a, b, biot, tol)
        return rise * theta_x, rise * theta_y

    return Problem("convective_plate", _zero, exact, None, gradient, a, b, smooth=False,
                   domain=domains.rectangle(a, b),
                   boundary={"bottom": Dirichlet(T_base), "right": right, "left": Insulated(),
                             "top": Insulated()})


def _zero(x, y):
    return np.zeros(np.broadcast(x, y).shape)


GRID_PROBLEMS = {
    "example1": example1,
    "example2": example2,
    "example3": example3,
    "exp_xy": exp_xy,
    "sin_sinh": sin_sinh,
    "disc_jump": lambda a=1.0, b=2.0: disc_source(a, b, kind="jump"),
    "disc_kink": lambda a=1.0, b=2.0: disc_source(a, b, kind="kink"),
}
"""The problems on the rectangle [0, a] x [0, b], each a factory of (a, b): they run on grids."""
DOMAIN_PROBLEMS = {
    "l_shape_corner": l_shape_corner,
    "annulus_smooth": annulus_smooth,
    "disc_exp_xy": disc_exp_xy,
    "plate_hole_smooth": plate_hole_smooth,
}
"""The problems on other domains, each a factory with the domain's own parameters."""
BOUNDARY_PROBLEMS = {
    "insulated_pipe": insulated_pipe,
    "convective_plate": convective_plate,
}
"""The classic exact benchmarks with insulated and convective boundaries (each a factory with
its own parameters): their ``boundary`` is not all Dirichlet."""
CATALOGUE = {**GRID_PROBLEMS, **DOMAIN_PROBLEMS, **BOUNDARY_PROBLEMS}
"""Every built-in problem by name."""
MMS_PREFIX = "mms:"
"""Problem names ``"mms:EXPR"`` are manufactured solutions (:func:`manufactured`)."""


def get_problem(name, **parameters):
    """A built-in problem by name (see :data:`CATALOGUE`), with its factory's parameters
    (``a`` and ``b`` for the problems of :data:`GRID_PROBLEMS`).

    A name ``"mms:EXPR"`` gives ``manufactured(EXPR, **parameters)``: the
    manufactured solution T = EXPR, by default on the rectangle [0, 1] x [0, 2]
    of the grid problems, Dirichlet on every edge.

    Examples
    --------
    >>> p = get_problem("mms:sin(x)*exp(y)")
    >>> p.name, p.domain.bounding_box
    ('mms:sin(x)*exp(y)', (0.0, 0.0, 1.0, 2.0))
    """
    if isinstance(name, str) and name.startswith(MMS_PREFIX):
        return manufactured(name[len(MMS_PREFIX):], **parameters)
    if name not in CATALOGUE:
        raise ValueError(f"unknown problem {name!r}; choose one of {', '.join(CATALOGUE)}, "
                         f"or {MMS_PREFIX}EXPR for a manufactured solution T = EXPR")
    try:
        return CATALOGUE[name](**parameters)
    except TypeError as exc:
        raise TypeError(f"problem {name!r} takes other parameters: {exc}") from None
