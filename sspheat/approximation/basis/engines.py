"""The SSPH weights of a batch of points, by the numba kernel or the batched numpy reference."""

import time

import numpy as np

from ..kernels import CUTOFF
from ..stencils import find_stencils
from .taylor import _taylor_terms


def _numpy_weights(xy, points, neighbours, w, h, exponents, rhs, min_rcond):
    """Batched numpy reference of :func:`sspheat._compiled.ssph_weights` (same returns)."""
    P = _taylor_terms((xy[neighbours] - points[:, None, :]) / h[:, None, None], exponents)
    C = np.matmul(P.transpose(0, 2, 1) * w[:, None, :], P)
    positive = (w > 0).sum(axis=1)
    eig = np.linalg.eigvalsh(C)
    with np.errstate(divide="ignore", invalid="ignore"):
        rcond = 1.0 / (eig.sum(axis=1) * (1.0 / eig).sum(axis=1))
    sound = (positive >= len(exponents)) & (eig[:, 0] > 0) & (rcond > min_rcond)
    weights = np.zeros(w.shape + (rhs.shape[-1],))
    if sound.any():
        z = np.linalg.solve(C[sound], rhs[sound])
        weights[sound] = w[sound, :, None] * np.matmul(P[sound], z)
    return sound, weights, positive


def _compiled_weights(xy, points, neighbours, w, h, exponents, rhs, min_rcond):
    from ..._compiled import ssph_weights   # compiled on first use, then cached on disk

    return ssph_weights(xy, points, neighbours, w, h, np.asarray(exponents, dtype=np.int64),
                        rhs, min_rcond)


ENGINES = {"compiled": _compiled_weights, "numpy": _numpy_weights}
"""Implementations of the SSPH weights: the numba kernel, and the batched numpy reference."""


def _weights(nodes, points, radius, exponents, rhs_of, settings, clock):
    """SSPH weights of a batch of points, all in the node set's normalised coordinates.

    Returns (sound, neighbours, inside, weights, positive): ``weights`` has
    shape (n, k, R) and is valid only for the rows where ``sound`` is True.
    Seconds spent are added to ``clock["search"]`` and ``clock["weights"]``.
    """
    start = time.perf_counter()
    stencil = find_stencils(nodes.search, points, radius)
    searched = time.perf_counter()
    clock["search"] += searched - start
    h = radius / CUTOFF
    # padding has distance inf: the kernel sees it at the cutoff, where it is zero
    q = np.minimum(stencil.distance / h[:, None], CUTOFF)
    w = np.where(stencil.inside, settings.kernel.shape(q), 0.0)
    sound, weights, positive = ENGINES[settings.engine](
        nodes.search.points, points, stencil.neighbours, w, h, exponents, rhs_of(h),
        settings.min_rcond)
    clock["weights"] += time.perf_counter() - searched
    return sound, stencil.neighbours, stencil.inside, weights, positive
