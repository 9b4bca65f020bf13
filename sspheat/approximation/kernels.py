"""Kernel (weight) functions of SSPH.

A kernel is written in terms of the normalised distance ``q = r / h`` and
vanishes for ``q >= 2``, as in Eqs. (12)-(13) of the paper. In 2D the full
weight is ``W(r) = G / (pi h^2) * shape(r / h)``, where the normalising
constant ``G`` makes ``W`` integrate to one over its support. SSPH weights do
not depend on ``G`` (it cancels in ``C^-1 D``), so the basis uses the shape
only; ``G`` is kept for the record and for users who need ``W`` itself.

Examples
--------
>>> from sspheat.approximation.kernels import get_kernel
>>> k = get_kernel("rsgf")
>>> k.name, round(float(k.normalisation), 6)
('rsgf', 0.331311)
>>> float(k.shape(0.0)), float(k.shape(2.0))
(4.0, 0.0)
"""

from dataclasses import dataclass
from typing import Callable

import numpy as np
from scipy.integrate import quad

from .._validation import check_finite, real_array

CUTOFF = 2.0
"""Normalised support radius ``q = r / h`` beyond which every kernel is zero."""


def _distance(q):
    """Normalised distances as floats; a kernel is radial, so q counts by its magnitude."""
    return np.abs(real_array(q, "q"))


def revised_super_gauss(q):
    """Revised super Gauss function, Eq. (12): ``(4 - q^2) exp(-q^2)`` for q < 2."""
    q = _distance(q)
    return np.where(q < CUTOFF, (4.0 - q**2) * np.exp(-(q**2)), 0.0)


def revised_gauss(q):
    """Revised Gauss function, Eq. (13): ``exp(-q^2) - exp(-4)`` for q < 2."""
    q = _distance(q)
    return np.where(q < CUTOFF, np.exp(-(q**2)) - np.exp(-4.0), 0.0)


def truncated_gaussian(q):
    """Plain Gaussian ``exp(-q^2)`` cut off at q = 2 (it jumps to zero there)."""
    q = _distance(q)
    return np.where(q < CUTOFF, np.exp(-(q**2)), 0.0)


def wendland_c2(q):
    """Wendland's C2 function ``(1 - q/2)^4 (2q + 1)`` for q < 2."""
    q = _distance(q)
    return np.where(q < CUTOFF, (1.0 - q / 2.0) ** 4 * (2.0 * q + 1.0), 0.0)


def constant(q):
    """Constant kernel on the support: the paper notes SSPH admits it."""
    q = _distance(q)
    return np.where(q < CUTOFF, 1.0, 0.0)


def _normalisation_2d(shape):
    """G such that ``G / (pi h^2) * shape(r/h)`` integrates to one in 2D."""
    integral, _ = quad(lambda q: float(shape(q)) * q, 0.0, CUTOFF, limit=200)
    return 1.0 / (2.0 * integral)


@dataclass(frozen=True)
class Kernel:
    """A named radial kernel with its 2D normalising constant.

    Parameters
    ----------
    name : str
        Short name used in reports (``"rsgf"``, ``"rgf"``, ...).
    shape : callable
        ``shape(q)``, vectorised over an array of normalised distances
        ``q = r / h``; must be zero for ``q >= 2``.
    normalisation : float
        The constant ``G`` of Eqs. (12)-(13) in 2D.
    """

    name: str
    shape: Callable
    normalisation: float

    def weight(self, r, h):
        """Full normalised weight ``W(r) = G / (pi h^2) * shape(r / h)``, for finite distances
        ``r`` and smoothing lengths ``h > 0``."""
        r, h = real_array(r, "r"), real_array(h, "h")
        check_finite(r, "r")
        if not np.all(np.isfinite(h) & (h > 0)):
            raise ValueError("the smoothing length h must be finite and > 0")
        return self.normalisation / (np.pi * h**2) * self.shape(r / h)


BUILTIN = {
    # G in closed form (docs/paper.md): 1/(3 + e^-4) and 1/(1 - 5 e^-4).
    "rsgf": Kernel("rsgf", revised_super_gauss, 1.0 / (3.0 + np.exp(-4.0))),
    "rgf": Kernel("rgf", revised_gauss, 1.0 / (1.0 - 5.0 * np.exp(-4.0))),
    "gaussian": Kernel("gaussian", truncated_gaussian, 1.0 / (1.0 - np.exp(-4.0))),
    "wendland_c2": Kernel("wendland_c2", wendland_c2, 7.0 / 4.0),
    "constant": Kernel("constant", constant, 0.25),
}
"""The built-in kernels by name."""


def get_kernel(kernel):
    """Return a :class:`Kernel` from a name, a :class:`Kernel` or a callable.

    Parameters
    ----------
    kernel : str, Kernel or callable
        A built-in name (see :data:`BUILTIN`), a :class:`Kernel`, or a
        vectorised function ``shape(q)`` of the normalised distance that is
        positive for ``q < 2`` and zero beyond; its normalising constant is
        computed by quadrature.

    Examples
    --------
    >>> import numpy as np
    >>> get_kernel(lambda q: np.where(q < 2, 2 - q, 0.0)).name
    '<lambda>'
    """
    if isinstance(kernel, Kernel):
        return kernel
    if isinstance(kernel, str):
        if kernel not in BUILTIN:
            raise ValueError(f"unknown kernel {kernel!r}; choose one of "
                             f"{', '.join(repr(k) for k in BUILTIN)}, or pass a callable shape(q)")
        return BUILTIN[kernel]
    if callable(kernel):
        name = getattr(kernel, "__name__", type(kernel).__name__)
        probe = real_array(kernel(np.array([0.0, 1.0, 1.99, 2.0, 3.0])), f"kernel {name}(q)")
        if probe.shape != (5,) or not np.all(np.isfinite(probe)):
            raise ValueError(f"kernel {name}: a kernel callable must map an array of q values "
                             "to an array of finite weights of the same shape")
        if probe[0] <= 0 or probe[3] != 0 or probe[4] != 0:
            raise ValueError(f"kernel {name}: a kernel callable must be positive at q = 0 and "
                             "zero for q >= 2 "
                             f"(got shape(0) = {probe[0]}, shape(2) = {probe[3]})")

        def shape(q):
            # a user's function is trusted with nothing: its weights are checked as real numbers
            return real_array(kernel(q), f"kernel {name}(q)")

        return Kernel(name, shape, _normalisation_2d(shape))
    raise TypeError(f"kernel must be a name, a Kernel or a callable, got {type(kernel).__name__}")
