"""The bucket grid and the KD-tree find the same neighbours, on every kind of particle set."""

import numpy as np
import pytest

import sspheat
from sspheat import _parallel
from sspheat.geometry.neighbours import CLUSTERING_LIMIT, BucketGrid, KDTree, neighbour_search


def _clouds():
    rng = np.random.default_rng(11)
    grid = sspheat.uniform_grid(21, 41, 1.0, 2.0).points
    yield "grid", grid
    yield "perturbed", sspheat.perturbed_grid(21, 41, 1.0, 2.0, fraction=0.4, seed=2).points
    yield "random", rng.uniform(-3.0, 5.0, size=(2000, 2))
    # a dense cluster in a sparse cloud, and a graded set: cells of very different crowding
    yield "clustered", np.vstack([rng.uniform(0, 1, (300, 2)),
                                  0.5 + 1e-3 * rng.standard_normal((700, 2))])
    yield "graded", np.column_stack([np.linspace(0, 1, 40) ** 3, np.zeros(40)]).repeat(
        10, axis=0) + np.column_stack([np.zeros(400), np.tile(np.linspace(0, 1, 10), 40)])
    yield "collinear", np.column_stack([np.linspace(0, 1, 50), 2 * np.linspace(0, 1, 50)])
    yield "thin", np.column_stack([rng.uniform(0, 1, 500), 1e-9 * rng.uniform(0, 1, 500)])


CLOUDS = dict(_clouds())


@pytest.fixture(params=list(CLOUDS))
def cloud(request):
    points = np.unique(CLOUDS[request.param], axis=0)
    return points, BucketGrid(points), KDTree(points)


def _as_sets(neighbours, distance):
    return [set(row[np.isfinite(d)].tolist()) for row, d in zip(neighbours, distance)]


def test_nearest_other_particle_agrees(cloud):
    points, grid, tree = cloud
    d_grid, i_grid = grid.nearest_other()
    d_tree, i_tree = tree.nearest_other()
    np.testing.assert_allclose(d_grid, d_tree, rtol=1e-14)
    assert np.all(i_grid != np.arange(len(points)))
    # ties may pick different particles, at the same distance
    np.testing.assert_allclose(np.hypot(*(points[i_grid] - points).T), d_tree, rtol=1e-14)


def test_nearest_particle_to_arbitrary_points_agrees(cloud, rng):
    points, grid, tree = cloud
    lo, hi = points.min(axis=0), points.max(axis=0)
    queries = rng.uniform(lo - (hi - lo), hi + (hi - lo), size=(500, 2))   # many outside
    np.testing.assert_allclose(grid.nearest(queries)[0], tree.nearest(queries)[0], rtol=1e-14)


@pytest.mark.parametrize("factor", [1.0, 1.5, 2.0, 4.5])
def test_particles_within_a_radius_agree(cloud, factor):
    points, grid, tree = cloud
    # a particle at exactly the radius is in or out by round-off (find_stencils keeps such
    # particles out with EDGE_TOLERANCE); the same margin here
    radius = factor * tree.nearest_other()[0] * (1 - 1e-10)
    found = grid.within(points, radius)
    assert found[0].shape == found[1].shape
    assert _as_sets(*found) == _as_sets(*tree.within(points, radius))
    counts = np.isfinite(found[1]).sum(axis=1)
    assert found[1].shape[1] == counts.max()
    assert np.all(found[1][np.isfinite(found[1])] < np.repeat(radius, counts))


def test_particles_exactly_at_the_radius_are_outside():
    points = sspheat.uniform_grid(5, 5).points
    spacing = 0.25
    for search in (BucketGrid(points), KDTree(points)):
        neighbours, distance = search.within(points[12:13], np.array([spacing]))
        assert _as_sets(neighbours, distance) == [{12}]


def test_clustered_particles_get_the_tree_and_even_ones_the_grid():
    assert isinstance(neighbour_search(CLOUDS["grid"]), BucketGrid)
    assert isinstance(neighbour_search(CLOUDS["random"]), BucketGrid)
    clustered = np.unique(CLOUDS["clustered"], axis=0)
    assert BucketGrid(clustered).crowding() > CLUSTERING_LIMIT
    assert isinstance(neighbour_search(clustered), KDTree)


def test_operators_do_not_depend_on_the_search_structure():
    nodes = sspheat.perturbed_grid(17, 33, 1.0, 2.0, fraction=0.3, seed=4)
    with_tree = sspheat.NodeSet(nodes.points, nodes.boundary, spacing_rule="nearest")
    nodes = sspheat.NodeSet(nodes.points, nodes.boundary, spacing_rule="nearest")
    object.__setattr__(with_tree, "search", KDTree(nodes.search.points))
    a = sspheat.ssph_operators(nodes, stencil_policy="grow", derivatives=("laplacian",))
    b = sspheat.ssph_operators(with_tree, stencil_policy="grow", derivatives=("laplacian",))
    np.testing.assert_array_equal(a.grown, b.grown)
    np.testing.assert_allclose(a["laplacian"].toarray(), b["laplacian"].toarray(),
                               rtol=1e-8, atol=1e-8 * abs(b["laplacian"]).max())


def test_parallel_and_serial_scans_agree(monkeypatch):
    points = sspheat.perturbed_grid(101, 101, fraction=0.3, seed=8).points   # several blocks
    radius = np.full(len(points), 0.025)
    serial = BucketGrid(points)
    expected = serial.nearest_other(), serial.within(points, radius)
    monkeypatch.setattr(_parallel, "PARALLEL_MIN", 1)
    parallel = BucketGrid(points)
    (d, i), (nb, dist) = parallel.nearest_other(), parallel.within(points, radius)
    np.testing.assert_array_equal(d, expected[0][0])
    np.testing.assert_array_equal(i, expected[0][1])
    np.testing.assert_array_equal(nb, expected[1][0])
    np.testing.assert_array_equal(dist, expected[1][1])
    # the NodeSet's spacing scan (k = 8): the same on every core, and its nearest is k = 1's
    for got, want in zip(parallel.nearest_and_kth_other(8), serial.nearest_and_kth_other(8)):
        np.testing.assert_array_equal(got, want)
    np.testing.assert_array_equal(parallel.nearest_and_kth_other(8)[1], i)


@pytest.mark.parametrize("k", [1, 2, 8])
def test_nearest_and_kth_nearest_other_particle_agree(cloud, k):
    points, grid, tree = cloud
    k = min(k, len(points) - 1)
    ranked = np.sort(np.hypot(*(points[:, None, :] - points[None, :, :]).T), axis=0)
    for search in (grid, tree):
        nearest, index, kth = search.nearest_and_kth_other(k)
        np.testing.assert_allclose(kth, ranked[k], rtol=1e-14)
        np.testing.assert_allclose(nearest, ranked[1], rtol=1e-14)
        np.testing.assert_allclose(np.hypot(*(points[index] - points).T), nearest, rtol=1e-14)
    # the bucket grid's nearest particle is the one its k = 1 scan finds (ties: the first
    # found); cKDTree may break ties differently for another k
    np.testing.assert_array_equal(grid.nearest_and_kth_other(k)[1], grid.nearest_other()[1])
