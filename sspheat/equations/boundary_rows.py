"""Boundary rows of the SSPH collocation system for Neumann and Robin conditions.

Every flux condition is ``dT/dn + alpha T = g`` (:mod:`sspheat.conditions`);
its row at a boundary node is ``n . (Q2, Q3) + alpha T_i = g``, n the outward
normal (``NodeSet.normals``) and (Q2, Q3) the SSPH estimate of the gradient.
:func:`boundary_parts` splits the boundary nodes into Dirichlet and flux ones
(with the corner rule below); :func:`constrained_gradient` builds the default
rows, :func:`ghost_particles` adds the fictitious nodes of ``flux_rows="ghost"``,
:func:`node_rows` the operators of the other rows, and :func:`flux_matrix` the rows.

Corners
-------
A node generator gives a corner (a polygon vertex) the tag of the edge that
leaves it counterclockwise and the bisector of the two edges' normals (see
:mod:`sspheat.domains`). Where two edges meet at a corner the rule is:

- a corner between a Dirichlet part and a flux part is Dirichlet, with the
  data of the Dirichlet part at the corner (as the Dirichlet nodes of finite
  elements include the end points of Dirichlet facets);
- a flux corner imposes the condition of its own tag with the normal of its
  own edge, not the bisector: the data of a condition are the normal
  derivative along that edge, and the bisector's normal derivative is a
  different quantity (for a 90 degree corner, ``(g_1 + g_2) / sqrt 2`` minus
  the Robin terms).
- a flux corner within one tag (both its nearest boundary nodes carry its
  tag) imposes the sum of the two edges' conditions, each with its edge's
  normal and its data taken as the limit along that edge (see
  :func:`_within_tag_corner`). The bisector's datum (a manufactured
  solution's at a vertex) with one edge's normal gave 6.5 % on the L-shape
  with a Neumann re-entrant corner (92 % with seed 1); one edge's normal with
  that edge's datum, 0.016 % but condition numbers 100 times larger and
  errors of 0.24 % with seed 1 (the neighbours of a re-entrant corner lie on
  both sides of either edge's normal); the sum, 0.0040 and 0.0056 %
  (FEM P1 on the same nodes: 0.011 %).

The corners are the node set's own (``NodeSet.corners``: the domain's
vertices, which :func:`sspheat.scattered_nodes` and the grids mark) where it
has them. A regular 36- to 64-gon with a tag per edge, whose 170-178 degree
vertices the geometric rule below misses, gave 1.2-3.3 % on a quadratic with
that rule and is exact with the known corners. Without them (``corners=None``,
such as :func:`sspheat.mesh_nodes`), the documented geometric rule decides: a
boundary node is a corner where its normal is more than :data:`CORNER_ANGLE`
away from perpendicular to both chords to its two nearest boundary nodes (a
vertex of interior angle below 120 degrees keeps the bisector; a circle needs
at least 7 nodes not to look like a polygon), or more than
:data:`TAG_CORNER_ANGLE` where the tag changes. Either way, a corner's edge
normal is the perpendicular of the chord to its nearest boundary node of the same tag. Not
handling corners so costs much: on the unit square with mixed edges (see
:func:`sspheat.solve_poisson`), the bisector and each corner's own tag gave
Eq. (15) errors of 2.0, 0.76, 0.40, 0.15 % against 0.56, 0.15, 0.037, 0.0087 %.
"""

from typing import NamedTuple

import numpy as np
import scipy.sparse as sp
from scipy.spatial import cKDTree

from ..approximation.basis import StencilError, _operators, _resolve_derivatives
from .conditions import conditions_for
from .._validation import evaluate_field
from ..geometry.nodes import NodeSet

