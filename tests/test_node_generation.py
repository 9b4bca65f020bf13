"""Scattered and mesh node sets: spacing guarantees, tags, normals, reproducibility, SSPH."""

import meshio
import numpy as np
import pytest
import skfem
from scipy.spatial import Delaunay, cKDTree

import sspheat
from sspheat import domains
from sspheat.geometry.domains import Spacing
from sspheat.geometry.node_generation import MIN_DISTANCE

from test_domains import DOMAINS, square_with_hole_mesh, write_gmsh


def graded(x, y):
    """Fine (0.02) at the origin, the L-shape's re-entrant corner, coarse (0.17) far from it."""
    return 0.02 + 0.15 * np.hypot(x, y) / np.sqrt(2)


CASES = {**{name: (domain, 0.08) for name, domain in DOMAINS.items()},
         "l_shape_graded": (domains.l_shape(), graded)}
NODES = {name: sspheat.scattered_nodes(domain, spacing) for name, (domain, spacing) in
         CASES.items()}


@pytest.mark.parametrize("name", CASES)
def test_nodes_keep_the_stated_minimum_distance(name):
    domain, spacing = CASES[name]
    nodes = NODES[name]
    s = Spacing(spacing)(nodes.points)
    pairs = cKDTree(nodes.points).query_pairs(s.max(), output_type="ndarray")
    i, j = pairs.T
    with_interior = ~(nodes.boundary[i] & nodes.boundary[j])
    distance = np.hypot(*(nodes.points[i] - nodes.points[j]).T)
    ratio = distance / (MIN_DISTANCE * np.minimum(s[i], s[j]))
    assert ratio[with_interior].min() >= 1.0 - 1e-12
    # the bound is reached: the nodes are packed, not merely far apart
    assert ratio[with_interior].min() < 1.0 + 1e-6


def empty_circles(points):
    """Centres and radii of the circumcircles of the Delaunay triangles: the empty circles."""
    triangles = Delaunay(points).simplices
    a, b, c = (points[triangles[:, k]] for k in range(3))
    ab, ac = b - a, c - a
    ab2, ac2 = (ab ** 2).sum(axis=1), (ac ** 2).sum(axis=1)
    cross = 2 * (ab[:, 0] * ac[:, 1] - ab[:, 1] * ac[:, 0])
    offset = np.column_stack([ac[:, 1] * ab2 - ab[:, 1] * ac2,
                              ab[:, 0] * ac2 - ac[:, 0] * ab2]) / cross[:, None]
    return a + offset, np.hypot(*offset.T)


@pytest.mark.parametrize("name", CASES)
def test_no_gap_is_left(name):
    """The nodes' exclusion circles (radius beta s(y)) cover the domain; no node of the local
    spacing fits in between, up to a few spots on a graded spacing."""
    domain, spacing = CASES[name]
    nodes = NODES[name]
    p, s = nodes.points, Spacing(spacing)(nodes.points)
    centres, radii = empty_circles(p)
    inside = domain.contains(centres)
    centres, radii = centres[inside], radii[inside]
    tree = cKDTree(p)
    # the centres of the empty circles are where the distance to the nodes peaks
    near = tree.query_ball_point(centres, MIN_DISTANCE * s.max())
    covered = [(np.hypot(*(p[j] - x).T) / (MIN_DISTANCE * s[j])).min() for x, j in
               zip(centres, near)]
    assert max(covered) < 1 + 1e-9   # measured: 1 on constant spacings, 0.96-0.97 graded
    s_centre = Spacing(spacing)(centres)
    near = tree.query_ball_point(centres, MIN_DISTANCE * s_centre)
    fits = [(np.hypot(*(p[j] - x).T) >= MIN_DISTANCE * np.minimum(sx, s[j]) * (1 + 1e-9)).all()
            for x, sx, j in zip(centres, s_centre, near)]
    if callable(spacing):
        # a node of a finer spacing than its neighbours' may fit closer to them than they
        # cover: measured 1 such spot in about 490 nodes on each of seeds 0 to 4
        assert sum(fits) <= 0.01 * len(nodes)
    else:
        assert not any(fits)
        assert radii.max() <= MIN_DISTANCE * spacing * (1 + 1e-9)


