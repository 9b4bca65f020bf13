"""Studies on a Dask cluster (``--scheduler``): the rows of local processes, failed and lost
cases as failure rows, no hang when the workers or the scheduler go away, and clear exits for
a missing package, a bad address or a scheduler without workers. On ``distributed.LocalCluster``
schedulers on loopback, with tiny case lists."""

import os
import runpy
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import dask
import pandas as pd
import pytest
from distributed import LocalCluster

from studies import _common, boundary_conditions, convergence, geometry, support_sweep, thresholds
from studies._common import REPO, DaskScheduler, run_cases

TESTS = Path(__file__).resolve().parent
STUDY_ARGS = ["--problems", "insulated_pipe", "--spacings", "0.1", "--seeds", "1"]
"""One node set, six methods: a tiny run of studies.boundary_conditions."""
STUDY_MAINS = [convergence.main, support_sweep.main, geometry.main, boundary_conditions.main,
               thresholds.main]
"""Every study that runs cases: each takes --scheduler beside --jobs."""
QUICK_CLOSE = {"distributed.comm.timeouts.connect": "1s"}


@pytest.fixture(scope="module")
def cluster():
    """Two worker processes of one thread; a case that kills its worker is not run again, and
    a worker holds one case at a time (by default Dask sends it a second one to queue, which
    would die with it). The last test closes its scheduler: closing the cluster then asks the
    closed scheduler to close the workers, hence a short connect timeout."""
    with dask.config.set({**QUICK_CLOSE, "distributed.scheduler.worker-saturation": 1.0}), \
            LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                         dashboard_address="127.0.0.1:0",
                         scheduler_kwargs={"allowed_failures": 0}) as c:
        yield c


@pytest.fixture
def bare_scheduler():
    """A scheduler with no worker."""
    with LocalCluster(n_workers=0, processes=False, protocol="tcp://", host="127.0.0.1",
                      dashboard_address="127.0.0.1:0") as c:
        yield c


@pytest.fixture
def lone_worker(bare_scheduler):
    """The scheduler of ``bare_scheduler`` with one worker process of its own (no nanny to
    start it again when it is killed): (cluster, the worker's process)."""
    # the tests' case functions are this module's: the worker imports it from TESTS
    path = [str(REPO), str(TESTS), *filter(None, [os.environ.get("PYTHONPATH")])]
    worker = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker",
                               bare_scheduler.scheduler_address, "--no-nanny", "--nthreads", "1",
                               "--no-dashboard"], cwd=REPO,
                              env=dict(os.environ, PYTHONPATH=os.pathsep.join(path)),
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        bare_scheduler.wait_for_workers(1, timeout=60)
        yield bare_scheduler, worker
    finally:
        worker.kill()
        worker.wait(timeout=30)


@pytest.fixture
def quick_waits(monkeypatch):
    monkeypatch.setattr(_common, "CONNECT_TIMEOUT", 2.0)
    monkeypatch.setattr(_common, "WORKER_WAIT", 1.0)
    monkeypatch.setattr(_common, "POLL_SECONDS", 0.2)


def comparable(frame):
    """The columns that do not change from run to run: not timings, and not the condition
    estimate, which scipy's ``onenormest`` makes from random vectors (two ``--jobs 1`` runs
    of the support sweep differed in 14 of its 104 rows)."""
    return frame[[c for c in frame.columns if not c.endswith("_seconds") and c != "condition"]]


def odd_fails_and_4_kills(n):
    if n == 4:
        os._exit(137)   # as a process killed by the kernel for running out of memory
    if n % 2:
        raise ValueError(f"case {n} is odd")
    return {"value": n}


def first_flags_then_sleeps(case):
    """Case 0 comes back at once and leaves the file ``case[1]``; the others take 20 s."""
    n, flag = case
    if n == 0:
        Path(flag).touch()
        return {"value": 0}
    time.sleep(20)
    return {"value": n}


def after_flag(flag, action, delay=2.0):
    """Run ``action()`` in a thread ``delay`` s after the file ``flag`` appears (within 60 s),
    time for case 0's result to reach the client."""
    def watch():
        deadline = time.monotonic() + 60
        while not Path(flag).exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        time.sleep(delay)
        action()
    threading.Thread(target=watch, daemon=True).start()


