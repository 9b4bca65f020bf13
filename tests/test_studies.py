"""The study command lines: small end-to-end runs and their errors."""

import importlib.util
import os
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

import sspheat
from sspheat import problems
from studies import _measure, convergence, performance
from studies._common import REPO


def run(*args):
    return subprocess.run([sys.executable, "-m", *args], cwd=REPO, capture_output=True, text=True)


@pytest.mark.parametrize("args, message", [
    (["--grids", "5by10"], "malformed grid '5by10'"),
    (["--grids", "2x10"], "at least 3 nodes"),
    (["--problems", "example9"], "unknown problem 'example9'"),
    (["--methods", "fem-P3"], "unknown method 'fem-P3'"),
    (["--methods", "fem-P1"], "unknown method 'fem-P1'"),   # FEM on the nodes' Delaunay mesh
    (["--jobs", "0"], "--jobs must be at least 1"),
    (["--quick", "--grids", "5x10"], "not both"),
    (["--out", "/proc/forbidden"], "cannot write to --out"),
])
def test_convergence_rejects_bad_arguments_in_one_line(args, message):
    result = run("studies.convergence", *args)
    assert result.returncode == 2
    assert result.stdout == "" and len(result.stderr.strip().splitlines()) == 1
    assert message in result.stderr and "Traceback" not in result.stderr


def test_support_sweep_rejects_a_coarse_step():
    result = run("studies.support_sweep", "--step", "0.5")
    assert result.returncode == 2 and "--step must be in" in result.stderr


def test_claims_needs_the_studies_first(tmp_path):
    result = run("studies.claims", "--out", str(tmp_path))
    assert result.returncode == 2 and "run python -m studies.convergence" in result.stderr


def test_small_end_to_end_run_writes_all_reports(tmp_path):
    out = str(tmp_path)
    result = run("studies.convergence", "--grids", "5x10,9x18,17x37", "--problems",
                 "example3,sin_sinh,exp_xy,disc_kink", "--methods", "ssph-rsgf,ssph-rgf,fem-tensor-P1",
                 "--out", out)
    assert result.returncode == 0, result.stderr
    frame = pd.read_csv(tmp_path / "convergence.csv")
    assert list(frame.columns) == convergence.COLUMNS and len(frame) == 4 * 3 * 3
    assert (tmp_path / "figures" / "convergence_exp_xy.png").stat().st_size > 10_000
    text = (tmp_path / "convergence.md").read_text()
    assert "python -m studies.convergence --grids 5x10,9x18,17x37" in text and "git commit" in text

    result = run("studies.support_sweep", "--grids", "5x10,9x18", "--problems", "example3",
                 "--timing-grid", "9x18", "--out", out)
    assert result.returncode == 0, result.stderr
    sweep = pd.read_csv(tmp_path / "support_sweep.csv")
    assert set(sweep.status) == {"ok", "too few neighbours"}   # d = 1.5 fails on 5x10
    assert len(sweep.support_factor.unique()) == 26

    result = run("studies.claims", "--out", out)
    assert result.returncode == 0, result.stderr
    claims = (tmp_path / "claims.md").read_text()
    assert claims.count("**Verdict:") == 5


def test_results_do_not_depend_on_jobs():
    args = (["example3", "exp_xy"], ["ssph-rsgf", "fem-tensor-P2"], [(5, 10), (9, 18)])
    serial = convergence.run_study(*args, jobs=1)
    parallel = convergence.run_study(*args, jobs=2)
    cols = ["problem", "method", "variant", "nx", "l2_nodal_percent", "l2_continuous", "h1_seminorm"]
    pd.testing.assert_frame_equal(serial[cols], parallel[cols])


