"""Studies that cannot publish wrong results: arguments, failure rows, rates, locked and staged
output, palettes, and the CSVs that claims reads. In-process and on tiny grids, to stay fast."""

import os
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

import sspheat
from studies import _common, _measure, claims, convergence, performance, support_sweep, thresholds
from studies._common import REPO, fitted_rate, parse_grids, staged_output, study_parser


def exit_of(main, args, capsys):
    """(exit status, stdout, stderr) of a study's ``main(args)`` that is expected to exit."""
    with pytest.raises(SystemExit) as stop:
        main(args)
    captured = capsys.readouterr()
    return stop.value.code, captured.out, captured.err


MANY_GRIDS = ",".join(f"{n}x{2 * n}" for n in range(5, 17))


@pytest.mark.parametrize("main, args, message", [
    (convergence.main, ["--grids", "5x10,9x18,9x18"], "grid 9x18 is given twice in --grids"),
    (convergence.main, ["--grids", "5x10,5X10"], "grid 5x10 is given twice in --grids"),
    (convergence.main, ["--problems", "example3,example3"],
     "problem 'example3' is given twice in --problems"),
    (convergence.main, ["--methods", "ssph-rsgf,fem-tensor-P1,ssph-rsgf"],
     "method 'ssph-rsgf' is given twice in --methods"),
    (convergence.main, ["--grids", ""], "--grids is empty"),
    (convergence.main, ["--problems", " "], "--problems is empty"),
    (convergence.main, ["--methods", ""], "--methods is empty"),
    (convergence.main, ["--grids", "5x10,,9x18"], "has an empty item"),
    (convergence.main, ["--grids", "3000x3000"], "the studies take at most 4,000,000"),
    (convergence.main, ["--grids", MANY_GRIDS], "make 504 cases; one run takes at most 500"),
    (convergence.main, ["--jobs", "999"], "--jobs 999 is more than the"),
    (convergence.main, ["--out", ""], "--out is empty"),
    (support_sweep.main, ["--grids", ""], "--grids is empty"),
    (support_sweep.main, ["--problems", ""], "--problems is empty"),
    (support_sweep.main, ["--timing-grid", ""], "--timing-grid is empty"),
    (support_sweep.main, ["--grids", "5x10,5x10"], "grid 5x10 is given twice in --grids"),
    (support_sweep.main, ["--problems", "example1,example1"], "given twice in --problems"),
    (support_sweep.main, ["--step", "0.001"], "--step must be in [0.01, 0.1]"),
    (support_sweep.main, ["--step", "0.03"], "divide 0.5"),
    (support_sweep.main, ["--step", "nan"], "--step must be in"),
    (support_sweep.main, ["--step", "0.01", "--problems", ",".join(sspheat.problems.GRID_PROBLEMS)],
     "make 11,044 cases; one run takes at most 6,000"),
    (support_sweep.main, ["--jobs", "999"], "--jobs 999 is more than the"),
    # few cases, but hours of work: bounded by their nodes, not only their number
    (support_sweep.main, ["--timing-grid", "1000x2000"], "one run solves at most 30,000,000"),
    (convergence.main, ["--grids", "1000x2000,1001x2000"], "one run solves at most 30,000,000"),
    (support_sweep.main, ["--out", " "], "--out is empty"),
    (claims.main, ["--out", ""], "--out is empty"),
    (performance.main, ["--out", ""], "--out is empty"),
    (thresholds.main, ["--jobs", "999"], "--jobs 999 is more than the"),
])
def test_bad_arguments_exit_2_with_one_line(main, args, message, capsys):
    status, out, err = exit_of(main, args, capsys)
    assert status == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and message in err, err


def test_a_repeated_grid_on_the_command_line_is_one_line_and_no_traceback():
    result = subprocess.run([sys.executable, "-m", "studies.convergence", "--grids",
                             "5x10,9x18,9x18"], cwd=REPO, capture_output=True, text=True)
    assert result.returncode == 2 and result.stdout == ""
    assert result.stderr.strip() == ("python -m studies.convergence: error: grid 9x18 is given "
                                     "twice in --grids; give each once")


