"""What every study shares: arguments, the run's output folder, failure rows, rates, reports."""

import argparse
import asyncio
import contextlib
import datetime
import fcntl
import functools
import itertools
import multiprocessing
import os
import platform
import queue
import re
import shlex
import shutil
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sspheat.approximation.basis import DEFAULT_SUPPORT_FACTOR

REPO = Path(__file__).resolve().parent.parent
DEFAULT_OUT = REPO / "reports"
PAPER_GRIDS = [(5, 10), (9, 18), (17, 37)]
"""The paper's grids, nodes along x by nodes along y (docs/paper.md)."""
SUPPORT_FACTOR = DEFAULT_SUPPORT_FACTOR
"""The paper's scaling factor d = 2 (support radius 2Δ, h = Δ), which it finds optimal."""
MAX_GRID_NODES = 4_000_000
"""The largest grid the ``--grids`` option of a study accepts (studies.performance makes its
own grids, to 10^7 nodes): a convergence or sweep case of 4x10^6 nodes solves in about a
minute, and a grid list is meant for many such cases."""
MAX_RUN_NODES = 30_000_000
"""Most nodes the cases of one run may hold together (each solve or timed build counts its
nodes): about 3 times the default support sweep's timings, an hour or so on 2 cores."""
LOCK_NAME = ".study.lock"
"""The lock file in ``--out``, held by the study run that writes there."""
STAGING_PREFIX = ".staging-"
"""Folders in ``--out`` where a run writes its files before they are published."""
CONNECT_TIMEOUT = 10.0
"""Seconds a Dask scheduler (``--scheduler``) has to answer: when a study starts (else it exits
2), when a run connects or reconnects to it, and for each question a run asks it."""
WORKER_WAIT = 60.0
"""Seconds a study waits while its Dask scheduler has no worker: at the start (then it exits 2),
or during the run, after every worker has left or died (then its cases that did not come back
become failure rows)."""
POLL_SECONDS = 2.0
"""While no result comes back, how often a run on a Dask cluster asks whether it has workers."""
DASK_INSTALL = "pip install 'sspheat[dask]'"
"""How a user gets ``distributed``, which ``--scheduler`` needs."""


@dataclass(frozen=True)
class DaskScheduler:
    """Where :func:`run_cases` sends the cases instead of local processes: a running
    ``dask.distributed`` scheduler and its workers.

    ``address`` is as ``dask scheduler`` prints it, e.g. ``tcp://10.0.0.5:8786``. The option
    ``--scheduler`` makes one after checking that the scheduler answers and has a worker (see
    :func:`reach_scheduler`); in Python, pass ``jobs=DaskScheduler(address)`` to a study's
    ``run_study``. The workers need this project installed, as the machine that runs the study.
    """

    address: str


class StudyArgumentParser(argparse.ArgumentParser):
    """An argument parser whose errors are one line on stderr and exit status 2.

    If the parser has the options ``--jobs`` and ``--scheduler``, the parsed ``jobs`` says
    where the cases run, as :func:`run_cases` takes it:

    - ``--jobs N``: N local processes, from 1 to the machine's cores (``os.cpu_count()``).
      More processes than cores would only compete for them, so a larger value is refused
      rather than silently capped. Without either option, 1.
    - ``--scheduler ADDRESS``: a :class:`DaskScheduler`, once :func:`reach_scheduler` has
      found the scheduler answering with a worker. Given with ``--jobs`` it is refused: the
      cluster's workers, not ``--jobs``, decide how many cases run at a time.
    """

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message}\n")

    def parse_args(self, args=None, namespace=None):
        parsed = super().parse_args(args, namespace)
        if hasattr(parsed, "jobs"):
            parsed.jobs = self._where_cases_run(parsed.jobs, parsed.scheduler)
        return parsed

    def _where_cases_run(self, jobs, scheduler):
        if scheduler is not None:
            if jobs is not None:
                self.error("give --jobs or --scheduler, not both: on a Dask cluster the "
                           "workers' threads decide how many cases run at a time")
            return reach_scheduler(self, scheduler)
        jobs = 1 if jobs is None else jobs
        cores = os.cpu_count() or 1
        if jobs < 1:
            self.error(f"--jobs must be at least 1, got {jobs}")
        if jobs > cores:
            self.error(f"--jobs {jobs} is more than the {cores} cores of this machine "
                       f"(os.cpu_count()); use at most {cores}")
        return jobs


