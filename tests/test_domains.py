"""Domains: membership, boundary nodes, tags, normals, areas, meshes, and bad input."""

import meshio
import numpy as np
import pytest
import skfem

import sspheat
from sspheat import domains
from sspheat.geometry.domains import CircleLoop, Domain, PolygonLoop

HOUSE = [[0, 0], [2, 0], [2, 1], [1, 1.5], [0, 1]]
TRIANGLE_HOLE = [[0.4, 0.3], [0.8, 0.3], [0.6, 0.7]]

DOMAINS = {
    "rectangle": domains.rectangle(a=1.0, b=2.0),
    "disc": domains.disc(radius=1.0, center=(0.5, -0.5)),
    "annulus": domains.annulus(r_inner=0.5, r_outer=1.0, center=(0.0, 0.0)),
    "l_shape": domains.l_shape(),
    "plate_with_hole": domains.plate_with_hole(),
    "polygon": domains.polygon(HOUSE, holes=[TRIANGLE_HOLE]),
}


def inside_by_formula(name, x, y):
    """Independent membership tests, one per domain of DOMAINS."""
    if name == "rectangle":
        return (0 < x) & (x < 1) & (0 < y) & (y < 2)
    if name == "disc":
        return (x - 0.5) ** 2 + (y + 0.5) ** 2 < 1
    if name == "annulus":
        r2 = x ** 2 + y ** 2
        return (0.25 < r2) & (r2 < 1)
    if name == "l_shape":
        square = (np.abs(x) < 1) & (np.abs(y) < 1)
        return square & ~((x >= 0) & (y <= 0))
    if name == "plate_with_hole":
        return (0 < x) & (x < 1) & (0 < y) & (y < 1) & ((x - 0.5) ** 2 + (y - 0.5) ** 2 > 0.0625)
    house = (0 < x) & (x < 2) & (y > 0) & (y < np.where(x < 1, 1 + 0.5 * x, 2 - 0.5 * x))
    in_hole = (y > 0.3) & (y < 0.3 + 2 * (x - 0.4)) & (y < 0.3 + 2 * (0.8 - x))
    return house & ~in_hole


@pytest.mark.parametrize("name", DOMAINS)
def test_contains_agrees_with_a_formula(name):
    domain = DOMAINS[name]
    xmin, ymin, xmax, ymax = domain.bounding_box
    rng = np.random.default_rng(3)
    points = rng.uniform([xmin - 0.1, ymin - 0.1], [xmax + 0.1, ymax + 0.1], (20000, 2))
    expected = inside_by_formula(name, *points.T)
    assert np.array_equal(domain.contains(points), expected)
    assert 0.2 < expected.mean() < 1.0   # the sample probes both sides


@pytest.mark.parametrize("vertices", [[[0, 0], [1, 0], [1, 2], [0, 2]],
                                      [[0.3, -1.7], [0.3, 0.1], [-2.5, 0.1], [-2.5, -1.7]]])
def test_an_axis_aligned_rectangle_answers_as_shapely_does(vertices):
    import shapely
    loop = PolygonLoop(vertices, "edge")
    assert loop._rectangle is not None
    x0, y0, x1, y1 = loop.bounds
    # its sides, its corners and a rounding unit either side of them
    xs = np.concatenate([np.linspace(x0, x1, 7), np.nextafter([x0, x0, x1, x1], [-9, 9, -9, 9])])
    ys = np.concatenate([np.linspace(y0, y1, 7), np.nextafter([y0, y0, y1, y1], [-9, 9, -9, 9])])
    points = np.column_stack([a.ravel() for a in np.meshgrid(xs, ys)])
    for closed, test in ((False, shapely.contains_xy), (True, shapely.intersects_xy)):
        expected = test(loop._shape, points[:, 0], points[:, 1])
        assert np.array_equal(loop.inside(points, closed), expected)
        assert 0 < expected.sum() < len(points)


def test_other_quadrilaterals_are_not_taken_for_rectangles():
    assert PolygonLoop([[0, 0], [1, 1], [0, 2], [-1, 1]], "edge")._rectangle is None   # rotated
    assert PolygonLoop([[0, 0], [2, 0], [1, 1], [0, 1]], "edge")._rectangle is None   # trapezoid


@pytest.mark.parametrize("name", DOMAINS)
@pytest.mark.parametrize("spacing", [0.1, lambda x, y: 0.03 + 0.1 * np.abs(x)])
def test_normals_are_unit_and_outward(name, spacing):
    domain = DOMAINS[name]
    points, tags, normals = domain.boundary_nodes(spacing)
    assert np.allclose(np.hypot(*normals.T), 1.0, rtol=0, atol=1e-14)
    step = 1e-6
    assert not domain.contains(points + step * normals).any()
    assert domain.contains(points - step * normals).all()
    assert (tags != "").all()


