"""Consistency of the SSPH basis: quadratics are reproduced exactly."""

import numpy as np
import pytest

import sspheat
from sspheat import _parallel, kernels

NAMES = ("value", "dx", "dy", "dxx", "dyy", "dxy", "laplacian")


def random_quadratic(rng):
    c = rng.normal(size=6)

    def f(x, y):
        return c[0] + c[1] * x + c[2] * y + c[3] * x**2 + c[4] * y**2 + c[5] * x * y

    def derivatives(x, y):
        return {"value": f(x, y), "dx": c[1] + 2 * c[3] * x + c[5] * y,
                "dy": c[2] + 2 * c[4] * y + c[5] * x, "dxx": 2 * c[3] + 0 * x,
                "dyy": 2 * c[4] + 0 * x, "dxy": c[5] + 0 * x, "laplacian": 2 * (c[3] + c[4]) + 0 * x}

    return f, derivatives


def assert_reproduces(ops, f, derivatives, nodes, rtol=1e-9):
    values = f(*nodes.points.T)
    exact = derivatives(*ops.points.T)
    for name in NAMES:
        scale = max(np.abs(exact[name]).max(), 1.0)
        np.testing.assert_allclose(ops[name] @ values, exact[name], rtol=rtol, atol=rtol * scale,
                                   err_msg=name)


@pytest.mark.parametrize("kernel", sorted(kernels.BUILTIN))
@pytest.mark.parametrize("fraction", [0.0, 0.1])
def test_quadratics_are_reproduced_at_interior_nodes(kernel, fraction, rng):
    nodes = sspheat.perturbed_grid(17, 37, 1.0, 2.0, fraction=fraction, seed=7)
    ops = sspheat.ssph_operators(nodes, nodes.points[nodes.interior], kernel=kernel)
    assert ops.grown.size == 0
    for _ in range(3):
        assert_reproduces(ops, *random_quadratic(rng), nodes)


def test_quadratics_are_reproduced_at_arbitrary_points(rng):
    nodes = sspheat.uniform_grid(9, 18, 1.0, 2.0)
    points = rng.uniform([0.2, 0.2], [0.8, 1.8], size=(200, 2))
    ops = sspheat.ssph_operators(nodes, points)
    assert_reproduces(ops, *random_quadratic(rng), nodes)


def test_higher_order_reproduces_cubics(rng):
    nodes = sspheat.uniform_grid(13, 13)
    ops = sspheat.ssph_operators(nodes, nodes.points[nodes.interior], order=3,
                                 support_factor=3.0, derivatives=("laplacian", (3, 0)),
                                 stencil_policy="grow")
    c = rng.normal(size=4)
    x, y = nodes.points.T
    f = c[0] * x**3 + c[1] * x**2 * y + c[2] * x * y**2 + c[3] * y**3
    xi, yi = ops.points.T
    np.testing.assert_allclose(ops["laplacian"] @ f, (6 * c[0] + 2 * c[2]) * xi
                               + (2 * c[1] + 6 * c[3]) * yi, rtol=1e-8, atol=1e-8)
    np.testing.assert_allclose(ops[(3, 0)] @ f, 6 * c[0], rtol=1e-7)


def test_operator_rows_are_sparse_and_local():
    nodes = sspheat.uniform_grid(17, 37, 1.0, 2.0)
    ops = sspheat.ssph_operators(nodes, nodes.points[nodes.interior], derivatives=("laplacian",))
    # d = 2 with dx > dy: the 9-point stencil (second neighbours sit on the support's edge)
    assert set(np.diff(ops["laplacian"].indptr)) == {9}


def test_boundary_stencil_raises_with_particle_and_sufficient_support():
    nodes = sspheat.uniform_grid(5, 10, 1.0, 2.0)
    with pytest.raises(sspheat.StencilError) as info:
        sspheat.ssph_operators(nodes, derivatives=("value",))
    error = info.value
    assert error.index == 0 and error.point == (0.0, 0.0)
    assert error.neighbours == 4
    assert "stencil_policy='grow'" in str(error) and "support_factor >=" in str(error)
    # the suggested support really is enough for that particle
    sspheat.ssph_operators(nodes, nodes.points[:1], support_factor=error.sufficient_support_factor)


def test_grow_policy_grows_only_unsound_stencils_and_keeps_consistency(rng):
    nodes = sspheat.uniform_grid(9, 18, 1.0, 2.0)
    ops = sspheat.ssph_operators(nodes, stencil_policy="grow")
    assert set(ops.grown) == set(np.flatnonzero(nodes.boundary))
    assert np.all(ops.support_radius[nodes.interior] == 2.0 * nodes.spacing[nodes.interior])
    assert_reproduces(ops, *random_quadratic(rng), nodes)


def test_heavily_perturbed_nodes_need_growth_with_the_papers_spacing_rule():
    nodes = sspheat.perturbed_grid(17, 37, 1.0, 2.0, fraction=0.3, seed=1, spacing_rule="nearest")
    with pytest.raises(sspheat.StencilError, match="particle"):
        sspheat.ssph_operators(nodes, nodes.points[nodes.interior])
    ops = sspheat.ssph_operators(nodes, nodes.points[nodes.interior], stencil_policy="grow")
    assert 0 < ops.grown.size < nodes.interior.size
    robust = sspheat.perturbed_grid(17, 37, 1.0, 2.0, fraction=0.3, seed=1)
    assert sspheat.ssph_operators(robust, at_nodes=robust.interior).grown.size == 0


