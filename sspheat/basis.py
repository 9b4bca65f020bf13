"""SSPH basis: weights that map nodal values to estimates of a function and its derivatives.

For an evaluation point x with particles j in its support, SSPH fits the
Taylor polynomial ``f(xi) = P(xi - x) Q(x)`` in the weighted least-squares
sense of Eqs. (5)-(8): ``C Q = D F`` with ``C = sum_j W_j P_j^T P_j`` and
``D = [W_j P_j^T]``. The estimate of a derivative with Taylor index r is row r
of ``K = C^-1 D``; because C is symmetric, row ``c^T K`` equals
``W_j P_j . z`` with ``z = C^-1 c``, one small solve per point and operator.

Offsets are scaled by the smoothing length h before P is formed (which
leaves K unchanged in exact arithmetic and keeps C well conditioned); the
derivative of order (a, b) is then ``a! b! Q_(a,b) / h^(a+b)``.

Examples
--------
>>> import numpy as np, sspheat
>>> nodes = sspheat.uniform_grid(9, 9)
>>> ops = sspheat.ssph_operators(nodes, nodes.points[~nodes.boundary], derivatives=("laplacian",))
>>> f = nodes.points[:, 0] ** 2 + 3 * nodes.points[:, 1] ** 2
>>> np.allclose(ops["laplacian"] @ f, 8.0)
True
"""

import numbers
import time
from dataclasses import dataclass, field, fields
from math import factorial

import numpy as np
import scipy.sparse as sp

from ._validation import as_points, integer_at_least, node_indices, one_of, positive_number
from .kernels import CUTOFF, get_kernel
from .nodes import NodeSet
from .stencils import find_stencils

NAMED_DERIVATIVES = {
    "value": {(0, 0): 1.0},
    "dx": {(1, 0): 1.0},
    "dy": {(0, 1): 1.0},
    "dxx": {(2, 0): 1.0},
    "dyy": {(0, 2): 1.0},
    "dxy": {(1, 1): 1.0},
    "laplacian": {(2, 0): 1.0, (0, 2): 1.0},
}
"""Operators by name, as linear combinations of partial derivatives (a, b) = d^(a+b)/dx^a dy^b."""

STENCIL_POLICIES = ("raise", "grow")
GROWTH_FACTOR = 1.1
"""Factor by which ``stencil_policy="grow"`` enlarges an unsound support at each step."""
MAX_GROWTH = 10.0
"""A support is never grown beyond this multiple of its initial radius."""
MAX_GROWTH_STEPS = int(np.ceil(np.log(MAX_GROWTH) / np.log(GROWTH_FACTOR)))
"""Growth steps from the initial radius to :data:`MAX_GROWTH` times it: the bound of every
growth loop."""
DEFAULT_SUPPORT_FACTOR = 2.0
"""d = 2: the paper's h = Delta (support radius 2 Delta)."""
CHUNK = 32768
"""Points processed at once: bounds the memory of the batched small matrices."""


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


def taylor_exponents(order):
    """Exponents (a, b) of the 2D Taylor terms ``dx^a dy^b`` up to total degree ``order``.

    >>> taylor_exponents(2)
    [(0, 0), (1, 0), (0, 1), (2, 0), (1, 1), (0, 2)]
    """
    return [(m - b, b) for m in range(order + 1) for b in range(m + 1)]


class StencilError(ValueError):
    """A point's support holds too few particles, or they give an ill-conditioned C.

    Attributes
    ----------
    index : int
        The point whose stencil failed: a row of the operator, or a node index
        when raised by :func:`sspheat.solve_poisson`.
    point : tuple of float
        Its coordinates.
    neighbours : int
        How many particles had a positive weight in its support.
    sufficient_support_factor : float or None
        A support factor that gives this point a sound stencil, if one was found.
    """

    def __init__(self, index, point, neighbours, sufficient_support_factor, detail,
                 what="evaluation point"):
        self.index, self.point, self.neighbours = index, point, neighbours
        self.sufficient_support_factor, self.detail, self.what = (
            sufficient_support_factor, detail, what)
        super().__init__(f"{what} {index} at ({point[0]:.6g}, {point[1]:.6g}) {detail}")

    def relabel(self, index, what):
        """The same error, naming the point by another index (e.g. its node number)."""
        return StencilError(index, self.point, self.neighbours, self.sufficient_support_factor,
                            self.detail, what)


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


def _resolve_derivatives(derivatives, order):
    """The requested derivatives as {name: {(a, b): coefficient}}, checked against ``order``."""
    if isinstance(derivatives, str):
        derivatives = (derivatives,)
    combos = {}
    for d in derivatives:
        if isinstance(d, str):
            if d not in NAMED_DERIVATIVES:
                raise ValueError(f"unknown derivative {d!r}; choose from "
                                 f"{', '.join(map(repr, NAMED_DERIVATIVES))} or give an "
                                 "exponent pair (a, b) for d^(a+b)/dx^a dy^b")
            combos[d] = NAMED_DERIVATIVES[d]
        else:
            pair = tuple(d) if isinstance(d, (tuple, list)) else ()
            if len(pair) != 2 or not all(isinstance(v, numbers.Integral) and not
                                         isinstance(v, bool) and v >= 0 for v in pair):
                raise ValueError(f"derivative {d!r} must be a name or a pair (a, b) of "
                                 "non-negative integers, for d^(a+b)/dx^a dy^b")
            combos[tuple(int(v) for v in pair)] = {tuple(int(v) for v in pair): 1.0}
    if not combos:
        raise ValueError("derivatives is empty: name at least one operator")
    for name, combo in combos.items():
        too_high = [e for e in combo if sum(e) > order]
        if too_high:
            raise ValueError(f"derivative {name!r} needs Taylor order {sum(too_high[0])}, "
                             f"but order={order}; raise order")
    return combos