@pytest.mark.parametrize("name", ["rectangle", "l_shape"])
def test_polygon_boundary_nodes_are_outside_the_open_domain(name):
    # axis-parallel edges: the nodes are exactly on them, so the open domain excludes them all
    points, _, _ = DOMAINS[name].boundary_nodes(0.1)
    assert not DOMAINS[name].contains(points).any()


@pytest.mark.parametrize("name, area", [
    ("rectangle", 2.0), ("disc", np.pi), ("annulus", 0.75 * np.pi), ("l_shape", 3.0),
    ("plate_with_hole", 1 - np.pi / 16), ("polygon", 2.5 - 0.08),
])
def test_area_and_bounding_box(name, area):
    domain = DOMAINS[name]
    assert domain.area == pytest.approx(area, rel=1e-14)
    xmin, ymin, xmax, ymax = domain.bounding_box
    points, _, _ = domain.boundary_nodes(0.05)
    # polygons reach their box at corners, circles between two nodes
    assert np.allclose([xmin, ymin], points.min(axis=0), rtol=0, atol=2e-3)
    assert np.allclose([xmax, ymax], points.max(axis=0), rtol=0, atol=2e-3)
    assert points.min(axis=0) @ [1, 1] >= xmin + ymin and points.max(axis=0) @ [1, 1] <= xmax + ymax


def test_rectangle_tags_edges_and_corners():
    points, tags, normals = domains.rectangle(a=1.0, b=2.0).boundary_nodes(0.25)
    x, y = points.T
    corner = np.isin(x, [0, 1]) & np.isin(y, [0, 2])
    for tag, on_edge, normal in [("bottom", y == 0, (0, -1)), ("right", x == 1, (1, 0)),
                                 ("top", y == 2, (0, 1)), ("left", x == 0, (-1, 0))]:
        assert on_edge[tags == tag].all()
        assert np.allclose(normals[(tags == tag) & ~corner], normal)
    # a corner belongs to the edge leaving it counterclockwise; its normal is the bisector
    at = {(px, py): (t, n) for (px, py), t, n in zip(points.tolist(), tags, normals)}
    root = np.sqrt(0.5)
    for xy, tag, normal in [((0, 0), "bottom", (-root, -root)), ((1, 0), "right", (root, -root)),
                            ((1, 2), "top", (root, root)), ((0, 2), "left", (-root, root))]:
        assert at[xy][0] == tag
        assert np.allclose(at[xy][1], normal, atol=1e-15)


def test_uniform_grid_tags_and_normals_match_the_rectangle():
    grid = sspheat.uniform_grid(nx=5, ny=9, a=1.0, b=2.0)   # dx = dy = 0.25
    points, tags, normals = domains.rectangle(a=1.0, b=2.0).boundary_nodes(0.25)
    where = {xy: k for k, xy in enumerate(map(tuple, grid.points.tolist()))}
    index = np.array([where[xy] for xy in map(tuple, points.tolist())])
    assert np.array_equal(np.sort(index), np.flatnonzero(grid.boundary))
    assert np.array_equal(grid.tags[index], tags)
    assert np.allclose(grid.normals[index], normals, rtol=0, atol=1e-15)
    assert (grid.tags[~grid.boundary] == "").all() and np.isnan(grid.normals[~grid.boundary]).all()
    jittered = sspheat.perturbed_grid(5, 9, 1.0, 2.0, fraction=0.3)
    assert np.array_equal(jittered.tags, grid.tags)


def test_l_shape_tags_and_reentrant_corner():
    points, tags, normals = domains.l_shape().boundary_nodes(0.25)
    origin = np.flatnonzero((points == 0).all(axis=1))
    assert origin.size == 1
    assert tags[origin[0]] == "reentrant"
    assert np.allclose(normals[origin[0]], np.array([1, -1]) / np.sqrt(2))
    x, y = points[tags == "reentrant"].T
    assert (((x == 0) & (y <= 0)) | ((y == 0) & (x >= 0))).all()
    assert set(tags) == {"bottom", "reentrant", "right", "top", "left"}