@pytest.mark.parametrize("name", CASES)
def test_boundary_nodes_come_first_and_match_the_domain(name):
    domain, spacing = CASES[name]
    nodes = NODES[name]
    points, tags, normals = domain.boundary_nodes(spacing)
    n = len(points)
    assert np.array_equal(nodes.boundary, np.arange(len(nodes)) < n)
    assert np.array_equal(nodes.points[:n], points)
    assert np.array_equal(nodes.tags[:n], tags) and (nodes.tags[n:] == "").all()
    assert np.array_equal(nodes.normals[:n], normals) and np.isnan(nodes.normals[n:]).all()
    assert domain.contains(nodes.points[n:]).all()


def test_tagged_nodes_lie_on_their_boundary():
    disc, ring, square = NODES["disc"], NODES["annulus"], NODES["rectangle"]
    assert np.allclose(np.hypot(*(disc.points[disc.tags == "circle"] - (0.5, -0.5)).T), 1.0,
                       rtol=0, atol=1e-15)
    for tag, radius in [("inner", 0.5), ("outer", 1.0)]:
        assert np.allclose(np.hypot(*ring.points[ring.tags == tag].T), radius, rtol=0, atol=1e-15)
    x, y = square.points.T
    for tag, on in [("left", x == 0), ("right", x == 1), ("bottom", y == 0), ("top", y == 2)]:
        assert on[square.tags == tag].all() and (square.tags == tag).sum() >= 13
    assert not (((x == 0) | (x == 1) | (y == 0) | (y == 2)) & ~square.boundary).any()


@pytest.mark.parametrize("name", CASES)
def test_normals_are_unit_and_outward(name):
    domain, _ = CASES[name]
    nodes = NODES[name]
    p, n = nodes.points[nodes.boundary], nodes.normals[nodes.boundary]
    assert np.allclose(np.hypot(*n.T), 1.0, rtol=0, atol=1e-14)
    assert not domain.contains(p + 1e-6 * n).any() and domain.contains(p - 1e-6 * n).all()


def test_same_seed_same_nodes_other_seed_other_nodes():
    domain, spacing = CASES["l_shape_graded"]
    again = sspheat.scattered_nodes(domain, spacing, seed=0)
    other = sspheat.scattered_nodes(domain, spacing, seed=1)
    assert np.array_equal(again.points, NODES["l_shape_graded"].points)
    interior = ~other.boundary
    assert len(other) != len(again) or not np.array_equal(other.points, again.points)
    # different, not merely reordered: few interior nodes of one seed are near one of the other
    distance, _ = cKDTree(again.points[~again.boundary]).query(other.points[interior])
    assert (distance < 1e-3).mean() < 0.05


def test_interior_nodes_come_in_cell_order_so_that_neighbours_lie_close_in_memory():
    # neighbours in a support of d = 2: their index distance is about a row of cells
    # (sqrt(N)) in cell order, about N / 3 in the random order nodes are accepted in
    nodes = sspheat.scattered_nodes(sspheat.domains.disc(), 0.01, seed=0)
    interior = np.flatnonzero(~nodes.boundary)
    pairs = cKDTree(nodes.points[interior]).query_pairs(0.02, output_type="ndarray")
    gap = np.abs(np.diff(interior[pairs], axis=1)).mean()
    assert gap < 3 * np.sqrt(len(nodes)), gap


def test_node_count_is_about_area_over_spacing_squared():
    # measured 1.08 to 1.27 at spacing 0.08 on the six domains (boundary nodes add most of the
    # excess); 0.99 at 10^5 nodes on the unit square
    for name in DOMAINS:
        domain, spacing = CASES[name]
        assert 0.95 < len(NODES[name]) / (domain.area / spacing ** 2) < 1.4


def test_graded_spacing_gives_denser_nodes_where_asked():
    nodes = NODES["l_shape_graded"]
    r = np.hypot(*nodes.points.T)
    near, far = (r < 0.25), (r > 1.0)
    area_near = 0.75 * np.pi * 0.25 ** 2
    area_far = domains.l_shape().area - 0.75 * np.pi * 1.0 ** 2
    density_near, density_far = near.sum() / area_near, far.sum() / area_far
    # the spacing is about 0.039 near and 0.14 far: (0.14 / 0.039)^2 = 13
    assert density_near > 8 * density_far
    # and each region is about as dense as its own spacing asks
    mean_near = np.mean(1 / graded(*nodes.points[near].T) ** 2)
    assert 0.7 < density_near / mean_near < 1.5


