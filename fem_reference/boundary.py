"""Boundary conditions of the FEM reference: tagged facets, Dirichlet DOFs, Neumann and Robin forms.

Every condition of ``problem.boundary`` (see :mod:`sspheat.conditions`) is
either ``T = g`` (Dirichlet) or ``dT/dn + alpha T = g`` (Neumann: alpha = 0;
Robin, heat flux, convection). With ``Txx + Tyy = p`` and ``dT/dn = g - alpha T``
on the natural part of the boundary, the weak form is ::

    int grad T . grad v + sum over Robin facets of int alpha T v
        = -int p v + sum over Neumann and Robin facets of int g v,

for all v vanishing on the Dirichlet facets. The facet integrals are
assembled with scikit-fem's ``FacetBasis`` on the facets of each tag (its
default rule, of degree twice the element's). Dirichlet values are
interpolated at the DOFs of the Dirichlet facets, then condensed out, as for
the all-Dirichlet problems (which give the same numbers as before).

Facet tags: :func:`tag_facets` gives every boundary facet of a mesh the tag of
the smooth part of the domain's boundary (a circle, or a chain of polygon edges
between two corners, see :func:`_chains`) on which both its vertices lie (to
1e-9 of the domain's size): a facet may span the vertices of a chain, as those
between the nodes of ``sspheat.scattered_nodes`` do on a many-sided polygon. A
facet with a vertex off the boundary, one that spans a corner (or a change of
tag), or one that cuts across the domain (its midpoint farther than
:data:`MAX_FACET_SAG` of its length from the boundary) is an error that says which. The tensor meshes of
``solve_poisson`` are thus tagged ``left``, ``right``, ``bottom``, ``top``,
and the node meshes of ``solve_on_nodes`` with the domain's tags, checked
against the nodes' own tags.

Corners, where facets of two tags meet at a vertex:

- A DOF on a Dirichlet facet is fixed: Dirichlet wins over a Neumann or
  Robin neighbour (whose facet integrals still cover all its facets). The
  SSPH collocation instead gives a corner node the condition of its own tag.
- Where two Dirichlet tags with different data meet, the vertex takes the
  data of the tag of the boundary facet that leaves it with the domain on
  its left: the tag :mod:`sspheat.domains` gives that corner node.

Curved boundaries are meshed by chords, so data are used slightly off the
true boundary: Neumann and Robin data at the facets' quadrature points, P2
Dirichlet data at chord midpoints. Both cost O(h^2): P2 converges at second
order there, not third (measured on the annulus and the disc; on the
insulated pipe, whose constant inner temperature is then applied inside the
hole, P2's H1-seminorm error falls as h^1.5).

Examples
--------
>>> import sspheat
>>> from fem_reference import tensor_mesh
>>> tags = tag_facets(tensor_mesh(3, 3, 1.0, 1.0), sspheat.domains.rectangle(1.0, 1.0))
>>> {tag: len(facets) for tag, facets in tags.items()}
{'bottom': 2, 'right': 2, 'top': 2, 'left': 2}
"""

import numpy as np
from skfem import BilinearForm, FacetBasis, LinearForm, asm

import sspheat
from sspheat.geometry._boundary_pieces import ON_PIECE_TOLERANCE, BoundaryPieces
from sspheat._validation import evaluate_field


@BilinearForm
def _boundary_mass(u, v, w):
    return u * v


@LinearForm
def _boundary_load(v, w):
    return w.g * v


def tag_facets(mesh, domain, nodes=None):
    """The boundary facets of ``mesh`` on each tagged piece of ``domain``.

    Parameters
    ----------
    mesh : skfem.Mesh
        A 2D mesh of the domain (triangles or quadrilaterals).
    domain : sspheat.domains.Domain
    nodes : sspheat.NodeSet, optional
        The nodes the mesh's vertices are (vertex i is node i). If every tag
        of their boundary nodes is one of the domain's, each facet's tag must
        be the tag of one of its two nodes (with the corner convention of
        :mod:`sspheat.domains`, a facet ending at a corner has one node of
        each tag).

    Returns
    -------
    dict
        ``{tag: sorted facet indices}``, every tag of the domain in its order.

    Raises
    ------
    ValueError
        A boundary facet that lies along no smooth part of the domain's
        boundary (see the module's notes), a tag with no facet, or facet tags
        that contradict the nodes'.
    """
    facets = mesh.boundary_facets()
    ends = mesh.p[:, mesh.facets[:, facets]]          # (coordinate, end, facet)
    start, end = ends[:, 0].T, ends[:, 1].T
    pieces = BoundaryPieces(domain)
    chains = _chains(domain)
    tolerance = ON_PIECE_TOLERANCE * pieces.size
    choice = np.empty(len(facets), dtype=int)
    for part in pieces.chunks(len(facets)):
        at_start = pieces.distances(start[part]) <= tolerance
        at_end = pieces.distances(end[part]) <= tolerance
        on = _on_one_chain(at_start, at_end, chains)
        midpoint = pieces.distances(0.5 * (start[part] + end[part]))
        sag = np.min(np.where(on, midpoint, np.inf), axis=1)
        length = np.hypot(*(end[part] - start[part]).T)
        lost = np.flatnonzero(~(sag <= MAX_FACET_SAG * length))
        if lost.size:
            k = int(lost[0])
            raise ValueError(_facet_error(start[part][k], end[part][k], at_start[k], at_end[k],
                                          domain))
        choice[part] = np.argmin(np.where(on, midpoint, np.inf), axis=1)
    tags = pieces.tags[choice]
    if nodes is not None:
        _check_against_nodes(mesh, facets, tags, nodes, domain)
    by_tag = {tag: np.sort(facets[tags == tag]) for tag in domain.tags}
    empty = [tag for tag, found in by_tag.items() if found.size == 0]
    if empty:
        raise ValueError(f"no boundary facet of the mesh lies on the part(s) {empty} of domain "
                         f"{domain.name!r}: the mesh does not cover that domain")
    return by_tag