def test_performance_small_run_reports_steps_memory_and_error(tmp_path):
    result = run("studies.performance", "--max-nodes", "3e3", "--repeats", "1",
                 "--out", str(tmp_path))
    assert result.returncode == 0, result.stderr
    frame = pd.read_csv(tmp_path / "performance.csv")
    rectangle, disc = frame[frame.domain == "rectangle"], frame[frame.domain == "disc"]
    assert set(rectangle.nodes) == {1035, 3003}
    # scattered nodes of the disc: about the target count (measured 1,056 and 3,077, the
    # boundary nodes adding to the area's)
    assert len(disc) == 2 and np.allclose(sorted(disc.nodes), [1e3, 3e3], rtol=0.1)
    ran = frame[frame.failure.isna()]
    assert (ran.peak_rss_mb > 50).all() and (ran.l2_nodal_percent < 1).all()
    assert (ran.user_cpu_seconds > 0).all() and (ran.system_cpu_seconds >= 0).all()
    assert "| system CPU (s) |" in (tmp_path / "performance.md").read_text()
    assert (frame.estimated_peak_mb > 200).all()
    # every finished solve records the true relative residual it was accepted with (SSPH:
    # AMG at most 10 rtol, direct MAX_DIRECT_RESIDUAL, both 1e-9; FEM's CG its rtol)
    assert (ran.residual > 0).all() and (ran.residual <= 1e-9).all()
    ssph = frame[frame.method == "ssph"]
    assert (ssph.step_search > 0).all() and (ssph.step_weights > 0).all()
    assert (ssph.search_structure == "BucketGrid").all() and (ran.first_run_seconds > 0).all()
    report = (tmp_path / "performance.md").read_text()
    assert "| 3,003 | SSPH RSGF (amg) |" in report   # against FEM P1 at its largest size
    assert "BucketGrid (8 of 8 SSPH cases)" in report
    assert "| SSPH RSGF (amg) | 1,035–3,003 |" in report   # AMG against direct
    assert "## Steps at the largest size of each method" in report
    assert "| solver (iterations, relative residual) |" in report
    assert "| SSPH RSGF (auto) on disc nodes | 3,0" in report
    solvers = pd.read_csv(tmp_path / "performance_solvers.csv")
    assert set(solvers.domain) == {"rectangle", "disc"} and (solvers.nodes <= 3100).all()
    library = solvers[solvers.solver.str.startswith("library AMG")]
    assert (library.algebraic_over_discretisation < 1e-3).all()
    peer = frame[frame.method == "ngsolve"]
    assert len(peer) == 2
    if importlib.util.find_spec("ngsolve"):
        # the same P1 discretisation on the same triangles as scikit-fem's
        fem = rectangle[(rectangle.method == "fem") & (rectangle.variant == "P1")
                        & (rectangle.solver_setting == "direct")]
        np.testing.assert_allclose(sorted(peer.l2_nodal_percent),
                                   sorted(fem.l2_nodal_percent), rtol=1e-3)
        assert (peer.residual <= performance.NGSOLVE_RTOL).all()
    else:
        assert peer.failure.str.contains("ngsolve is not installed").all()


@pytest.mark.skipif(not importlib.util.find_spec("ngsolve"),
                    reason="the optional peer ngsolve is not installed")
def test_ngsolve_peer_refuses_a_solve_above_its_tolerance(monkeypatch):
    problem = problems.get_problem(performance.PROBLEM)
    row = performance.ngsolve_p1(problem, 11, 21)
    assert 0 < row["residual"] <= performance.NGSOLVE_RTOL and row["iterations"] < 200
    # a tolerance below what CG reaches (here it stopped after 3 iterations at 3.3e-16; on
    # another build it may run to its limit): the peer raises instead of returning the numbers
    monkeypatch.setattr(performance, "NGSOLVE_RTOL", row["residual"] / 10)
    with pytest.raises(RuntimeError, match="true relative residual of .* above NGSOLVE_RTOL"):
        performance.ngsolve_p1(problem, 11, 21)


