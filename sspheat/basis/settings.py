"""The choices that say how SSPH weights are built: :class:`SSPHSettings`."""

from dataclasses import dataclass, fields

from .._validation import integer_at_least, one_of, positive_number
from ..kernels import get_kernel
from .engines import ENGINES

STENCIL_POLICIES = ("raise", "grow")
DEFAULT_SUPPORT_FACTOR = 2.0
"""d = 2: the paper's h = Delta (support radius 2 Delta)."""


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
        object.__setattr__(self, "support_factor",
                           positive_number(self.support_factor, "support_factor"))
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
