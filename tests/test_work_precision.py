"""python -m studies.work_precision: the "to reach" interpolation, the CLI on its quick levels,
and claim 5's remedy lines read from its CSV."""

import numpy as np
import pandas as pd
import pytest

from studies import claims, work_precision
from studies.work_precision import to_reach


# ---- DOFs and seconds to reach a target ---------------------------------------------------

@pytest.mark.parametrize("rate", [1.0, 2.0, 4.5])
@pytest.mark.parametrize("between, fraction", [(0, 0.5), (1, 0.3), (3, 0.9)])
def test_to_reach_is_exact_for_a_power_law(rate, between, fraction):
    cost = np.array([150.0, 560.0, 2100.0, 8400.0, 33000.0])
    error = 0.1 * (cost / cost[0]) ** -rate
    # a target between two measured cases, a fraction of the way in log error
    target = error[between] * (error[between + 1] / error[between]) ** fraction
    value, how = to_reach(cost, error, target)
    assert how == "interpolated"
    assert value == pytest.approx(cost[0] * (target / 0.1) ** (-1.0 / rate), rel=1e-12)


def test_to_reach_never_extrapolates():
    cost = np.array([100.0, 400.0, 1600.0])
    error = np.array([1e-3, 1e-4, 1e-5])
    assert to_reach(cost, error, 1e-6) == (pytest.approx(np.nan, nan_ok=True), "not reached")
    assert np.isnan(to_reach(cost, error, 1e-6)[0])
    assert to_reach(cost, error, 1e-2) == (100.0, "coarsest")   # an upper bound only
    assert to_reach(cost, error, 1e-5) == (pytest.approx(1600.0), "interpolated")


def test_to_reach_takes_the_first_crossing_of_an_erratic_series():
    cost = np.array([1.0, 2.0, 4.0, 8.0])
    error = np.array([1e-2, 1e-4, 1e-3, 1e-5])   # reached at 2, lost at 4, reached again
    value, how = to_reach(cost, error, 1e-3)
    assert how == "interpolated" and value == pytest.approx(np.sqrt(2.0), rel=1e-12)


def test_to_reach_refuses_failed_cases():
    with pytest.raises(ValueError, match="finished cases only"):
        to_reach([1.0, 2.0], [1e-3, np.nan], 1e-4)
    with pytest.raises(ValueError, match="1-D of one length"):
        to_reach([1.0, 2.0], [1e-3], 1e-4)


# ---- the CLI -------------------------------------------------------------------------------

def exit_status(argv, capsys):
    with pytest.raises(SystemExit) as info:
        work_precision.main(argv)
    return info.value.code, capsys.readouterr().err


@pytest.mark.parametrize("argv, message", [
    (["--setups", "square"], "unknown setup 'square'"),
    (["--setups", "disc,disc"], "given twice"),
    (["--setups", ""], "is empty"),
    (["--jobs", "0"], "--jobs must be at least 1"),
    (["--quick", "--out", ""], "--out is empty"),
    (["--levels", "3"], "unrecognized arguments"),
])
def test_bad_arguments_exit_2_in_one_line(argv, message, capsys, tmp_path):
    status, err = exit_status(argv + (["--out", str(tmp_path)] if "--out" not in argv else []),
                              capsys)
    assert status == 2 and message in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "work_precision.csv").exists()


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("work_precision")
    work_precision.main(["--quick", "--setups", "rectangle,disc_jump", "--out", str(out)])
    return out, pd.read_csv(out / "work_precision.csv")