def _quick_row(case):
    return dict(end_to_end_seconds=1e-3 * case.nodes, nodes=case.nodes, l2_nodal_percent=1.0)


def test_performance_does_not_run_a_case_whose_memory_estimate_is_too_large(monkeypatch):
    # 300 MB free: the 10^3-node cases fit (estimated about 223 MB), 10^6 nodes do not
    monkeypatch.setattr(performance, "available_mb", lambda: 300.0)
    frame = performance.run_study([1e3, 1e6], ["fem-tensor-P1-amg"], repeats=1, progress=False,
                                  worker=_quick_row, curved_methods=["ssph-rsgf"])
    assert frame.failure.isna().tolist() == [True, True, False, False]
    assert frame.failure[2].startswith("not run: its peak memory is estimated at 2.4 GB")
    assert "above the 0.2 GB available to it" in frame.failure[2]


def test_performance_does_not_run_a_case_expected_to_take_too_long(monkeypatch):
    monkeypatch.setattr(performance, "CASE_SECONDS", 5.0)
    frame = performance.run_study([1e3, 3e3, 1e4], ["ssph-rgf"], repeats=1, progress=False,
                                  worker=_quick_row)
    # 1 s and 3 s ran; 10^4 nodes would take about 10 s
    assert frame.failure.isna().tolist() == [True, True, False]
    assert "expected to take 10 s" in frame.failure[2]


def test_performance_runs_fewer_repeats_where_all_would_take_too_long(monkeypatch):
    monkeypatch.setattr(performance, "CASE_SECONDS", 25.0)
    frame = performance.run_study([1e3, 3e3, 1e4], ["ssph-rgf"], repeats=3, progress=False,
                                  worker=_quick_row)
    # 1 s and 3 s per run, three of each fit; 10^4 nodes take about 10 s a run: two fit
    assert frame.repeats.tolist() == [3, 3, 2] and frame.failure.isna().all()


def test_performance_solver_comparison_records_a_failing_solver_and_goes_on(monkeypatch):
    from sspheat.equations import solvers

    direct_only = solvers.solve_linear

    def no_amg(A, rhs, solver="auto", **options):
        if solver == "amg":
            raise solvers.SolveError("AMG broke down (as a test)", None)
        return direct_only(A, rhs, solver, **options)

    monkeypatch.setattr(solvers, "solve_linear", no_amg)
    rows = pd.DataFrame(performance.solver_comparison("rectangle", 1000, 1)).set_index("solver")
    assert rows.note["library AMG (discretisation target)"] == (
        "failed: SolveError: AMG broke down (as a test)")
    assert rows.note["library AMG, RGF"].startswith("failed: SolveError")
    assert rows.algebraic_over_discretisation["SuperLU"] == 0.0


def test_performance_solver_comparison_runs_every_solver():
    rows = pd.DataFrame(performance.solver_comparison("rectangle", 1000, 1)).set_index("solver")
    notes = rows.note.fillna("").drop("PARDISO (pypardiso)")
    assert not notes.str.startswith("failed").any(), notes.to_dict()
    assert rows.iterations["previous AMG (pyamg defaults, rtol 1e-10)"] >= 1


def _goal_rows(seconds_at_1e7, peak_mb, sizes=(1e5, 1e6, 1e7), failure=np.nan):
    rows = [dict(method="fem", variant="P1", solver_setting="amg", domain="rectangle",
                 nodes=1e6, end_to_end_seconds=20.0, setup_seconds=10.0, peak_rss_mb=2500.0,
                 failure=np.nan)]
    times = {1e5: 0.4, 4e6: 19.0, 1e6: 4.0, 1e7: seconds_at_1e7}
    for n in sizes:
        rows.append(dict(method="ssph", variant="rsgf", solver_setting="amg",
                         domain="rectangle", nodes=n, end_to_end_seconds=times[n],
                         setup_seconds=times[n] / 2, peak_rss_mb=peak_mb if n == 1e7 else 500.0,
                         failure=failure if n == 1e7 else np.nan))
    return pd.DataFrame(rows)


