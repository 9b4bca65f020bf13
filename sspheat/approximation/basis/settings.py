"""The choices that say how SSPH weights are built: :class:`SSPHSettings`."""

import numbers
from dataclasses import dataclass, fields

from ..._validation import one_of, positive_number, warn_caller
from ..kernels import get_kernel
from .engines import ENGINES

STENCIL_POLICIES = ("raise", "grow")


class _OrderDefault:
    """The value of a setting not given, which then takes its order's default."""

    def __repr__(self):
        return "ORDER_DEFAULT"


ORDER_DEFAULT = _OrderDefault()
"""The default of ``support_factor`` and ``stencil_policy``: the order's
(:func:`default_support_factor`, :func:`default_stencil_policy`). None is not a setting."""
DEFAULT_SUPPORT_FACTOR = 2.0
"""d = 2: the paper's h = Delta (support radius 2 Delta), the default of order 2."""
MAX_ORDER = 6
"""Highest Taylor order offered. Order 6 (28 terms) converges but erratically (condition
numbers up to 7e7 on scattered nodes); at order 8 (45 terms) nodes next to the boundary
had no sound stencil, C's estimated reciprocal condition staying below ``min_rcond`` with
69-109 positive weights (from d = 1.5 grown 10-fold on grids and scattered nodes of the
rectangle, disc and L-shape; d = 4 to 8 grown 10-fold on the rectangle; docs/orders.md)."""
DEFAULT_SUPPORT_FACTORS = {1: 2.0, 2: DEFAULT_SUPPORT_FACTOR, 3: 2.0, 4: 2.5, 5: 3.0, 6: 3.5}
"""The support factor d of each order when none is given. Above order 2 it is about the
smallest d at which the stencils of scattered nodes are sound, and the default
``stencil_policy`` of those orders grows the supports that are not (see
:data:`FIXED_SUPPORT_ORDERS`): larger supports made order 4 unstable. Measured on
T = e^(xy) sin y, Dirichlet, Eq. (15) % at the finest level (uniform 65x129 and scattered
nodes of spacing 0.0125 of [0, 1] x [0, 2], seed 0), rsgf / rgf, with the rate fitted in
N^(-1/2) over four levels: order 4 at d = 2.5 (grown where needed): grid 2.3e-7 / 2.9e-7
(4.74 / 4.80), scattered 2.4e-7 / 2.5e-7 (4.35 / 4.66); at a fixed d = 3.5: grid 8.7e-7 /
1.5e-6 (rgf 5.4e-2 at 17x33, above its 3.0e-2 at 9x17), scattered 5.7e-5 / 4.2e-4 (3.62 /
3.25, condition numbers up to 2.4e7). Grids need d > 3 at the nodes next to an edge (a
quartic needs five distinct coordinates along each axis), the paper's anisotropic grids up
to 3.4 (5x10); scattered nodes were sound from d = 2.25-2.875 (rectangle, disc, annulus,
L-shape, plate with a hole, seeds 0-2). Order 3 (d = 2) gains nothing over order 2: rate
2.0 and errors 1.04 times order 2's on the grids. Order 5 (d = 3) gains nothing over
order 4: 8.8e-7 / 4.9e-7 (grid / scattered, rsgf)."""
FIXED_SUPPORT_ORDERS = (1, 2)
"""The orders whose default ``stencil_policy`` is "raise", as in the paper: every stencil
has the support asked for. Above them it is "grow", since no fixed d suits every node set
(see :data:`DEFAULT_SUPPORT_FACTORS`)."""
MEASURED_SUPPORT_FACTORS = (1.5, 4.0)
"""The range of d the paper and ``studies.support_sweep`` measure; above it a warning.
Measured on Example 3 (uniform grids of [0, 1] x [0, 2], Eq. (15) in %), rsgf / rgf:
17x33: 0.017 / 0.17 at d = 4, 0.25 / 4.1 at 5, 1.2 / 4.9 at 6, 183 / 18 at 8;
33x65: 0.0027 / 0.017 at 4, 0.026 / 0.33 at 5, 0.14 / 0.37 at 6, 1.4 / 0.90 at 8.
The supports then span a good part of the domain and the fit's truncation error grows
with them, while the solve's checks (residual, condition) still pass."""
MAX_SUPPORT_FACTOR = 10.0
"""Largest d accepted: a support of d spacings holds about pi d^2 / 4 particles (80 at
d = 10) and errors are already large at d = 8 (see :data:`MEASURED_SUPPORT_FACTORS`)."""


