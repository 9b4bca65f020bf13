"""Adaptive quadrature over triangles of an integrand that may jump inside them.

Forcing by averaging (:mod:`sspheat.equations.forcing`) integrates a source that is given
as a black-box callable and may be discontinuous anywhere. :func:`integrate` sums, for
every owner (a node's cell or support), the integrals over its triangles, splitting a
triangle into four (at its edge midpoints) wherever two rules on it disagree:

- the accepted value is a degree-4 rule with six points strictly inside the triangle
  (:data:`OPEN_RULE`), so a jump along a triangle's edge is integrated exactly;
- the error estimate is its difference from a degree-3 rule on the vertices, edge midpoints
  and centroid (:data:`CLOSED_RULE`), pulled towards the centroid by :data:`INSET` so that
  these points too lie inside. A straight jump through a triangle separates its vertices,
  so some of the 13 points always see either side, and for a two-valued integrand the two
  rules agree only if all 13 values are equal.

The integrand is a field f times a weight w >= 0 (1 by default). A triangle t of owner o is
accepted when the estimate is at most ``tolerance * scale_o * sqrt(area_t * area_o)``
(``scale_o`` the largest |f| times the largest w sampled on the owner's first level,
``area_o`` the owner's area): along a curve of jumps the number of cut triangles doubles at
each level while their areas shrink fourfold, so the accepted errors add up to about
``tolerance * scale_o * area_o``, and a triangle refined :func:`max_depth` times is
accepted, within that budget. An integrand that needs refinement over a whole area (one
that is not piecewise smooth at the scale of the triangles) is refused once the active
triangles exceed :data:`MAX_ACTIVE`, and one whose estimates left at the last level exceed
its owner's budget (a pole) is refused too.

Examples
--------
The area of the unit square below the line x + 2 y = 1, which cuts both triangles, to the
tolerance; and a field that jumps along the triangles' shared edge, exactly:

>>> import numpy as np
>>> square = np.array([[[0, 0], [1, 0], [1, 1]], [[0, 0], [1, 1], [0, 1]]], float)
>>> def below(points, owner):
...     return np.where(points[:, 0] + 2 * points[:, 1] < 1.0, 1.0, 0.0)
>>> area = integrate(square, np.zeros(2, int), 1, below, 1e-4)[0, 0]
>>> bool(abs(area - 0.25) < 1e-4)
True
>>> def left(points, owner):
...     return np.where(points[:, 0] > points[:, 1], 2.0, 0.0)
>>> round(float(integrate(square, np.zeros(2, int), 1, left, 1e-4)[0, 0]), 12)
1.0
"""

import numpy as np

INSET = 2.0 ** -20
"""Fraction by which the points of :data:`CLOSED_RULE` are pulled towards the centroid: a
jump closer than about this fraction of a triangle's size to its edge goes unseen (an
error of at most about this fraction of the triangle's integral), and one along the edge
is not mistaken for a jump inside."""
_OPEN_ORBITS = ((0.445948490915965, 0.223381589678011), (0.091576213509771, 0.109951743655322))
"""Barycentric orbits (a, a, 1 - 2a) and weights of the degree-4 six-point rule (Strang and
Fix; Dunavant's rule 4)."""


def _orbits(orbits):
    points, weights = [], []
    for a, w in orbits:
        for k in range(3):
            point = np.full(3, a)
            point[k] = 1.0 - 2.0 * a
            points.append(point)
            weights.append(w)
    return np.array(points), np.array(weights)


OPEN_RULE = _orbits(_OPEN_ORBITS)
"""(barycentric points (6, 3), weights (6,)) of the accepted rule, weights summing to 1."""


def _closed_rule():
    vertices = np.eye(3)
    midpoints = (vertices + np.roll(vertices, -1, axis=0)) / 2.0
    points = np.vstack([vertices, midpoints, np.full((1, 3), 1.0 / 3.0)])
    points = (1.0 - INSET) * points + INSET / 3.0
    return points, np.array([3.0] * 3 + [8.0] * 3 + [27.0]) / 60.0


CLOSED_RULE = _closed_rule()
"""(barycentric points (7, 3), weights (7,)) of the estimating rule: vertices 3/60, edge
midpoints 8/60, centroid 27/60 (degree 3), inset by :data:`INSET`."""
_POINTS = np.vstack([OPEN_RULE[0], CLOSED_RULE[0]])
MAX_ACTIVE = 2 ** 22
"""Most triangles one level of refinement may hold beyond four times the first level's."""
CHUNK = 2 ** 15
"""Triangles evaluated at once (13 integrand points each): bounds the memory in use."""


def max_depth(tolerance):
    """Levels of refinement a triangle may get: enough that the 2^depth triangles along a
    jump, each of area 4^-depth of the first, hold at most ``tolerance`` of an owner's area.

    >>> max_depth(1e-3)
    12
    """
    return int(np.ceil(np.log2(1.0 / tolerance))) + 2