def test_performance_goals_say_met_or_not_met_from_the_rows():
    met = "\n".join(performance.goals(_goal_rows(48.0, 8000.0)))
    assert "| SSPH RSGF (amg) | peak RSS at 10^7 nodes | met: 7.81 GB" in met
    assert "| growth exponent 10^5–10^7 | met: 1.04 over 100,000–10,000,000 nodes" in met
    assert "| 10^6 nodes against FEM P1 | met: 0.20 of FEM P1's best" in met
    missed = "\n".join(performance.goals(_goal_rows(80.0, 11000.0)))
    assert "peak RSS at 10^7 nodes | **not met**: 10.74 GB" in missed
    assert "growth exponent 10^5–10^7 | **not met**: 1.15" in missed
    assert "not checked" in "\n".join(performance.goals(_goal_rows(48.0, 8000.0)[:3]))
    # two sizes near the top alone do not make a 10^5-10^7 exponent
    near_top = "\n".join(performance.goals(_goal_rows(48.0, 8000.0, sizes=(4e6, 1e7))))
    assert "growth exponent 10^5–10^7 | not checked (no finished case of 10^5" in near_top
    died = "\n".join(performance.goals(_goal_rows(np.nan, np.nan, failure="its process died")))
    assert "peak RSS at 10^7 nodes | **not met**: its process died" in died


def _error_rows(variant, rates, method="fem", domain="rectangle", first=1e-2):
    """Rows of one method at 10^3, 10^4, ... nodes whose error falls at ``rates`` per decade."""
    errors = first * 10.0 ** -np.concatenate([[0.0], np.cumsum(rates)])
    return [dict(method=method, variant=variant, solver_setting="auto", domain=domain,
                 nodes=10.0 ** (3 + i), l2_nodal_percent=e) for i, e in enumerate(errors)]


def test_performance_says_where_an_error_stops_falling():
    # first half of P2's steps 2.0, 2.6, 2.0: the median 2.0 (a mean, 2.2, would flag 1.05);
    # then 1.05 (0.53 of it: falling) and 0.8 (0.4 of it: flagged)
    frame = pd.DataFrame(_error_rows("P2", [2.0, 2.6, 2.0, 1.05, 0.8])
                         # the wobble of the disc's rates in the committed report
                         + _error_rows("rsgf", [0.96, 1.04, 1.02], "ssph", "disc")
                         + _error_rows("rgf", [0.02, 0.0, -0.03, 0.05], "ssph")   # flat
                         + _error_rows("P1", [1.0, 0.0]))                     # 3 sizes
    stalls = {key[:2]: (rate, None if s is None else list(s.nodes))
              for key, rate, s in performance.error_stalls(frame)}
    assert stalls == {("fem", "P2"): (pytest.approx(2.0), [1e8]),
                      ("ssph", "rsgf"): (pytest.approx(1.0, abs=0.05), []),
                      ("ssph", "rgf"): (pytest.approx(0.01), None)}
    text = "\n".join(performance.stall_lines(frame))
    assert "| FEM P2 (auto) | 2.00 (4.00 in h) | 100,000,000 (" in text
    assert "| SSPH RSGF (auto) on disc nodes | 1.00 (2.00 in h) | none |" in text
    assert "| SSPH RGF (auto) | 0.01 | its error does not fall |" in text
    assert "round-off floor" in text and "FEM P1" not in text
    # an SSPH stall beside a steady P2: no word on P2's floor
    other = pd.DataFrame(_error_rows("P2", [2.0, 2.0, 2.0])
                         + _error_rows("rgf", [1.0, 1.0, 1.0, 0.1], "ssph"))
    text = "\n".join(performance.stall_lines(other))
    assert "| SSPH RGF (auto) | 1.00 (2.00 in h) | 10,000,000 (" in text
    assert "round-off floor" not in text
    # failed rows and errors that are not positive are left out; a repeated size is refused
    broken = pd.DataFrame(_error_rows("P2", [2.0, 2.0, 2.0, 0.2])).assign(failure=None)
    broken.loc[1, "l2_nodal_percent"], broken.loc[2, "failure"] = 0.0, "its process died"
    assert performance.error_stalls(broken) == []   # 3 sizes left
    with pytest.raises(ValueError, match="has the size 1,000 twice"):
        performance.error_stalls(pd.DataFrame(_error_rows("P2", [2.0, 2.0, 2.0]) * 2))