@dataclass(frozen=True)
class SSPHSettings:
    """How SSPH weights are built: one validated, immutable set of choices.

    Parameters
    ----------
    kernel : str, Kernel or callable
        See :func:`sspheat.kernels.get_kernel`; stored as a :class:`Kernel`.
    support_factor : float, optional
        d of the paper: support radius in units of the node spacing Delta
        (``h = d Delta / 2``); d = 2 is the paper's h = Delta. By default
        that of the order, :func:`default_support_factor`.
    order : int
        Order of the Taylor expansion, 1 to :data:`MAX_ORDER` (2 in the
        paper: 6 terms; order k has (k + 1)(k + 2) / 2).
    stencil_policy : {"raise", "grow"}, optional
        What to do when a point has fewer positive weights than Taylor terms,
        or ``C`` has an estimated reciprocal condition number below
        ``min_rcond``: raise :class:`StencilError`, or enlarge that point's
        support by ``GROWTH_FACTOR`` until it is sound, at most ``MAX_GROWTH``
        fold (then it raises). By default that of the order,
        :func:`default_stencil_policy`: "raise" at orders 1 and 2, "grow" above.
    min_rcond : float
        Smallest accepted estimate ``1 / (trace(C) trace(C^-1))`` of the
        reciprocal condition number of the scaled C (it lies between rcond/T^2
        and rcond, T the number of Taylor terms, and is cheap by Cholesky); in (0, 1).
    engine : {"compiled", "numpy"}
        The numba kernel, or the batched numpy reference it is tested against.

    Examples
    --------
    >>> s = SSPHSettings(kernel="rgf")
    >>> s.kernel.name, s.support_factor, s.stencil_policy
    ('rgf', 2.0, 'raise')
    >>> four = s.replace(order=4)   # the defaults of order 2 follow the order
    >>> four.order, four.support_factor, four.stencil_policy
    (4, 2.5, 'grow')
    >>> SSPHSettings(order=4, support_factor=3.5).support_factor
    3.5
    """

    kernel: object = "rsgf"
    support_factor: float = ORDER_DEFAULT
    order: int = 2
    stencil_policy: str = ORDER_DEFAULT
    min_rcond: float = 1e-10
    engine: str = "compiled"

    def __post_init__(self):
        object.__setattr__(self, "kernel", get_kernel(self.kernel))
        object.__setattr__(self, "order", check_order(self.order))
        object.__setattr__(self, "support_factor",
                           default_support_factor(self.order)
                           if self.support_factor is ORDER_DEFAULT
                           else _support_factor(self.support_factor))
        if self.stencil_policy is ORDER_DEFAULT:
            object.__setattr__(self, "stencil_policy", default_stencil_policy(self.order))
        one_of(self.stencil_policy, STENCIL_POLICIES, "stencil_policy")
        min_rcond = positive_number(self.min_rcond, "min_rcond")
        if min_rcond >= 1.0:
            raise ValueError(f"min_rcond must be below 1 (a reciprocal condition number), "
                             f"got {min_rcond:g}")
        object.__setattr__(self, "min_rcond", min_rcond)
        one_of(self.engine, tuple(ENGINES), "engine")

    def replace(self, **changes):
        """A copy with some settings changed (validated again).

        With a new ``order``, a support factor and a stencil policy that are the
        defaults of the old order (and are not changed too) become the new order's.
        """
        current = {f.name: getattr(self, f.name) for f in fields(self)}
        if "order" in changes:
            defaults = {"support_factor": default_support_factor(self.order),
                        "stencil_policy": default_stencil_policy(self.order)}
            current |= {name: ORDER_DEFAULT for name, value in defaults.items()
                        if current[name] == value}
        return settings_from(current | changes)


def settings_from(options):
    """:class:`SSPHSettings` from keyword options, naming any unknown one."""
    known = [f.name for f in fields(SSPHSettings)]
    unknown = sorted(set(options) - set(known))
    if unknown:
        raise TypeError(f"unknown SSPH setting(s) {', '.join(map(repr, unknown))}; the settings "
                        f"are {', '.join(known)}")
    return SSPHSettings(**options)


def check_order(order):
    """``order`` as an int from 1 to :data:`MAX_ORDER`, or a TypeError or ValueError
    that says which orders there are."""
    if isinstance(order, bool) or not isinstance(order, numbers.Integral):
        raise TypeError(f"order must be an integer from 1 to {MAX_ORDER} (the Taylor order of "
                        f"the SSPH fit), got {order!r}")
    if not 1 <= order <= MAX_ORDER:
        raise ValueError(f"order must be from 1 to {MAX_ORDER}, got {order}: "
                         + (f"orders above {MAX_ORDER} are not offered (at order 8 the nodes "
                            "next to the boundary had no sound stencil at any support, C being "
                            "too ill-conditioned)" if order > MAX_ORDER else
                            "it is the Taylor order of the SSPH fit (2 in the paper)"))
    return int(order)


def default_support_factor(order):
    """The support factor d used at ``order`` when none is given
    (:data:`DEFAULT_SUPPORT_FACTORS`).

    >>> default_support_factor(2), default_support_factor(4)
    (2.0, 2.5)
    """
    return DEFAULT_SUPPORT_FACTORS[check_order(order)]


def default_stencil_policy(order):
    """The stencil policy used at ``order`` when none is given: "raise" for the paper's
    fixed supports (:data:`FIXED_SUPPORT_ORDERS`), "grow" above.

    >>> default_stencil_policy(2), default_stencil_policy(4)
    ('raise', 'grow')
    """
    return "raise" if check_order(order) in FIXED_SUPPORT_ORDERS else "grow"


def _support_factor(value):
    """``value`` as d, refused above :data:`MAX_SUPPORT_FACTOR`, warned about above the measured range."""
    d = positive_number(value, "support_factor")
    low, high = MEASURED_SUPPORT_FACTORS
    if d > MAX_SUPPORT_FACTOR:
        raise ValueError(f"support_factor {d:g} is above {MAX_SUPPORT_FACTOR:g}: a support that "
                         "large spans much of the node set and gives large truncation errors "
                         f"(183 % at d = 8 on Example 3, 17x33); use d in [{low:g}, {high:g}], "
                         "the range the paper measures")
    if d > high:
        warn_caller(f"support_factor {d:g} is above the measured range [{low:g}, {high:g}]: "
                    "errors grow fast there (Example 3, 17x33, rsgf: 0.017 % at d = 4, 1.2 % "
                    "at 6, 183 % at 8) although the solve's checks pass")
    return d