@pytest.mark.parametrize("name", CASES)
def test_ssph_operators_are_exact_for_quadratics_at_interior_nodes(name, rng):
    nodes = NODES[name]
    c = rng.normal(size=6)
    x, y = nodes.points.T
    f = c[0] + c[1] * x + c[2] * y + c[3] * x * x + c[4] * x * y + c[5] * y * y
    ops = sspheat.ssph_operators(nodes, at_nodes=nodes.interior,
                                 derivatives=("laplacian", "dx", "dy"), stencil_policy="grow")
    xi, yi = nodes.points[nodes.interior].T
    scale = np.abs(c).sum() * max(1.0, np.abs(nodes.points).max()) ** 2
    # measured: at most 2e-12 relative on every case
    assert np.abs(ops["laplacian"] @ f - 2 * (c[3] + c[5])).max() < 1e-6 * scale
    assert np.abs(ops["dx"] @ f - (c[1] + 2 * c[3] * xi + c[4] * yi)).max() < 1e-6 * scale
    assert np.abs(ops["dy"] @ f - (c[2] + c[4] * xi + 2 * c[5] * yi)).max() < 1e-6 * scale


@pytest.mark.parametrize("spacing, error, match", [
    (0.0, ValueError, "spacing must be a finite number > 0"),
    (-1.0, ValueError, "spacing must be a finite number > 0"),
    (np.inf, ValueError, "spacing must be a finite number > 0"),
    (None, TypeError, "spacing must be a positive number or a function"),
    (1.5, ValueError, "spacing 1.5 is larger than the domain"),
    (lambda x, y: 3.0 + 0 * x, ValueError, "spacing 3 is larger than the domain"),
    (lambda x, y: x, ValueError, r"spacing\(x, y\) returned -?[0-9.e-]+ at"),
    (lambda x, y: np.where(x > 0, np.nan, 0.1), ValueError, r"returned nan at"),
    (1e-5, ValueError, r"needs about 3.14e\+10 nodes, more than MAX_NODES"),
])
def test_scattered_nodes_reject_bad_spacing(spacing, error, match):
    with pytest.raises(error, match=match):
        sspheat.scattered_nodes(domains.disc(), spacing)


def test_scattered_nodes_reject_bad_domain_and_seed():
    with pytest.raises(TypeError, match="domain must be a sspheat.domains.Domain"):
        sspheat.scattered_nodes("disc", 0.1)
    with pytest.raises(TypeError, match="seed must be an integer"):
        sspheat.scattered_nodes(domains.disc(), 0.1, seed=0.5)


# --- mesh nodes ----------------------------------------------------------------------------

def check_mesh_normals(nodes, domain):
    p, n = nodes.points[nodes.boundary], nodes.normals[nodes.boundary]
    assert np.allclose(np.hypot(*n.T), 1.0, rtol=0, atol=1e-14)
    assert not domain.contains(p + 1e-6 * n).any() and domain.contains(p - 1e-6 * n).all()


@pytest.mark.parametrize("mesh", [skfem.MeshTri().refined(3).with_defaults(),
                                  skfem.MeshQuad().refined(3).with_defaults()],
                         ids=["tri", "quad"])
def test_mesh_nodes_of_a_scikit_fem_mesh(mesh):
    nodes = sspheat.mesh_nodes(mesh)
    assert np.array_equal(nodes.points, mesh.p.T)
    assert np.array_equal(np.flatnonzero(nodes.boundary), np.sort(mesh.boundary_nodes()))
    x, y = nodes.points.T
    corner = np.isin(x, [0, 1]) & np.isin(y, [0, 1])
    for tag, on, normal in [("left", x == 0, (-1, 0)), ("right", x == 1, (1, 0)),
                            ("bottom", y == 0, (0, -1)), ("top", y == 1, (0, 1))]:
        assert on[nodes.tags == tag].all()
        assert np.allclose(nodes.normals[(nodes.tags == tag) & ~corner], normal)
    # corners as for domains: the edge leaving counterclockwise, the bisector
    origin = np.flatnonzero((x == 0) & (y == 0))[0]
    assert nodes.tags[origin] == "bottom"
    assert np.allclose(nodes.normals[origin], -np.sqrt(0.5))
    check_mesh_normals(nodes, domains.from_mesh(mesh))