def study_parser(name, description, writes_reports=True, jobs=False):
    """The argument parser of ``python -m studies.<name>``, with ``--out``, and ``--jobs``
    and ``--scheduler`` if ``jobs`` (see :class:`StudyArgumentParser`)."""
    parser = StudyArgumentParser(prog=f"python -m studies.{name}", description=description)
    if writes_reports:
        parser.add_argument("--out", default=str(DEFAULT_OUT),
                            help="folder for the reports (default: reports/ of the repository)")
    if jobs:
        parser.add_argument("--jobs", type=int,
                            help=f"parallel processes, from 1 to the {os.cpu_count() or 1} "
                                 "cores of this machine (default 1)")
        parser.add_argument("--scheduler", metavar="ADDRESS",
                            help="run the cases on the workers of the running Dask scheduler "
                                 "at ADDRESS (as `dask scheduler` prints it, e.g. "
                                 "tcp://10.0.0.5:8786) instead of local processes; not with "
                                 f"--jobs; needs {DASK_INSTALL}")
    return parser


def reach_scheduler(parser, address):
    """A :class:`DaskScheduler` at ``address``, or exit 2 saying what is wrong: ``distributed``
    is not installed (:data:`DASK_INSTALL`), or :func:`scheduler_workers` finds no scheduler
    there, or one without a worker.

    >>> reach_scheduler(study_parser("x", ""), "tcp://localhost:99999")
    Traceback (most recent call last):
    ...
    SystemExit: 2
    """
    try:
        import distributed  # noqa: F401  (what --scheduler needs, checked before any work)
    except ImportError:
        parser.error(f"--scheduler needs the package distributed, which is not installed: "
                     f"{DASK_INSTALL} (or pip install distributed)")
    try:
        workers = scheduler_workers(address)
    except ValueError as exc:
        parser.error(f"--scheduler {address!r} is not a scheduler address ({exc}); give "
                     "HOST:PORT or tcp://HOST:PORT, as `dask scheduler` prints it")
    except OSError as exc:
        parser.error(f"{exc}; start one with `dask scheduler` and give the address it prints")
    except Exception as exc:   # noqa: BLE001  (whatever else answered there, say what it did)
        parser.error(f"cannot use {address} as a Dask scheduler: {describe_failure(exc)}")
    if not workers:
        parser.error(f"the Dask scheduler at {address} has no worker (waited "
                     f"{WORKER_WAIT:g} s); start some with `dask worker {address}`")
    return DaskScheduler(address)


def scheduler_workers(address):
    """How many workers the Dask scheduler at ``address`` has, after waiting up to
    :data:`WORKER_WAIT` seconds for the first (a line on stderr says so).

    ValueError if ``address`` is not one; OSError if nothing there answers as a Dask
    scheduler within :data:`CONNECT_TIMEOUT` seconds (a server of another kind can accept
    the connection and never answer: that is bounded too). The client runs in a thread of
    its own, so that this works where an event loop is already running (e.g. Jupyter).
    """
    _check_address(address)
    with ThreadPoolExecutor(1) as thread:
        return thread.submit(asyncio.run, _worker_count(address)).result()


def _check_address(address):
    """ValueError unless ``address`` has a scheme Dask knows and, where the scheme has ports,
    a port from 1 to 65535: checked before a client is made, as a client fails on these only
    slowly (a port out of range) or with warnings at exit (a scheme it does not know)."""
    from distributed.comm import get_address_host_port, parse_address
    from distributed.comm.registry import get_backend

    scheme = parse_address(address)[0]
    get_backend(scheme)
    if scheme in ("tcp", "tls", "ws", "wss"):
        port = get_address_host_port(address)[1]
        if not 0 < port < 65536:
            raise ValueError(f"port {port} is not from 1 to 65535")


async def _worker_count(address):
    """:func:`scheduler_workers` in an event loop: an asynchronous client, closed before it
    returns (one that failed to connect leaves nothing that fails again at exit)."""
    from distributed import Client

    client = Client(address, asynchronous=True, timeout=CONNECT_TIMEOUT, set_as_default=False)
    try:
        try:
            # a little longer than the client's own timeout, so that its message comes first
            # where it has one (nothing listening, a host that cannot be reached)
            await asyncio.wait_for(client, CONNECT_TIMEOUT + 2)
            workers = await asyncio.wait_for(client.nthreads(), CONNECT_TIMEOUT)
        except (OSError, asyncio.TimeoutError) as exc:
            detail = " ".join(str(exc).split()) or "it accepted the connection but did not answer"
            raise OSError(f"no Dask scheduler answered at {address} within "
                          f"{CONNECT_TIMEOUT:g} s ({detail})") from None
        if not workers:
            print(f"waiting up to {WORKER_WAIT:g} s for a worker to join the Dask scheduler at "
                  f"{address}", file=sys.stderr)
            with contextlib.suppress(asyncio.TimeoutError):
                await client.wait_for_workers(1, timeout=WORKER_WAIT)
            workers = await asyncio.wait_for(client.nthreads(), CONNECT_TIMEOUT)
        return len(workers)
    finally:
        with contextlib.suppress(asyncio.TimeoutError):
            await asyncio.wait_for(client.close(), CONNECT_TIMEOUT)


