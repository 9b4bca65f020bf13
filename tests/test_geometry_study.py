"""The measuring step, the registry of methods, and python -m studies.geometry (small, fast)."""

import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

import fem_reference
import sspheat
from studies import _measure, geometry
from studies._common import REPO


@pytest.fixture(scope="module")
def disc():
    problem = sspheat.problems.disc_exp_xy()
    nodes = sspheat.scattered_nodes(problem.domain, 0.2, seed=0)
    return problem, nodes, _measure.quadrature_on(nodes, problem.domain)


def known_field(problem, nodes, offset):
    """A result whose field is the exact solution plus a constant."""
    return _measure.MethodResult(
        "known", problem.exact(*nodes.points.T) + offset,
        lambda xy: problem.exact(*xy.T) + offset,
        lambda xy: np.column_stack(problem.gradient(*xy.T)),
        dict.fromkeys(_measure.INFO_COLUMNS, 0), dict.fromkeys(_measure.TIMING_COLUMNS, 0.0))


def test_the_exact_field_has_zero_errors(disc):
    problem, nodes, quad = disc
    row = _measure.measure(problem, nodes, known_field(problem, nodes, 0.0), quad)
    assert [row[e] for e in _measure.ERROR_COLUMNS] == [0.0, 0.0, 0.0, 0.0]
    assert sorted(row) == sorted(_measure.ROW_COLUMNS)


def test_a_constant_offset_has_the_known_errors(disc):
    problem, nodes, quad = disc
    offset = 0.01
    row = _measure.measure(problem, nodes, known_field(problem, nodes, offset), quad)
    mesh = fem_reference.node_mesh(nodes, problem.domain)
    a, b, c = (mesh.p[:, mesh.t[k]] for k in range(3))
    area = 0.5 * np.abs((b - a)[0] * (c - a)[1] - (b - a)[1] * (c - a)[0]).sum()
    exact = problem.exact(*nodes.points.T)
    assert row["l2_continuous"] == pytest.approx(offset * np.sqrt(area), rel=1e-12)
    assert row["max_error"] == pytest.approx(offset, rel=1e-12)
    assert row["l2_nodal_percent"] == pytest.approx(
        100 * offset * np.sqrt(len(nodes)) / np.linalg.norm(exact), rel=1e-12)
    assert row["h1_seminorm"] == 0.0


@pytest.mark.parametrize("method", list(_measure.NODE_SET_METHODS))
def test_every_method_returns_one_shape(disc, method):
    problem, nodes, quad = disc
    result = _measure.solve(method, problem, nodes)
    assert isinstance(result, _measure.MethodResult) and result.method == method
    assert result.temperature.shape == (len(nodes),)
    assert result.evaluate(quad.points).shape == (len(quad.points),)
    assert result.gradient(quad.points).shape == (len(quad.points), 2)
    assert set(result.info) == set(_measure.INFO_COLUMNS)
    assert set(result.timings) == set(_measure.TIMING_COLUMNS)
    assert result.timings["total_seconds"] == pytest.approx(
        result.timings["setup_seconds"] + result.timings["solve_seconds"])


@pytest.mark.parametrize("element", ["P1", "P2"])
def test_fem_measured_by_the_common_step_agrees_with_its_own_errors(disc, element):
    problem, nodes, quad = disc
    row = _measure.measure(problem, nodes, _measure.solve(f"fem-{element}", problem, nodes), quad)
    own = fem_reference.solve_on_nodes(problem, nodes, element, intorder=_measure.ERROR_INTORDER)
    assert row["l2_continuous"] == pytest.approx(own.l2_error, rel=1e-9)
    assert row["h1_seminorm"] == pytest.approx(own.h1_seminorm_error, rel=1e-9)
    assert row["l2_nodal_percent"] == pytest.approx(own.l2_nodal_percent, rel=1e-12)