def test_mesh_nodes_of_a_gmsh_file_written_by_meshio(tmp_path):
    mesh = square_with_hole_mesh()
    path = tmp_path / "plate.msh"
    on_hole = np.flatnonzero(np.abs(mesh.p[:, mesh.facets].mean(axis=1) - 0.5).max(axis=0)
                             < 0.2)
    hole = np.intersect1d(on_hole, mesh.boundary_facets())
    write_gmsh(path, mesh, {"hole": hole})
    nodes = sspheat.mesh_nodes(path)
    assert np.allclose(nodes.points, mesh.p.T)
    assert set(nodes.tags.tolist()) == {"", "hole", "boundary"}
    at_hole = nodes.tags == "hole"
    assert at_hole.sum() == 8
    # normals at the hole point into it, toward its centre
    towards = np.einsum("ij,ij->i", nodes.normals[at_hole], 0.5 - nodes.points[at_hole])
    assert (towards > 0).all()
    check_mesh_normals(nodes, domains.from_mesh(path))


def test_mesh_nodes_reject_meshes_without_boundary_information(tmp_path):
    with pytest.raises(ValueError, match="no boundary information"):
        sspheat.mesh_nodes(meshio.Mesh(np.random.default_rng(0).random((4, 2)), []))
    with pytest.raises(ValueError, match="no boundary information"):
        sspheat.mesh_nodes(meshio.Mesh(np.eye(3)[:, :2], [("line", np.array([[0, 1], [1, 2]]))]))
    orphan = meshio.Mesh(np.array([[0, 0], [1, 0], [0, 1], [5, 5]], dtype=float),
                         [("triangle", np.array([[0, 1, 2]]))])
    with pytest.raises(ValueError, match="1 mesh vertices belong to no triangle or quad"):
        sspheat.mesh_nodes(orphan)
    unreadable = tmp_path / "broken.msh"
    unreadable.write_text("not a mesh at all")
    with pytest.raises(ValueError, match="could not read"):
        sspheat.mesh_nodes(unreadable)
    with pytest.raises(FileNotFoundError, match="does not exist"):
        sspheat.mesh_nodes(tmp_path / "nowhere.msh")
    bowtie = meshio.Mesh(np.array([[0, 0], [1, 0], [0, 1], [-1, 0], [0, -1]], dtype=float),
                         [("triangle", np.array([[0, 1, 2], [0, 3, 4]]))])
    with pytest.raises(ValueError, match="boundary touches itself at vertex 0"):
        sspheat.mesh_nodes(bowtie)


# --- NodeSet tags and normals --------------------------------------------------------------

POINTS = [[0.0, 0.0], [1.0, 0.0], [0.5, 0.5]]


def test_nodeset_defaults_for_tags_and_normals():
    nodes = sspheat.NodeSet(POINTS, [True, True, False])
    assert nodes.tags.tolist() == ["boundary", "boundary", ""]
    assert np.isnan(nodes.normals).all() and nodes.normals.shape == (3, 2)
    with pytest.raises(ValueError):
        nodes.tags[0] = "x"


@pytest.mark.parametrize("tags, normals, error, match", [
    (["a", "b"], None, ValueError, r"one string per point, shape \(3,\)"),
    (["a", "", ""], None, ValueError, "node 1 is on the boundary but has tag ''"),
    (["a", "b", "c"], None, ValueError, "node 2 is off the boundary but has tag 'c'"),
    ([1, 2, 3], None, TypeError, "tags must be strings"),
    (None, np.zeros((3, 3)), ValueError, r"normals must have shape \(3, 2\)"),
    (None, [[0, -1], [0, -2], [np.nan, np.nan]], ValueError, "boundary nodes; node 1 has"),
    (None, [[0, -1], [np.nan, 0], [np.nan, np.nan]], ValueError, "unit vectors on boundary nodes"),
    (None, [[0, -1], [0, -1], [0, 1]], ValueError, "NaN at nodes off the boundary; node 2"),
])
def test_nodeset_rejects_bad_tags_and_normals(tags, normals, error, match):
    with pytest.raises(error, match=match):
        sspheat.NodeSet(POINTS, [True, True, False], tags=tags, normals=normals)


