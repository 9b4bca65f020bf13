"""Boundary rows of the SSPH collocation system for Neumann and Robin conditions.

Every flux condition is ``dT/dn + alpha T = g`` (:mod:`sspheat.conditions`);
its row at a boundary node is ``n . (Q2, Q3) + alpha T_i = g``, n the outward
normal (``NodeSet.normals``) and (Q2, Q3) the SSPH estimate of the gradient.
:func:`boundary_parts` splits the boundary nodes into Dirichlet and flux ones
(with the corner rule below); :func:`ghost_particles` adds the fictitious
nodes of ``flux_rows="ghost"``; :func:`flux_operators` builds the rows.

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

A boundary node is a corner where its normal makes an angle of more than
:data:`CORNER_ANGLE` with both chords to its two nearest boundary nodes'
perpendiculars (a vertex of interior angle below 120 degrees; a circle needs
at least 7 nodes not to look like one); its edge's normal is the
perpendicular of the chord to its nearest boundary node of the same tag.
"""

from typing import NamedTuple

import numpy as np
import scipy.sparse as sp
from scipy.spatial import cKDTree

from .basis import StencilError, _operators, _resolve_derivatives
from .conditions import conditions_for
from ._validation import evaluate_field
from .nodes import NodeSet

FLUX_ROWS = ("ghost", "plain")
"""How Neumann and Robin nodes are treated (see :func:`sspheat.solve_poisson`)."""
CORNER_ANGLE = np.radians(30.0)
"""A boundary node whose normal is this far from perpendicular to the chords to both its
nearest boundary nodes is a corner (interior angle below 180 - 2 * 30 = 120 degrees)."""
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
    corners, edge_normals, dirichlet_neighbour = _corners(nodes.points[edge], tags, normals,
                                                          kind == "dirichlet")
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
    return BoundaryParts(edge[~flux], values[~flux], edge[flux], normals[flux], alpha[flux],
                         values[flux], edge[corners])


def _corners(points, tags, normals, is_dirichlet):
    """Corners among the boundary nodes: their positions in ``points``, their edge normals,
    and for each the position of a Dirichlet node next to it (-1 if none)."""
    none = np.zeros(0, dtype=int)
    if len(points) < 3 or np.isnan(normals).any(axis=1).all():
        return none, np.zeros((0, 2)), none
    _, near = cKDTree(points).query(points, k=3)
    near = near[:, 1:]
    chords = points[near] - points[:, None, :]
    chords /= np.linalg.norm(chords, axis=-1, keepdims=True)
    with np.errstate(invalid="ignore"):
        off = np.abs(np.einsum("nkd,nd->nk", chords, normals)).min(axis=1)
    corners = np.flatnonzero(off > np.sin(CORNER_ANGLE))
    same = tags[near[corners]] == tags[corners][:, None]
    pick = np.where(same[:, 0] | ~same[:, 1], 0, 1)
    chord = chords[corners, pick]
    edge_normals = np.column_stack([chord[:, 1], -chord[:, 0]])
    edge_normals *= np.sign(np.einsum("nd,nd->n", edge_normals, normals[corners]))[:, None]
    # where no neighbour shares the tag, the chord is along the other edge: keep the bisector
    lone = ~same.any(axis=1)
    edge_normals[lone] = normals[corners[lone]]
    next_dirichlet = is_dirichlet[near[corners]]
    dirichlet_neighbour = np.where(next_dirichlet.any(axis=1),
                                   near[corners, np.argmax(next_dirichlet, axis=1)], -1)
    return corners, edge_normals, dirichlet_neighbour


def _check_normals(nodes, flux, normals):
    missing = np.flatnonzero(np.isnan(normals).any(axis=1))
    if missing.size:
        i = int(flux[missing[0]])
        raise ValueError(f"boundary node {i} at ({nodes.points[i, 0]:.6g}, {nodes.points[i, 1]:.6g}) "
                         f"with tag {str(nodes.tags[i])!r} has a Neumann or Robin condition but "
                         f"no normal ({missing.size} such node(s)): build the nodes with outward "
                         "normals, NodeSet(points, boundary, tags, normals), or with "
                         "sspheat.scattered_nodes / mesh_nodes, which fill them in")


def ghost_particles(nodes, flux):
    """The particles with one ghost node ``x_b + Delta_b n_b`` outside each flux node.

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
    step = nodes.spacing[flux][:, None]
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


def flux_matrix(gradient, flux, normals, alpha, scale, n_columns):
    """Rows ``n . grad T + alpha T`` at the flux nodes, in normalised coordinates (where
    ``alpha`` becomes ``alpha * scale``), from the SSPH ``gradient`` = (dx, dy) operators."""
    dx, dy = gradient
    own = sp.csr_matrix((alpha * scale, (np.arange(flux.size), flux)),
                        shape=(flux.size, n_columns))
    return (sp.diags(normals[:, 0]) @ dx + sp.diags(normals[:, 1]) @ dy + own).tocsr()