def test_jobs_up_to_the_cores_is_accepted():
    parser = study_parser("x", "", writes_reports=False, jobs=True)
    assert parser.parse_args(["--jobs", str(os.cpu_count())]).jobs == os.cpu_count()


def test_the_largest_sweep_step_count_is_within_the_bound():
    cases, timings = support_sweep.sweep_cases(support_sweep.EXAMPLES, _common.PAPER_GRIDS,
                                               support_sweep.support_factors(step=0.01))
    assert len(cases) + len(timings) == 4518 + 502 <= support_sweep.MAX_CASES


def test_a_step_accepted_within_round_off_sweeps_the_same_d_ending_at_4():
    for step in (0.05, 0.01, 0.025, 0.1):
        factors = support_sweep.support_factors(step=step)
        assert factors == support_sweep.support_factors(step=step * (1 + 2e-10))
        assert factors[0] == 1.5 and factors[-1] == 4.0 and 2.0 in factors
        assert len(factors) == round(2.5 / step) + 1


# ---- rates only from distinct, finished cases ------------------------------------------

def synthetic_runs(spacings, rate=2.0):
    """Rows of convergence.csv with errors exactly C h^rate."""
    h = np.asarray(spacings, float)
    return pd.DataFrame(dict(problem="p", method="ssph", variant="rsgf", nx=range(len(h)),
                             ny=range(len(h)), spacing=h, l2_nodal_percent=3 * h ** rate,
                             l2_continuous=h ** rate, h1_seminorm=h ** (rate - 1),
                             failure=[None] * len(h)))


def test_fitted_rate_needs_two_distinct_spacings():
    assert fitted_rate([0.2, 0.1], [4.0, 1.0]) == pytest.approx(2.0)
    assert np.isnan(fitted_rate([0.2, 0.2, 0.1], [4.0, 4.0, 1.0]))
    assert np.isnan(fitted_rate([0.2], [4.0]))
    assert np.isnan(fitted_rate([0.2, 0.1], [4.0, np.nan]))
    with pytest.raises(ValueError, match="1-D of one length"):
        fitted_rate([0.2, 0.1], [4.0])


def test_rates_of_a_repeated_case_are_nan():
    runs = synthetic_runs([0.4, 0.2, 0.1, 0.05])
    assert convergence.asymptotic_rate(runs, "l2_continuous") == pytest.approx(2.0)
    for repeated in (runs.iloc[[0, 0, 1, 2, 3]], runs.iloc[[0, 1, 2, 2, 3]]):
        assert np.isnan(convergence.asymptotic_rate(repeated, "l2_continuous"))
        table = convergence.rate_table(repeated, "l2_continuous")
        assert np.isnan(table.fitted_rate[0]) and np.isnan(table.pairwise[0]).all()


def test_failed_rows_enter_no_rate():
    runs = synthetic_runs([0.4, 0.2, 0.1, 0.05])
    runs.loc[2, ["l2_continuous", "failure"]] = [1e3, "RuntimeError: the solve diverged"]
    table = convergence.rate_table(runs, "l2_continuous")
    assert table.fitted_rate[0] == pytest.approx(2.0)   # from 0.2 and 0.05 only
    assert table.pairwise[0][0] == pytest.approx(2.0) and np.isnan(table.pairwise[0][1:]).all()
    runs.loc[1, "failure"] = "StencilError: too few"
    assert np.isnan(convergence.asymptotic_rate(runs, "l2_continuous"))   # 1 grid is left


# ---- a case that raises is a failure row, and the study goes on ------------------------