def _items(text, option):
    """The comma-separated items of an option's value; ValueError if it or an item is empty."""
    if not text.strip():
        raise ValueError(f"{option} is empty; give at least one value, or leave the option out "
                         "for the default")
    items = [item.strip() for item in text.split(",")]
    if "" in items:
        raise ValueError(f"{option} {text!r} has an empty item; separate values by single commas")
    return items


def _refuse_repeats(values, labels, option):
    """ValueError naming the first value given twice: a repeated case would be counted twice."""
    seen = set()
    for value, label in zip(values, labels):
        if value in seen:
            raise ValueError(f"{label} is given twice in {option}; give each once")
        seen.add(value)


def parse_grids(text, option="--grids"):
    """``"5x10,9x18"`` -> [(5, 10), (9, 18)]; ValueError naming a bad, repeated or empty item.

    >>> parse_grids("5x10, 9X18")
    [(5, 10), (9, 18)]
    >>> parse_grids("5x10,9x18,5x10")
    Traceback (most recent call last):
    ...
    ValueError: grid 5x10 is given twice in --grids; give each once
    """
    grids = []
    for item in _items(text, option):
        match = re.fullmatch(r"(\d+)x(\d+)", item, re.IGNORECASE | re.ASCII)
        if not match:
            raise ValueError(f"malformed grid {item!r} in {option}; write NXxNY, e.g. 17x37")
        nx, ny = int(match[1]), int(match[2])
        if nx < 3 or ny < 3:
            raise ValueError(f"grid {item!r} needs at least 3 nodes per direction")
        if nx * ny > MAX_GRID_NODES:
            raise ValueError(f"grid {item!r} has {nx * ny:,} nodes; the studies take at most "
                             f"{MAX_GRID_NODES:,}")
        grids.append((nx, ny))
    _refuse_repeats(grids, [f"grid {nx}x{ny}" for nx, ny in grids], option)
    return grids


def format_grids(grids):
    """[(5, 10), (9, 18)] -> ``"5x10,9x18"``, as ``--grids`` takes them."""
    return ",".join(f"{nx}x{ny}" for nx, ny in grids)


def parse_names(text, known, what, option=None):
    """Comma-separated names, each checked against ``known`` and given once.

    >>> parse_names("b, a", ["a", "b"], "problem")
    ['b', 'a']
    >>> parse_names("a,a", ["a", "b"], "problem")
    Traceback (most recent call last):
    ...
    ValueError: problem 'a' is given twice in --problems; give each once
    """
    option = option or f"--{what}s"
    names = _items(text, option)
    unknown = [n for n in names if n not in known]
    if unknown:
        raise ValueError(f"unknown {what} {', '.join(map(repr, unknown))}; "
                         f"choose from {', '.join(known)}")
    _refuse_repeats(names, [f"{what} {n!r}" for n in names], option)
    return names


MMS_HELP = ("or mms:EXPR, the manufactured solution T = EXPR (no commas) on the rectangle "
            "[0, 1] x [0, 2], Dirichlet on every edge")
"""What ``--problems`` of a grid study says of manufactured problems."""


def parse_problems(text, known, option="--problems"):
    """Comma-separated problem names, each once: one of ``known``, or ``mms:EXPR`` (a
    manufactured solution, see ``sspheat.problems.get_problem``; a formula has no commas).

    A formula is checked here, before any work: a bad one is a ValueError with the
    manufactured-solution parser's message. Formulas are returned as the problem names
    (``mms:`` and the formula stripped of surrounding blanks).

    >>> parse_problems("example3, mms: x*y + 1", ["example3"])
    ['example3', 'mms:x*y + 1']
    >>> parse_problems("mms:x.real", ["example3"])
    Traceback (most recent call last):
    ...
    ValueError: problem 'mms:x.real' in --problems: the expression may not use attribute access ('x.real'); use only numbers, x, y, + - * / **, the constants pi, e and the functions sin, cos, tan, exp, log, sqrt, sinh, cosh, tanh, asin, acos, atan
    """
    from sspheat import problems

    names = []
    for item in _items(text, option):
        if item.startswith(problems.MMS_PREFIX):
            try:
                item = problems.get_problem(item).name
            except ValueError as exc:
                raise ValueError(f"problem {item!r} in {option}: {exc}") from None
        elif item not in known:
            raise ValueError(f"unknown problem {item!r}; choose from {', '.join(known)}, or "
                             f"{problems.MMS_PREFIX}EXPR for a manufactured solution T = EXPR")
        names.append(item)
    _refuse_repeats(names, [f"problem {n!r}" for n in names], option)
    return names