FLUX_ROWS = ("ghost", "constrained", "plain")
"""How Neumann and Robin nodes are treated (see :func:`sspheat.solve_poisson`)."""
CORNER_ANGLE = np.radians(30.0)
"""A boundary node whose normal is this far from perpendicular to the chords to both its
nearest boundary nodes is a corner (interior angle below 180 - 2 * 30 = 120 degrees)."""
SIDE_NEIGHBOURS = 8
"""Nearest nodes whose directions from a flux node tell the inner side of its boundary."""
MAX_OUTWARD_SIDE = 0.15
"""Largest component along a flux node's normal of the mean unit offset to its
:data:`SIDE_NEIGHBOURS` nearest nodes. Measured with the generated normals (the largest over
a node set's boundary nodes; seeds 0 and 1, spacings 0.1-0.0125): -0.08 to -0.33 on
scattered nodes of the rectangle, disc, annulus (also 0.9-1), L-shape, plate with a hole
and a triangle, +0.037 on a 10-pointed star (a node next to a sharp re-entrant vertex),
-0.43 to -0.65 on uniform grids (3x3 to 65x65), -0.30 on a perturbed grid (45 %), -0.04 to
-0.54 on mesh vertices (scikit-fem square, disc, L-shape), 0 where all the neighbours lie
on the boundary line (uniform_grid(5, 100)); flipped normals give about -1 times these."""
SMOOTH_CHORD_ANGLE = np.radians(150.0)
"""The chords from a flux node to its two nearest boundary nodes make at least this angle
where the boundary is smooth there (measured: at least 168.7 degrees on the generated
circles from spacing 0.1 of the radius, 180 on straight edges; corners 20-90, and nodes next
to acute vertices whose two nearest boundary nodes lie on the same side)."""
MAX_NORMAL_TILT = np.radians(0.5)
"""Largest angle between a flux node's normal and the perpendicular of the boundary there
(from its two nearest boundary nodes, where their chords make :data:`SMOOTH_CHORD_ANGLE` or
more). Measured on the generated normals of the node sets of :data:`MAX_OUTWARD_SIDE`:
below 0.01 degrees; radial normals on unevenly spaced circle nodes give about a quarter of
the difference of the two chords' angles at the centre (0.7 degrees at spacings 0.1 R and
0.05 R); rotated normals cost much more than their angle suggests (a re-run of the hostile
probe: 5, 10, 14 degrees on a Robin disc gave 1.25, 2.5, 3.55 % instead of 0.117 %; 3 to 10
degrees on a Neumann edge of the square 24 to 85 times the error, and 1-1.9 degrees still
14-28 times FEM P1's), hence a small bound on straight boundaries; where the boundary bends
between the two chords, half the bend is allowed on top (:func:`check_normal_directions`),
which covers the circles' uneven spacing and polygon vertices without a node."""
MAX_DOMAIN_NORMAL_TILT = np.radians(0.2)
"""Largest angle between a flux node's normal and the outward normal of the node set's
``domain`` there, where the node set has one (corners aside). The generated normals are
exact to rounding; the chord test above must allow half the bend between nodes, so on the
disc at spacing 0.05 it accepted normals rotated by up to 1.9 degrees, which cost 1.2, 1.5,
1.8, 2.3, 3.3 and 4.2 times the correct normals' error (Robin, exp(x*y), 0.117 %) at 0.3, 0.5,
0.7, 1, 1.5 and 1.9 degrees; on the square's Neumann top, 0.3 and 0.5 degrees cost 1.5 and
3.1 times (0.031 %)."""
EDGE_LIMIT_STEP = 1e-3
"""The data of a flux corner within one tag are taken along its edge, at this fraction and
twice it of the chord to the next node of that edge (see :func:`_edge_limit`)."""
TAG_CORNER_ANGLE = np.radians(5.0)
"""Without known corners (``NodeSet.corners`` None), where the tag changes a node is a corner
already at this angle (an interior angle below 170 degrees): the vertices of regular polygons
with up to about 30 sides, while a circle split into two tags needs nodes at most 0.17 of its
radius apart not to look like one."""
GHOST_DISTANCE = 0.5
"""A ghost node sits this many spacings Delta outside its boundary node, along the normal."""
GHOST_MIN_DISTANCE = 0.5
"""A ghost node closer than this many spacings Delta to a node or an earlier ghost (at a
re-entrant corner, the ghosts of the two edges meet) is left out; its boundary node then
carries the flux row alone."""


