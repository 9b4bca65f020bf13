"""python -m studies.boundary_conditions (small, fast), and the registry's boundary conditions."""

import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

import sspheat
from studies import _measure, boundary_conditions as bc, geometry
from studies._common import REPO

FORMULA = "mms:x*x*y + exp(x)"


def run(*args):
    return subprocess.run([sys.executable, "-m", "studies.boundary_conditions", *args], cwd=REPO,
                          capture_output=True, text=True)


def test_small_end_to_end_run_writes_every_output(tmp_path):
    result = run("--problems", f"insulated_pipe,{FORMULA}", "--spacings", "0.25,0.2,0.15",
                 "--seeds", "1", "--out", str(tmp_path))
    assert result.returncode == 0, result.stderr
    frame = pd.read_csv(tmp_path / "boundary_conditions.csv")
    assert list(frame.columns) == bc.COLUMNS
    setups = 1 + len(bc.SETUPS)
    assert len(frame) == setups * 3 * len(bc.METHODS)
    assert set(frame.method) == set(bc.METHODS) and frame.failure.isna().all()
    assert ((frame.flux_nodes > 0) == (frame.conditions != "dirichlet")).all()
    assert (frame.l2_nodal_percent > 0).all()
    figures = sorted(p.name for p in (tmp_path / "figures").iterdir())
    assert len(figures) == setups + 1 and "boundary_conditions_error_maps.png" in figures
    assert all((tmp_path / "figures" / f).stat().st_size > 10_000 for f in figures)
    text = (tmp_path / "boundary_conditions.md").read_text()
    assert "## Goals of issue 10, as measured" in text and "met**" in text
    assert "## Ablation of the SSPH flux rows" in text and "| constrained | ghost | plain |" in text
    assert f"### {FORMULA} on the annulus, mixed" in text
    assert all(f"figures/{f}" in text for f in figures)


@pytest.mark.parametrize("args, message", [
    (["--problems", "example3"], "unknown problem 'example3'"),
    (["--problems", "mms:x.real"], "may not use attribute access"),
    (["--problems", "mms:1+"], "is not a valid formula"),
    (["--problems", "mms:2"], "is constant on the domain"),
    (["--problems", "insulated_pipe,insulated_pipe"], "given twice in --problems"),
    (["--problems", ""], "--problems is empty"),
    (["--spacings", "0.1", "--quick"], "not both"),
    (["--spacings", "0.1,-1"], "must be a positive number"),
    (["--spacings", "3"], "spacing 3 is larger than the domain"),
    (["--spacings", "0.001"], "more than this study's 50,000"),
    (["--spacings", "1e-300"], "makes more than 1e+308 nodes"),
    (["--seeds", "0"], "--seeds '0' must be a whole number from 1 to 10"),
    (["--seeds", "10"], "make 560 cases; one run takes at most 300"),
    (["--jobs", "0"], "--jobs must be at least 1"),
    (["--out", ""], "--out is empty"),
])
def test_bad_arguments_exit_2_with_one_line(args, message, capsys, tmp_path):
    with pytest.raises(SystemExit) as stop:
        bc.main(["--out", str(tmp_path), *args])
    captured = capsys.readouterr()
    assert stop.value.code == 2 and captured.out == ""
    assert len(captured.err.strip().splitlines()) == 1 and message in captured.err


def test_an_mms_problem_runs_through_the_registry_with_its_conditions():
    problem = bc.setup_problem(FORMULA, "annulus", "mixed")
    assert {t: type(c).__name__ for t, c in problem.boundary.items()} == {
        "inner": "HeatFlux", "outer": "Convection"}
    nodes = sspheat.scattered_nodes(problem.domain, 0.1, seed=0)
    quad = _measure.quadrature_on(nodes, problem.domain)
    rows = {m: _measure.measure(problem, nodes, _measure.solve(m, problem, nodes), quad)
            for m in ("ssph-rsgf", "fem-P1")}
    # measured: 0.16 % (SSPH) and 0.085 % (P1) on these 279 nodes, twice that allowed; the
    # heat flux of the inner wall with its sign flipped gives 48 % and 47 %
    assert rows["ssph-rsgf"]["l2_nodal_percent"] < 0.32
    assert rows["fem-P1"]["l2_nodal_percent"] < 0.17
    direct = sspheat.solve_poisson(nodes, problem.source, dict(problem.boundary))
    assert np.array_equal(_measure.solve("ssph-rsgf", problem, nodes).temperature,
                          direct.temperature)