def test_quick_run_writes_a_row_per_case(quick_run):
    out, frame = quick_run
    setups = work_precision.SETUPS
    expected = sum(len(setups[s].quick_levels) * len(setups[s].methods)
                   for s in ("rectangle", "disc_jump"))
    assert list(frame.columns) == work_precision.COLUMNS and len(frame) == expected
    assert frame.failure.isna().all()
    assert not frame.duplicated(["setup", "method", "level"]).any()
    # the relative error is the absolute one over ||T||, both by the same quadrature
    np.testing.assert_allclose(frame.relative_l2, frame.l2_continuous / frame.norm_l2, rtol=1e-5)
    # FEM Pk has more unknowns than nodes, SSPH exactly the nodes
    ssph = frame.method.str.startswith("ssph")
    assert (frame.dofs[ssph] == frame.nodes[ssph]).all()
    rectangle = frame[frame.setup == "rectangle"]
    assert (rectangle.dofs[rectangle.method == "fem-tensor-P3"].to_numpy()
            > rectangle.dofs[rectangle.method == "fem-tensor-P2"].to_numpy()).all()
    for name in ("work_precision_rectangle.png", "work_precision_disc_jump.png"):
        assert (out / "figures" / name).stat().st_size > 10_000


def test_quick_run_reports_the_table_rates_and_goals(quick_run):
    out, frame = quick_run
    text = (out / "work_precision.md").read_text()
    assert "| method | rate | DOFs to 0.0001 | s to 0.0001 | DOFs to 1e-06 |" in text
    assert "interpolated linearly in log error" in text and "never extrapolated" in text
    assert text.count("- Order-4 SSPH") == 2 and "- Forcing goal on disc_jump" in text
    # order 4 measured 4.93 (RSGF) and 4.88 (RGF) over 9x17 and 17x33 of the rectangle
    rates = work_precision.rate_table(frame)
    order4 = rates[(rates.setup == "rectangle") & rates.method.str.startswith("ssph4")]
    assert (order4.rate > 4.4).all() and (order4.cases == 2).all()
    assert "Order-4 SSPH rate ≥ 3.8 on smooth problems (grid nodes): **met**" in text
    # FEM P1 reached no target on the rectangle (1.5e-3 at 17x33)
    reach = work_precision.reach_table(frame)
    p1 = reach[(reach.setup == "rectangle") & (reach.method == "fem-tensor-P1")]
    assert (p1.dofs_how == "not reached").all() and p1.dofs.isna().all()


def test_rates_use_distinct_finished_cases_beyond_the_coarsest():
    nodes = np.array([100, 400, 1600, 6400])
    frame = pd.DataFrame(dict(setup="rectangle", method="ssph4-rsgf", nodes=nodes,
                              relative_l2=1e-2 * (nodes / 100.0) ** -2.0,
                              failure=[np.nan, np.nan, np.nan, "SolveError: ..."]))
    rates = work_precision.rate_table(frame)
    assert rates.rate.iloc[0] == pytest.approx(4.0) and rates.cases.iloc[0] == 2
    frame.loc[2, "failure"] = "StencilError: ..."
    assert np.isnan(work_precision.rate_table(frame).rate.iloc[0])   # one case is no rate


# ---- claim 5 reads the remedy from the CSV -------------------------------------------------

def synthetic(methods_rates, setup="disc_jump"):
    """Rows of ``setup`` whose relative error is 1e-2 (N / 153)^(-rate / 2) per method."""
    rows = []
    for n in work_precision.QUICK_GRID_LEVELS:
        nodes = n * (2 * n - 1)
        for method, rate in methods_rates.items():
            rows.append(dict(setup=setup, method=method, level=f"{n}x{2 * n - 1}", nodes=nodes,
                             relative_l2=1e-2 * (nodes / 153.0) ** (-rate / 2), failure=np.nan))
    return pd.DataFrame(rows)


def test_claims_say_where_the_remedy_was_not_measured(tmp_path):
    assert claims.load_remedy(tmp_path) is None
    text = claims.remedy_lines(None, tmp_path)
    assert "work_precision.csv is missing" in text[0]
    assert "run python -m studies.work_precision" in text[0]
    frame = synthetic({"ssph-rsgf": 1.5, "fem-tensor-P1": 2.0})
    line = claims.remedy_lines(frame, tmp_path)[0]
    assert "no averaged-forcing case" in line and "ssph-rsgf" in line and "(rate 1.50)" in line