class BoundaryParts(NamedTuple):
    """The boundary nodes split by the kind of their condition (after the corner rule).

    Attributes
    ----------
    dirichlet : ndarray of int
        Nodes with ``T = t_bar``.
    t_bar : ndarray
        Their temperatures.
    flux : ndarray of int
        Nodes with ``n . grad T + alpha T = g``.
    normals, alpha, g : ndarray, shapes (F, 2), (F,), (F,)
        At the flux nodes: the normal of the row (a corner's edge normal), the
        Robin coefficient (0 for Neumann) and the data.
    corners : ndarray of int
        The boundary nodes found to be corners (see the module's notes).
    """

    dirichlet: np.ndarray
    t_bar: np.ndarray
    flux: np.ndarray
    normals: np.ndarray
    alpha: np.ndarray
    g: np.ndarray
    corners: np.ndarray


def boundary_parts(nodes, boundary):
    """Resolve ``boundary`` (a callable or a mapping {tag: condition}) over the boundary nodes.

    Parameters
    ----------
    nodes : NodeSet
    boundary : callable or mapping
        See :func:`sspheat.conditions.conditions_for`.

    Returns
    -------
    BoundaryParts

    Raises
    ------
    ValueError
        A tag without a condition or a condition without a tag, no condition
        fixing the temperature level, non-finite data, or flux nodes without
        normals.

    Examples
    --------
    >>> import sspheat
    >>> nodes = sspheat.uniform_grid(4, 4)
    >>> parts = boundary_parts(nodes, {"left": sspheat.Dirichlet(0.0),
    ...                                "bottom": sspheat.Dirichlet(0.0),
    ...                                "right": sspheat.Insulated(),
    ...                                "top": sspheat.Robin(1.0, 2.0)})
    >>> parts.flux.tolist(), parts.normals.tolist()   # the corner (1, 1) is "top": normal (0, 1)
    ([7, 11, 13, 14, 15], [[1.0, 0.0], [1.0, 0.0], [0.0, 1.0], [0.0, 1.0], [0.0, 1.0]])
    >>> parts.dirichlet.tolist()   # the corners (1, 0) and (0, 1) meet a Dirichlet edge
    [0, 1, 2, 3, 4, 8, 12]
    """
    edge = np.flatnonzero(nodes.boundary)
    tags = nodes.tags[edge]
    conditions = conditions_for(boundary, tags.tolist())
    if callable(boundary) and not isinstance(boundary, dict):
        # Dirichlet everywhere: one evaluation, as solve_poisson always did
        t_bar = evaluate_field(boundary, *nodes.points[edge].T, "dirichlet")
        return BoundaryParts(edge, t_bar, edge[:0], np.zeros((0, 2)), np.zeros(0), np.zeros(0),
                             edge[:0])
    kind = np.array([conditions[t].kind for t in tags.tolist()])
    flux = kind != "dirichlet"
    normals = nodes.normals[edge].copy()
    # the nodes' own normals first: the corner rule builds on them
    check_normal_directions(nodes, edge[flux & ~np.isnan(normals).any(axis=1)])
    known = None if nodes.corners is None else nodes.corners[edge]
    corners, edge_normals, dirichlet_neighbour, along = _corners(nodes.points[edge], tags,
                                                                 normals, kind == "dirichlet",
                                                                 known)
    normals[corners] = edge_normals
    # a flux corner next to a Dirichlet part takes that part's condition
    owner = tags.astype(object)
    takes_over = corners[flux[corners] & (dirichlet_neighbour >= 0)]
    owner[takes_over] = tags[dirichlet_neighbour[flux[corners] & (dirichlet_neighbour >= 0)]]
    flux[takes_over] = False
    _check_normals(nodes, edge[flux], normals[flux])
    values = np.empty(edge.size)
    alpha = np.zeros(edge.size)
    for tag in sorted(set(owner.tolist())):
        at = np.flatnonzero(owner == tag)
        values[at] = conditions[tag].data(*nodes.points[edge[at]].T)
        alpha[at] = conditions[tag].alpha
    # a corner within one tag: the sum of its edges' conditions, each as the limit along it
    within = (along[:, 0] >= 0) & flux[corners]
    if within.any():
        at, ends = corners[within], along[within]
        values[at], spread = _within_tag_corner(conditions, tags[at], nodes.points[edge[at]],
                                                nodes.points[edge[ends]], normals[at])
        alpha[at] /= spread
    return BoundaryParts(edge[~flux], values[~flux], edge[flux], normals[flux], alpha[flux],
                         values[flux], edge[corners])