def run_until(action, tmp_path, address):
    """The results of three cases of :func:`first_flags_then_sleeps` on the scheduler at
    ``address``, with ``action()`` done once case 0 came back; within 15 s."""
    flag = tmp_path / "flag"
    after_flag(flag, action)
    start = time.monotonic()
    results = run_cases(first_flags_then_sleeps, [(n, str(flag)) for n in range(3)],
                        DaskScheduler(address), "test")
    assert time.monotonic() - start < 15   # the cases out would take 20 s
    return results


def test_a_study_gives_the_rows_of_jobs_1(cluster):
    args = (["example3", "exp_xy"], ["ssph-rsgf", "fem-tensor-P1"], [(5, 10)])
    remote = convergence.run_study(*args, jobs=DaskScheduler(cluster.scheduler_address))
    local = convergence.run_study(*args, jobs=1)
    assert remote.failure.isna().all() and len(remote) == 4
    pd.testing.assert_frame_equal(comparable(remote), comparable(local))


def test_a_case_that_raises_is_the_failure_row_of_jobs_1(cluster):
    remote = run_cases(odd_fails_and_4_kills, list(range(4)),
                       DaskScheduler(cluster.scheduler_address), "test")
    assert remote == run_cases(odd_fails_and_4_kills, list(range(4)), 1, "test")
    assert remote[1] == {"failure": "ValueError: case 1 is odd"}


def test_a_worker_that_runs_other_code_gives_failure_rows(cluster, monkeypatch):
    monkeypatch.setattr(_common, "code_fingerprint", lambda: "0123456789ab")   # here only
    results = run_cases(odd_fails_and_4_kills, [0, 2], DaskScheduler(cluster.scheduler_address),
                        "test")
    assert len(results) == 2 and all(set(r) == {"failure"} for r in results)
    assert results[0]["failure"].startswith("RuntimeError: this Dask worker runs other code of "
                                            "the project (sources ")
    assert results[0]["failure"].endswith("than the machine that runs the study (0123456789ab): "
                                          "install the same version on every worker")