def test_finely_sampled_polygons_get_nodes_at_the_spacing_not_at_every_vertex():
    # a 30,000-gon took over 60 s (a node at every vertex, 2e-4 apart at spacing 0.05);
    # nodes now run along the chains between corners (turns of 15 degrees or more)
    angle = np.linspace(0.0, 2 * np.pi, 30000, endpoint=False)
    r = 1 + 0.3 * np.cos(5 * angle)
    star = domains.polygon(np.column_stack([r * np.cos(angle), r * np.sin(angle)]),
                           tags=["star"] * 30000)
    points, tags, normals = star.boundary_nodes(0.05)
    gaps = np.hypot(*(np.roll(points, -1, axis=0) - points).T)
    assert gaps.max() <= 0.05 and gaps.min() > 0.045   # measured 0.0496-0.0500
    assert np.allclose(np.hypot(*normals.T), 1.0)
    nodes = sspheat.scattered_nodes(star, 0.05)
    assert len(nodes) < 1500   # measured 1,415; a node per vertex gave 31,215


def test_a_tag_change_on_a_straight_edge_stays_a_node():
    square = domains.polygon([[0, 0], [0.5, 0], [1, 0], [1, 1], [0, 1]],
                             tags=["hot", "cold", "wall", "wall", "wall"])
    points, tags, _ = square.boundary_nodes(0.3)
    assert [0.5, 0.0] in points.tolist()
    assert tags[points.tolist().index([0.5, 0.0])] == "cold"


@pytest.mark.parametrize("make_domain", [
    # 3,000 edges of their own tags (the default): every vertex stays a node, 2e-3 apart
    lambda: domains.polygon(np.column_stack([np.cos(t := np.linspace(0, 2 * np.pi, 3000,
                                                                     endpoint=False)),
                                             np.sin(t)])),
    # a square hole of side 1e-3 (0.02 of the spacing)
    lambda: domains.polygon([(0, 0), (1, 0), (1, 1), (0, 1)],
                            holes=[[(0.5, 0.5), (0.501, 0.5), (0.501, 0.501), (0.5, 0.501)]]),
])
def test_boundary_nodes_the_solve_would_refuse_are_refused_before_the_fill(make_domain):
    with pytest.raises(ValueError, match="below MIN_SEPARATION.*Use a spacing at most"):
        sspheat.scattered_nodes(make_domain(), 0.05)


def test_a_tiny_disc_gets_its_nodes_without_an_overflow_warning():
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        nodes = sspheat.scattered_nodes(sspheat.domains.disc(1e-100), 1e-101, seed=0)
    assert len(nodes) > 300 and np.abs(nodes.points).max() <= 1e-100


def _grid_with(domain):
    g = sspheat.uniform_grid(11, 21, 1.0, 2.0)
    return sspheat.NodeSet(g.points, g.boundary, tags=g.tags, normals=g.normals,
                           corners=g.corners, domain=domain)


@pytest.mark.parametrize("domain", [sspheat.domains.disc(), sspheat.domains.rectangle(1, 1),
                                    sspheat.domains.rectangle(2, 4), sspheat.domains.l_shape()])
def test_a_grid_with_a_domain_it_does_not_fill_is_refused(domain):
    # re-probe 4, NW4: accepted, then a flux solve blamed the problem's boundary data
    with pytest.raises(ValueError, match=r"node \d+ at \(.*\) is a boundary node .* off the "
                                         r"boundary of the node set's domain .*give the nodes' "
                                         r"own domain"):
        _grid_with(domain)


@pytest.mark.parametrize("change", [dict(scale=2.0), dict(shift=0.1), dict(domain=0.9),
                                    dict(domain="square"), dict(domain="shifted")])
def test_disc_nodes_with_a_domain_they_do_not_fill_are_refused(change):
    disc = sspheat.domains.disc()
    nodes = sspheat.scattered_nodes(disc, 0.1, seed=0)
    domain = {0.9: sspheat.domains.disc(0.9), "square": sspheat.domains.rectangle(2, 2),
              "shifted": sspheat.domains.disc(1.0, (0.01, 0.0))}.get(change.get("domain"), disc)
    points = nodes.points * change.get("scale", 1.0) + change.get("shift", 0.0)
    with pytest.raises(ValueError, match="off the boundary of the node set's domain"):
        nodes.replace(points=points, domain=domain)