def test_performance_runs_each_repeat_without_the_previous_ones_cyclic_garbage(
        monkeypatch, without_cyclic_collector):
    # scikit-fem's mesh and its cached mapping refer to each other: without a collection
    # between repeats, each FEM repeat ran beside the previous one's mesh
    import weakref

    class Cycle:
        pass

    previous, alive = [], []

    def once_leaving_a_cycle(problem, case):
        alive.append(bool(previous) and previous[-1]() is not None)
        garbage = Cycle()
        garbage.itself = garbage
        previous.append(weakref.ref(garbage))
        return dict(end_to_end_seconds=1.0, nodes=case.nodes)

    monkeypatch.setattr(performance, "_once", once_leaving_a_cycle)
    row = performance.run_case(performance.Case("fem-tensor-P1-amg", 1e3, 3))
    assert alive == [False, False, False] and row["end_to_end_seconds"] == 1.0


def _out_of_memory_above_2000_nodes(case):
    if case.nodes > 2000:
        raise MemoryError("Unable to allocate 7.6 GiB")
    return _quick_row(case)


def test_performance_tries_no_larger_size_after_a_memory_error():
    frame = performance.run_study([1e3, 3e3, 1e4], ["ssph-rgf"], repeats=1, progress=False,
                                  worker=_out_of_memory_above_2000_nodes)
    assert frame.failure[1] == "MemoryError: Unable to allocate 7.6 GiB"
    assert frame.failure[2] == "not run: failed at 3,003 nodes"


def _dies_above_2000_nodes(case):
    if case.nodes > 2000:
        os._exit(137)   # as a process killed by the kernel for running out of memory
    return performance.run_case(case)


def test_performance_records_a_case_whose_process_died_and_goes_on(tmp_path):
    frame = performance.run_study([1e3, 3e3, 1e4], ["ssph-rsgf-direct"], repeats=1,
                                  progress=False, worker=_dies_above_2000_nodes)
    assert list(frame.nodes) == [1035, 3003, 10011]
    assert pd.isna(frame.failure[0]) and frame.end_to_end_seconds[0] > frame.total_seconds[0] > 0
    assert "process died" in frame.failure[1]
    assert frame.failure[2] == "not run: failed at 3,003 nodes"
    performance.report(frame, tmp_path)
    report = (tmp_path / "performance.md").read_text()
    assert "## Cases that did not finish" in report
    assert "| SSPH RSGF (direct) | 10,011 | not run: failed at 3,003 nodes |" in report


@pytest.mark.parametrize("args, message", [
    (["--max-nodes", "10"], "--max-nodes must be a finite number of nodes, at least 100; got 10"),
    (["--max-nodes", "nan"], "--max-nodes must be a finite number of nodes, at least 100; got nan"),
    (["--min-nodes", "nan"], "--min-nodes must be a finite number of nodes, at least 100; got nan"),
    (["--min-nodes", "inf"], "--min-nodes must be a finite number of nodes, at least 100; got inf"),
    (["--min-nodes", "5e3", "--max-nodes", "2e3"], "--min-nodes 5000 is more than --max-nodes 2000"),
    (["--max-nodes", "2e7"], "--max-nodes must be at most 1e+07"),
    (["--solver-nodes", "5e6"], "--solver-nodes must be 0 (no comparison) or from 100 to 1e6"),
])
def test_performance_rejects_bad_sizes_naming_the_option(args, message):
    result = run("studies.performance", *args)
    assert result.returncode == 2 and message in result.stderr, result.stderr


