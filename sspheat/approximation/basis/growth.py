"""What to do with an unsound stencil: raise, or grow that point's support until it is sound."""

import numpy as np

from .errors import StencilError

GROWTH_FACTOR = 1.1
"""Factor by which ``stencil_policy="grow"`` enlarges an unsound support at each step."""
MAX_GROWTH = 10.0
"""A support is never grown beyond this multiple of its initial radius."""
MAX_GROWTH_STEPS = int(np.ceil(np.log(MAX_GROWTH) / np.log(GROWTH_FACTOR)))
"""Growth steps from the initial radius to :data:`MAX_GROWTH` times it: the bound of every
growth loop."""
CHUNK = 32768
"""Points processed at once: bounds the memory of the batched small matrices."""


def _sound_entries(points, radius, spacing, scale, settings, n_terms, weights_of, index_type):
    """The operators' entries at every point, by batches of :data:`CHUNK` points, growing
    unsound supports by :data:`GROWTH_FACTOR` if ``settings.stencil_policy`` is "grow".

    ``radius`` (normalised, per point) is grown in place. Returns (rows, counts,
    cols, vals, grown): per batch, its sound rows, their entry counts, columns
    and weights; and a boolean mask of the points whose support was grown.
    """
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
                    raise _stencil_error(int(idx[bad]), points, radius, spacing / scale,
                                         settings, int(positive[bad]), n_terms,
                                         weights_of, scale)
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
            f"({pending.size} point(s) in all); check for collinear or isolated particles near "
            f"it. An order-{settings.order} fit also needs {settings.order + 1} distinct "
            "coordinates along each axis: a grid needs that many nodes a side, or a lower order")
    return rows, counts, cols, vals, grown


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