def test_interior_nodes_outside_the_domain_are_refused():
    # the L-shape's own nodes, with one interior node added in its cut-out
    shape = sspheat.domains.l_shape()
    nodes = sspheat.scattered_nodes(shape, 0.1, seed=0)
    extra = np.vstack([nodes.points, [0.5, -0.5]])
    with pytest.raises(ValueError, match=rf"node {len(nodes)} at \(0.5, -0.5\) is an interior "
                                         "node outside the node set's domain"):
        nodes.replace(points=extra, boundary=np.append(nodes.boundary, False),
                      tags=np.append(nodes.tags, ""), normals=np.vstack([nodes.normals,
                                                                         [np.nan, np.nan]]),
                      corners=np.append(nodes.corners, False))


def test_nodes_within_rounding_of_the_domain_are_accepted():
    nodes = sspheat.scattered_nodes(sspheat.domains.disc(), 0.05, seed=0)
    nudged = nodes.points * (1 + 1e-9)   # 1e-9 off the circle: 2e-8 of the spacing
    assert len(nodes.replace(points=nudged)) == len(nodes)


def test_a_corner_mask_that_disagrees_with_the_domain_is_refused():
    # re-probe 4, NW5: all False gave 3.70 % against FEM 0.090 % (41 x), silently
    g = sspheat.uniform_grid(21, 41, 1.0, 2.0)
    with pytest.raises(ValueError, match=r"node 0 at \(0, 0\) is a corner of the node set's "
                                         r"domain, but corners does not mark it \(4 node"):
        g.replace(corners=np.zeros(len(g), bool))
    wrong = g.corners.copy()
    wrong[1] = True
    with pytest.raises(ValueError, match=r"node 1 at \(0.05, 0\) is marked in corners, but is "
                                         "not a corner"):
        g.replace(corners=wrong)
    assert g.replace(corners=None).corners is None   # the geometric rule, by choice


@pytest.mark.parametrize("slots", [1, 2])
def test_the_cells_lists_beyond_their_slots_give_the_same_nodes(slots, monkeypatch):
    # a cell stores CELL_SLOTS nodes side by side and lists the rest: with fewer slots most
    # checks read the lists (a graded spacing puts many nodes in the cells of its fine part),
    # and the conflict checks, hence the nodes, must not change
    from sspheat.geometry import node_generation

    def graded(x, y):
        return 0.004 + 0.3 * np.hypot(x, y) ** 2

    expected = sspheat.scattered_nodes(domains.l_shape(), graded, seed=1).points
    monkeypatch.setattr(node_generation, "CELL_SLOTS", slots)
    assert np.array_equal(sspheat.scattered_nodes(domains.l_shape(), graded, seed=1).points,
                          expected)


@pytest.mark.parametrize("chunk", [100, 4096])
def test_the_candidates_drawn_in_chunks_give_the_same_nodes(chunk, monkeypatch):
    # the first pass draws its candidates CANDIDATE_CHUNK at a time and the gap passes test
    # theirs for the domain as many at a time: the random stream, hence the nodes, must not
    # depend on it (the annulus: points fall in its hole; the graded L-shape: some are thinned
    # out; with 100, the gap passes of both come in several chunks)
    from sspheat.geometry import node_generation

    annulus = sspheat.problems.get_problem("annulus_smooth").domain
    cases = [(annulus, 0.03), (domains.l_shape(), graded)]
    expected = [sspheat.scattered_nodes(domain, spacing, seed=2).points
                for domain, spacing in cases]
    monkeypatch.setattr(node_generation, "CANDIDATE_CHUNK", chunk)
    for (domain, spacing), points in zip(cases, expected):
        assert np.array_equal(sspheat.scattered_nodes(domain, spacing, seed=2).points, points)


def test_gap_corners_beyond_their_room_are_counted_and_found_again(monkeypatch):
    # with no room for corners every gap pass overflows, counts them and scans again: the
    # nodes must be the same
    from sspheat.geometry import node_generation

    expected = sspheat.scattered_nodes(domains.l_shape(), graded, seed=3).points
    monkeypatch.setattr(node_generation, "GAP_CORNERS_PER_NODE", 0)
    assert np.array_equal(sspheat.scattered_nodes(domains.l_shape(), graded, seed=3).points,
                          expected)