def test_polygon_tags_follow_the_given_edges_in_either_direction():
    vertices = np.array(HOUSE, dtype=float)
    named = [f"e{k}" for k in range(5)]
    for order, tags in [(slice(None), named), (slice(None, None, -1), None)]:
        given = vertices[order]
        edge_tags = tags or [f"edge{k}" for k in range(5)]
        domain = domains.polygon(given, tags=tags)
        points, node_tags, _ = domain.boundary_nodes(0.05)
        for k in range(5):
            a, b = given[k], given[(k + 1) % 5]
            on = node_tags == edge_tags[k]
            # nodes of edge k lie on the segment from a to b
            t = (points[on] - a) @ (b - a) / ((b - a) @ (b - a))
            assert np.allclose(a + t[:, None] * (b - a), points[on], atol=1e-12)
            assert ((t >= -1e-12) & (t <= 1 + 1e-12)).all() and on.sum() >= 2


def test_polygon_holes_are_tagged_and_their_normals_point_into_the_hole():
    domain = domains.polygon(HOUSE, holes=[TRIANGLE_HOLE])
    points, tags, normals = domain.boundary_nodes(0.05)
    hole = tags == "hole0"
    centre = np.mean(TRIANGLE_HOLE, axis=0)
    assert hole.sum() > 10
    assert (np.einsum("ij,ij->i", normals[hole], centre - points[hole]) > 0).all()
    assert domain.tags == ("edge0", "edge1", "edge2", "edge3", "edge4", "hole0")


@pytest.mark.parametrize("name", DOMAINS)
def test_boundary_nodes_include_corners_and_keep_the_spacing(name):
    domain = DOMAINS[name]
    spacing = 0.07
    points, _, _ = domain.boundary_nodes(spacing)
    for k, loop in enumerate(domain.loops):
        nodes, _, _ = loop.discretise(domains.Spacing(spacing), hole=k > 0)
        gaps = np.hypot(*(np.roll(nodes, -1, axis=0) - nodes).T)
        assert gaps.max() <= spacing * (1 + 1e-12)
        if isinstance(loop, PolygonLoop):
            assert all((np.abs(points - v).max(axis=1) == 0).any() for v in loop.vertices)
            lengths = np.hypot(*(np.roll(loop.vertices, -1, axis=0) - loop.vertices).T)
            expected = np.ceil(lengths / spacing).sum()
        else:
            expected = np.ceil(2 * np.pi * loop.radius / spacing)
            radii = np.hypot(*(nodes - loop.center).T)
            assert np.allclose(radii, loop.radius, rtol=0, atol=1e-15)
        assert len(nodes) == expected


def test_variable_boundary_spacing_follows_the_spacing_function():
    def spacing(x, y):
        return 0.01 + 0.2 * np.hypot(x, y)

    points, _, _ = domains.l_shape().boundary_nodes(spacing)
    ahead = np.roll(points, -1, axis=0)
    gaps = np.hypot(*(ahead - points).T)
    local = np.maximum(spacing(*points.T), spacing(*ahead.T))
    assert (gaps <= 1.01 * local).all()
    assert (gaps >= 0.5 * local).mean() > 0.95   # not needlessly fine either
    near = np.hypot(*points.T) < 0.1
    assert gaps[near].max() < 0.04 and gaps[~near].max() > 0.2


def test_inradius():
    assert DOMAINS["rectangle"].inradius == pytest.approx(0.5, rel=1e-3)
    assert DOMAINS["annulus"].inradius == pytest.approx(0.25, rel=4e-3)
    assert DOMAINS["disc"].inradius == pytest.approx(1.0, rel=1e-3)


def test_domains_are_immutable():
    domain = domains.l_shape()
    with pytest.raises(AttributeError):
        domain.holes = ()
    with pytest.raises(ValueError):
        domain.outer.vertices[0, 0] = 3.0


# --- meshes --------------------------------------------------------------------------------

def square_with_hole_mesh():
    """A scikit-fem mesh of [0, 1]^2 without the square (0.375, 0.625)^2."""
    mesh = skfem.MeshTri.init_tensor(np.linspace(0, 1, 9), np.linspace(0, 1, 9))
    centre = mesh.p[:, mesh.t].mean(axis=1)
    hole = (np.abs(centre - 0.5) < 0.125).all(axis=0)
    return mesh.remove_elements(np.flatnonzero(hole))