@functools.lru_cache(maxsize=32)
def cached_problem(name):
    """``sspheat.problems.get_problem(name)``, made once per process: deriving a manufactured
    problem (``mms:EXPR``) with sympy takes about a second, and a study asks for it per case."""
    from sspheat import problems

    return problems.get_problem(name)


def file_stem(name):
    """A file name part for a problem name: the name itself if it is a plain identifier, else
    its letters and digits with a short hash of the whole (a formula may hold ``/`` or ``*``).

    >>> file_stem("example3")
    'example3'
    >>> file_stem("mms:exp(x*y)/2")
    'mms_exp_x_y_2_77bf8bf8'
    """
    if re.fullmatch(r"\w+", name, re.ASCII):
        return name
    import hashlib

    readable = "_".join(re.findall(r"[A-Za-z0-9]+", name))[:40]
    return f"{readable}_{hashlib.sha1(name.encode()).hexdigest()[:8]}"


def check_spacing_nodes(area, h, limit, where, factor=1.0):
    """ValueError unless a node set of spacing ``h`` on ``area`` has about ``limit`` nodes at most.

    The estimate is ``factor * area / h**2``, divided in two steps so that a tiny ``h``
    gives infinitely many nodes rather than a division by an underflowed ``h**2``.

    >>> check_spacing_nodes(1.0, 1e-300, 1000, "--spacings 1e-300 on a square")
    Traceback (most recent call last):
    ...
    ValueError: --spacings 1e-300 on a square makes more than 1e+308 nodes, more than this study's 1,000 per node set; use a larger spacing
    """
    estimate = factor * (area / h) / h
    if estimate > limit:
        count = f"about {estimate:,.0f}" if np.isfinite(estimate) else "more than 1e+308"
        raise ValueError(f"{where} makes {count} nodes, more than this study's {limit:,} per "
                         "node set; use a larger spacing")


def check_case_count(parser, count, limit, made_by, nodes=0):
    """Exit 2 if a run would hold more than ``limit`` cases, or its cases more than
    :data:`MAX_RUN_NODES` nodes together: every study is bounded in its work, not only in
    the number of its cases."""
    if count > limit:
        parser.error(f"{made_by} make {count:,} cases; one run takes at most {limit:,}")
    if nodes > MAX_RUN_NODES:
        parser.error(f"{made_by} make {nodes:,.0f} nodes over all cases; one run solves at most "
                     f"{MAX_RUN_NODES:,} (the default convergence run solves about 2.1 million "
                     "and the support sweep times about 9.7 million): use fewer or smaller grids")


def prepare_out(parser, out):
    """Create the output folder (and figures/) or exit 2 if it is empty or cannot be written."""
    if not str(out).strip():
        parser.error("--out is empty; name a folder (the default is reports/ of the repository)")
    path = Path(out)
    try:
        (path / "figures").mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=path):
            pass
    except OSError as exc:
        parser.error(f"cannot write to --out {out!r}: {exc.strerror or exc}")
    return path


@contextlib.contextmanager
def staged_output(parser, out):
    """Hold the folder ``out`` for one run, and publish the run's files there as a set.

    Yields a staging folder laid out like ``out`` (with ``figures/``), into which the run
    writes every file: data first, so that a failure in plotting cannot lose them.

    - While the block runs, ``out/.study.lock`` is locked (``fcntl.flock``, non-blocking):
      another study run into the same folder exits 2, naming the process that holds it.
    - When the block ends without error, the staged files are renamed into ``out``: data
      (CSV) first, then figures, Markdown last. No file of ``out`` is touched before that.
    - When it raises after some CSV was staged, nothing is published: the staging folder is
      kept as ``out/unpublished-<UTC time>-<pid>`` and a line on stderr says so.
    - Staging folders of runs that were killed are removed by the next run.
    """
    out = Path(out)
    with run_lock(parser, out):
        for stale in out.glob(f"{STAGING_PREFIX}*"):
            # safe: only the holder of the lock stages, so these belong to killed runs
            shutil.rmtree(stale, ignore_errors=True)
        stage = Path(tempfile.mkdtemp(dir=out, prefix=STAGING_PREFIX))
        (stage / "figures").mkdir()
        try:
            yield stage
        except BaseException:
            _keep_or_remove(stage, out, parser.prog)
            raise
        _publish(stage, out)