def test_a_grid_ssph_cannot_solve_is_a_failure_row(tmp_path):
    grids = [(3, 3), (5, 10), (9, 18), (17, 37)]
    frame = convergence.run_study(["example3"], ["ssph-rsgf"], grids)
    assert list(frame.columns) == convergence.COLUMNS and len(frame) == 4
    assert frame.failure[0].startswith("StencilError: node 4 at (0.5, 1)")
    assert np.isnan(frame.loc[0, list(convergence.ERRORS)].astype(float)).all()
    assert frame.failure[1:].isna().all() and (frame.l2_continuous[1:] > 0).all()
    rates = convergence.all_rates(frame)
    fitted = rates.set_index("error").fitted_rate
    # every grid but the coarsest (3x3, failed): the three that finished
    assert fitted["l2_nodal_percent"] == fitted_rate(frame.spacing[1:], frame.l2_nodal_percent[1:])
    assert 1.85 < fitted["l2_nodal_percent"] < 1.95
    assert np.isnan(rates.pairwise[0][0]) and np.isfinite(rates.pairwise[0][1:]).all()
    convergence.report(frame, rates, tmp_path, grids)
    text = (tmp_path / "convergence.md").read_text()
    assert "## Cases that did not finish (1 of 4)" in text
    assert "| example3 | SSPH RSGF | 3×3 | StencilError: node 4" in text
    assert "| 3×3 | 9 | *failed* |" in text


def test_any_solver_error_is_a_failure_row_and_the_study_goes_on(monkeypatch):
    import fem_reference

    solve = fem_reference.solve_poisson

    def fails_on_9x18(problem, nx, ny, **kwargs):
        if nx == 9:
            raise RuntimeError("the solve cannot be trusted\n(residual 2e-6)")
        return solve(problem, nx, ny, **kwargs)

    monkeypatch.setattr(fem_reference, "solve_poisson", fails_on_9x18)
    frame = convergence.run_study(["example3"], ["fem-tensor-P1"], [(5, 10), (9, 18), (17, 37)])
    assert list(frame.failure.isna()) == [True, False, True]
    assert frame.failure[1] == "RuntimeError: the solve cannot be trusted (residual 2e-6)"
    failures = thresholds.check(frame, convergence.all_rates(frame), pd.DataFrame(
        columns=["kind"]))
    assert failures == ["example3 fem-P1 9x18 did not finish: RuntimeError: the solve cannot "
                        "be trusted (residual 2e-6)"]
    with pytest.raises(ValueError, match="no thresholds from a run with failed cases"):
        thresholds.derive(frame, convergence.all_rates(frame))


def test_support_sweep_records_other_errors_as_failed_rows(monkeypatch, tmp_path):
    solve = sspheat.solve_poisson

    def fails_at_d_17(*args, support_factor=2.0, **kwargs):
        if support_factor == 1.7:
            raise MemoryError("no memory left")
        return solve(*args, support_factor=support_factor, **kwargs)

    monkeypatch.setattr(sspheat, "solve_poisson", fails_at_d_17)
    frame, timing = support_sweep.run_study(["example3"], [(5, 10)], [1.5, 1.7, 2.0],
                                            timing_grid=(5, 10))
    status = frame.set_index(["kernel", "support_factor"]).status
    assert status["rsgf", 1.5] == support_sweep.TOO_FEW and status["rsgf", 2.0] == "ok"
    assert status["rsgf", 1.7] == status["rgf", 1.7] == support_sweep.FAILED
    assert (frame.failure[frame.status == "failed"] == "MemoryError: no memory left").all()
    assert frame.failure[frame.status != "failed"].isna().all()
    assert frame.first_bad_node.dtype == "Int64"
    support_sweep.report(frame, timing, tmp_path)
    text = (tmp_path / "support_sweep.md").read_text()
    assert "## Runs that failed (2)" in text
    assert "| example3 | 5×10 | rsgf | 1.7 | MemoryError: no memory left |" in text
    assert "| 1.7 | *failed* | *failed* |" in text


# ---- one run at a time per folder, its files published as a set ------------------------

HOLDER = """
import sys
from studies._common import staged_output, study_parser
with staged_output(study_parser("holder", ""), sys.argv[1]):
    print("held", flush=True)
    sys.stdin.read()
"""


