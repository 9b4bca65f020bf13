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
ENTRIES_PER_POINT = 24
"""First guess of the operators' entries per point (17-18 measured on scattered nodes at
d = 2, 13 on grids): the buffers of :class:`_Entries` start at this and grow by half."""


class _Entries:
    """The operators' entries, batch after batch, in buffers that grow geometrically.

    Kept as one list of small arrays per batch, they were interleaved on the heap with
    each batch's temporaries, and the heap kept their space after they were joined:
    on 10^6 scattered nodes the process then held 300 MB more for the rest of the solve
    (peak 1,604 MB instead of 1,376 MB). Large buffers are mapped and returned whole.
    """

    def __init__(self, n_points, n_values, index_type):
        self.size, self.rows_size = 0, 0
        self.rows = np.empty(n_points, dtype=np.int64)
        self.counts = np.empty(n_points, dtype=np.int64)
        capacity = max(n_points * ENTRIES_PER_POINT, 1)
        self.cols = np.empty(capacity, dtype=index_type)
        self.vals = np.empty((capacity, n_values))

    def append(self, rows, counts, cols, vals, at):
        """Add one batch: its sound rows, their entry counts, and the entries ``at`` of its
        columns and weights, flattened to one row per (point, neighbour).

        The entries are taken by index straight into the buffers: a boolean mask over the
        batch's (points, neighbours, operators) array took six times as long (24 ms
        against 4 ms per batch of 32,768 points). The weights with ``mode="clip"`` (``at``
        is in range by construction): with the default ``"raise"`` numpy takes into a
        temporary copy of ``out`` and copies it back, 14.3 ms against 3.5 ms for such a
        batch. The columns change type (int64 to the buffer's), which takes a temporary
        whatever the mode.
        """
        end = self.size + at.size
        if end > self.cols.size:
            capacity = max(end, self.cols.size + self.cols.size // 2)
            self.cols = _grown(self.cols, self.size, capacity)
            self.vals = _grown(self.vals, self.size, capacity)
        self.cols[self.size:end] = cols[at]
        np.take(vals, at, axis=0, out=self.vals[self.size:end], mode="clip")
        self.size = end
        stop = self.rows_size + rows.size
        self.rows[self.rows_size:stop], self.counts[self.rows_size:stop] = rows, counts
        self.rows_size = stop

    def arrays(self):
        """(rows, counts, cols, vals) of every batch so far, in the order added; the
        buffers are shrunk to them in place (a view would keep the spare capacity alive in
        the matrices built from it)."""
        self.cols.resize(self.size, refcheck=False)
        self.vals.resize((self.size, self.vals.shape[1]), refcheck=False)
        return self.rows[:self.rows_size], self.counts[:self.rows_size], self.cols, self.vals


def _grown(array, used, capacity):
    """A copy of ``array[:used]`` in a buffer of ``capacity`` rows."""
    bigger = np.empty((capacity,) + array.shape[1:], dtype=array.dtype)
    bigger[:used] = array[:used]
    return bigger


def _sound_entries(points, radius, spacing, scale, settings, n_terms, weights_of, index_type):
    """The operators' entries at every point, by batches of :data:`CHUNK` points, growing
    unsound supports by :data:`GROWTH_FACTOR` if ``settings.stencil_policy`` is "grow".

    ``radius`` (normalised, per point) is grown in place. Returns (rows, counts,
    cols, vals, grown): the sound rows batch after batch, their entry counts, columns
    and weights (one row of ``vals`` per entry, one column per operator); and a boolean
    mask of the points whose support was grown.
    """
    entries = None
    grown = np.zeros(len(points), dtype=bool)
    pending = np.arange(len(points))
    for step in range(MAX_GROWTH_STEPS + 1):
        unsound = []
        for start in range(0, pending.size, CHUNK):
            idx = pending[start:start + CHUNK]
            sound, nbrs, inside, w, positive = weights_of(idx, radius[idx])
            keep = inside & sound[:, None]
            if entries is None:   # the number of operators is known from the first batch
                entries = _Entries(len(points), w.shape[-1], index_type)
            entries.append(idx[sound], keep.sum(axis=1)[sound], nbrs.reshape(-1),
                           w.reshape(-1, w.shape[-1]), np.flatnonzero(keep))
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
    return (*entries.arrays(), grown)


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
