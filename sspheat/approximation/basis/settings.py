"""The choices that say how SSPH weights are built: :class:`SSPHSettings`."""

from dataclasses import dataclass, fields

from ..._validation import integer_at_least, one_of, positive_number, warn_caller
from ..kernels import get_kernel
from .engines import ENGINES

STENCIL_POLICIES = ("raise", "grow")
DEFAULT_SUPPORT_FACTOR = 2.0
"""d = 2: the paper's h = Delta (support radius 2 Delta)."""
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
    support_factor : float
        d of the paper: support radius in units of the node spacing Delta
        (``h = d Delta / 2``); d = 2 is the paper's h = Delta.
    order : int
        Order of the Taylor expansion (2 in the paper: 6 terms).
    stencil_policy : {"raise", "grow"}
        What to do when a point has fewer positive weights than Taylor terms,
        or ``C`` has an estimated reciprocal condition number below
        ``min_rcond``: raise :class:`StencilError`, or enlarge that point's
        support by ``GROWTH_FACTOR`` until it is sound, at most ``MAX_GROWTH``
        fold (then it raises).
    min_rcond : float
        Smallest accepted estimate ``1 / (trace(C) trace(C^-1))`` of the
        reciprocal condition number of the scaled C (it lies between rcond/T^2
        and rcond, T the number of Taylor terms, and is cheap by Cholesky); in (0, 1).
    engine : {"compiled", "numpy"}
        The numba kernel, or the batched numpy reference it is tested against.

    Examples
    --------
    >>> s = SSPHSettings(kernel="rgf")
    >>> s.kernel.name, s.support_factor, s.replace(order=3).order
    ('rgf', 2.0, 3)
    """

    kernel: object = "rsgf"
    support_factor: float = DEFAULT_SUPPORT_FACTOR
    order: int = 2
    stencil_policy: str = "raise"
    min_rcond: float = 1e-10
    engine: str = "compiled"

    def __post_init__(self):
        object.__setattr__(self, "kernel", get_kernel(self.kernel))
        object.__setattr__(self, "support_factor", _support_factor(self.support_factor))
        object.__setattr__(self, "order", integer_at_least(self.order, 1, "order"))
        one_of(self.stencil_policy, STENCIL_POLICIES, "stencil_policy")
        min_rcond = positive_number(self.min_rcond, "min_rcond")
        if min_rcond >= 1.0:
            raise ValueError(f"min_rcond must be below 1 (a reciprocal condition number), "
                             f"got {min_rcond:g}")
        object.__setattr__(self, "min_rcond", min_rcond)
        one_of(self.engine, tuple(ENGINES), "engine")

    def replace(self, **changes):
        """A copy with some settings changed (validated again)."""
        return settings_from({f.name: getattr(self, f.name) for f in fields(self)} | changes)


def settings_from(options):
    """:class:`SSPHSettings` from keyword options, naming any unknown one."""
    known = [f.name for f in fields(SSPHSettings)]
    unknown = sorted(set(options) - set(known))
    if unknown:
        raise TypeError(f"unknown SSPH setting(s) {', '.join(map(repr, unknown))}; the settings "
                        f"are {', '.join(known)}")
    return SSPHSettings(**options)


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