MAX_FACET_SAG = 0.3
"""Farthest the midpoint of a boundary facet may lie from the domain's boundary, as a fraction of
the facet's length: a chord of a circle sags by tan(angle / 4) / 2 of its length (0.29 at the
3 nodes a circle gets at least), a chord across a vertex of a chain of polygon edges, whose
turns are each below ``sspheat.domains.CORNER_ANGLE``, by about a quarter of its turn in
radians. A facet that sags more cuts across the domain."""


def _chains(domain):
    """The smooth part each piece of :class:`BoundaryPieces` belongs to, shape (pieces,).

    A polygon loop's edges between two corners (vertices where the boundary turns
    by ``sspheat.domains.CORNER_ANGLE`` or more, or the tag changes) are one part,
    as are all of a loop's edges if it has no corner; a circle is one part. The
    package's node sets put a node at every corner and space the others along
    each part, so their boundary facets may span the vertices within a part.
    """
    from sspheat.domains import CircleLoop

    chains, circles, count = [], [], 0
    for loop in domain.loops:
        if isinstance(loop, CircleLoop):
            circles.append(-1)
            continue
        corner = domain.corner_mask(loop.vertices)
        # edge k starts at vertex k; the edges before the first corner close the last part
        chain = np.cumsum(corner) - 1
        chain[chain < 0] = max(int(corner.sum()) - 1, 0)
        chains.append(count + chain)
        count += max(int(corner.sum()), 1)
    circles = count + np.arange(len(circles))
    return np.concatenate(chains + [circles]).astype(int)


def _on_one_chain(at_start, at_end, chains):
    """Which pieces (K, pieces) a facet with ends on ``at_start`` and ``at_end`` lies along: the
    pieces of a part (see :func:`_chains`) that holds a piece of each end (all of its pieces: a
    facet may span several vertices of a finely divided curve)."""
    parts = chains.max() + 1
    hits = np.zeros((len(at_start), parts, 2), dtype=bool)
    rows, cols = np.nonzero(at_start)
    hits[rows, chains[cols], 0] = True
    rows, cols = np.nonzero(at_end)
    hits[rows, chains[cols], 1] = True
    shared = hits.all(axis=2)                                   # (K, parts)
    return shared[:, chains]


def _facet_error(start, end, at_start, at_end, domain):
    """The message for a boundary facet that lies along no smooth part of the domain's boundary."""
    where = (f"the mesh's boundary facet from ({start[0]:.6g}, {start[1]:.6g}) to "
             f"({end[0]:.6g}, {end[1]:.6g})")
    of = f"domain {domain.name!r} (tags {list(domain.tags)})"
    if not (at_start.any() and at_end.any()):
        off = start if not at_start.any() else end
        return (f"{where} has the end ({off[0]:.6g}, {off[1]:.6g}) off the boundary of {of}: "
                "the mesh's boundary vertices must lie on the domain's boundary; mesh that "
                "domain (or give the domain of this mesh)")
    if not (_on_one_chain(at_start[None], at_end[None], _chains(domain))).any():
        return (f"{where} spans a corner of {of} (a vertex where the boundary turns by "
                "15 degrees or more, or where the tag changes): mesh that domain with a vertex "
                "at every corner")
    return (f"{where} cuts across {of}: its midpoint lies farther than {MAX_FACET_SAG:g} of its "
            "length from the boundary; use a finer mesh of that domain")


def _check_against_nodes(mesh, facets, tags, nodes, domain):
    """Raise if a facet's tag is neither of its two nodes' tags (nodes tagged like the domain)."""
    if not isinstance(nodes, sspheat.NodeSet):
        raise TypeError(f"nodes must be a sspheat.NodeSet, got {type(nodes).__name__}")
    if not set(nodes.tags[nodes.boundary]) <= set(domain.tags):
        return   # tagged otherwise (e.g. the default "boundary"): the domain decides alone
    v0, v1 = mesh.facets[:, facets]
    wrong = np.flatnonzero((nodes.tags[v0] != tags) & (nodes.tags[v1] != tags))
    if wrong.size:
        k = int(wrong[0])
        i, j = int(v0[k]), int(v1[k])
        raise ValueError(f"the boundary facet between nodes {i} and {j} lies on the domain's "
                         f"part {tags[k]!r}, but the nodes are tagged {str(nodes.tags[i])!r} and "
                         f"{str(nodes.tags[j])!r} ({wrong.size} such facet(s)): the node set's "
                         "tags do not match its domain")