def _corners(points, tags, normals, is_dirichlet, known=None):
    """Corners among the boundary nodes and the normals of their rows.

    The corners are ``known`` (a mask over ``points``, the node set's own
    ``corners``) where given, else those of the geometric rule (the module's notes).

    Returns the corners' positions in ``points``; their row normals (the
    own edge's normal at a corner between tags, the normalised sum of both
    edges' normals at a corner within one tag); for each the position of a
    Dirichlet node next to it (-1 if none); and, shape (C, 2), the positions of
    the two nodes along its edges for a corner within one tag (-1 for the others).
    """
    none = np.zeros(0, dtype=int)
    if len(points) < 3 or np.isnan(normals).any(axis=1).all():
        return none, np.zeros((0, 2)), none, np.zeros((0, 2), dtype=int)
    _, near = cKDTree(points).query(points, k=3)
    near = near[:, 1:]
    chords = points[near] - points[:, None, :]
    chords /= np.linalg.norm(chords, axis=-1, keepdims=True)
    with np.errstate(invalid="ignore"):
        off = np.abs(np.einsum("nkd,nd->nk", chords, normals)).min(axis=1)
    # where the tag changes, an obtuse vertex (up to 180 - 2 TAG_CORNER_ANGLE degrees) is a
    # corner too: with the bisector, the vertices of a hexagon to a 12-gon between flux tags
    # gave 4.5-7.3 % on a quadratic (Neumann on all edges but one), exact with the rule
    own = tags[near] == tags[:, None]
    tag_change = own.any(axis=1) & ~own.all(axis=1)
    if known is None:
        corners = np.flatnonzero((off > np.sin(CORNER_ANGLE))
                                 | (tag_change & (off > np.sin(TAG_CORNER_ANGLE))))
    else:
        corners = np.flatnonzero(known)
    same = tags[near[corners]] == tags[corners][:, None]
    # the perpendiculars of both chords, on the side of the node's (bisector) normal
    perpendicular = np.stack([chords[corners, :, 1], -chords[corners, :, 0]], axis=-1)
    perpendicular *= np.sign(np.einsum("nkd,nd->nk", perpendicular,
                                       normals[corners]))[..., None]
    pick = np.where(same[:, 0] | ~same[:, 1], 0, 1)
    edge_normals = perpendicular[np.arange(corners.size), pick]
    # where no neighbour shares the tag (its edge holds no other node), the tag's edge is the
    # one that leaves the corner in the direction of travel, the normal turned
    # counterclockwise (the convention of sspheat.domains): the bisector with that edge's
    # data gave 4-8 % on a quadratic on a 40- or 64-gon at one node per edge
    lone = np.flatnonzero(~same.any(axis=1))
    ahead = np.einsum("nkd,nd->nk", chords[corners[lone]],
                      np.stack([-normals[corners[lone], 1], normals[corners[lone], 0]], axis=-1))
    forward = np.argmax(ahead, axis=1)
    edge_normals[lone] = perpendicular[lone, forward]
    # two nodes ahead of the bisector is no vertex with an edge each way: keep the bisector
    unclear = (ahead > 0).all(axis=1) | (ahead < 0).all(axis=1)
    edge_normals[lone[unclear]] = normals[corners[lone[unclear]]]
    within = same.all(axis=1)
    both = perpendicular[within].sum(axis=1)
    edge_normals[within] = both / np.linalg.norm(both, axis=1, keepdims=True)
    next_dirichlet = is_dirichlet[near[corners]]
    dirichlet_neighbour = np.where(next_dirichlet.any(axis=1),
                                   near[corners, np.argmax(next_dirichlet, axis=1)], -1)
    along = np.where(within[:, None], near[corners], -1)
    return corners, edge_normals, dirichlet_neighbour, along