def test_bad_input_to_the_measuring_step_is_named(disc):
    problem, nodes, quad = disc
    with pytest.raises(ValueError, match="unknown method 'fem-P4'"):
        _measure.solve("fem-P4", problem, nodes)
    p3 = _measure.solve("fem-P3", problem, nodes)
    with pytest.raises(ValueError, match="fem-P3 needs an error quadrature of degree at least 8"):
        _measure.measure(problem, nodes, p3, quad)
    short = _measure.MethodResult("short", np.zeros(3), None, None, {}, {})
    with pytest.raises(ValueError, match="one per node"):
        _measure.measure(problem, nodes, short, quad)
    field = _measure.solve("fem-P1", problem, nodes).evaluate
    with pytest.raises(ValueError, match="outside the FEM mesh"):
        field(np.array([[5.0, 5.0]]))


def test_a_method_that_raises_is_a_failure_row_and_enters_no_rate(monkeypatch):
    def refuse(problem, nodes):
        raise sspheat.SolveError("cannot vouch", None)

    monkeypatch.setitem(_measure.METHODS, "fem-P1", refuse)
    frame = geometry.run_study(["disc_exp_xy"], ["uniform"], [0.3, 0.2], ["ssph-rsgf", "fem-P1"])
    failed = frame[frame.method == "fem-P1"]
    assert failed.failure.str.startswith("SolveError: cannot vouch").all()
    assert frame[frame.method == "ssph-rsgf"].failure.isna().all()
    rates = geometry.rate_table(frame)
    assert np.isnan(geometry.rate_of(rates, "disc_exp_xy", "uniform", "fem-P1"))
    assert np.isfinite(geometry.rate_of(rates, "disc_exp_xy", "uniform", "ssph-rsgf"))


def test_graded_nodes_are_finer_at_the_focus():
    _, nodes = geometry.make_nodes("l_shape_corner", "graded", 0.1)
    near = np.hypot(*nodes.points.T) < 0.2
    assert near.sum() > 0.1 * len(nodes)   # 1 % of the area


@pytest.mark.parametrize("problem, vertices", [("l_shape_corner", 65), ("disc_exp_xy", 41)])
def test_mesh_nodes_fill_the_domain_and_triangulate_as_it(problem, vertices):
    problem_, nodes = geometry.make_nodes(problem, "mesh", 2)
    assert len(nodes) == vertices
    fem_reference.node_mesh(nodes, problem_.domain)   # raises if the nodes do not fit it


def test_the_mesh_kind_runs_only_where_a_mesh_is_made():
    cases = geometry.study_cases(["annulus_smooth", "disc_exp_xy"], ["mesh"], [0.1], ["fem-P1"])
    assert [(c.problem, c.size) for c in cases] == [("disc_exp_xy", lv)
                                                     for lv in geometry.MESH_LEVELS]


def run(*args):
    return subprocess.run([sys.executable, "-m", "studies.geometry", *args], cwd=REPO,
                          capture_output=True, text=True)


def test_small_end_to_end_run_writes_all_reports(tmp_path):
    result = run("--problems", "disc_exp_xy", "--spacings", "0.3,0.2", "--out", str(tmp_path))
    assert result.returncode == 0, result.stderr
    frame = pd.read_csv(tmp_path / "geometry.csv")
    assert list(frame.columns) == geometry.COLUMNS
    # uniform and graded at 2 spacings from SEEDS seeds each, and the mesh refined twice
    # (SMALL_MESH_LEVELS, one node set a level)
    scattered = 2 * 2 * geometry.SEEDS
    assert len(frame) == (scattered + 2) * len(_measure.NODE_SET_METHODS) and frame.failure.isna().all()
    assert sorted(frame.level.dropna().unique()) == list(geometry.SMALL_MESH_LEVELS)
    assert sorted(frame.seed.dropna().unique()) == list(range(geometry.SEEDS))
    assert frame[frame.node_kind == "mesh"].seed.isna().all()
    rules = pd.read_csv(tmp_path / "geometry_spacing_rules.csv")
    assert set(rules.spacing_rule) == {"nearest", "neighbours"}
    for name in ("nodes", "error_maps", "convergence_disc_exp_xy"):
        assert (tmp_path / "figures" / f"geometry_{name}.png").stat().st_size > 10_000
    text = (tmp_path / "geometry.md").read_text()
    assert "python -m studies.geometry --problems disc_exp_xy" in text
    assert "## Goals of issue 9, as measured" in text and "met**" in text
    assert f"## How much is the nodes' chance: {geometry.SEEDS} seeds" in text