def test_a_dirichlet_problem_solves_as_with_its_dirichlet_callable():
    problem = sspheat.problems.get_problem("disc_exp_xy")
    nodes = sspheat.scattered_nodes(problem.domain, 0.15, seed=2)
    by_callable = sspheat.solve_poisson(nodes, problem.source, problem.dirichlet).temperature
    for method in _measure.FLUX_ROW_METHODS:   # the flux rows do not act without flux nodes
        assert np.array_equal(_measure.solve(method, problem, nodes).temperature, by_callable)


def test_the_ablation_entries_are_distinct():
    entries = [_measure.METHODS[m] for m in _measure.FLUX_ROW_METHODS]
    assert sorted(e.flux_rows for e in entries) == sorted(sspheat.equations.boundary_rows.FLUX_ROWS)
    assert entries[0].flux_rows == _measure.DEFAULT_FLUX_ROWS
    assert len({e.label for e in entries}) == len(entries)
    assert not set(_measure.FLUX_ROW_METHODS[1:]) & set(_measure.NODE_SET_METHODS)
    problem = sspheat.problems.insulated_pipe()
    nodes = sspheat.scattered_nodes(problem.domain, 0.1, seed=0)
    temperatures = [_measure.solve(m, problem, nodes).temperature
                    for m in _measure.FLUX_ROW_METHODS]
    for i, t in enumerate(temperatures):
        for u in temperatures[i + 1:]:
            assert np.abs(t - u).max() > 1e-5


def synthetic(errors, failures=()):
    """Mean rows of one setup and two methods: SSPH with ``errors``, P1 twice those."""
    rows = []
    for i, (h, e) in enumerate(zip((0.1, 0.07, 0.05, 0.035), errors)):
        for method, factor in (("ssph-rsgf", 1.0), ("fem-P1", 2.0)):
            rows.append(dict(problem="insulated_pipe", domain="annulus", conditions="convection",
                             method=method, spacing=h, nodes=100 * 2 ** i,
                             l2_nodal_percent=factor * e, l2_continuous=factor * e,
                             failure="boom" if (method, i) in failures else np.nan))
    return pd.DataFrame(rows)


def test_goals_come_from_finished_cases_only():
    setup = ("insulated_pipe", "annulus", "convection")
    good = synthetic([8e-2, 4e-2, 2e-2, 1e-2])   # rate 2 in N^(-1/2)
    rates = bc.rate_table(good)
    assert bc.rate_of(rates, setup, "ssph-rsgf") == pytest.approx(2.0)
    text = "\n".join(bc.goal_lines(good, rates, [setup]))
    assert "| 2.00 (2.00) | yes | **met** | 0.50–0.50 | **met** |" in text
    failed = synthetic([8e-2, 4e-2, 2e-2, 1e-2], failures=[("ssph-rsgf", 3)])
    text = "\n".join(bc.goal_lines(failed, bc.rate_table(failed), [setup]))
    assert "| no | **not met** |" in text        # a failed spacing: not monotone, not met
    rising = synthetic([8e-2, 4e-2, 5e-2, 1e-2])
    assert not bc.monotone(rising, setup, "ssph-rsgf")


def test_mesh_vertices_solve_a_dirichlet_problem_and_refuse_flux_conditions():
    problem, nodes = geometry.make_nodes("disc_exp_xy", "mesh", 2)   # tagged "boundary"
    by_callable = sspheat.solve_poisson(nodes, problem.source, problem.dirichlet).temperature
    assert np.array_equal(_measure.solve("ssph-rsgf", problem, nodes).temperature, by_callable)
    with pytest.raises(ValueError, match=r"boundary tags \['boundary'\] are not those of problem "
                                         "'insulated_pipe' \\(inner, outer\\)"):
        _measure.solve("ssph-rsgf", sspheat.problems.insulated_pipe(), nodes)