def _within_tag_corner(conditions, tags, corner_points, ends, normals):
    """The data of corners within one tag, and ``spread`` by which to divide their alpha.

    The normal derivative is not defined at a vertex, and each edge's data hold on that
    edge only (a manufactured solution's normal derivative jumps there; a user's callable
    may differ between the edges). With ``n_1 . grad T + alpha T = g_1`` and the same on
    the other edge, their sum divided by ``|n_1 + n_2|`` is the row along the corner's
    normal ``n = (n_1 + n_2) / |n_1 + n_2|`` (``normals``): ``n . grad T + (alpha /
    spread) T = (g_1 + g_2) / |n_1 + n_2|``, ``spread = |n_1 + n_2| / 2``. Each ``g_k``
    is the limit along the edge toward ``ends[:, k]``, ``2 g(c + s) - g(c + 2 s)``, ``s``
    a :data:`EDGE_LIMIT_STEP` of the chord (exact to O(s^2)). One edge's normal alone
    (as at corners between tags) gave a row whose own weight nearly vanishes at a
    re-entrant corner, where neighbours lie on both sides of that normal: condition
    numbers 100 times larger and erratic errors on the L-shape.
    """
    # |n_k . n| = cos(half the angle between the edges' normals), and a chord along an
    # edge makes the complementary angle with n
    chord = ends[:, 0] - corner_points
    along = np.einsum("nd,nd->n", chord, normals) / np.linalg.norm(chord, axis=1)
    spread = np.sqrt(np.maximum(1.0 - along ** 2, 0.0))
    total = np.zeros(len(tags))
    for k in range(2):
        step = EDGE_LIMIT_STEP * (ends[:, k] - corner_points)
        for tag in sorted(set(tags.tolist())):
            at = np.flatnonzero(tags == tag)
            near, far = (conditions[tag].data(*(corner_points[at] + j * step[at]).T)
                         for j in (1, 2))
            total[at] += 2.0 * near - far
    return total / (2.0 * spread), spread


def _check_normals(nodes, flux, normals):
    missing = np.flatnonzero(np.isnan(normals).any(axis=1))
    if missing.size:
        i = int(flux[missing[0]])
        raise ValueError(f"boundary node {i} at ({nodes.points[i, 0]:.6g}, {nodes.points[i, 1]:.6g}) "
                         f"with tag {str(nodes.tags[i])!r} has a Neumann or Robin condition but "
                         f"no normal ({missing.size} such node(s)): build the nodes with outward "
                         "normals, NodeSet(points, boundary, tags, normals), or with "
                         "sspheat.scattered_nodes / mesh_nodes, which fill them in")


def check_normal_directions(nodes, flux):
    """Raise unless the normals of the flux nodes point outward and across the boundary.

    Two checks of ``nodes.normals`` at the nodes ``flux``, in the node set's
    normalised coordinates:

    - across: where the chords to the two nearest boundary nodes make an
      angle of at least :data:`SMOOTH_CHORD_ANGLE` (not a corner), the normal
      must be within :data:`MAX_NORMAL_TILT` of perpendicular to their
      difference (the boundary's direction there);
    - domain: where the node set has a ``domain``, the normal must be within
      :data:`MAX_DOMAIN_NORMAL_TILT` of the domain's outward normal (corners aside);
    - outward: the mean of the unit offsets to the :data:`SIDE_NEIGHBOURS`
      nearest nodes must not have a component along the normal above
      :data:`MAX_OUTWARD_SIDE` (the neighbours lie on the inner side).

    Inward normals gave a 57 % error silently, normals rotated by 34 degrees
    0.39 % instead of 1e-12 %, and tangents a singular matrix.

    Examples
    --------
    >>> import sspheat
    >>> g = sspheat.uniform_grid(5, 5)
    >>> flipped = sspheat.NodeSet(g.points, g.boundary, tags=g.tags, normals=-g.normals)
    >>> check_normal_directions(flipped, [1])   # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: the normal of boundary node 1 at (0.25, 0), (-0, 1), points into the domain: ...
    """
    flux = np.asarray(flux, dtype=int)
    if flux.size == 0:
        return
    unit, normals = nodes.search.points, nodes.normals[flux]
    edge = np.flatnonzero(nodes.boundary)
    _, ends = cKDTree(unit[edge]).query(unit[flux], k=3)
    chords = unit[edge[ends[:, 1:]]] - unit[flux][:, None, :]
    chords /= np.linalg.norm(chords, axis=-1, keepdims=True)
    cosine = np.einsum("nd,nd->n", chords[:, 0], chords[:, 1])
    smooth = cosine <= np.cos(SMOOTH_CHORD_ANGLE)
    along = chords[:, 0] - chords[:, 1]
    with np.errstate(invalid="ignore", divide="ignore"):
        tilt = np.degrees(np.arcsin(np.minimum(np.abs(np.einsum("nd,nd->n", along, normals))
                                               / np.linalg.norm(along, axis=1), 1.0)))
    # where the boundary bends between the two chords (a circle, a polygon vertex without a
    # node), any normal between their perpendiculars is right: half the bend more is allowed
    bend = 180.0 - np.degrees(np.arccos(np.clip(cosine, -1.0, 1.0)))
    allowed = np.degrees(MAX_NORMAL_TILT) + bend / 2
    _refuse(nodes, flux, smooth & (tilt > allowed), tilt,
            "is {:.1f} degrees from perpendicular to the boundary through its nearest "
            f"boundary nodes (at most {np.degrees(MAX_NORMAL_TILT):g} allowed away from "
            "corners, plus half the boundary's bend there): give outward unit normals, "
            "perpendicular to the boundary")
    if nodes.domain is not None:
        _check_against_domain(nodes, flux)
    k = min(SIDE_NEIGHBOURS + 1, len(nodes))
    _, near = cKDTree(unit).query(unit[flux], k=k)
    offsets = unit[near[:, 1:]] - unit[flux][:, None, :]
    offsets /= np.linalg.norm(offsets, axis=-1, keepdims=True)
    side = np.einsum("nd,nd->n", offsets.mean(axis=1), normals)
    _refuse(nodes, flux, side > MAX_OUTWARD_SIDE, side, "points into the domain: the mean "
            "direction to its nearest nodes has a component of {:.2f} along it (at most "
            f"{MAX_OUTWARD_SIDE:g} with outward normals); flip the normals")