def test_reports_are_written_with_ordinary_permissions(tmp_path):
    import os
    import stat

    from studies._common import write_text

    write_text(tmp_path / "r.md", "x")
    umask = os.umask(0)
    os.umask(umask)
    assert stat.S_IMODE((tmp_path / "r.md").stat().st_mode) == 0o666 & ~umask


@pytest.mark.parametrize("method", ["fem-tensor-P2", "fem-tensor-Q1"])
def test_fem_fields_on_their_own_mesh_are_interpolated_as_if_located(method):
    p, nodes = problems.exp_xy(), sspheat.uniform_grid(9, 17, 1.0, 2.0)
    result = _measure.solve(method, p, nodes)
    quadrature = _measure.quadrature_of(result, nodes, p.domain)
    values, gradients = result.evaluate.at_quadrature(quadrature)
    np.testing.assert_allclose(values, result.evaluate(quadrature.points), rtol=1e-12, atol=1e-13)
    np.testing.assert_allclose(gradients, result.gradient(quadrature.points), rtol=1e-10,
                               atol=1e-11)
    with pytest.raises(ValueError, match="not on this field's mesh"):
        result.evaluate.at_quadrature(_measure.quadrature_on(
            sspheat.uniform_grid(5, 9, 1.0, 2.0), p.domain))


def test_cpu_seconds_are_the_process_user_and_system_time_since_a_moment():
    import time

    before, start = performance._cpu_now(), time.process_time()
    while time.process_time() - start < 0.3:   # user code only, 0.3 s of this process's CPU
        sum(range(1000))
    cpu = performance._cpu_seconds_since(before)
    assert set(cpu) == {"user_cpu_seconds", "system_cpu_seconds"}
    assert cpu["user_cpu_seconds"] >= 0.2 and cpu["system_cpu_seconds"] < cpu["user_cpu_seconds"]


def _fake_cpu_clock(monkeypatch):
    """performance._cpu_now as a clock whose k-th reading is (k^2, 10 k^2), from k = 1."""
    readings = iter(range(1, 10))
    monkeypatch.setattr(performance, "_cpu_now", lambda: (lambda k: (k * k, 10 * k * k))(
        next(readings)))


@pytest.mark.parametrize("method, user", [("ssph-rsgf-amg", 4 - 1), ("fem-tensor-P1-amg", 9 - 4)])
def test_a_runs_cpu_window_is_its_end_to_end(method, user, monkeypatch):
    # a clock whose k-th reading is (k^2, 10 k^2): SSPH's window runs from before its
    # NodeSet (reading 1) to after its solve (2); FEM's from after the NodeSet it is given
    # (2) to after its solve (3)
    _fake_cpu_clock(monkeypatch)
    row = performance._once(problems.get_problem(performance.PROBLEM),
                            performance.Case(method, 1e3, 1))
    assert (row["user_cpu_seconds"], row["system_cpu_seconds"]) == (user, 10 * user)


@pytest.mark.skipif(not importlib.util.find_spec("ngsolve"),
                    reason="the optional peer ngsolve is not installed")
def test_ngsolve_cpu_window_is_its_end_to_end(monkeypatch):
    # its clock starts after the imports and the source's translation, stops after the check
    # of its residual (readings 1 and 2 of a clock that reads (k^2, 10 k^2))
    _fake_cpu_clock(monkeypatch)
    row = performance._once(problems.get_problem(performance.PROBLEM),
                            performance.Case("ngsolve-P1", 1e3, 1))
    assert (row["user_cpu_seconds"], row["system_cpu_seconds"]) == (3, 30)