def test_a_study_cli_run_with_scheduler_writes_the_csv_of_jobs_1(cluster, tmp_path):
    result = subprocess.run([sys.executable, "-m", "studies.boundary_conditions", *STUDY_ARGS,
                             "--scheduler", cluster.scheduler_address,
                             "--out", str(tmp_path / "dask")],
                            cwd=REPO, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    assert "Traceback" not in result.stderr and "did not finish" not in result.stderr
    boundary_conditions.main([*STUDY_ARGS, "--jobs", "1", "--out", str(tmp_path / "jobs")])
    remote = pd.read_csv(tmp_path / "dask" / "boundary_conditions.csv")
    local = pd.read_csv(tmp_path / "jobs" / "boundary_conditions.csv")
    assert len(remote) == 6 and remote.failure.isna().all()
    pd.testing.assert_frame_equal(comparable(remote), comparable(local))
    assert "--scheduler" in (tmp_path / "dask" / "boundary_conditions.md").read_text()


@pytest.mark.filterwarnings("ignore:.*found in sys.modules:RuntimeWarning")
@pytest.mark.parametrize("module", [convergence, support_sweep, geometry, boundary_conditions])
def test_a_study_run_with_python_m_calls_the_main_of_its_importable_module(module, monkeypatch):
    # python -m runs a study as __main__, whose functions Dask workers cannot import (the
    # boundary conditions' cases failed so); its __main__ block calls the module's main
    called = []
    monkeypatch.setattr(module, "main", lambda: called.append(module.__name__))
    monkeypatch.setattr(sys, "argv", [module.__name__, "--help"])
    with pytest.raises(SystemExit) as stop:
        runpy.run_module(module.__name__, run_name="__main__")
    assert called == [module.__name__] and stop.value.code is None


def test_a_case_that_kills_its_worker_is_a_failure_row(cluster):
    results = run_cases(odd_fails_and_4_kills, list(range(5)),
                        DaskScheduler(cluster.scheduler_address), "test")
    assert results[:4] == [{"value": 0}, {"failure": "ValueError: case 1 is odd"},
                           {"value": 2}, {"failure": "ValueError: case 3 is odd"}]
    assert results[4] == {"failure": "its process died (most likely killed for running out of "
                                     "memory) the one time Dask ran it; another case on the "
                                     "same worker may have been the cause"}


def test_cases_still_out_when_the_scheduler_goes_away_are_failure_rows(cluster, tmp_path,
                                                                       quick_waits):
    # the last test on this cluster: it closes the cluster's scheduler
    address = cluster.scheduler_address
    results = run_until(lambda: cluster.sync(cluster.scheduler.close), tmp_path, address)
    assert results[0] == {"value": 0}
    lost = (f"lost: Dask cancelled it before it came back (the connection to the scheduler at "
            f"{address} was lost, or the scheduler restarted)")
    assert results[1:] == [{"failure": lost}] * 2


def test_cases_still_out_when_every_worker_is_gone_are_failure_rows(lone_worker, tmp_path,
                                                                    quick_waits):
    cluster, worker = lone_worker
    address = cluster.scheduler_address
    results = run_until(lambda: os.kill(worker.pid, signal.SIGKILL), tmp_path, address)
    assert results[0] == {"value": 0}
    lost = (f"lost: the Dask scheduler at {address} had no worker for 1 s (every worker had "
            "left or died) before this case came back")
    assert results[1:] == [{"failure": lost}] * 2


def test_a_scheduler_without_workers_is_refused_before_any_work(bare_scheduler, quick_waits,
                                                                capsys):
    address = bare_scheduler.scheduler_address
    with pytest.raises(ConnectionError, match=f"the Dask scheduler at {address} has no worker"):
        run_cases(odd_fails_and_4_kills, [0], DaskScheduler(address), "test")
    with pytest.raises(SystemExit) as stop:
        convergence.main(["--scheduler", address, "--out", "/nonexistent/never-made"])
    err = capsys.readouterr().err
    assert stop.value.code == 2
    assert f"the Dask scheduler at {address} has no worker (waited 1 s)" in err
    assert f"start some with `dask worker {address}`" in err


@pytest.mark.parametrize("address, message", [
    ("127.0.0.1:99999", "is not a scheduler address (port 99999 is not from 1 to 65535)"),
    ("http://127.0.0.1:8787", "is not a scheduler address (unknown address scheme 'http'"),
    ("localhost", "is not a scheduler address (missing port number"),
    ("tcp://127.0.0.1:1", "no Dask scheduler answered at tcp://127.0.0.1:1 within 2 s"),
])
def test_a_bad_address_exits_2_in_one_line(address, message, quick_waits, capsys):
    start = time.monotonic()
    with pytest.raises(SystemExit) as stop:
        convergence.main(["--scheduler", address])
    err = capsys.readouterr().err
    assert stop.value.code == 2 and len(err.strip().splitlines()) == 1
    assert message in err and "Traceback" not in err, err
    assert time.monotonic() - start < 10   # the connect timeout is 2 s here


@pytest.mark.parametrize("main", STUDY_MAINS)
def test_every_study_refuses_jobs_with_scheduler(main, capsys):
    with pytest.raises(SystemExit) as stop:
        main(["--jobs", "1", "--scheduler", "127.0.0.1:8786"])
    err = capsys.readouterr().err
    assert stop.value.code == 2 and "give --jobs or --scheduler, not both" in err


def test_scheduler_without_distributed_says_how_to_install_it(monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "distributed", None)   # import distributed fails
    with pytest.raises(SystemExit) as stop:
        convergence.main(["--scheduler", "127.0.0.1:8786"])
    err = capsys.readouterr().err
    assert stop.value.code == 2 and len(err.strip().splitlines()) == 1
    assert "--scheduler needs the package distributed" in err
    assert "pip install 'sspheat[dask]'" in err


def test_the_readme_states_the_waits_of_the_code():
    text = (REPO / "README.md").read_text()
    section = " ".join(text.split("## Sweeps on a Dask cluster", 1)[1].split("\n## ", 1)[0].split())
    assert f"does not answer within {_common.CONNECT_TIMEOUT:g} s" in section
    assert f"no worker after {_common.WORKER_WAIT:g} s" in section
    assert f"no worker is left for {_common.WORKER_WAIT:g} s" in section