def _publish_order(path):
    return {".csv": 0, ".md": 2}.get(path.suffix, 1), str(path)


def _publish(stage, out):
    for path in sorted((p for p in stage.rglob("*") if p.is_file()), key=_publish_order):
        target = out / path.relative_to(stage)
        target.parent.mkdir(parents=True, exist_ok=True)
        os.replace(path, target)
    shutil.rmtree(stage)


def _keep_or_remove(stage, out, prog):
    """After a failed run: keep the staged files if they hold data, else remove them."""
    if not any(stage.rglob("*.csv")):
        shutil.rmtree(stage, ignore_errors=True)
        return
    stamp = datetime.datetime.now(datetime.timezone.utc).strftime("%Y%m%dT%H%M%SZ")
    kept = out / f"unpublished-{stamp}-{os.getpid()}"
    stage.rename(kept)
    print(f"{prog}: the run failed before publishing; nothing in {out} was replaced, and the "
          f"files it had written (its data first) are kept in {kept}", file=sys.stderr)


@contextlib.contextmanager
def run_lock(parser, out, name=None):
    """Hold ``out/.study.lock`` exclusively for the block, or exit 2 naming its holder.

    The holder removes the file when it is done (while still holding it), so an opener
    checks after locking that it holds the file that is still there, and tries again once if not.
    ``name`` is the folder's name in the messages; by default ``--out`` (which another run may
    avoid by choosing another).
    """
    path = out / LOCK_NAME
    what = f"--out {str(out)!r}" if name is None else name
    advice = ", or choose another --out" if name is None else ""
    for _ in range(3):
        try:
            handle = open(path, "a+")
        except OSError as exc:
            parser.error(f"cannot write to {what}: {exc.strerror or exc}")
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            handle.seek(0)
            holder = handle.read().strip() or "a process that has not said which yet"
            handle.close()
            parser.error(f"{what} is in use by another study run ({holder}); wait for it to "
                         f"finish{advice}")
        if _is_file_at(handle, path):
            break
        handle.close()
    else:
        parser.error(f"cannot lock {what}: its {LOCK_NAME} keeps being replaced")
    try:
        started = datetime.datetime.now(datetime.timezone.utc)
        handle.seek(0)
        handle.truncate()
        handle.write(f"pid {os.getpid()}, {parser.prog}, since {started:%Y-%m-%d %H:%M:%S} UTC")
        handle.flush()
        yield
    finally:
        path.unlink(missing_ok=True)
        handle.close()


def _is_file_at(handle, path):
    try:
        here, there = os.fstat(handle.fileno()), os.stat(path)
    except FileNotFoundError:
        return False
    return (here.st_dev, here.st_ino) == (there.st_dev, there.st_ino)