def write_gmsh(path, mesh, groups):
    """Write a scikit-fem mesh as gmsh 2.2 with named physical lines (name -> facet indices)."""
    lines, ids, field_data = [], [], {"domain": np.array([100, 2])}
    for k, (name, facets) in enumerate(groups.items(), start=1):
        lines.append(mesh.facets[:, facets].T)
        ids.append(np.full(len(facets), k))
        field_data[name] = np.array([k, 1])
    ids = np.concatenate(ids)
    triangles = np.full(mesh.t.shape[1], 100)
    out = meshio.Mesh(mesh.p.T, [("line", np.concatenate(lines)), ("triangle", mesh.t.T)],
                      cell_data={"gmsh:physical": [ids, triangles],
                                 "gmsh:geometrical": [ids, triangles]},
                      field_data=field_data)
    meshio.write(path, out, file_format="gmsh22", binary=False)


def test_from_mesh_of_a_scikit_fem_mesh_with_named_boundaries():
    domain = domains.from_mesh(skfem.MeshTri().refined(3).with_defaults())
    assert domain.area == pytest.approx(1.0, rel=1e-14)
    assert set(domain.tags) == {"left", "right", "bottom", "top"}
    points, tags, normals = domain.boundary_nodes(1 / 8)
    assert len(points) == 32
    assert (points[tags == "left", 0] == 0).all() and (points[tags == "top", 1] == 1).all()
    assert not domain.contains(points + 1e-6 * normals).any()


def test_from_mesh_finds_holes_and_defaults_unnamed_facets():
    mesh = square_with_hole_mesh()
    domain = domains.from_mesh(mesh)
    assert len(domain.holes) == 1 and domain.tags == ("boundary",)
    assert domain.area == pytest.approx(1 - 0.25 ** 2, rel=1e-12)
    assert not domain.contains([[0.5, 0.5]])[0] and domain.contains([[0.1, 0.5]])[0]


def test_from_mesh_reads_gmsh_physical_groups(tmp_path):
    mesh = skfem.MeshTri().refined(2).with_defaults()
    path = tmp_path / "square.msh"
    write_gmsh(path, mesh, {"cold": mesh.boundaries["left"], "hot": mesh.boundaries["top"]})
    domain = domains.from_mesh(path)
    assert set(domain.tags) == {"cold", "hot", "boundary"}
    points, tags, _ = domain.boundary_nodes(0.25)
    assert (points[tags == "cold", 0] == 0).all() and (points[tags == "hot", 1] == 1).all()
    assert domains.from_mesh(str(path)).area == pytest.approx(1.0)


# --- bad input -----------------------------------------------------------------------------

@pytest.mark.parametrize("vertices, holes, error, match", [
    ([[0, 0], [1, 1], [1, 0], [0, 1]], (), ValueError, "not simple.*Self-intersection"),
    ([[0, 0], [1, 0]], (), ValueError, "at least 3 vertices, got 2"),
    ([[0, 0], [1, 0], [2, 0]], (), ValueError, "zero area"),
    ([[0, 0], [1, 0], [1, 0], [0, 1]], (), ValueError, "vertices 1 and 2 coincide"),
    ([[0, 0], [1, 0], [np.nan, 1]], (), ValueError, "NaN"),
    ([[0, 0], [4, 0], [4, 4], [0, 4]], [[[5, 5], [6, 5], [6, 6]]], ValueError,
     "hole 0 is not strictly inside"),
    ([[0, 0], [4, 0], [4, 4], [0, 4]], [[[3, 1], [5, 1], [5, 2]]], ValueError,
     "hole 0 is not strictly inside"),
    ([[0, 0], [4, 0], [4, 4], [0, 4]], [[[0, 1], [1, 1], [1, 2]]], ValueError,
     "hole 0 is not strictly inside"),
    ([[0, 0], [4, 0], [4, 4], [0, 4]], [[[1, 1], [2, 1], [2, 2]], [[1.5, 1.2], [3, 1.2], [3, 3]]],
     ValueError, "holes 0 and 1 overlap or touch"),
    ([[0, 0], [4, 0], [4, 4], [0, 4]], [[[1, 1], [2, 1], [2, 2]], [[2, 1], [3, 1], [3, 2]]],
     ValueError, "holes 0 and 1 overlap or touch"),
])
def test_polygon_rejects_bad_geometry(vertices, holes, error, match):
    with pytest.raises(error, match=match):
        domains.polygon(vertices, holes=holes)