def _right_hand_sides(combos, exponents, h):
    """Per point, the vectors c with ``c . Q`` = each requested derivative: shape (n, T, R)."""
    rhs = np.zeros((h.size, len(exponents), len(combos)))
    for r, combo in enumerate(combos.values()):
        for (a, b), coeff in combo.items():
            t = exponents.index((a, b))
            rhs[:, t, r] = coeff * factorial(a) * factorial(b) / h ** (a + b)
    return rhs


def _taylor_terms(offsets, exponents):
    """P: the Taylor terms dx^a dy^b of each offset, shape offsets.shape[:-1] + (T,)."""
    order = max(a + b for a, b in exponents)
    dx = [np.ones(offsets.shape[:-1])]
    dy = [np.ones(offsets.shape[:-1])]
    for _ in range(order):
        dx.append(dx[-1] * offsets[..., 0])
        dy.append(dy[-1] * offsets[..., 1])
    return np.stack([dx[a] * dy[b] for a, b in exponents], axis=-1)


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
    from ._compiled import ssph_weights   # compiled on first use, then cached on disk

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
        ``support_factor`` (2.0), ``order`` (2), ``stencil_policy`` ("raise"),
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
    rows, counts, cols, vals = [], [], [], []
    grown = np.zeros(len(points), dtype=bool)
    pending = np.arange(len(points))
    for step in range(MAX_GROWTH_STEPS + 1):
        unsound = []
        for start in range(0, pending.size, CHUNK):
            idx = pending[start:start + CHUNK]
            sound, nbrs, inside, w, positive = weights_of(idx, radius[idx])
            keep = inside & sound[:, None]
            rows.append(idx[sound])
            counts.append(keep.sum(axis=1)[sound])
            cols.append(nbrs[keep].astype(index_type))
            vals.append(w[keep])
            if not sound.all():
                if settings.stencil_policy == "raise":
                    bad = int(np.flatnonzero(~sound)[0])
                    raise _stencil_error(int(idx[bad]), points, radius, spacing / nodes.scale,
                                         settings, int(positive[bad]), len(exponents),
                                         weights_of, nodes.scale)
                unsound.append(idx[~sound])
        pending = np.concatenate(unsound) if unsound else pending[:0]
        if not pending.size:
            break
        grown[pending] = True
        radius[pending] *= GROWTH_FACTOR
    if pending.size:
        i = int(pending[0])
        raise StencilError(
            i, tuple(float(v) for v in points[i]), 0, None,
            f"has no sound SSPH stencil even with its support grown {MAX_GROWTH:g}-fold "
            f"({pending.size} point(s) in all); check for collinear or isolated particles near it")

    start = time.perf_counter()
    matrices = _csr_matrices(rows, counts, cols, vals, (len(points), len(nodes)), combos)
    clock["matrices"] = time.perf_counter() - start
    return SSPHOperators(matrices, points, radius * nodes.scale, np.flatnonzero(grown), settings,
                         clock)


def _csr_matrices(rows, counts, cols, vals, shape, names):
    """CSR operators from per-batch rows, their entry counts, columns and values.

    Each row's entries are contiguous in its batch, and every row occurs once,
    so ordering the rows is enough: no COO sort or duplicate summation.
    """
    rows, counts = np.concatenate(rows), np.concatenate(counts)
    cols, vals = np.concatenate(cols), np.concatenate(vals)
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    order = np.argsort(rows, kind="stable")
    if not np.array_equal(order, np.arange(order.size)):   # grown rows came later
        new_starts = np.cumsum(counts[order]) - counts[order]
        entry = np.repeat(starts[order] - new_starts, counts[order]) + np.arange(cols.size)
        cols, vals = cols[entry], vals[entry]
    # indptr and indices of one type, or scipy copies both
    index_type = cols.dtype if cols.size < np.iinfo(np.int32).max else np.int64
    cols = cols.astype(index_type, copy=False)
    indptr = np.zeros(shape[0] + 1, dtype=index_type)
    indptr[rows[order] + 1] = counts[order]
    indptr = np.cumsum(indptr, dtype=index_type)
    # each matrix owns its index arrays: scipy sorts them in place (abs(), max()), which
    # would scramble every other operator sharing them
    return {name: sp.csr_matrix((np.ascontiguousarray(vals[:, r]), cols if r == 0 else cols.copy(),
                                 indptr if r == 0 else indptr.copy()), shape=shape)
            for r, name in enumerate(names)}


def _stencil_error(i, points, radius, spacing, settings, positive, n_terms, weights_of, scale):
    """A StencilError for point i that says how large a support would do (radius and
    spacing in normalised coordinates, reported in the points' units)."""
    sufficient = None
    for step in range(1, MAX_GROWTH_STEPS + 1):
        trial = radius[i] * GROWTH_FACTOR**step
        if weights_of(np.array([i]), np.array([trial]))[0][0]:
            sufficient = trial / spacing[i]
            break
    hint = (f"support_factor >= {sufficient:.3g} would suffice for it"
            if sufficient is not None else f"no support up to {MAX_GROWTH:g}x larger suffices")
    return StencilError(
        i, tuple(float(v) for v in points[i]), positive, sufficient,
        f"has {positive} particle(s) with positive weight in its support of radius "
        f"{radius[i] * scale:.4g} (support_factor {settings.support_factor:g} x spacing "
        f"{spacing[i] * scale:.4g}), or they lie so that C is singular; a {n_terms}-term SSPH "
        f"fit needs at least {n_terms} in general position. {hint}; or pass "
        "stencil_policy='grow' to grow unsound supports automatically.")