def integrate(triangles, owner, owners, integrand, tolerance, where=str):
    """The integral of ``integrand`` over each owner's triangles, refined where it jumps.

    Parameters
    ----------
    triangles : ndarray, shape (K, 3, 2)
        Vertices in the integrand's coordinates; triangles of zero area are allowed.
    owner : ndarray of int, shape (K,)
        The owner of each triangle, in ``range(owners)``.
    owners : int
    integrand : callable
        ``integrand(points, owner)`` with points of shape (P, 2) and the owner of each:
        values f of shape (P,) or (P, C), or a pair (f, w) with weights w >= 0 of shape
        (P,), whose integrals ``int w f`` are wanted; finite.
    tolerance : float
        Relative error budget of an owner's integral (see the module's description).
    where : callable
        ``where(k)`` names owner k in error messages (by default its number).

    Returns
    -------
    ndarray, shape (owners, C)
        ``C = 1`` for a scalar integrand.

    Raises
    ------
    ValueError
        If the integrand returns non-finite values, needs refining over whole areas (more
        than :data:`MAX_ACTIVE` triangles beyond four times the first level's), or has not
        settled within the budget after :func:`max_depth` levels (it is unbounded).
    """
    triangles = np.asarray(triangles, float)
    owner = np.asarray(owner)
    areas = triangle_areas(triangles)
    owner_area = np.bincount(owner, weights=areas, minlength=owners)
    values, estimates, peaks = _evaluate(triangles, owner, areas, integrand, where)
    scale = np.zeros((owners, values.shape[1]))
    np.maximum.at(scale, owner, peaks)
    total = np.zeros((owners, values.shape[1]))
    limit = 4 * len(triangles) + MAX_ACTIVE
    depth = max_depth(tolerance)
    for level in range(depth + 1):
        budget = tolerance * scale[owner] * np.sqrt(areas * owner_area[owner])[:, None]
        done = np.all(estimates <= budget, axis=1)
        if level == depth:
            _check_settled(estimates[~done], owner[~done], tolerance * scale
                           * owner_area[:, None], depth, where)
            done[:] = True
        for c in range(values.shape[1]):
            total[:, c] += np.bincount(owner[done], weights=values[done, c], minlength=owners)
        if done.all():
            break
        triangles, owner = _children(triangles[~done]), np.repeat(owner[~done], 4)
        if len(triangles) > limit:
            raise ValueError(f"the integrand still needs refining on {len(triangles) // 4:,} "
                             f"triangles after {level + 1} level(s) (the first in "
                             f"{where(int(owner[0]))}): it varies on scales below the cells "
                             "over whole areas, not only along curves of jumps; a source to "
                             "average must be piecewise smooth at the scale of the node spacing")
        areas = triangle_areas(triangles)
        values, estimates, _ = _evaluate(triangles, owner, areas, integrand, where)
    return total


def _check_settled(estimates, owner, budget, depth, where):
    """Raise if the estimates left on an owner's last level exceed its whole budget: along
    a curve of bounded jumps they add up to a quarter of it at most (see :func:`max_depth`)."""
    left = np.zeros_like(budget)
    for c in range(budget.shape[1]):
        left[:, c] = np.bincount(owner, weights=estimates[:, c], minlength=len(budget))
    over = np.flatnonzero(np.any(left > budget, axis=1))
    if over.size:
        raise ValueError(f"the integral over {where(int(over[0]))} has not settled after "
                         f"{depth} levels of refinement ({over.size} in all): the "
                         "integrand looks unbounded there; a source to average must be "
                         "bounded (a jump is fine, a pole is not)")


def triangle_areas(triangles):
    """Areas of triangles given as vertices of shape (K, 3, 2)."""
    edges = triangles[:, 1:] - triangles[:, :1]
    return 0.5 * np.abs(edges[:, 0, 0] * edges[:, 1, 1] - edges[:, 0, 1] * edges[:, 1, 0])


def _evaluate(triangles, owner, areas, integrand, where):
    """The open rule's integrals of w f, the estimates |open - closed| and the largest
    |f| times the largest w on each triangle, chunk by chunk: arrays of shape (K, C)."""
    values, estimates, peaks = [], [], []
    for start in range(0, len(triangles), CHUNK):
        part = slice(start, start + CHUNK)
        points = np.matmul(_POINTS, triangles[part]).reshape(-1, 2)
        owners = np.repeat(owner[part], len(_POINTS))
        f, w = _weighted(integrand(points, owners), len(points))
        f, w = f.reshape(-1, len(_POINTS), f.shape[1]), w.reshape(-1, len(_POINTS), 1)
        open_sum = np.matmul(OPEN_RULE[1], (w * f)[:, :6])
        closed_sum = np.matmul(CLOSED_RULE[1], (w * f)[:, 6:])
        if not np.isfinite(closed_sum - open_sum).all():   # any NaN or inf reaches the sums
            bad = ~np.isfinite(closed_sum - open_sum).all(axis=1)
            raise ValueError(f"the integrand is not finite in "
                             f"{where(int(owner[part][np.argmax(bad)]))}: a source to average "
                             "must be finite everywhere in the domain")
        values.append(areas[part, None] * open_sum)
        estimates.append(areas[part, None] * np.abs(open_sum - closed_sum))
        peaks.append(np.abs(f).max(axis=1) * w.max(axis=1))
    return np.concatenate(values), np.concatenate(estimates), np.concatenate(peaks)


def _weighted(result, count):
    """An integrand's values (count, C) and weights (count,), from f or (f, w)."""
    f, w = result if isinstance(result, tuple) else (result, None)
    f = np.asarray(f, float).reshape(count, -1)
    return f, np.ones(count) if w is None else np.asarray(w, float).reshape(count)


def _children(triangles):
    """Each triangle split into four at its edge midpoints: shape (4 K, 3, 2)."""
    a, b, c = triangles[:, 0], triangles[:, 1], triangles[:, 2]
    ab, bc, ca = (a + b) / 2.0, (b + c) / 2.0, (c + a) / 2.0
    return np.stack([np.stack(t, axis=1) for t in ((a, ab, ca), (ab, b, bc), (ca, bc, c),
                                                   (ab, bc, ca))], axis=1).reshape(-1, 3, 2)