def test_a_second_run_into_the_same_out_refuses_naming_the_holder(tmp_path, capsys):
    holder = subprocess.Popen([sys.executable, "-c", HOLDER, str(tmp_path)], cwd=REPO,
                              stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline() == "held\n"
        status, out, err = exit_of(convergence.main, ["--grids", "5x10", "--problems",
                                                      "example3", "--out", str(tmp_path)], capsys)
        assert status == 2 and len(err.strip().splitlines()) == 1
        assert f"is in use by another study run (pid {holder.pid}, python -m studies.holder" in err
    finally:
        holder.communicate("")
    assert holder.returncode == 0 and not (tmp_path / _common.LOCK_NAME).exists()
    with staged_output(study_parser("x", ""), tmp_path):   # free again once the holder is done
        pass


LOCK_HOLDER = """
import sys
from pathlib import Path
from studies._common import run_lock, study_parser
with run_lock(study_parser("holder", ""), Path(sys.argv[1])):
    print("held", flush=True)
    sys.stdin.read()
"""


def test_a_second_thresholds_run_refuses_at_once_naming_the_holder(tmp_path, capsys,
                                                                    monkeypatch):
    from studies import thresholds

    monkeypatch.setattr(thresholds, "THRESHOLDS", tmp_path / "regression_thresholds.csv")
    monkeypatch.setattr(thresholds, "measured_quick_run", lambda jobs: pytest.fail("it ran"))
    holder = subprocess.Popen([sys.executable, "-c", LOCK_HOLDER, str(tmp_path)], cwd=REPO,
                              stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline() == "held\n"
        status, out, err = exit_of(thresholds.main, [], capsys)
        assert status == 2 and len(err.strip().splitlines()) == 1
        assert ("the folder of regression_thresholds.csv is in use by another study run "
                f"(pid {holder.pid}") in err
    finally:
        holder.communicate("")
    assert holder.returncode == 0 and not list(tmp_path.iterdir())


def old_reports(out):
    (out / "figures").mkdir(parents=True, exist_ok=True)
    for name in ("convergence.csv", "convergence.md", "figures/convergence_example3.png"):
        (out / name).write_text("old run")


def test_outputs_are_published_as_a_set_data_first(tmp_path, monkeypatch):
    old_reports(tmp_path)
    (tmp_path / ".staging-killed").mkdir()   # left by a killed run
    replaced = []
    monkeypatch.setattr(_common.os, "replace",
                        lambda src, dst: replaced.append(os.path.relpath(dst, tmp_path))
                        or os.rename(src, dst))
    with staged_output(study_parser("x", ""), tmp_path) as stage:
        assert not (tmp_path / ".staging-killed").exists()
        for name in ("convergence.md", "figures/convergence_example3.png", "convergence.csv"):
            _common.write_text(stage / name, "new run")
        assert {(tmp_path / n).read_text() for n in ("convergence.csv", "convergence.md")} == {
            "old run"}
    published = [p for p in replaced if not p.startswith(_common.STAGING_PREFIX)]
    assert published == ["convergence.csv", "figures/convergence_example3.png", "convergence.md"]
    assert {p.read_text() for p in tmp_path.rglob("*.*")} == {"new run"}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["convergence.csv", "convergence.md",
                                                          "figures"]


def test_a_failed_run_replaces_nothing_and_keeps_its_data(tmp_path, capsys):
    old_reports(tmp_path)
    with pytest.raises(RuntimeError, match="plotting failed"):
        with staged_output(study_parser("x", ""), tmp_path) as stage:
            _common.write_text(stage / "convergence.csv", "new run")
            raise RuntimeError("plotting failed")
    assert {p.read_text() for p in tmp_path.glob("*.*")} == {"old run"}
    kept, = tmp_path.glob("unpublished-*")
    assert (kept / "convergence.csv").read_text() == "new run"
    assert str(kept) in capsys.readouterr().err
    with pytest.raises(KeyboardInterrupt):   # stopped before any data: nothing is kept
        with staged_output(study_parser("x", ""), tmp_path):
            raise KeyboardInterrupt
    assert len(list(tmp_path.glob("unpublished-*"))) == 1
    assert not list(tmp_path.glob(".staging-*")) and not (tmp_path / _common.LOCK_NAME).exists()


def test_a_plotting_failure_does_not_lose_the_computed_run(tmp_path, monkeypatch):
    old_reports(tmp_path)

    def broken(*args):
        raise RuntimeError("no display")

    monkeypatch.setattr(convergence, "plot_problem", broken)
    with pytest.raises(RuntimeError, match="no display"):
        convergence.main(["--grids", "5x10,9x18", "--problems", "example3", "--methods",
                          "fem-tensor-P1", "--out", str(tmp_path)])
    assert {p.read_text() for p in [*tmp_path.glob("convergence*"),
                                    *tmp_path.glob("figures/*")]} == {"old run"}
    kept, = tmp_path.glob("unpublished-*")
    data = pd.read_csv(kept / "convergence.csv")
    assert list(data.nx) == [5, 9] and (data.l2_continuous > 0).all()
    assert "## example3" in (kept / "convergence.md").read_text()


# ---- palettes that do not run out, grids matched on (nx, ny) ----------------------------

def test_convergence_plot_has_a_marker_for_a_seventh_method(tmp_path, monkeypatch):
    monkeypatch.setitem(_measure.METHODS, "fem-tensor-P3", _measure.FEM("fem-tensor-P3", "P3"))
    methods = convergence.METHODS + ("fem-tensor-P3",)
    monkeypatch.setattr(convergence, "METHODS", methods)
    runs = pd.concat([synthetic_runs([0.2, 0.1]).assign(method=_measure.METHODS[m].kind,
                                                         variant=_measure.METHODS[m].variant)
                      for m in methods], ignore_index=True)
    runs["total_seconds"] = 1.0
    assert len(convergence.methods_in(runs)) == 7
    convergence.plot_problem(runs, "p", tmp_path / "p.png")
    assert (tmp_path / "p.png").stat().st_size > 10_000


def sweep_rows(grids, factors=(1.5, 2.0, 2.5)):
    rows = [dict(problem="example3", kernel=k, nx=nx, ny=ny, nodes=nx * ny, support_factor=d,
                 status="ok", l2_nodal_percent=1e-3 * nx * d, setup_seconds=1e-3,
                 first_bad_node=-1, sufficient_support_factor=np.nan, failure=np.nan)
            for nx, ny in grids for k in support_sweep.KERNELS for d in factors]
    return pd.DataFrame(rows, columns=support_sweep.COLUMNS)


def test_sweep_plot_has_a_colour_for_every_grid(tmp_path):
    frame = sweep_rows([(n, 2 * n) for n in range(5, 16)])   # 11 grids, 10 colours
    timing = frame[frame.nx == 5].assign(nonzeros_per_row=9.0, basis_seconds=1e-3)[
        support_sweep.TIMING_COLUMNS]
    support_sweep.plot_example(frame, timing, "example3", tmp_path / "s.png")
    assert (tmp_path / "s.png").stat().st_size > 10_000


def test_sweep_report_tells_grids_of_one_nx_apart(tmp_path):
    frame = sweep_rows([(5, 10), (5, 20)])
    timing = frame[frame.ny == 10].assign(nonzeros_per_row=9.0, basis_seconds=1e-3)[
        support_sweep.TIMING_COLUMNS]
    support_sweep.report(frame, timing, tmp_path)
    text = (tmp_path / "support_sweep.md").read_text()
    assert "| d | 5×10 RSGF | 5×10 RGF | 5×20 RSGF | 5×20 RGF |" in text
    assert "| 2.0 | 1.000e-02 | 1.000e-02 | 1.000e-02 | 1.000e-02 |" in text
    frame.loc[frame.ny == 20, "l2_nodal_percent"] *= 3
    support_sweep.report(frame, timing, tmp_path)
    assert "| 2.0 | 1.000e-02 | 1.000e-02 | 3.000e-02 | 3.000e-02 |" in (
        tmp_path / "support_sweep.md").read_text()


# ---- claims validates the CSVs it reads -------------------------------------------------

VALID = {
    "convergence": "problem,method,variant,nx,ny,nodes,spacing,l2_nodal_percent,l2_continuous,"
                   "failure\nexample3,ssph,rsgf,5,10,50,0.2,0.01,0.001,\n",
    "support_sweep": "problem,kernel,nx,ny,nodes,support_factor,status,l2_nodal_percent,failure\n"
                     "example3,rsgf,5,10,50,2.0,ok,0.01,\n",
    "support_sweep_timing": "kernel,nx,ny,support_factor,status,basis_seconds,failure\n"
                            "rsgf,9,18,2.0,ok,0.001,\n",
}


@pytest.mark.parametrize("name, content, message", [
    ("convergence", "", "convergence.csv is empty"),
    ("convergence", VALID["convergence"].splitlines()[0] + "\n", "convergence.csv has no rows"),
    ("convergence", "a,b\n1,2\n", "convergence.csv lacks the column(s) problem, method"),
    ("convergence", VALID["convergence"].replace("0.01,", "abc,"),
     "column l2_nodal_percent holds 'abc' in row 2, not a finite, non-negative number"),
    ("convergence", VALID["convergence"].replace("0.01,", "inf,"),
     "column l2_nodal_percent holds 'inf' in row 2, not a finite, non-negative number"),
    ("convergence", VALID["convergence"].replace("0.01,", "-1,"),
     "column l2_nodal_percent holds '-1' in row 2, not a finite, non-negative number"),
    ("convergence", VALID["convergence"].replace(",5,10,", ",5.5,10,"),
     "column nx holds '5.5' in row 2, not a whole number"),
    ("convergence", VALID["convergence"].replace(",\n", ",StencilError: x\n"),
     "convergence.csv: no case finished"),
    ("convergence", '"a,b\n1,2\n', "cannot read"),
    ("convergence", VALID["convergence"].replace("example3", "example9"),
     "problem 'example9' in row 2 is not one the studies run"),
    ("convergence", VALID["convergence"].replace("0.01,0.001", "0,0.001"),
     "every l2_nodal_percent of the finished cases is 0"),
    ("support_sweep", VALID["support_sweep"].replace("0.01,", "0.0,"),
     "every l2_nodal_percent of the finished cases is 0"),
    ("support_sweep", VALID["support_sweep"].replace("ok", "maybe"), "unknown status 'maybe'"),
    ("support_sweep", VALID["support_sweep"].replace(",failure", ",other"),
     "support_sweep.csv lacks the column(s) failure"),
    ("support_sweep_timing", "\x00\x01\x02\xff\xfe", "support_sweep_timing.csv"),
    ("convergence", VALID["convergence"] + VALID["convergence"].splitlines()[1] + "\n",
     "row 3 repeats the case of row 2 (problem example3, method ssph, variant rsgf, nx 5, ny 10)"),
    ("support_sweep", VALID["support_sweep"] + VALID["support_sweep"].splitlines()[1] + "\n",
     "row 3 repeats the case of row 2"),
    ("support_sweep_timing", VALID["support_sweep_timing"]
     + VALID["support_sweep_timing"].splitlines()[1].replace("0.001", "0.002") + "\n",
     "row 3 repeats the case of row 2 (kernel rsgf, nx 9, ny 18, support_factor 2.0)"),
])
def test_claims_rejects_a_bad_csv_in_one_line(tmp_path, capsys, name, content, message):
    for file, text in VALID.items():
        (tmp_path / f"{file}.csv").write_text(content if file == name else text)
    status, out, err = exit_of(claims.main, ["--out", str(tmp_path)], capsys)
    assert status == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and message in err and f"{name}.csv" in err, err
    assert not (tmp_path / "claims.md").exists()


def test_parse_grids_names_the_option():
    with pytest.raises(ValueError, match="malformed grid '5x²' in --timing-grid"):
        parse_grids("5x²", "--timing-grid")


def test_claim_4_is_not_checked_without_a_rate_from_distinct_finished_grids():
    runs = synthetic_runs([0.4, 0.2, 0.1, 0.05]).assign(problem="example3")
    assert claims.claim_quadratic(runs)[0] == claims.HOLDS   # rate 2.00 exactly
    assert claims.claim_quadratic(runs.assign(problem="exp_xy"))[0] == claims.NOT_CHECKED
    assert claims.claim_quadratic(runs.iloc[[0, 1, 2, 3, 3]])[0] == claims.NOT_CHECKED
    runs.loc[2:, "failure"] = "SolveError: residual too large"
    verdict, text = claims.claim_quadratic(runs)
    assert verdict == claims.NOT_CHECKED and "fitted rate — over the grids" in text[0]


# ---- the registry's methods on the rectangle's grids -------------------------------------

@pytest.mark.parametrize("method", [m for m in _measure.METHODS
                                    if m not in _measure.NODE_SET_METHODS])   # geometry's: there
def test_every_grid_method_returns_one_shape_and_is_measured_on_its_own_mesh(method):
    problem = sspheat.problems.exp_xy()
    nodes = sspheat.uniform_grid(5, 9, problem.a, problem.b)
    result = _measure.solve(method, problem, nodes)
    assert result.method == method and result.temperature.shape == (len(nodes),)
    quad = _measure.quadrature_of(result, nodes, problem.domain)
    assert quad.points.shape == (len(result.evaluate(quad.points)), 2)
    assert set(result.timings) == set(_measure.TIMING_COLUMNS)
    assert set(result.steps) <= set(_measure.STEP_COLUMNS) and result.steps
    row = _measure.measure(problem, nodes, result, quad)
    # measured on this 5x9 grid: 0.0012 (FEM Q2) to 0.080 (FEM P1); FEM P3 1.8e-4 and 2.0e-4
    low = 1e-4 if _measure.METHODS[method].variant == "P3" else 1e-3
    assert sorted(row) == sorted(_measure.ROW_COLUMNS) and low < row["l2_continuous"] < 0.1


def test_the_tensor_mesh_needs_the_grid_and_settings_must_exist():
    problem = sspheat.problems.exp_xy()
    jittered = sspheat.perturbed_grid(5, 9, problem.a, problem.b, fraction=0.2)
    with pytest.raises(ValueError, match="fem-tensor-Q1 solves on the tensor mesh of a "
                                         "rectangle: give the nodes of sspheat.uniform_grid"):
        _measure.solve("fem-tensor-Q1", problem, jittered)
    nodes = sspheat.uniform_grid(5, 9, problem.a, problem.b)
    with pytest.raises(ValueError, match="method 'ssph-rsgf' has no setting 'kernal'"):
        _measure.solve("ssph-rsgf", problem, nodes, kernal="rgf")
    assert _measure.solve("ssph-rsgf", problem, nodes, support_factor=2.5).temperature.shape == (
        45,)


def test_grid_nodes_are_measured_on_the_tensor_triangulation():
    problem = sspheat.problems.exp_xy()
    nodes = sspheat.uniform_grid(5, 9, problem.a, problem.b)
    from fem_reference import tensor_mesh

    mesh = _measure.triangulation(nodes, problem.domain)
    assert (mesh.t == tensor_mesh(5, 9, problem.a, problem.b, "tri").t).all()
    assert _measure.grid_shape(sspheat.perturbed_grid(5, 9, 1.0, 2.0), problem.domain) is None


def test_the_methods_of_each_study_have_distinct_csv_names():
    for methods in (convergence.METHODS, performance.METHODS):
        entries = [performance.PEERS.get(m) or _measure.METHODS[m] for m in methods]
        names = [(e.kind, e.variant, e.solver) for e in entries]
        assert len(set(names)) == len(names)
    assert len({_measure.METHODS[m].variant for m in convergence.METHODS}) == len(
        convergence.METHODS)


def test_a_failure_row_says_what_a_command_line_user_can_do():
    import sspheat

    with pytest.raises(sspheat.StencilError) as info:
        sspheat.solve_poisson(sspheat.uniform_grid(3, 3, 1.0, 2.0), lambda x, y: 0 * x,
                              lambda x, y: x)
    row = _common.describe_failure(info.value)
    assert row.startswith("StencilError: ") and "stencil_policy='grow'" in row
    assert row.endswith(_common.CLI_STENCIL_NOTE) and "from the command line" in row
    assert _common.describe_failure(ValueError("x")) == "ValueError: x"
