"""Sparse SSPH operators at a set of evaluation points: :func:`ssph_operators`."""

import time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from ..._validation import as_points, node_indices
from ..kernels import CUTOFF
from ...geometry.nodes import NodeSet
from .assembly import _csr_matrices
from .engines import _weights
from .growth import _sound_entries
from .settings import SSPHSettings, settings_from
from .taylor import NAMED_DERIVATIVES, _resolve_derivatives, _right_hand_sides, taylor_exponents


@dataclass(frozen=True, eq=False)
class SSPHOperators:
    """Sparse SSPH operators at a set of evaluation points.

    ``ops[name]`` is a sparse matrix of shape (n_points, n_nodes): applied to
    nodal values it gives the SSPH estimate of that derivative at each point.

    Attributes
    ----------
    matrices : dict
        Operator name (or exponent tuple (a, b)) to CSR matrix.
    points : ndarray, shape (n, 2)
        The evaluation points.
    support_radius : ndarray, shape (n,)
        Support radius used at each point, after any growth.
    grown : ndarray of int
        Indices of the points whose support was grown (``stencil_policy="grow"``).
    settings : SSPHSettings
        As passed to :func:`ssph_operators`; ``kernel``, ``support_factor``
        and ``order`` are also attributes of the operators.
    timings : dict
        Seconds spent in ``"search"`` (neighbours), ``"weights"`` (kernel and
        SSPH weights) and ``"matrices"`` (sparse assembly of the operators).
    """

    matrices: dict
    points: np.ndarray
    support_radius: np.ndarray
    grown: np.ndarray
    settings: SSPHSettings
    timings: dict = field(default_factory=dict)

    kernel = property(lambda self: self.settings.kernel)
    support_factor = property(lambda self: self.settings.support_factor)
    order = property(lambda self: self.settings.order)

    def __getitem__(self, name):
        try:
            return self.matrices[name]
        except KeyError:
            raise KeyError(f"operator {name!r} was not built; built: "
                           f"{', '.join(map(repr, self.matrices))}") from None


def ssph_operators(nodes, points=None, *, at_nodes=None, derivatives=tuple(NAMED_DERIVATIVES),
                   **settings):
    """Build sparse SSPH operators that map nodal values to estimates at ``points``.

    Parameters
    ----------
    nodes : NodeSet
        The particles carrying the values.
    points : array_like, shape (n, 2), optional
        Where to estimate; the particles themselves by default. The smoothing
        length at a point that is not a particle is that of its nearest particle.
    at_nodes : array_like of int, optional
        Instead of ``points``: indices of the particles to estimate at (such
        as ``nodes.interior``), which spares the search for nearest particles.
    derivatives : sequence
        Names from :data:`NAMED_DERIVATIVES` and/or exponent pairs (a, b).
    **settings
        The fields of :class:`SSPHSettings`: ``kernel`` ("rsgf"),
        ``support_factor`` (the order's, 2.0 at order 2), ``order`` (2),
        ``stencil_policy`` (the order's: "raise" at order 2, "grow" above),
        ``min_rcond`` (1e-10), ``engine`` ("compiled").

    Returns
    -------
    SSPHOperators
        In the units of the points. Where those are so large or small that a
        derivative scaled to them is not representable in floating point, it
        raises ValueError (``solve_poisson`` works in normalised coordinates).
    """
    settings = settings_from(settings)
    points, spacing = _evaluation_points(nodes, points, at_nodes)
    combos = _resolve_derivatives(derivatives, settings.order)
    return _operators(nodes, points, spacing, combos, settings, units="points")


def _check_representable(combos, h, scale):
    """Raise if a derivative scaled to the points' units, of size about 1/(h scale)^order,
    would leave the normal floating-point range (coordinates near 1e-300 or 1e300)."""
    order = max(sum(term) for combo in combos.values() for term in combo)
    if h.size == 0:
        return
    exponent = -order * (np.log2(scale) + np.log2(np.array([h.min(), h.max()])))
    if order and np.any(np.abs(exponent) > 1000):
        raise ValueError(f"derivatives of order {order} are not representable in floating point "
                         f"in the units of these points (the node set spans about {scale:.3g}); "
                         "rescale the coordinates (the method is scale-invariant), or use "
                         "solve_poisson, which works in normalised coordinates")


def _evaluation_points(nodes, points, at_nodes):
    """The evaluation points and their spacing Delta (that of the nearest particle)."""
    if not isinstance(nodes, NodeSet):
        raise TypeError(f"nodes must be a sspheat.NodeSet, got {type(nodes).__name__}; "
                        "build one with sspheat.NodeSet(points, boundary) or sspheat.uniform_grid")
    if at_nodes is not None:
        if points is not None:
            raise ValueError("give points or at_nodes, not both")
        at_nodes = node_indices(at_nodes, len(nodes), "at_nodes")
        return nodes.points[at_nodes], nodes.spacing[at_nodes]
    if points is None:
        return nodes.points, nodes.spacing
    points = as_points(points, "points")
    return points, nodes.spacing[nodes.search.nearest(nodes.to_unit(points))[1]]


def _operators(nodes, points, spacing, combos, settings, units):
    """SSPH operators at ``points`` (with spacing Delta), in the points' units or, with
    ``units="normalised"``, as derivatives in the node set's normalised coordinates."""
    if len(points) == 0:
        empty = {name: sp.csr_matrix((0, len(nodes))) for name in combos}
        return SSPHOperators(empty, points, np.zeros(0), np.zeros(0, dtype=int), settings,
                             {"search": 0.0, "weights": 0.0, "matrices": 0.0})
    exponents = taylor_exponents(settings.order)
    unit_points = nodes.to_unit(points)
    radius = settings.support_factor * spacing / nodes.scale
    # derivative (a, b) in the points' units is the normalised one over scale^(a+b); the
    # scale is a power of two, so this is exact unless it under- or overflows
    to_points = 1.0 / nodes.scale if units == "points" else 1.0
    if units == "points":
        _check_representable(combos, radius / CUTOFF, nodes.scale)

    def rhs_of(h):
        return _right_hand_sides(combos, exponents, h / to_points)

    clock = {"search": 0.0, "weights": 0.0}

    def weights_of(idx, r):
        return _weights(nodes, unit_points[idx], r, exponents, rhs_of, settings, clock)

    # scipy stores indices as int32 where they fit; giving it int32 saves copies
    index_type = np.int32 if len(nodes) < np.iinfo(np.int32).max else np.int64
    rows, counts, cols, vals, grown = _sound_entries(
        points, radius, spacing, nodes.scale, settings, len(exponents), weights_of, index_type)

    start = time.perf_counter()
    matrices = _csr_matrices(rows, counts, cols, vals, (len(points), len(nodes)), combos)
    clock["matrices"] = time.perf_counter() - start
    return SSPHOperators(matrices, points, radius * nodes.scale, np.flatnonzero(grown), settings,
                         clock)