def tag_mesh(mesh, domain, nodes=None):
    """``mesh`` with its boundary facets named by the domain's tags (``mesh.boundaries``).

    See :func:`tag_facets` for the parameters and checks.
    """
    return mesh.with_boundaries(tag_facets(mesh, domain, nodes))


def _vertex_tags(mesh):
    """Each vertex's tag: that of the boundary facet leaving it with the domain on the left
    ("" for interior vertices)."""
    own = np.full(mesh.p.shape[1], "", dtype=object)
    centroids = mesh.p[:, mesh.t].mean(axis=1)                 # (2, cells)
    for tag, facets in mesh.boundaries.items():
        v0, v1 = mesh.facets[:, facets]
        inside = centroids[:, mesh.f2t[0, facets]] - mesh.p[:, v0]
        along = mesh.p[:, v1] - mesh.p[:, v0]
        left = along[0] * inside[1] - along[1] * inside[0] > 0
        own[np.where(left, v0, v1)] = tag
    return own


def _dirichlet_groups(conditions):
    """The Dirichlet conditions, each once, with the tags that carry it (equal conditions,
    such as the default one on every tag, are evaluated once on all their DOFs)."""
    groups = []
    for tag, condition in conditions.items():
        if condition.kind != "dirichlet":
            continue
        for group in groups:
            if group[0] == condition:
                group[1].append(tag)
                break
        else:
            groups.append((condition, [tag]))
    return groups


def _dirichlet_data(problem, condition, points):
    """A Dirichlet condition's values at the points (2, K); named ``dirichlet`` in error
    messages when they are the problem's own ``dirichlet`` data (the default boundary)."""
    if condition.value is problem.dirichlet:
        return evaluate_field(problem.dirichlet, *points, "dirichlet")
    return condition.data(*points)


def _facets_of(mesh, tags):
    return np.unique(np.concatenate([mesh.boundaries[tag] for tag in tags]))


def apply_conditions(problem, basis, A, b):
    """Add the Neumann and Robin facet terms and set the Dirichlet DOFs.

    Parameters
    ----------
    problem : sspheat.problems.Problem
        Its ``boundary`` maps every tag of ``basis.mesh.boundaries`` to a condition.
    basis : skfem.CellBasis
        On a mesh tagged by :func:`tag_mesh`.
    A, b : sparse matrix, ndarray
        The stiffness matrix and the source's load vector.

    Returns
    -------
    A, b, dofs, fixed
        The system with the facet terms, a DOF vector holding the Dirichlet
        values, and the indices of the fixed (Dirichlet) DOFs, sorted.
    """
    mesh = basis.mesh
    conditions = problem.boundary
    if mesh.boundaries is None or set(mesh.boundaries) != set(conditions):
        raise ValueError(f"the mesh's tagged boundaries {sorted(mesh.boundaries or ())} are not "
                         f"problem {problem.name!r}'s tags {sorted(conditions)}: tag the mesh "
                         "with fem_reference.boundary.tag_mesh on the problem's domain")
    for tag, condition in conditions.items():
        if condition.kind == "dirichlet":
            continue
        facet_basis = FacetBasis(mesh, basis.elem, facets=mesh.boundaries[tag])
        x, y = np.asarray(facet_basis.global_coordinates())   # each (facets, quadrature points)
        g = condition.data(x.ravel(), y.ravel()).reshape(x.shape)
        b = b + asm(_boundary_load, facet_basis, g=g)
        if condition.alpha > 0:
            A = A + condition.alpha * asm(_boundary_mass, facet_basis)
    dofs = basis.zeros()
    groups = _dirichlet_groups(conditions)
    if not groups:
        return A, b, dofs, np.zeros(0, dtype=int)
    times_fixed = np.zeros(basis.N, dtype=int)
    for condition, tags in groups:
        group = basis.get_dofs(facets=_facets_of(mesh, tags)).all()
        dofs[group] = _dirichlet_data(problem, condition, basis.doflocs[:, group])
        times_fixed[group] += 1
    if len(groups) > 1:
        # a corner between two Dirichlet data takes its own tag's (see the module's notes)
        own = _vertex_tags(mesh)
        shared = np.flatnonzero(times_fixed[basis.nodal_dofs[0]] > 1)
        for condition, tags in groups:
            corner = basis.nodal_dofs[0, shared[np.isin(own[shared], tags)]]
            if corner.size:
                dofs[corner] = _dirichlet_data(problem, condition, basis.doflocs[:, corner])
    fixed = np.flatnonzero(times_fixed)
    return A, b, dofs, fixed