@pytest.mark.parametrize("make, error, match", [
    (lambda: domains.polygon(HOUSE, tags=["a", "b"]), ValueError,
     "one tag per edge: the polygon has 5 edges, got 2"),
    (lambda: domains.polygon(HOUSE, tags=["a", "b", "", "d", "e"]), ValueError, "non-empty string"),
    (lambda: domains.polygon(HOUSE, tags=["a", "b", 3, "d", "e"]), TypeError, "must be a string"),
    (lambda: domains.annulus(r_inner=1.0, r_outer=0.5), ValueError, "r_inner must be smaller"),
    (lambda: domains.disc(radius=0.0), ValueError, "radius must be a finite number > 0"),
    (lambda: domains.disc(center=(0.0, 1.0, 2.0)), ValueError, "center must be a pair"),
    (lambda: domains.rectangle(a=-1.0), ValueError, "a must be a finite number > 0"),
    (lambda: domains.plate_with_hole(radius=0.6), ValueError, "hole 0 is not strictly inside"),
    (lambda: Domain("square"), TypeError, "outer must be a PolygonLoop or a CircleLoop"),
    (lambda: Domain(CircleLoop((0, 0), 1.0, "c"), ["x"]), TypeError, "hole 0 must be"),
])
def test_domain_factories_reject_bad_arguments(make, error, match):
    with pytest.raises(error, match=match):
        make()


@pytest.mark.parametrize("spacing, error, match", [
    (0.0, ValueError, "spacing must be a finite number > 0"),
    (-0.1, ValueError, "spacing must be a finite number > 0"),
    (np.nan, ValueError, "spacing must be a finite number > 0"),
    ("0.1", TypeError, "spacing must be a positive number or a function"),
    (0.6, ValueError, "spacing 0.6 is larger than the domain.*radius 0.5"),
    (lambda x, y: x - 0.5, ValueError, r"spacing\(x, y\) returned -0.5 at \(x, y\) = \(0, 0\)"),
    (lambda x, y: np.where(y > 1.5, np.nan, 0.1), ValueError, r"returned nan at"),
    (lambda x, y: np.full(3, 0.1), ValueError, "one value per point"),
    (lambda x, y: 5.0 + x, ValueError, "larger than the domain"),
])
def test_boundary_nodes_reject_bad_spacing(spacing, error, match):
    with pytest.raises(error, match=match):
        domains.rectangle(a=1.0, b=2.0).boundary_nodes(spacing)


def test_from_mesh_rejects_what_it_cannot_use(tmp_path):
    with pytest.raises(FileNotFoundError, match="does not exist"):
        domains.from_mesh(tmp_path / "missing.msh")
    garbage = tmp_path / "garbage.msh"
    garbage.write_text("$MeshFormat\nthis is not a mesh\n")
    with pytest.raises(ValueError, match="could not read .*garbage.msh.* as a mesh"):
        domains.from_mesh(garbage)
    unknown = tmp_path / "garbage.xyz"
    unknown.write_text("1 2 3\n")
    with pytest.raises(ValueError, match="could not read .*garbage.xyz.* as a mesh"):
        domains.from_mesh(unknown)
    points_only = meshio.Mesh(np.random.default_rng(0).random((5, 2)), [])
    with pytest.raises(ValueError, match="no triangle or quad cells, so it has no boundary"):
        domains.from_mesh(points_only)
    lines_only = meshio.Mesh(np.eye(2), [("line", np.array([[0, 1]]))])
    with pytest.raises(ValueError, match="no boundary information"):
        domains.from_mesh(lines_only)
    with pytest.raises(TypeError, match="expected a meshio.Mesh, a scikit-fem mesh or the path"):
        domains.from_mesh(42)
    two = skfem.MeshTri.init_tensor(np.linspace(0, 3, 4), np.linspace(0, 1, 2))
    middle = np.abs(two.p[0, two.t].mean(axis=0) - 1.5) < 0.5   # cells over 1 < x < 2
    two = two.remove_elements(np.flatnonzero(middle))
    with pytest.raises(ValueError, match="the mesh has 2 separate parts"):
        domains.from_mesh(two)
    tetra = skfem.MeshTet()
    with pytest.raises(ValueError, match="expected a 2D triangle or quad mesh"):
        domains.from_mesh(tetra)


def test_corners_are_the_vertices_that_turn_or_change_tag():
    t = np.linspace(0, 2 * np.pi, 64, endpoint=False)
    circle_like = domains.polygon(np.column_stack([np.cos(t), np.sin(t)]),
                                  tags=["a"] * 32 + ["b"] * 32)
    # 5.6 degrees a turn: only the two tag changes are corners
    np.testing.assert_allclose(circle_like.corners, [[1.0, 0.0], [-1.0, 0.0]], atol=1e-15)
    assert len(domains.l_shape().corners) == 6 and len(domains.disc().corners) == 0
    plate = domains.plate_with_hole(1.0, 1.0, 0.25)
    points, _, _ = plate.boundary_nodes(0.1)
    assert plate.corner_mask(points).sum() == 4