def atomic_write(path, write):
    """Call ``write(temporary_path)``, then rename onto ``path``: no half-written reports."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=path.suffix)
    os.close(fd)
    try:
        write(tmp)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)   # mkstemp makes files private; reports are not
        os.replace(tmp, path)
    except BaseException:
        os.unlink(tmp)
        raise


def write_text(path, text):
    atomic_write(path, lambda tmp: Path(tmp).write_text(text))


def write_csv(path, frame):
    atomic_write(path, lambda tmp: frame.to_csv(tmp, index=False, float_format="%.6e"))


def save_figure(path, figure, axes=(), legend_size=8):
    """Grid and legend on ``axes``, tight layout, then write the PNG atomically."""
    import matplotlib.pyplot as plt

    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=legend_size)
    figure.tight_layout()
    atomic_write(path, lambda tmp: figure.savefig(tmp, dpi=110, format="png"))
    plt.close(figure)


def palette(keys, styles):
    """``{key: style}`` for every key, cycling through ``styles``, so it never runs out.

    >>> palette("abc", "os")
    {'a': 'o', 'b': 's', 'c': 'o'}
    """
    return dict(zip(keys, itertools.cycle(styles)))


def git_commit():
    try:
        out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=REPO, text=True,
                             capture_output=True, check=True).stdout.strip()
        # the generated files themselves do not make the code "uncommitted"
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no", "--",
                                ".", ":!reports", ":!README.md",
                                ":!tests/regression_thresholds.csv"],
                               cwd=REPO, text=True, capture_output=True, check=True).stdout.strip()
        return out + (" (with uncommitted changes)" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def run_header(title, module):
    """Markdown lines saying what was run, how to rerun it, on what."""
    import numpy
    import scipy
    import skfem

    command = " ".join(["python -m", f"studies.{module}", *map(shlex.quote, sys.argv[1:])])
    memory = ""
    try:
        pages = os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
        memory = f", {pages / 2**30:.0f} GiB memory"
    except (ValueError, OSError, AttributeError):
        pass
    return [
        f"# {title}",
        "",
        "Generated by code; do not edit by hand. Rerun with:",
        "",
        f"    {command}",
        "",
        f"- date: {datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M UTC}",
        f"- git commit: {git_commit()}",
        f"- Python {platform.python_version()}, numpy {numpy.__version__}, scipy "
        f"{scipy.__version__}, scikit-fem {skfem.__version__}",
        f"- machine: {os.cpu_count()} cores{memory}, {platform.machine()}",
        "",
    ]


def fitted_rate(spacing, errors):
    """Least-squares slope of log(error) against log(spacing), from distinct cases only.

    Points whose error is not finite and positive (a failed case has a NaN error) are left
    out. The slope needs at least 2 points left; and every spacing must be given once, since
    a repeated spacing is a repeated case that would weigh one grid twice. NaN otherwise.

    >>> round(fitted_rate([0.1, 0.05, 0.025], [4e-2, 1e-2, 2.5e-3]), 6)
    2.0
    >>> fitted_rate([0.1, 0.1, 0.05], [4e-2, 4e-2, 1e-2])
    nan
    >>> fitted_rate([0.1, 0.05], [4e-2, float("nan")])
    nan
    """
    spacing, errors = np.asarray(spacing, float), np.asarray(errors, float)
    if spacing.ndim != 1 or spacing.shape != errors.shape:
        raise ValueError(f"spacing and errors must be 1-D of one length, got shapes "
                         f"{spacing.shape} and {errors.shape}")
    ok = np.isfinite(errors) & (errors > 0) & np.isfinite(spacing) & (spacing > 0)
    if ok.sum() < 2 or np.unique(spacing).size < spacing.size:
        return float("nan")
    return float(np.polyfit(np.log(spacing[ok]), np.log(errors[ok]), 1)[0])


CLI_STENCIL_NOTE = ("(no option of the studies grows supports or sets support_factor: from "
                    "the command line, use finer grids or node sets; in Python, pass "
                    "stencil_policy='grow' or a larger support_factor to sspheat.solve_poisson)")
"""Said after a library message that recommends what only a Python caller can pass."""


def describe_failure(exc):
    """One line naming an exception's class and message: the ``failure`` of a row.

    A message that recommends ``stencil_policy='grow'`` (or a support_factor) is followed
    by :data:`CLI_STENCIL_NOTE`, as the reader of a study's rows ran it from the command line.
    """
    text = " ".join(f"{type(exc).__name__}: {exc}".split())
    return f"{text} {CLI_STENCIL_NOTE}" if "stencil_policy='grow'" in text else text


def attempt(function, case):
    """``function(case)``, or ``{"failure": ...}`` naming the exception it raised.

    A case that raises (a ``StencilError``, a solve that cannot be trusted, running out of
    memory, ...) is a result: its row says why, and the study goes on with the next case.
    """
    try:
        return function(case)
    except Exception as exc:   # noqa: BLE001  (every solver error becomes a failure row)
        return {"failure": describe_failure(exc)}


def finished(frame):
    """The rows of the cases that ran to the end (an empty ``failure``)."""
    return frame[frame["failure"].isna()]


def measured_rows(problem, nodes, methods, columns, extra):
    """One row per method on one node set, measured on the nodes' triangulation: the
    method's ``columns(method)``, ``extra`` and the measured columns; a method that raises
    gives a failure row."""
    from . import _measure

    quadrature = _measure.quadrature_on(nodes, problem.domain)
    rows = []
    for method in methods:
        try:
            measured = _measure.measure(problem, nodes, _measure.solve(method, problem, nodes),
                                        quadrature)
        except Exception as exc:   # noqa: BLE001  (a method that cannot vouch is a failure row)
            measured = {"failure": describe_failure(exc)}
        rows.append(dict(columns(method), **extra, **measured))
    return rows


def nodal_errors(problem, nodes, methods):
    """``|T_h - T|`` at the nodes for each method, or the description of its failure: what an
    error map draws."""
    from . import _measure

    exact = problem.exact(*nodes.points.T)
    errors = {}
    for method in methods:
        try:
            errors[method] = np.abs(_measure.solve(method, problem, nodes).temperature - exact)
        except Exception as exc:   # noqa: BLE001  (a map that cannot be drawn says why)
            errors[method] = describe_failure(exc)
    return errors


def rate_text(value):
    """A rate with two decimals; a dash where none could be fitted."""
    return f"{value:.2f}" if np.isfinite(value) else "—"


def verdict(met):
    """A goal's verdict, in bold."""
    return "**met**" if met else "**not met**"