def test_weights_do_not_depend_on_kernel_normalisation():
    nodes = sspheat.perturbed_grid(9, 9, fraction=0.2, seed=3)
    base = kernels.BUILTIN["rsgf"]
    scaled = kernels.Kernel("x", lambda q: 7.0 * base.shape(q), 1.0)
    pts = nodes.points[nodes.interior]
    a = sspheat.ssph_operators(nodes, pts, kernel=base, derivatives=("dxx",))["dxx"]
    b = sspheat.ssph_operators(nodes, pts, kernel=scaled, derivatives=("dxx",))["dxx"]
    np.testing.assert_allclose(a.toarray(), b.toarray(), rtol=1e-10, atol=1e-8)


# on uniform nodes C is well conditioned and the engines agree to 1e-9; the grown
# stencils of 30 %-perturbed nodes may have cond(C) up to 1e10 (the soundness threshold
# is 1e-10 on an estimate that bounds 1/cond from below), which amplifies round-off to
# about 1e-6 of a row's largest weight (measured: 5e-7, Wendland C2, dxy). Each row is one
# solve with its own C, so the error is compared with that row's scale.
@pytest.mark.parametrize("fraction, policy, rtol", [(0.0, "raise", 1e-9), (0.3, "grow", 1e-6)])
@pytest.mark.parametrize("kernel", ["rsgf", "rgf", "wendland_c2"])
def test_compiled_and_numpy_engines_give_the_same_operators(fraction, policy, rtol, kernel):
    nodes = sspheat.perturbed_grid(33, 65, 1.0, 2.0, fraction=fraction, seed=5)
    pts = nodes.points[nodes.interior]
    args = dict(kernel=kernel, stencil_policy=policy, derivatives=NAMES)
    fast = sspheat.ssph_operators(nodes, pts, engine="compiled", **args)
    reference = sspheat.ssph_operators(nodes, pts, engine="numpy", **args)
    np.testing.assert_array_equal(fast.grown, reference.grown)
    for name in NAMES:
        a, b = fast[name], reference[name]
        np.testing.assert_array_equal(a.indptr, b.indptr)
        np.testing.assert_array_equal(a.indices, b.indices)
        row_scale = np.maximum.reduceat(np.abs(b.data), b.indptr[:-1])
        row_of_entry = np.repeat(np.arange(b.shape[0]), np.diff(b.indptr))
        relative = np.abs(a.data - b.data) / row_scale[row_of_entry]
        assert relative.max() <= rtol, (name, relative.max())


def test_engines_agree_on_which_stencils_are_unsound():
    nodes = sspheat.uniform_grid(9, 18, 1.0, 2.0)
    for engine in ("compiled", "numpy"):
        with pytest.raises(sspheat.StencilError) as info:
            sspheat.ssph_operators(nodes, engine=engine)
        assert info.value.index == 0 and info.value.neighbours == 4


def test_operators_at_nodes_equal_operators_at_their_coordinates():
    nodes = sspheat.perturbed_grid(17, 37, 1.0, 2.0, fraction=0.1, seed=2)
    by_index = sspheat.ssph_operators(nodes, at_nodes=nodes.interior, derivatives=("laplacian",))
    by_point = sspheat.ssph_operators(nodes, nodes.points[nodes.interior], derivatives=("laplacian",))
    assert (by_index["laplacian"] != by_point["laplacian"]).nnz == 0
    with pytest.raises(ValueError, match="outside"):
        sspheat.ssph_operators(nodes, at_nodes=[0, len(nodes)])
    with pytest.raises(ValueError, match="not both"):
        sspheat.ssph_operators(nodes, nodes.points[:2], at_nodes=[0, 1])


def test_weights_on_all_cores_equal_weights_on_one(monkeypatch):
    nodes = sspheat.perturbed_grid(33, 65, 1.0, 2.0, fraction=0.3, seed=5)   # 9 blocks
    serial = sspheat.ssph_operators(nodes, stencil_policy="grow", derivatives=NAMES)
    monkeypatch.setattr(_parallel, "PARALLEL_MIN", 1)
    parallel = sspheat.ssph_operators(nodes, stencil_policy="grow", derivatives=NAMES)
    for name in NAMES:
        np.testing.assert_array_equal(parallel[name].data, serial[name].data)
        np.testing.assert_array_equal(parallel[name].indices, serial[name].indices)


# scipy sorts a CSR matrix's indices in place (sort_indices, sum_duplicates, abs): operators
# of one call must not share their index arrays, or one such call scrambles the others
@pytest.mark.parametrize("in_place", ["sort_indices", "sum_duplicates", "abs"])
def test_operators_of_one_call_are_independent_matrices(in_place):
    nodes = sspheat.perturbed_grid(10, 17, 1.0, 2.0, fraction=0.3, seed=34852)
    ops = sspheat.ssph_operators(nodes, derivatives=("value", "dx"), stencil_policy="grow")
    before = ops["dx"].toarray()
    if in_place == "abs":
        abs(ops["value"])
    else:
        getattr(ops["value"], in_place)()
    np.testing.assert_array_equal(ops["dx"].toarray(), before)


def test_operators_do_not_depend_on_how_their_entry_buffers_grow(monkeypatch):
    from sspheat.approximation.basis import growth

    nodes = sspheat.perturbed_grid(33, 65, 1.0, 2.0, fraction=0.3, seed=3)
    expected = sspheat.ssph_operators(nodes, derivatives=("laplacian", "dx"),
                                      stencil_policy="grow")
    monkeypatch.setattr(growth, "ENTRIES_PER_POINT", 1)   # grows at every batch
    monkeypatch.setattr(growth, "CHUNK", 100)
    again = sspheat.ssph_operators(nodes, derivatives=("laplacian", "dx"), stencil_policy="grow")
    for name in ("laplacian", "dx"):
        difference = expected[name] - again[name]
        assert difference.nnz == 0 or abs(difference).max() == 0.0