@pytest.mark.skipif(not work_precision.FORCING_METHODS,
                    reason="this build's METHODS has no averaged-forcing entry")
def test_claims_report_the_remedys_gain(tmp_path):
    worse, better = work_precision.FORCING_METHODS[:2]
    frame = synthetic({"ssph-rsgf": 1.5, worse: 1.8, better: 2.0, "fem-tensor-P1": 2.0})
    frame.loc[frame.method == better, "relative_l2"] *= 0.5
    frame.to_csv(tmp_path / "work_precision.csv", index=False)
    line = claims.remedy_lines(claims.load_remedy(tmp_path), tmp_path)[0]
    n = work_precision.QUICK_GRID_LEVELS[-1]
    finest = n * (2 * n - 1) / 153.0
    gain = finest ** (-1.5 / 2) / (0.5 * finest ** (-2.0 / 2))
    assert f"the best averaging {better}" in line and "(rate 2.00)" in line
    assert f"{gain:.3g} times smaller" in line and "fem-tensor-P1" in line


@pytest.mark.parametrize("edit, message", [
    (lambda f: f.drop(columns="relative_l2"), "lacks the column(s) relative_l2"),
    (lambda f: f.assign(relative_l2="big"), "column relative_l2 holds 'big'"),
    (lambda f: f.assign(method=["ssph9-xyz", *f.method[1:]]), "method 'ssph9-xyz' in row 2"),
    (lambda f: pd.concat([f, f.iloc[[0]]]), "repeats the case of row 2"),
    (lambda f: f.assign(relative_l2=0.0), "every relative_l2 of the finished cases is 0"),
])
def test_claims_refuse_a_bad_work_precision_csv(tmp_path, edit, message):
    edit(synthetic({"ssph-rsgf": 1.5, "fem-tensor-P1": 2.0})).to_csv(
        tmp_path / "work_precision.csv", index=False)
    with pytest.raises(ValueError, match="rerun python -m studies.work_precision") as info:
        claims.load_remedy(tmp_path)
    assert message in str(info.value)


# ---- the goals on synthetic series ---------------------------------------------------------

def power_series(setup, method, nodes, dofs_per_node, error0, rate, seconds_per_dof):
    dofs = dofs_per_node * nodes
    return pd.DataFrame(dict(setup=setup, method=method, nodes=nodes, dofs=dofs,
                             total_seconds=seconds_per_dof * dofs, failure=np.nan,
                             relative_l2=error0 * (nodes / nodes[0]) ** (-rate / 2)))


def test_the_precision_goal_compares_interpolated_costs():
    nodes = np.array([150.0, 600.0, 2400.0, 9600.0])
    order4 = [power_series("rectangle", m, nodes, 1, 1e-4, 4.5, 1e-5)
              for m in work_precision.ORDER4]
    p2 = power_series("rectangle", "fem-tensor-P2", nodes, 4, 1e-4, 3.0, 2e-5)
    frame = pd.concat([*order4, p2], ignore_index=True)
    line = work_precision.precision_goal(frame, work_precision.reach_table(frame))[0]
    assert "**met**" in line and "not met" not in line
    # P2 a thousand times cheaper per DOF: fewer seconds than order 4, the goal is not met
    frame.loc[frame.method == "fem-tensor-P2", "total_seconds"] /= 1e3
    line = work_precision.precision_goal(frame, work_precision.reach_table(frame))[0]
    assert "**not met**" in line


def test_the_forcing_goal_says_when_it_could_not_be_checked():
    nodes = np.array([45.0, 153.0, 561.0])
    frame = pd.concat([power_series("disc_jump", m, nodes, 1, 1e-2, 1.5, 1e-5)
                       for m in ("ssph-rsgf", "fem-tensor-P1")], ignore_index=True)
    rates = work_precision.rate_table(frame)
    line = work_precision.forcing_goal(frame, rates)[0]
    assert "**not checked**" in line
    assert "not checked" in work_precision.forcing_goal(frame.assign(setup="disc_kink"),
                                                        rates)[0]