def p1_ratios(cases, method):
    """Eq. (15) of ``method`` over FEM P1's, per spacing where both finished, among the rows
    ``cases`` of one setup."""
    sub = finished(cases)
    both = sub[sub.method == method].merge(sub[sub.method == "fem-P1"], on="spacing",
                                           suffixes=("", "_p1"))
    return (both.l2_nodal_percent / both.l2_nodal_percent_p1).to_numpy(float)


def failure_lines(frame, columns, cells):
    """A report's account of the cases that did not finish: ``columns`` name them, and
    ``cells(row)`` gives a failed row's cells in that order; the failure comes last."""
    failed = frame[frame.failure.notna()]
    if failed.empty:
        return [f"All {len(frame)} cases finished.", ""]
    return ([f"## Cases that did not finish ({len(failed)} of {len(frame)})", "",
             "They enter no table value and no rate.", ""]
            + markdown_table([*columns, "what happened"],
                             [[*cells(r), r.failure] for r in failed.itertuples()]) + [""])


def run_cases(function, cases, jobs, description):
    """``[attempt(function, c) for c in cases]`` with a progress bar, in ``jobs`` processes,
    or as tasks on a Dask cluster if ``jobs`` is a :class:`DaskScheduler`.

    Results come back in the order of ``cases`` wherever they ran; a case that raised comes
    back as ``{"failure": ...}`` (see :func:`attempt`), and on a cluster so does a case that
    was lost (see :func:`_run_on_cluster`).
    """
    from tqdm import tqdm

    bar = dict(total=len(cases), desc=description, disable=None, leave=False)
    if isinstance(jobs, DaskScheduler):
        return _run_on_cluster(function, cases, jobs.address, bar)
    guarded = functools.partial(attempt, function)
    if jobs == 1:
        warm_up()
        return [guarded(c) for c in tqdm(cases, **bar)]
    # spawn, not fork: the compiled SSPH kernel runs OpenMP threads, which fork breaks
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=jobs, mp_context=context,
                             initializer=_one_thread_per_process) as pool:
        return list(tqdm(pool.map(guarded, cases), **bar))


def _run_on_cluster(function, cases, address, bar):
    """:func:`run_cases` on the Dask scheduler at ``address``: one task per case, results
    shown by the progress bar as they come back.

    A case's task runs :func:`attempt` on a worker, so a case that raises is recorded as in
    local processes. A case that comes back otherwise is a failure row too, saying why:

    - its task raised outside :func:`attempt` (e.g. the worker could not import this
      project, or runs other code of it: see :func:`code_fingerprint`): that exception, as
      :func:`describe_failure` words it;
    - its worker died each time Dask ran it (Dask's ``KilledWorker``, after the scheduler's
      ``allowed-failures`` plus one deaths);
    - Dask cancelled it: the connection to the scheduler was lost (Dask then cancels every
      case still out at once), or the scheduler was restarted;
    - the scheduler had no worker for :data:`WORKER_WAIT` seconds: every case still out.

    ConnectionError, before any case is sent, if :func:`scheduler_workers` finds no scheduler
    at ``address``, or one without a worker.
    """
    from distributed import Client
    from tqdm import tqdm

    try:
        if not scheduler_workers(address):
            raise OSError(f"the Dask scheduler at {address} has no worker (waited "
                          f"{WORKER_WAIT:g} s)")
        client = Client(address, timeout=CONNECT_TIMEOUT, set_as_default=False)
    except OSError as exc:
        raise ConnectionError(str(exc)) from exc
    with client, tqdm(**bar) as progress:
        task = functools.partial(_on_worker, function, code_fingerprint())
        futures = client.map(task, cases, pure=False)
        results = _as_they_return(client, futures, address, progress)
        _settle(client)   # closing the client then releases the tasks of cases still out
    return results


def _as_they_return(client, futures, address, progress):
    """The outcome of each future, in their order, gathered as they finish (``progress``
    counts them); when no worker has been there for :data:`WORKER_WAIT` seconds, every case
    still out is a failure row saying so."""
    returned = queue.SimpleQueue()   # indices of the finished futures, in that order
    for index, future in enumerate(futures):
        future.add_done_callback(lambda _, index=index: returned.put(index))
    results = [None] * len(futures)
    out = set(range(len(futures)))
    seen = time.monotonic()   # when a worker was last known to be there
    # ends once every case is back, or when no worker has been there for WORKER_WAIT s;
    # a case's own work is bounded by the study's limits, as in local processes
    while out:
        try:
            index = returned.get(timeout=POLL_SECONDS)
        except queue.Empty:
            if _has_workers(client):
                seen = time.monotonic()
            elif time.monotonic() - seen > WORKER_WAIT:
                break
            continue
        seen = time.monotonic()
        results[index] = _outcome(futures[index], address)
        out.discard(index)
        progress.update()
    for index in out:
        results[index] = {"failure": f"lost: the Dask scheduler at {address} had no worker for "
                                     f"{WORKER_WAIT:g} s (every worker had left or died) before "
                                     "this case came back"}
    return results