def _check_against_domain(nodes, flux):
    """Raise unless the normals of the flux nodes off the corners are within
    :data:`MAX_DOMAIN_NORMAL_TILT` of the outward normals of the node set's domain."""
    from ..geometry._boundary_pieces import BoundaryPieces

    corner = (nodes.domain.corner_mask(nodes.points[flux]) if nodes.corners is None
              else nodes.corners[flux])
    at = flux[~corner]
    if at.size == 0:
        return
    exact = BoundaryPieces(nodes.domain).outward_normals(nodes.points[at])
    cosine = np.einsum("nd,nd->n", exact, nodes.normals[at])
    tilt = np.degrees(np.arccos(np.clip(cosine, -1.0, 1.0)))
    _refuse(nodes, at, tilt > np.degrees(MAX_DOMAIN_NORMAL_TILT), tilt,
            "is {:.2f} degrees from the outward normal of the node set's domain there (at most "
            f"{np.degrees(MAX_DOMAIN_NORMAL_TILT):g} allowed): give the domain's outward unit "
            "normals")


def _refuse(nodes, flux, bad, measure, what):
    """Raise naming the first flux node where ``bad`` holds (``what`` formats ``measure``)."""
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        i = int(flux[k])
        raise ValueError(f"the normal of boundary node {i} at ({nodes.points[i, 0]:.6g}, "
                         f"{nodes.points[i, 1]:.6g}), ({nodes.normals[i, 0]:.3g}, "
                         f"{nodes.normals[i, 1]:.3g}), {what.format(measure[k])} "
                         f"({int(bad.sum())} flux node(s) in all); Neumann and Robin rows "
                         "use these normals")