@pytest.mark.parametrize("args, message", [
    (["--problems", "example3"], "unknown problem 'example3'"),
    (["--problems", "disc_exp_xy,disc_exp_xy"], "given twice in --problems"),
    (["--spacings", "0"], "must be a positive number"),
    (["--spacings", "0.1,x"], "spacing 'x' in --spacings must be a positive number"),
    (["--spacings", "0.1,0.1"], "given twice in --spacings"),
    (["--spacings", "5"], "--spacings 5 on l_shape_corner: spacing 5 is larger than the domain"),
    (["--spacings", "0.1", "--quick"], "not both"),
    (["--spacings", "1e-300", "--problems", "annulus_smooth"],   # h**2 underflows (B6)
     "makes more than 1e+308 nodes, more than this study's 200,000"),
    (["--node-kinds", "gmsh"], "unknown node kind 'gmsh'"),
    (["--jobs", "0"], "--jobs must be at least 1"),
    (["--seeds", "0"], "--seeds '0' must be a whole number from 1 to 10"),
    (["--seeds", "2.5"], "--seeds '2.5' must be a whole number"),
    (["--seeds", "10", "--spacings", "0.1,0.07,0.05"], "make 304 cases; one run takes at most 200"),
    (["--out", ""], "--out is empty"),
])
def test_bad_arguments_exit_2_with_one_line(args, message, capsys, tmp_path):
    # --out first, so that an argument that turned out valid cannot write into reports/
    with pytest.raises(SystemExit) as stop:
        geometry.main(["--out", str(tmp_path), *args])
    captured = capsys.readouterr()
    assert stop.value.code == 2 and captured.out == ""
    assert len(captured.err.strip().splitlines()) == 1 and message in captured.err


def synthetic(ssph_factor, ssph_power):
    """Rows of annulus_smooth: SSPH error ssph_factor * N^-ssph_power, P1's N^-1."""
    rows = []
    for n, h in ((100, 0.2), (400, 0.1), (1600, 0.05)):
        for method, error in (("ssph-rsgf", ssph_factor * n ** -ssph_power), ("fem-P1", n ** -1.0)):
            rows.append(dict(problem="annulus_smooth", node_kind="uniform", method=method,
                             spacing=h, nodes=n, l2_nodal_percent=error, l2_continuous=error,
                             h1_seminorm=error, failure=np.nan))
    return pd.DataFrame(rows)