def _settle(client):
    """Wait until a client that lost its scheduler has reconnected or given up (at most
    :data:`CONNECT_TIMEOUT` seconds): closing it meanwhile makes Dask log a traceback."""
    deadline = time.monotonic() + CONNECT_TIMEOUT + POLL_SECONDS
    while client.status == "connecting" and time.monotonic() < deadline:
        time.sleep(0.1)


def _has_workers(client):
    """Whether the client's scheduler answers within :data:`CONNECT_TIMEOUT` with a worker."""
    if client.status != "running":
        return False
    try:
        return bool(client.nthreads(callback_timeout=CONNECT_TIMEOUT))
    except (OSError, RuntimeError):   # the connection was lost, or is being re-made
        return False


def _outcome(future, address):
    """The result of a case's finished task: what the case returned, or its failure row."""
    from distributed import KilledWorker

    if future.status in ("finished", "lost"):   # lost: its worker died; Dask computes it again
        try:
            return future.result(timeout=CONNECT_TIMEOUT)
        except Exception as exc:   # noqa: BLE001  (a result that cannot be fetched is lost)
            return {"failure": f"lost: its result could not be fetched from the Dask cluster "
                               f"({describe_failure(exc)})"}
    if future.status == "error":
        exc = future.exception()
        if isinstance(exc, KilledWorker):
            runs = exc.allowed_failures + 1   # Dask gives up once a case killed one more
            ran = "the one time" if runs == 1 else f"each of the {runs} times"
            # Dask counts a death against every case its worker held, not only the one running
            return {"failure": f"its process died (most likely killed for running out of "
                               f"memory) {ran} Dask ran it; another case on the same worker "
                               "may have been the cause"}
        return {"failure": describe_failure(exc)}
    return {"failure": f"lost: Dask cancelled it before it came back (the connection to the "
                       f"scheduler at {address} was lost, or the scheduler restarted)"}


def _on_worker(function, fingerprint, case):
    """:func:`attempt` ``(function, case)`` in a Dask worker, set up as a local process is;
    RuntimeError if the worker's :func:`code_fingerprint` is not ``fingerprint``, the study's:
    its rows would silently come from other code."""
    here = code_fingerprint()
    if here != fingerprint:
        raise RuntimeError(f"this Dask worker runs other code of the project (sources "
                           f"{here}) than the machine that runs the study ({fingerprint}): "
                           "install the same version on every worker")
    _one_thread_per_process()
    return attempt(function, case)


@functools.cache
def code_fingerprint():
    """A short hash of the Python sources of sspheat, fem_reference and studies as this
    process imports them (paths and contents): two processes that print the same one run the
    same code of the project."""
    import hashlib

    import fem_reference
    import sspheat

    digest = hashlib.sha1()
    for package in (sspheat, fem_reference, sys.modules[__package__]):
        root = Path(package.__file__).parent
        for path in sorted(root.rglob("*.py")):
            digest.update(path.relative_to(root.parent).as_posix().encode())
            digest.update(path.read_bytes())
    return digest.hexdigest()[:12]


def _one_thread_per_process():
    """Parallel cases already use the cores: keep each worker's kernel single-threaded.

    ``numba.set_num_threads`` holds for the calling thread only, so a Dask worker calls this
    in every task; the warm-up is once per process.
    """
    import numba

    numba.set_num_threads(1)
    _warm_up_once()


@functools.cache
def _warm_up_once():
    warm_up()


def warm_up():
    """Load the compiled SSPH kernel and pyamg once, so the first timed case does not pay it.

    The first SSPH call of a process loads the numba kernel from its cache (about 0.3 s);
    that is a cost per process, not per solve.
    """
    import pyamg  # noqa: F401  (imported for its load time only)

    import sspheat

    problem = sspheat.problems.example3()
    sspheat.solve_poisson(sspheat.uniform_grid(5, 5), problem.source, problem.dirichlet)


def markdown_table(header, rows):
    """A Markdown table from a header list and rows of already formatted cells."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return lines


def fmt(value, digits=3):
    """A float in short scientific notation; a dash for NaN."""
    if value is None or not np.isfinite(value):
        return "—"
    return f"{value:.{digits}e}"