def ghost_particles(nodes, flux):
    """The particles with one ghost node ``x_b + GHOST_DISTANCE Delta_b n_b`` outside each
    flux node (distances 0.3 to 1 Delta measured: 0.5 was steadiest; see solve_poisson).

    Ghosts closer than :data:`GHOST_MIN_DISTANCE` spacings to a node or an
    earlier ghost are left out.

    Returns
    -------
    particles : NodeSet
        ``nodes`` followed by the ghosts (tag ``"ghost"``, boundary True).
    with_ghost : ndarray of int
        The flux nodes (indices into ``nodes``) that got a ghost, in the
        order of the ghosts.
    """
    step = GHOST_DISTANCE * nodes.spacing[flux][:, None]
    candidates = nodes.points[flux] + step * nodes.normals[flux]
    distance, _ = cKDTree(nodes.points).query(candidates)
    keep = distance >= GHOST_MIN_DISTANCE * step[:, 0]
    close_pairs = cKDTree(candidates).query_pairs(GHOST_MIN_DISTANCE * float(step.max()),
                                                  output_type="ndarray")
    for a, b in close_pairs[np.argsort(close_pairs[:, 1], kind="stable")]:
        if keep[a] and keep[b] and (np.linalg.norm(candidates[a] - candidates[b])
                                    < GHOST_MIN_DISTANCE * min(step[a, 0], step[b, 0])):
            keep[b] = False
    ghosts = candidates[keep]
    particles = NodeSet(np.vstack([nodes.points, ghosts]),
                        np.concatenate([nodes.boundary, np.ones(len(ghosts), dtype=bool)]),
                        np.concatenate([nodes.tags, np.full(len(ghosts), "ghost")]),
                        spacing_rule=nodes.spacing_rule)
    return particles, flux[keep]


ORDERS = {"value": 0, "dx": 1, "dy": 1, "laplacian": 2}


def node_rows(particles, nodes, index, derivatives, settings):
    """SSPH operators at the nodes ``index`` of ``nodes`` (with their own spacing), over the
    ``particles`` (``nodes`` itself, or with ghosts appended), as derivatives in the
    normalised coordinates of ``nodes``; a StencilError names the node.

    Returns the :class:`sspheat.SSPHOperators` and a list of the operators, in the order
    of ``derivatives``.
    """
    try:
        ops = _operators(particles, nodes.points[index], nodes.spacing[index],
                         _resolve_derivatives(derivatives, settings.order), settings,
                         units="normalised")
    except StencilError as error:
        raise error.relabel(int(index[error.index]), "node") from None
    # d/du in the particles' unit coordinates is (their scale / nodes' scale) d/du of the
    # nodes'; both scales are powers of two, so the conversion is exact
    ratio = nodes.scale / particles.scale
    return ops, [ops[name] * ratio ** ORDERS[name] if ratio != 1.0 else ops[name]
                 for name in derivatives]


def normal_derivative(gradient, normals):
    """``n . grad`` from the (dx, dy) operators and one normal per row."""
    dx, dy = gradient
    return sp.diags(normals[:, 0]) @ dx + sp.diags(normals[:, 1]) @ dy


def flux_matrix(normal_rows, flux, alpha, scale):
    """Rows ``n . grad T + alpha T`` at the flux nodes, in normalised coordinates (where
    ``alpha`` becomes ``alpha * scale``), from the rows of ``n . grad``."""
    own = sp.csr_matrix((alpha * scale, (np.arange(flux.size), flux)), shape=normal_rows.shape)
    return (normal_rows + own).tocsr()


def constrained_gradient(nodes, flux, normals, settings):
    """SSPH estimates of ``n . grad T`` at the flux nodes from a fit constrained by the PDE.

    The Taylor fit of Eqs. (5)-(8) at a boundary node sees its neighbours on
    one side only, so the second derivative along the normal, and with it the
    gradient, is poorly determined. Here the weighted least-squares fit is
    solved subject to ``Txx + Tyy = p`` at the node (a Lagrange multiplier):
    with ``C z + c mu = e``, ``c . z = 0`` (c: the Laplacian's Taylor row, e:
    that of ``n . grad``), the estimate is ``sum_j W_j (P_j . z) T_j + mu p``.
    Unsound fits (fewer positive weights than Taylor terms, or a system of
    reciprocal condition below ``min_rcond``) raise, or with
    ``stencil_policy="grow"`` grow their support as :func:`sspheat.ssph_operators` does.

    Returns
    -------
    rows : scipy.sparse.csr_matrix, shape (F, M)
        The weights of the nodal temperatures, in normalised coordinates.
    source_weight : ndarray, shape (F,)
        ``mu``: the weight of the (normalised) source at each flux node.
    """
    from ..approximation.basis import GROWTH_FACTOR, MAX_GROWTH_STEPS

    radius = settings.support_factor * nodes.spacing[flux] / nodes.scale
    rows, mu = [None] * flux.size, np.zeros(flux.size)
    pending = np.arange(flux.size)
    for _ in range(MAX_GROWTH_STEPS + 1):
        sound, fits = _constrained_fits(nodes, flux[pending], normals[pending], radius[pending],
                                        settings)
        for k in np.flatnonzero(sound):
            rows[pending[k]], mu[pending[k]] = fits[k]
        if sound.all():
            break
        if settings.stencil_policy == "raise":
            bad = pending[~sound]
            _raise_unsound(nodes, flux[bad], _sufficient_hint(nodes, flux[bad], normals[bad],
                                                              radius[bad], settings))
        pending = pending[~sound]
        radius[pending] *= GROWTH_FACTOR
    else:
        _raise_unsound(nodes, flux[pending], "even with its support grown; check for "
                       "collinear or isolated particles near it")
    return sp.vstack(rows, format="csr"), mu