@pytest.mark.parametrize("factor, power, rate, ratio", [
    (0.5, 1.0, "**met**", "**met**"),        # rate 2 in N^(-1/2), half P1's error
    (0.1, 0.8, "**not met**", "**met**"),    # rate 1.6, below P1 on these nodes
    (2.0, 1.0, "**met**", "**not met**"),    # twice P1's error
])
def test_the_goals_are_judged_from_the_numbers(factor, power, rate, ratio):
    frame = synthetic(factor, power)
    lines = geometry.goal_lines(frame, geometry.rate_table(frame))
    row = next(line for line in lines if line.startswith("| annulus_smooth | ssph-rsgf"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[2].startswith(f"{2 * power:.2f}") and cells[3] == rate and cells[5] == ratio


def test_example1_is_graded_toward_both_hot_corners():
    problem, nodes = geometry.make_nodes("example1", "graded", 0.1)
    _, uniform = geometry.make_nodes("example1", "uniform", 0.1)
    assert problem.name == "example1" and problem.domain.area == 2.0
    for corner in geometry.GRADING_FOCUS["example1"]:
        near = lambda pts: int((np.hypot(*(pts - corner).T) < 0.2).sum())
        # measured: 47 and 48 nodes within 0.2 of a corner against 9 and 9 on uniform nodes
        assert near(nodes.points) > 3 * near(uniform.points)


def test_seeds_give_different_node_sets_and_the_mean_is_over_them(monkeypatch):
    cases = geometry.study_cases(["disc_exp_xy"], ["uniform", "mesh"], [0.3], ["fem-P1"],
                                 levels=(2,), seeds=3)
    assert [(c.node_kind, c.seed) for c in cases] == [("uniform", 0), ("uniform", 1),
                                                      ("uniform", 2), ("mesh", None)]
    a, b = (geometry.make_nodes("disc_exp_xy", "uniform", 0.3, seed)[1] for seed in (0, 1))
    assert len(a) != len(b) or not np.array_equal(a.points, b.points)
    frame = geometry.run_study(["disc_exp_xy"], ["uniform", "mesh"], [0.3, 0.2], ["fem-P1"],
                               levels=(2,), seeds=3)
    mean = geometry.mean_over_seeds(frame)
    assert len(mean) == 3 and "seed" not in mean.columns
    for h, group in frame[frame.node_kind == "uniform"].groupby("spacing"):
        row = mean[(mean.node_kind == "uniform") & (mean.spacing == h)].iloc[0]
        assert row.l2_continuous == pytest.approx(group.l2_continuous.mean(), rel=1e-12)
        assert row.nodes == round(group.nodes.mean())
    # one failed seed makes the mean's case a failure, which enters no rate
    frame["failure"] = frame.failure.astype(object)
    frame.loc[frame.index[1], "failure"] = "SolveError: cannot vouch"
    mean = geometry.mean_over_seeds(frame)
    failed = mean[mean.failure.notna()]
    assert len(failed) == 1 and failed.failure.iloc[0].startswith("failed for seed(s) 1 of 3")
    assert np.isnan(geometry.rate_of(geometry.rate_table(mean), "disc_exp_xy", "uniform",
                                     "fem-P1"))


def test_the_gain_at_equal_n_interpolates_the_uniform_errors():
    rows = [dict(problem="example1", node_kind=kind, method="fem-P1", spacing=h, nodes=n,
                 l2_continuous=e, failure=np.nan)
            for kind, h, n, e in (("uniform", 0.1, 100, 1.0), ("uniform", 0.05, 400, 0.25),
                                  ("graded", 0.1, 200, 0.1), ("graded", 0.05, 800, 0.01))]
    gains = geometry.equal_n_gains(pd.DataFrame(rows), "example1", "fem-P1", "l2_continuous")
    # at N = 200 the uniform error is 1/2 (rate 2 in N^(-1/2)); N = 800 lies outside
    np.testing.assert_allclose(gains, [5.0])


def test_the_seed_spread_is_reported_from_each_seeds_fit():
    rows = []
    for seed, power in ((0, 0.9), (1, 1.1)):
        for h, n in ((0.2, 100), (0.1, 400), (0.05, 1600)):
            error = n ** -power
            rows.append(dict(problem="disc_exp_xy", node_kind="uniform", method="ssph-rsgf",
                             spacing=h, level=pd.NA, seed=seed, nodes=n, l2_nodal_percent=error,
                             l2_continuous=error, h1_seminorm=error, failure=np.nan))
    frame = pd.DataFrame(rows)
    mean = frame.groupby(geometry.CASE_KEYS, dropna=False, as_index=False).mean(numeric_only=True)
    mean["failure"] = np.nan
    lines = geometry.spread_lines(frame, geometry.rate_table(mean))
    row = next(line for line in lines if line.startswith("| disc_exp_xy"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[5] == "1.80–2.20" and cells[7] == "1.80–2.20"
    assert float(cells[3]) == pytest.approx(1600 ** 0.2, abs=0.01)