def _sufficient_hint(nodes, flux, normals, radius, settings):
    """What to do about unsound constrained fits: the support_factor that makes all of
    them sound, found by growing their supports as ``stencil_policy="grow"`` would."""
    from ..approximation.basis import GROWTH_FACTOR, MAX_GROWTH_STEPS

    pending = np.ones(flux.size, dtype=bool)
    for step in range(1, MAX_GROWTH_STEPS + 1):
        sound, _ = _constrained_fits(nodes, flux[pending], normals[pending],
                                     radius[pending] * GROWTH_FACTOR ** step, settings)
        pending[np.flatnonzero(pending)[sound]] = False
        if not pending.any():
            return (f"support_factor >= {settings.support_factor * GROWTH_FACTOR ** step:.3g} "
                    "would suffice for all of them, or pass stencil_policy='grow' to grow "
                    "these supports only")
    return ("no support up to 10x larger suffices for all of them; check for collinear or "
            "isolated particles near them")


def _constrained_fits(nodes, flux, normals, radius, settings):
    """Per flux node: whether its constrained fit is sound, and (its row, mu)."""
    from ..approximation.basis import CUTOFF, _taylor_terms, taylor_exponents
    from ..approximation.stencils import find_stencils

    exponents = taylor_exponents(settings.order)
    terms = len(exponents)
    points = nodes.search.points[flux]
    stencil = find_stencils(nodes.search, points, radius)
    h = radius / CUTOFF
    q = np.minimum(stencil.distance / h[:, None], CUTOFF)
    w = np.where(stencil.inside, settings.kernel.shape(q), 0.0)
    P = _taylor_terms((nodes.search.points[stencil.neighbours] - points[:, None, :])
                      / h[:, None, None], exponents)
    kkt = np.zeros((flux.size, terms + 1, terms + 1))
    kkt[:, :terms, :terms] = np.matmul(P.transpose(0, 2, 1) * w[:, None, :], P)
    rhs = np.zeros((flux.size, terms + 1))
    for t, (a, b) in enumerate(exponents):
        if (a, b) in ((2, 0), (0, 2)):   # Txx + Tyy = 2 (Q20 + Q02) / h^2
            kkt[:, t, terms] = kkt[:, terms, t] = 2.0 / h ** 2
        elif (a, b) in ((1, 0), (0, 1)):
            rhs[:, t] = normals[:, 0 if a else 1] / h
    with np.errstate(divide="ignore", invalid="ignore"):
        rcond = 1.0 / np.linalg.cond(kkt)
    sound = ((w > 0).sum(axis=1) >= terms) & (rcond > settings.min_rcond)
    z = np.zeros_like(rhs)
    if sound.any():
        z[sound] = np.linalg.solve(kkt[sound], rhs[sound][..., None])[..., 0]
    weights = w * np.einsum("nkt,nt->nk", P, z[:, :terms])
    fits = [(sp.csr_matrix((weights[k][stencil.inside[k]],
                            (np.zeros(int(stencil.inside[k].sum()), dtype=int),
                             stencil.neighbours[k][stencil.inside[k]])),
                           shape=(1, len(nodes))), z[k, terms]) for k in range(flux.size)]
    return sound, fits


def _raise_unsound(nodes, bad, hint):
    i = int(bad[0])
    raise StencilError(i, tuple(float(v) for v in nodes.points[i]), 0, None,
                       f"has too few particles in its support, or they lie so that its "
                       f"PDE-constrained gradient fit is singular ({bad.size} flux node(s) in "
                       f"all): {hint}", what="node")
