"""Speed and memory of SSPH against scikit-fem (and NGSolve) on the same nodes, 10^3 to 10^7 nodes.

    python -m studies.performance                  # up to about 10^6 nodes
    python -m studies.performance --max-nodes 1e7  # on to 10^7, as far as memory allows

Every case runs in a fresh process (so its peak RSS is its own), ``--repeats``
times, and the median of each step is reported with the error reached. The
methods run on nx by (2 nx - 1) grids of the rectangle; SSPH also runs on
scattered (Poisson-disk) nodes of the unit disc, a curved domain. Before a case
runs, its peak memory is estimated (:data:`MEMORY_MODEL`) and its time
extrapolated from the method's previous size; a case whose estimate exceeds the
memory available or :data:`CASE_SECONDS` is not run, and the report says so and
why. A case whose process dies all the same is listed as not finished, and its
method is not tried at larger sizes. A solver comparison solves one SSPH system
per domain with each linear solver (:func:`solver_comparison`). Writes
``performance.csv``, ``performance_solvers.csv``, ``performance.md`` and
``figures/performance.png``.
"""

import gc
import importlib.util
import math
import multiprocessing
import os
import resource
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, replace

import numpy as np
import pandas as pd

import sspheat

from . import _measure
from ._common import (attempt, finished, fitted_rate, fmt, markdown_table, prepare_out, run_header,
                      save_figure, staged_output, study_parser, write_csv, write_text)

PROBLEM = "exp_xy"
"""Smooth and not separable, so nodal errors are a fair yardstick for both methods: the
continuous errors (quadrature at every size) are left to the convergence study."""
CURVED_PROBLEM = "disc_exp_xy"
"""The same T = e^(xy) on the unit disc, solved on scattered nodes (a curved domain)."""
TARGET_NODES = (1e3, 3e3, 1e4, 3e4, 1e5, 3e5, 1e6, 2e6, 4e6, 1e7)
MIN_NODES = 1e2
"""The smallest size --min-nodes and --max-nodes take."""
MAX_REPEATS = 20
"""Most runs per case: medians of more gain nothing, and the study's time grows with them."""
NGSOLVE_PRECONDITIONER = "multigrid"
"""NGSolve's preconditioner for its P1 peer. Geometric multigrid needs a hierarchy of
refined meshes, and netgen's refinement of a coarser grid is not this grid (at 4,005 nodes
its P1 error was 6.8e-3 % against 4.4e-3 % on the grid itself), so the peer runs on the
grid alone, one level, where "multigrid" factorises it directly. Measured on the 10^6-node
grid (wall, shared machine): 49 s end to end, against 63 s with "bddc" and 83 s with "h1amg"
(41 CG iterations)."""
NGSOLVE_RTOL = 1e-10
"""NGSolve's CG tolerance, and the largest true relative residual of the condensed system its
peer accepts, as scikit-fem's AMG CG accepts its rtol. Measured with the one-level
"multigrid": 2 iterations and 5.7e-16 to 3.3e-15 from 10^3 to 3 x 10^5 nodes. CG's tol is on
the preconditioned residual and the peer does not restart (scikit-fem restarts twice), so
with a weaker preconditioner ("bddc", "h1amg") the true residual may end above it: the case
then fails, saying so, rather than publish the numbers."""
METHODS = ("ssph-rsgf-direct", "ssph-rsgf-amg", "ssph-rgf", "fem-tensor-P1-direct",
           "fem-tensor-P1-amg", "fem-tensor-P2", "ngsolve-P1")
"""The methods this study times on the rectangle: those of :data:`studies._measure.METHODS`
(SSPH and scikit-fem on the tensor mesh of the same nodes, with the direct and the AMG
solver or ``auto``), and the peers of :data:`PEERS`."""
CURVED_METHODS = ("ssph-rsgf",)
"""The methods this study times on scattered nodes of the disc."""
DOMAINS = ("rectangle", "disc")


@dataclass(frozen=True)
class Peer:
    """A finite element code outside the project, measured on the same grid if installed."""

    kind: str
    variant: str
    solver: str
    module: str


PEERS = {"ngsolve-P1": Peer("ngsolve", "P1", NGSOLVE_PRECONDITIONER, "ngsolve")}
"""Optional peers (``pip install sspheat[peers]``): skipped, and noted, where not installed."""
BASELINE_MB = 220.0
"""Peak RSS of a case process before its first solve: Python and the imported libraries."""
MEMORY_MODEL = {
    "ssph-rsgf-direct": (3016.0, 1.10), "ssph-rsgf-amg": (800.0, 1.0), "ssph-rgf": (800.0, 1.0),
    "ssph-rsgf": (1000.0, 1.0), "fem-tensor-P1-direct": (3612.0, 1.10),
    "fem-tensor-P1-amg": (2290.0, 1.0), "fem-tensor-P2": (6363.0, 1.0),
    "ngsolve-P1": (2316.0, 1.10)}
"""Peak RSS above :data:`BASELINE_MB` at 10^6 nodes (MB) and its growth exponent in N, per
method ("ssph-rsgf": on the disc's scattered nodes), measured on this project's 2-core,
24 GB machine: SSPH with AMG 1,010 MB at 10^6 grid nodes and 7.3 GB at 10^7, 1,227 MB at
10^6 disc nodes and 8.6 GB at 10^7; scikit-fem P1 2,510 (AMG) and 3,832 MB (SuperLU), P2
6,583 MB, NGSolve P1 2,536 MB at 10^6. The direct solvers' fill grows faster than N.
:func:`estimated_peak_mb` extrapolates from them."""
MEMORY_FRACTION = 0.8
"""Share of the memory available when a case is about to run (MemAvailable, else the
physical memory) that its estimated peak may take."""
CASE_SECONDS = 900.0
"""Longest a case's repeats may be expected to take together (extrapolated from the
method's previous size in this run): longer cases are not run."""
SOLVER_NODES = 3e5
"""Default size of the solver comparison (``--solver-nodes``)."""


def estimated_peak_mb(method, nodes):
    """The peak RSS (MB) a case of ``method`` on ``nodes`` nodes is expected to reach.

    >>> round(estimated_peak_mb("fem-tensor-P1-amg", 1e7))
    23120
    """
    per_million, exponent = MEMORY_MODEL[method]
    return BASELINE_MB + per_million * (nodes / 1e6) ** exponent


def available_mb():
    """Memory a new process can have without swapping (MemAvailable), else the physical
    memory, in MB."""
    try:
        with open("/proc/meminfo") as meminfo:
            for line in meminfo:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) / 1024
    except OSError:
        pass
    return os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE") / 2**20


@dataclass(frozen=True)
class Case:
    method: str
    """Its name in :data:`studies._measure.METHODS` or :data:`PEERS`."""
    target: float
    """About this many nodes."""
    repeats: int
    domain: str = "rectangle"

    @property
    def grid(self):
        """``(nx, ny)`` of the rectangle's grid; None on the disc."""
        return grid_for(self.target) if self.domain == "rectangle" else None

    @property
    def nodes(self):
        """The node count: exact on the grid, the target on the disc (its rows have the
        count the node generator gave)."""
        return self.grid[0] * self.grid[1] if self.grid else int(round(self.target))

    def columns(self):
        """The CSV columns that say which case a row is."""
        entry = PEERS.get(self.method) or _measure.METHODS[self.method]
        nx, ny = self.grid or (np.nan, np.nan)
        return dict(method=entry.kind, variant=entry.variant, solver_setting=entry.solver,
                    domain=self.domain, nx=nx, ny=ny, nodes=self.nodes, repeats=self.repeats)


COLUMNS = (["method", "variant", "solver_setting", "domain", "nx", "ny", "nodes", "repeats"]
           + list(_measure.ROW_COLUMNS) + ["step_nodes", *_measure.STEP_COLUMNS,
                                           "end_to_end_seconds", "first_run_seconds",
                                           "user_cpu_seconds", "system_cpu_seconds",
                                           "search_structure", "peak_rss_mb",
                                           "estimated_peak_mb", "failure"])
"""The columns of performance.csv: the case (``method`` and ``variant`` as in convergence.csv,
the solver it asks for, the domain), the measuring step's columns (``solver`` is the solver
used; ``measure_seconds`` the error norms), the steps, end to end (SSPH: from the
coordinates, building the NodeSet included), the process's user and system CPU seconds over
the end to end (:func:`_cpu_seconds_since`; FEM's also the untimed preparation of
:func:`studies._measure.solve`, a process's first run the import of fem_reference: 0.08 s
at 1,035 nodes), memory (measured, and estimated before the case ran). Each is the median
over the repeats on its own, so the CPU seconds and end to end may come from different
repeats."""


def grid_for(nodes):
    """An nx by (2 nx - 1) grid of [0, 1] x [0, 2] with about ``nodes`` nodes."""
    nx = max(3, int(round((1 + np.sqrt(1 + 8 * nodes)) / 4)))
    return nx, 2 * nx - 1


def make_nodes(problem, case):
    """The case's nodes: the rectangle's uniform grid, or scattered nodes of the disc at the
    spacing that gives about ``case.target`` of them (seed 0)."""
    if case.domain == "rectangle":
        return sspheat.uniform_grid(*case.grid, problem.a, problem.b)
    return sspheat.scattered_nodes(problem.domain, math.sqrt(problem.domain.area / case.target),
                                   seed=0)


def _once(problem, case):
    """One run from the coordinates: the NodeSet (timed for SSPH, which needs its neighbour
    search; FEM builds its mesh from nx and ny), the solve, the errors at the nodes."""
    if case.method in PEERS:
        return ngsolve_p1(problem, *case.grid)
    before = _cpu_now()
    start = time.perf_counter()
    nodes = make_nodes(problem, case)
    built = time.perf_counter() - start
    ssph = _measure.METHODS[case.method].kind == "ssph"
    if not ssph:
        before = _cpu_now()   # FEM is given its nodes: its end to end starts from its mesh
    result = _measure.solve(case.method, problem, nodes)
    cpu = _cpu_seconds_since(before)
    row = dict(_measure.measure(problem, nodes, result, None), **result.steps, **cpu)
    row["nodes"] = len(nodes)
    if ssph:
        row.update(step_nodes=built, end_to_end_seconds=built + row["total_seconds"],
                   search_structure=type(nodes.search).__name__)
    else:
        row["end_to_end_seconds"] = row["total_seconds"]
    return row


def _cpu_now():
    """This process's user and system CPU seconds so far (every thread), to the
    microsecond."""
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime, usage.ru_stime


def _cpu_seconds_since(before):
    """CPU seconds of this process since ``before`` (a :func:`_cpu_now`): in user code, and
    in the kernel on its behalf (the first write to memory fresh from the operating system,
    mostly: docs/scale.md measures how much that costs on a virtual machine)."""
    user, system = _cpu_now()
    return dict(user_cpu_seconds=user - before[0], system_cpu_seconds=system - before[1])


def ngsolve_p1(problem, nx, ny):
    """NGSolve P1 on the tensor mesh of the nx by ny grid (the triangles of
    :func:`fem_reference.tensor_mesh`), Dirichlet data at the boundary vertices, CG with
    :data:`NGSOLVE_PRECONDITIONER` to :data:`NGSOLVE_RTOL`, on every core (its
    TaskManager); RuntimeError unless the true relative residual of the free DOFs' rows is
    within it. Steps: mesh (vertices and triangles handed to netgen), basis (space,
    forms, preconditioner registered), assembly (matrix and preconditioner, load vector,
    Dirichlet data), solve."""
    import netgen.meshing as meshing
    import ngsolve
    from ngsolve.krylovspace import CGSolver

    source = ngsolve_source(problem, ngsolve)
    cpu = _cpu_now()
    clock = [time.perf_counter()]
    points, triangles, segments = _tensor_grid(nx, ny, problem.a, problem.b)
    mesh = meshing.Mesh(dim=2)
    mesh.AddPoints(np.column_stack([points, np.zeros(len(points))]))
    mesh.Add(meshing.FaceDescriptor(surfnr=1, domin=1, bc=1))
    mesh.AddElements(dim=2, index=1, data=triangles, base=0)
    mesh.AddElements(dim=1, index=1, data=segments, base=0)
    mesh.SetBCName(0, "boundary")
    mesh = ngsolve.Mesh(mesh)
    clock.append(time.perf_counter())
    with ngsolve.TaskManager():
        space = ngsolve.H1(mesh, order=1, dirichlet="boundary")
        u, v = space.TnT()
        stiffness = ngsolve.BilinearForm(ngsolve.grad(u) * ngsolve.grad(v) * ngsolve.dx)
        preconditioner = ngsolve.Preconditioner(stiffness, NGSOLVE_PRECONDITIONER)
        load = ngsolve.LinearForm(-source * v * ngsolve.dx(bonus_intorder=2))
        clock.append(time.perf_counter())
        stiffness.Assemble()
        load.Assemble()
        field = ngsolve.GridFunction(space)
        values = field.vec.FV().NumPy()
        fixed = ~np.array(space.FreeDofs(), dtype=bool)   # P1: DOF i is vertex i
        dirichlet = problem.exact(*points[fixed].T)
        values[fixed] = dirichlet
        residual = load.vec.CreateVector()
        residual.data = load.vec - stiffness.mat * field.vec
        clock.append(time.perf_counter())
        # the free values are zero here: these rows are the condensed system's b
        rhs_norm = float(np.linalg.norm(residual.FV().NumPy()[~fixed])) or 1.0
        cg = CGSolver(stiffness.mat, preconditioner.mat, tol=NGSOLVE_RTOL, maxiter=200)
        field.vec.data += cg * residual
        # CG's tol is on the preconditioned residual: the true one is checked, inside the
        # solve's time as scikit-fem's and SSPH's solves check theirs
        residual.data = load.vec - stiffness.mat * field.vec
        relative = float(np.linalg.norm(residual.FV().NumPy()[~fixed])) / rhs_norm
        clock.append(time.perf_counter())
        cpu = _cpu_seconds_since(cpu)
    if not relative <= NGSOLVE_RTOL:
        limit = " (its limit)" if cg.iterations >= cg.maxiter else ""
        raise RuntimeError(f"NGSolve's CG stopped after {cg.iterations} iterations{limit} at "
                           f"a true relative residual of {relative:.2g}, above NGSOLVE_RTOL = "
                           f"{NGSOLVE_RTOL:g}: its solution is not a solve of the system")
    if not np.array_equal(values[fixed], dirichlet):
        raise RuntimeError("NGSolve's solve changed the Dirichlet values: its solution is "
                           "not one of this problem")
    temperature, exact = values.copy(), problem.exact(*points.T)
    steps = np.diff(clock)
    setup = float(steps[:3].sum())
    measured = time.perf_counter()
    row = dict(l2_nodal_percent=sspheat.l2_error_percent(temperature, exact),
               max_error=sspheat.max_error(temperature, exact), l2_continuous=np.nan,
               h1_seminorm=np.nan, setup_seconds=setup, solve_seconds=float(steps[3]),
               total_seconds=setup + float(steps[3]), dofs=len(points),
               solver=f"ngsolve-{NGSOLVE_PRECONDITIONER}", iterations=cg.iterations,
               residual=relative, condition=np.nan, grown_nodes=0, step_mesh=float(steps[0]),
               step_basis=float(steps[1]), step_assembly=float(steps[2]), **cpu)
    row["measure_seconds"] = time.perf_counter() - measured
    row["end_to_end_seconds"] = row["total_seconds"]
    return row


def ngsolve_source(problem, ngsolve):
    """The study's source p = (x^2 + y^2) e^(xy) as an NGSolve coefficient function, checked
    against ``problem.source`` (NGSolve cannot call the problem's numpy function)."""
    x, y = ngsolve.x, ngsolve.y
    source = (x * x + y * y) * ngsolve.exp(x * y)
    mesh = ngsolve.Mesh(ngsolve.unit_square.GenerateMesh(maxh=0.5))
    probe = np.array([[0.3, 0.4], [0.9, 0.1], [0.5, 0.5]])
    theirs = np.array([source(mesh(*xy)) for xy in probe])
    if not np.allclose(theirs, problem.source(*probe.T), rtol=1e-13):
        raise ValueError(f"the NGSolve peer knows the source of {PROBLEM!r} only, not that "
                         f"of {problem.name!r}")
    return source


def _tensor_grid(nx, ny, a, b):
    """The vertices (N, 2) and triangles (K, 3) of :func:`fem_reference.tensor_mesh`, and the
    boundary segments counterclockwise, as int32 arrays."""
    from fem_reference.mesh import tensor_cells

    points, triangles = tensor_cells(nx, ny, a, b)
    ring = np.concatenate([np.arange(nx - 1), nx - 1 + nx * np.arange(ny - 1),
                           nx * ny - 1 - np.arange(nx - 1), nx * (ny - 1) - nx * np.arange(ny - 1)])
    segments = np.column_stack([ring, np.roll(ring, -1)])
    return (np.ascontiguousarray(points.T), np.ascontiguousarray(triangles.T, dtype=np.int32),
            segments.astype(np.int32))


def peer_missing(method):
    """Why a peer cannot run here (its package is not installed), or None."""
    peer = PEERS.get(method)
    if peer is None or importlib.util.find_spec(peer.module) is not None:
        return None
    return f"not run: {peer.module} is not installed (pip install sspheat[peers])"


def run_case(case):
    """All repeats of one case in this (fresh) process; medians and the peak RSS.

    Each repeat starts after a full garbage collection (not timed), so that none runs beside
    the previous one's cyclic garbage: scikit-fem's mesh caches a mapping that refers back to
    it, which left about 280 bytes per vertex of each FEM run to the cyclic collector.
    """
    problem = sspheat.problems.get_problem(PROBLEM if case.domain == "rectangle"
                                           else CURVED_PROBLEM)
    runs = []
    for _ in range(case.repeats):
        gc.collect()
        runs.append(_once(problem, case))
    row = case.columns()
    for key in runs[0]:
        values = [r[key] for r in runs]
        row[key] = values[0] if isinstance(values[0], str) else float(np.median(values))
    row["nodes"] = int(runs[0].get("nodes", case.nodes))
    row["first_run_seconds"] = runs[0]["end_to_end_seconds"]
    row["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return row


def run_study(sizes, methods, repeats, progress=True, worker=run_case, curved_methods=()):
    """Every method (names in :data:`studies._measure.METHODS` or :data:`PEERS`) at every size
    on the rectangle, and every one of ``curved_methods`` on the disc, each case in a fresh
    process.

    A case that raises is recorded with its ``failure``, and so is a case whose process dies
    (most likely killed for running out of memory), whose method is then not tried at larger
    sizes; the study goes on. A case is not run (and its row says why) when its peer is not
    installed, when its estimated peak memory exceeds :data:`MEMORY_FRACTION` of the memory
    available, or when one run is expected to take more than :data:`CASE_SECONDS` (a case
    gets fewer than ``repeats`` runs where they would take longer together:
    :func:`with_planned_repeats`; its ``repeats`` column says how many it had).
    """
    from tqdm import tqdm

    cases = [Case(m, n, repeats, domain) for n in sizes
             for domain, names in (("rectangle", methods), ("disc", curved_methods))
             for m in names]
    rows, failed = [], {}
    for case in tqdm(cases, desc="performance", disable=None if progress else True,
                     leave=False):
        case = with_planned_repeats(rows, case)
        row = in_fresh_process(case, worker, failed, rows)
        if out_of_memory(row):
            failed[case.method, case.domain] = case.nodes
        rows.append(row)
    return pd.DataFrame(rows).reindex(columns=COLUMNS)


DIED = "its process died (most likely killed for running out of memory)"


def in_fresh_process(case, worker=run_case, failed=None, rows=()):
    """``case``'s row: its columns, its estimated peak and ``worker(case)``, run in a fresh
    process of its own; or, with its ``failure``, a case that raised, whose process died
    (:data:`DIED`), or that is not run (:func:`_reason_not_to_run`, given the sizes that
    ``failed`` and the ``rows`` so far)."""
    columns = dict(case.columns(), estimated_peak_mb=estimated_peak_mb(case.method, case.nodes))
    reason = _reason_not_to_run(case, failed or {}, rows, columns["estimated_peak_mb"])
    if reason:
        return dict(columns, failure=reason)
    # one fresh process per case: peak memory is per case, and no case warms another's
    # caches; a pool of its own, so that a killed process does not end the study
    with ProcessPoolExecutor(max_workers=1,
                             mp_context=multiprocessing.get_context("spawn")) as pool:
        try:
            return dict(columns, **pool.submit(attempt, worker, case).result())
        except BrokenProcessPool:
            return dict(columns, failure=DIED)


def out_of_memory(row):
    """Did the case run out of memory (its process died, or it raised MemoryError)? Then
    a larger size of its method would not fit either."""
    failure = str(row.get("failure", ""))
    return failure == DIED or failure.startswith("MemoryError")


def _reason_not_to_run(case, failed, rows, estimate):
    """Why ``case`` is not run, decided before it runs (None: run it)."""
    if (case.method, case.domain) in failed:
        return f"not run: failed at {failed[case.method, case.domain]:,} nodes"
    missing = peer_missing(case.method)
    if missing:
        return missing
    budget = MEMORY_FRACTION * available_mb()
    if estimate > budget:
        return (f"not run: its peak memory is estimated at {estimate / 1024:.1f} GB "
                "(MEMORY_MODEL, measured on this project's machine), above the "
                f"{budget / 1024:.1f} GB available to it "
                f"({MEMORY_FRACTION:.0%} of the memory free when it was due)")
    seconds = extrapolated_seconds(rows, case)
    if seconds > CASE_SECONDS:
        return (f"not run: its {case.repeats} run(s) are expected to take {seconds:.0f} s "
                f"(extrapolated from its smaller sizes), above the {CASE_SECONDS:.0f} s a case "
                "may take")
    return None


def with_planned_repeats(rows, case):
    """``case`` with as many of its repeats as are expected to fit in :data:`CASE_SECONDS`
    together, at least one (at 10^7 nodes one run is the measurement; a case whose single
    run is expected to take longer is then not run).

    >>> rows = [dict(method="ssph", variant="rsgf", solver_setting="auto", domain="disc",
    ...              nodes=n, end_to_end_seconds=t) for n, t in ((1e6, 30.0), (4e6, 130.0))]
    >>> with_planned_repeats(rows, Case("ssph-rsgf", 1e7, 3, "disc")).repeats
    2
    >>> with_planned_repeats(rows, Case("ssph-rsgf", 1e6, 3, "disc")).repeats
    3
    """
    one = extrapolated_seconds(rows, replace(case, repeats=1))
    if one <= 0:
        return case
    return replace(case, repeats=max(1, min(case.repeats, int(CASE_SECONDS // one))))


def extrapolated_seconds(rows, case):
    """The expected wall time of a case's repeats: its method's end to end at its largest
    finished size in ``rows``, grown like N^e (e the slope between its two largest finished
    sizes, at least 1); 0 without a finished size.

    >>> rows = [dict(method="fem", variant="P1", solver_setting="amg", domain="rectangle",
    ...              nodes=n, end_to_end_seconds=t) for n, t in ((1e5, 1.0), (1e6, 20.0))]
    >>> round(extrapolated_seconds(rows, Case("fem-tensor-P1-amg", 4e6, 3)))
    364
    """
    keys = case.columns()
    done = sorted((r["nodes"], r["end_to_end_seconds"]) for r in rows
                  if all(r.get(k) == keys[k] for k in ("method", "variant", "solver_setting",
                                                        "domain"))
                  and not isinstance(r.get("failure"), str)
                  and np.isfinite(r.get("end_to_end_seconds", np.nan)))
    if not done:
        return 0.0
    (n1, t1), (n2, t2) = done[-2] if len(done) > 1 else done[-1], done[-1]
    exponent = max(1.0, math.log(t2 / t1) / math.log(n2 / n1)) if n2 > n1 else 1.0
    return case.repeats * t2 * (case.nodes / n2) ** exponent


GROUP = ["method", "variant", "solver_setting", "domain"]
"""The columns that name a method of this study, and its domain, in its rows."""
WINDOWS = ((1e4, 1e6), (1e5, 1e7))
"""The size ranges over which growth exponents are fitted."""


def growth_exponents(frame, windows=WINDOWS):
    """Least-squares slopes of log time against log N per method and window, from at least
    two finished sizes in the window (the window's nodes say which ran)."""
    rows = []
    for key, g in frame.groupby(GROUP, sort=False):
        for low, high in windows:
            w = g[(g.nodes >= 0.9 * low) & (g.nodes <= 1.1 * high)]
            if w.nodes.nunique() >= 2:
                rows.append(dict(zip(GROUP, key), window=f"{low:.0e}–{high:.0e}",
                                 setup=fitted_rate(w.nodes, w.setup_seconds),
                                 total=fitted_rate(w.nodes, w.end_to_end_seconds),
                                 nodes=f"{int(w.nodes.min()):,}–{int(w.nodes.max()):,}"))
    return pd.DataFrame(rows)


def name(method, variant, solver, domain="rectangle"):
    """A method's label in the report: SSPH RSGF (amg), FEM P1 (direct), NGSolve P1 (...);
    on the disc, followed by "on disc nodes"."""
    label = {"ssph": f"SSPH {variant.upper()}", "fem": f"FEM {variant}",
             "ngsolve": f"NGSolve {variant}"}[method]
    return f"{label} ({solver})" + (" on disc nodes" if domain == "disc" else "")


def _name(row):
    return name(row.method, row.variant, row.solver_setting, row.domain)


def plot(frame, out):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_n, ax_e) = plt.subplots(1, 2, figsize=(12, 4.8))
    for key, g in frame.groupby(GROUP, sort=False):
        g = g.sort_values("nodes")
        method = key[0]
        style = dict(marker="o" if method == "ssph" else "s",
                     linestyle="-" if method == "ssph" else "--", label=name(*key))
        ax_n.loglog(g.nodes, g.end_to_end_seconds, **style)
        ax_e.loglog(g.end_to_end_seconds, g.l2_nodal_percent, **style)
    n = np.array([frame.nodes.min(), frame.nodes.max()])
    ax_n.loglog(n, frame.end_to_end_seconds.min() * n / n[0], color="0.6", lw=0.8, linestyle=":",
                label="slope 1 (linear in N)")
    ax_n.set_xlabel("nodes N")
    ax_n.set_ylabel("wall time, nodes to temperatures (s, median)")
    ax_n.set_title("time against size")
    ax_e.set_xlabel("wall time, nodes to temperatures (s, median)")
    ax_e.set_ylabel("Eq. (15) nodal L2 error (%)")
    ax_e.set_title("work-precision (T = e^(xy), rectangle and disc)")
    save_figure(out / "figures" / "performance.png", fig, (ax_n, ax_e), legend_size=7)


RATIO_TARGET = 0.25
"""SSPH end to end at 10^6 nodes over FEM P1's best end to end: the target of issue 12."""


def ratios(frame):
    """SSPH against FEM P1 (and NGSolve P1) at every size of 10^6 nodes or more where FEM P1
    finished, or at its largest size if it finished none so large."""
    rect = frame[frame.domain == "rectangle"]
    fem_sizes = rect.nodes[(rect.method == "fem") & (rect.variant == "P1")]
    if fem_sizes.empty:
        return []
    sizes = sorted(n for n in fem_sizes.unique() if n >= 0.9e6) or [fem_sizes.max()]
    lines = ["## SSPH against FEM P1", "",
             "At each size: FEM P1 (scikit-fem) mesh + basis + assembly, its best end to end "
             "(of its solvers), NGSolve P1 where it ran, and each SSPH method's operators "
             "(nodes + search + weights + matrices) and end to end, as ratios to FEM's. "
             f"Targets: end to end at most {RATIO_TARGET} of best FEM P1 at 10^6 nodes, "
             "operators at most 0.5 of FEM setup. System CPU: the seconds each run's "
             "process spent in the kernel over its end to end (SSPH's, then best FEM P1's). "
             "The cases here run minutes apart; "
             "studies.head_to_head measures the same ratio in alternating rounds "
             "(head_to_head.md).", ""]
    rows = []
    for n in sizes:
        top = rect[rect.nodes == n]
        fem = top[(top.method == "fem") & (top.variant == "P1")]
        fem_setup = fem.setup_seconds.min()
        best = fem.loc[fem.end_to_end_seconds.idxmin()]
        peer = top[top.method == "ngsolve"]
        peer_text = (f"{peer.end_to_end_seconds.iloc[0]:.2f}" if len(peer) else "—")
        for r in top[top.method == "ssph"].itertuples():
            operators = r.step_nodes + r.step_search + r.step_weights + r.step_matrices
            rows.append([f"{int(n):,}", _name(r), f"{operators:.2f}",
                         f"{operators / fem_setup:.2f}", f"{r.end_to_end_seconds:.2f}",
                         f"{best.end_to_end_seconds:.2f} ({best.solver_setting})",
                         f"{r.end_to_end_seconds / best.end_to_end_seconds:.2f}", peer_text,
                         (f"{r.end_to_end_seconds / peer.end_to_end_seconds.iloc[0]:.2f}"
                          if len(peer) else "—"),
                         f"{_seconds(r.system_cpu_seconds)} / "
                         f"{_seconds(best.system_cpu_seconds)}", f"{r.peak_rss_mb:.0f}"])
    lines += markdown_table(["nodes", "SSPH", "operators (s)", "ratio to FEM setup",
                             "end to end (s)", "best FEM P1 end to end (s)",
                             "ratio to best FEM P1", "NGSolve P1 end to end (s)",
                             "ratio to NGSolve", "system CPU, SSPH / FEM (s)",
                             "peak RSS (MB)"], rows) + [""]
    return lines


PEAK_TARGET_MB = 10 * 1024
"""Peak RSS of SSPH at 10^7 nodes: at most 10 GB (issue 12)."""
EXPONENT_TARGET = 1.1
"""Fitted end-to-end growth exponent of SSPH from 10^5 to 10^7 nodes: at most 1.1 (issue 12)."""


def goals(frame):
    """The issue-12 goals, each said met or not met from this run's rows (finished or not):
    SSPH at about 10^7 nodes within :data:`PEAK_TARGET_MB`, its growth exponent over
    10^5-10^7 (fitted from finished cases at both ends and between) at most
    :data:`EXPONENT_TARGET`, and at 10^6 nodes end to end within :data:`RATIO_TARGET` of FEM
    P1's best. A 10^7 case that failed or was not run misses its goals, saying why; a goal
    this run has no rows for is said not checked."""
    def verdict(ok):
        return "met" if ok else "**not met**"

    rows = []
    done = finished(frame)
    exponents = {tuple(getattr(r, c) for c in GROUP): r
                 for r in growth_exponents(done, windows=(WINDOWS[-1],)).itertuples()}
    # the goals are SSPH's with its scalable solver: SuperLU's fill is not linear in N
    scalable = frame[(frame.method == "ssph") & (frame.solver_setting != "direct")]
    for key, g in scalable.groupby(GROUP, sort=False):
        largest = g[g.nodes >= 0.9e7]
        top = largest[largest.failure.isna()]
        low = g[(g.nodes >= 0.9e5) & (g.nodes <= 1.1e5) & g.failure.isna()]
        if top.empty:
            why = ("not checked (no case of 10^7 nodes in this run)" if largest.empty else
                   f"**not met**: {largest.failure.iloc[0]}")
            rows += [[name(*key), "peak RSS at 10^7 nodes", why],
                     [name(*key), "growth exponent 10^5–10^7", why]]
            continue
        peak = top.peak_rss_mb.max()
        rows.append([name(*key), "peak RSS at 10^7 nodes",
                     f"{verdict(peak <= PEAK_TARGET_MB)}: {peak / 1024:.2f} GB "
                     f"(target ≤ {PEAK_TARGET_MB / 1024:.0f} GB)"])
        fit = exponents.get(key)
        if fit is None or low.empty:
            rows.append([name(*key), "growth exponent 10^5–10^7", "not checked (no finished "
                         "case of 10^5 nodes in this run)"])
        else:
            rows.append([name(*key), "growth exponent 10^5–10^7",
                         f"{verdict(fit.total <= EXPONENT_TARGET)}: {fit.total:.2f} over "
                         f"{fit.nodes} nodes (target ≤ {EXPONENT_TARGET})"])
    frame = done
    rect = frame[(frame.domain == "rectangle") & (frame.nodes >= 0.9e6) & (frame.nodes <= 1.1e6)]
    fem = rect[(rect.method == "fem") & (rect.variant == "P1")]
    for r in rect[(rect.method == "ssph") & (rect.solver_setting != "direct")].itertuples():
        if fem.empty:
            rows.append([_name(r), "10^6 nodes against FEM P1", "not checked (no FEM P1 row)"])
            continue
        ratio = r.end_to_end_seconds / fem.end_to_end_seconds.min()
        rows.append([_name(r), "10^6 nodes against FEM P1",
                     f"{verdict(ratio <= RATIO_TARGET)}: {ratio:.2f} of FEM P1's best end to "
                     f"end (target ≤ {RATIO_TARGET})"])
    if not rows:
        return []
    return (["## Goals of issue 12", ""]
            + markdown_table(["method", "goal", "this run"], rows) + [""])


def solver_agreement(frame):
    """Does AMG's tolerance limit the error? Its Eq. (15) error against the direct solver's,
    for every method run with both, at every size."""
    rows = []
    for (method, variant), g in frame[frame.domain == "rectangle"].groupby(
            ["method", "variant"], sort=False):
        direct = g[g.solver_setting == "direct"].set_index("nodes").l2_nodal_percent
        amg = g[g.solver_setting == "amg"].set_index("nodes").l2_nodal_percent
        both = direct.index.intersection(amg.index)
        if len(both):
            change = (amg[both] - direct[both]).abs() / direct[both]
            rows.append([name(method, variant, "amg"), f"{int(both.min()):,}–{int(both.max()):,}",
                         f"{change.max():.1e}", f"{int(change.idxmax()):,}"])
    if not rows:
        return []
    return (["## Does the AMG tolerance limit the error?", "",
             "Largest relative difference between the Eq. (15) error with AMG and with the "
             "direct solver on the same nodes, over the sizes where both ran (methods run "
             "only with solver auto have no such pair; the solver comparison below measures "
             "the algebraic error on the disc's nodes too).", ""]
            + markdown_table(["method", "nodes", "largest relative difference", "at nodes"],
                             rows) + [""])


STALL_FRACTION = 0.5
"""A size at which a method's error falls, from the size before, at less than this fraction
of its typical rate is one where the error has stopped falling. In the report generated at
f54296f the healthy methods' rates between consecutive sizes stayed within 0.98-1.08 of their
typical rate (:func:`error_stalls`), and FEM P2's fell to -0.69 and 0.08 of its typical rate
at its floor (0.87 at the size before, where the floor begins: the criterion catches a
floor, not its onset)."""
MIN_FALLING_RATE = 0.1
"""A median rate below this is an error that does not fall (no stall can be told from it)."""


def error_stalls(frame):
    """Does the error keep falling? Each method's typical rate and the sizes where it falls
    at less than :data:`STALL_FRACTION` of it.

    The typical rate is the median, over the first half of a method's steps between
    consecutive sizes, of the rate of its Eq. (15) error (round-off and the solver's limits
    grow with N, so the smaller sizes set it). A method needs 4 distinct sizes.

    Parameters
    ----------
    frame : DataFrame
        Rows of performance.csv. Failed rows, and errors that are not finite and positive,
        are left out; a size given twice within one method raises ValueError.

    Returns
    -------
    list of (key, rate, stalled)
        ``key`` the method's :data:`GROUP` values; ``rate`` its typical rate; ``stalled``
        the rows of the sizes where the error fell at less than :data:`STALL_FRACTION` of it,
        or None where ``rate`` is below :data:`MIN_FALLING_RATE` (an error that does not
        fall has no stall to tell).

    Examples
    --------
    >>> rows = pd.DataFrame(dict(method="fem", variant="P2", solver_setting="auto",
    ...                          domain="rectangle", nodes=[1e3, 1e4, 1e5, 1e6],
    ...                          l2_nodal_percent=[1e-3, 1e-5, 1e-7, 2e-7]))
    >>> [(key[1], round(rate, 6), list(stalled.nodes))
    ...  for key, rate, stalled in error_stalls(rows)]
    [('P2', 2.0, [1000000.0])]
    """
    if "failure" in frame:
        frame = finished(frame)
    errors = frame.l2_nodal_percent
    frame = frame[np.isfinite(errors) & (errors > 0)]
    found = []
    for key, g in frame.groupby(GROUP, sort=False):
        if g.nodes.duplicated().any():
            twice = int(g.nodes[g.nodes.duplicated()].iloc[0])
            raise ValueError(f"{name(*key)} has the size {twice:,} twice: a repeated case "
                             "has no rate; give each size once")
        if len(g) < 4:
            continue
        g = g.sort_values("nodes")
        # e ~ N^-rate between each pair of consecutive sizes: the project's one rate fit
        # (convergence.rate_table's pairwise rates), against N, negated
        rates = np.array([-fitted_rate(g.nodes.iloc[i:i + 2], g.l2_nodal_percent.iloc[i:i + 2])
                          for i in range(len(g) - 1)])
        rate = float(np.median(rates[:math.ceil(len(rates) / 2)]))
        stalled = (g.iloc[1:][rates < STALL_FRACTION * rate] if rate >= MIN_FALLING_RATE
                   else None)
        found.append((key, rate, stalled))
    return found


def stall_lines(frame):
    """The report's section on :func:`error_stalls` ([] where no method has 4 sizes)."""
    stalls = error_stalls(frame)
    if not stalls:
        return []
    rows = []
    for key, rate, stalled in stalls:
        if stalled is None:
            rows.append([name(*key), f"{rate:.2f}", "its error does not fall"])
        else:
            rows.append([name(*key), f"{rate:.2f} ({2 * rate:.2f} in h)",
                         ", ".join(f"{int(r.nodes):,} ({r.l2_nodal_percent:.2g} %)"
                                   for r in stalled.itertuples()) or "none"])
    p2 = any(key == ("fem", "P2", "auto", "rectangle") and stalled is not None and len(stalled)
             for key, _, stalled in stalls)
    return (["## Does the error keep falling?", "",
             "Each method's typical rate: the median, over the first half of its steps between "
             "consecutive sizes, of the rate of its Eq. (15) error (its slope against 1/N; "
             "twice that against the spacing h). Then the sizes at which the error fell, from "
             f"the size before, at less than {STALL_FRACTION:g} of that rate. Such an error "
             "may measure round-off or the linear solve rather than the discretisation (or a "
             "change of the method's order): at those sizes it is not to be read as the "
             "method's accuracy."
             + (" FEM P2 on the rectangle: fem_reference.solver.default_rtol records that at "
                "300,700 vertices four solutions of its assembled system (CG to 1e-12 and "
                "1e-13, SuperLU, and a refinement with residuals in extended precision) lie "
                "further apart than the error its h^4 rate predicts there, so its error is "
                "at the round-off floor from that size, which no CG tolerance removes."
                if p2 else ""), ""]
            + markdown_table(["method", "typical rate", "sizes where it fell at less than "
                              f"{STALL_FRACTION:g} of that rate (error)"], rows) + [""])


def step_table(frame):
    """Each method's steps at the largest size it finished: where the time goes."""
    rows = []
    for key, g in frame.groupby(GROUP, sort=False):
        r = next(g.sort_values("nodes").tail(1).itertuples())
        if r.method == "ssph":
            steps = [r.step_nodes, r.step_search, r.step_weights, r.step_matrices,
                     r.step_assembly]
        else:
            steps = [r.step_mesh, np.nan, r.step_basis, np.nan, r.step_assembly]
        rows.append([name(*key), f"{int(r.nodes):,}", *(_seconds(v) for v in steps),
                     _seconds(r.solve_seconds),
                     f"{r.solver} ({int(r.iterations)}, {r.residual:.1e})",
                     _seconds(r.measure_seconds), _seconds(r.end_to_end_seconds),
                     f"{r.peak_rss_mb:,.0f}", f"{r.estimated_peak_mb:,.0f}"])
    return (["## Steps at the largest size of each method", "",
             "Seconds (medians). SSPH: nodes (the NodeSet: on the disc, generating the "
             "scattered nodes too), neighbour search, weights, sparse matrices, assembly "
             "(checks and the condensed system), solve; FEM and NGSolve: mesh, basis (in the "
             "weights column), assembly, solve. Error norms: the exact solution and "
             "Eq. (15) at the nodes.", ""]
            + markdown_table(["method", "nodes", "nodes / mesh", "search", "weights / basis",
                              "matrices", "assembly", "solve",
                              "solver (iterations, relative residual)",
                              "error norms", "end to end", "peak RSS (MB)",
                              "estimated peak (MB)"], rows) + [""])


def _seconds(value):
    return "—" if not np.isfinite(value) else f"{value:.3g}"


SOLVER_COLUMNS = ("domain", "nodes", "solver", "setup_seconds", "solve_seconds",
                  "total_seconds", "iterations", "residual", "algebraic_over_discretisation",
                  "note")
"""The columns of performance_solvers.csv: one SSPH system, one row per linear solver."""


def solver_comparison(domain, nodes, repeats):
    """Solve one SSPH system (RSGF, d = 2) of about ``nodes`` nodes on ``domain`` with each
    linear solver, in this process; rows of :data:`SOLVER_COLUMNS`.

    Solvers: the library's AMG (:func:`sspheat.equations.solvers.solve_linear`, hierarchy by
    :func:`~sspheat.equations.multigrid.amg_hierarchy`, stopping at the discretisation
    target); the previous AMG (pyamg's Ruge-Stueben or nonsymmetric smoothed-aggregation
    defaults, BiCGStab to a fixed 1e-10); SuperLU; PARDISO where pypardiso is installed;
    and, on the same nodes, the RGF system by the library's AMG and with the RSGF system's
    hierarchy reused (kernels swept on one node set; its setup, done once, is not timed). The algebraic error is measured against SuperLU's solution and
    divided by SuperLU's discretisation error, both in the Euclidean norm at the unknowns.
    """
    import pyamg
    import scipy.sparse.linalg as spla

    from sspheat.equations import multigrid, solvers

    problem = sspheat.problems.get_problem(PROBLEM if domain == "rectangle" else CURVED_PROBLEM)
    case = Case("ssph-rsgf", nodes, 1, domain)
    points = make_nodes(problem, case)
    systems = {kernel: sspheat.solve_poisson(points, problem.source, problem.dirichlet,
                                             kernel=kernel, solver="amg")
               for kernel in ("rsgf", "rgf")}
    sol = systems["rsgf"]
    A, rhs = sol.matrix, sol.rhs
    reference = solvers.solve_linear(A, rhs, "direct")[0]

    def library():
        x, info = solvers.solve_linear(A, rhs, "amg")
        return x, info.iterations, ""

    def previous():
        if multigrid._m_matrix_signs(A):
            ml = pyamg.ruge_stuben_solver(A, max_coarse=500, interpolation="direct",
                                          presmoother=("gauss_seidel", {"sweep": "forward"}),
                                          postsmoother=("gauss_seidel", {"sweep": "backward"}))
        else:
            ml = pyamg.smoothed_aggregation_solver(A, symmetry="nonsymmetric", max_coarse=500)
        residuals = []
        x = ml.solve(rhs, tol=1e-10, maxiter=200, accel="bicgstab", residuals=residuals)
        return x, len(residuals) - 1, ""

    def superlu():
        return solvers.solve_linear(A, rhs, "direct")[0], 0, ""

    def pardiso():
        import pypardiso

        return pypardiso.spsolve(A.tocsr(), rhs), 0, ""

    other = systems["rgf"]

    def fresh():
        x, info = solvers.solve_linear(other.matrix, other.rhs, "amg")
        return x, info.iterations, "RGF system"

    rsgf_hierarchy = multigrid.amg_hierarchy(A)[0]   # built once, as a sweep would

    def reused():
        # the RGF system on the same nodes, preconditioned by the RSGF system's hierarchy
        count = []
        x, _ = spla.bicgstab(other.matrix, other.rhs, rtol=1e-10, maxiter=200,
                             M=rsgf_hierarchy.aspreconditioner(),
                             callback=lambda xk: count.append(1))
        return x, len(count), "RGF system, RSGF hierarchy (setup not timed), to 1e-10"

    candidates = {"library AMG (discretisation target)": library,
                  "previous AMG (pyamg defaults, rtol 1e-10)": previous, "SuperLU": superlu,
                  "PARDISO (pypardiso)": pardiso, "library AMG, RGF": fresh,
                  "RSGF hierarchy reused for RGF": reused}
    rows = []
    for label, solve in candidates.items():
        row = dict(domain=domain, nodes=len(points), solver=label)
        if label.startswith("PARDISO") and importlib.util.find_spec("pypardiso") is None:
            rows.append(dict(row, note="not run: pypardiso is not installed"))
            continue
        runs = []
        try:
            for _ in range(repeats):
                start = time.perf_counter()
                x, iterations, note = solve()
                runs.append(time.perf_counter() - start)
        except Exception as exc:   # one solver's failure is its row, not the comparison's end
            rows.append(dict(row, note=f"failed: {type(exc).__name__}: {exc}"))
            continue
        target = other if "RGF" in label else sol
        residual = np.linalg.norm(target.matrix @ x - target.rhs) / np.linalg.norm(target.rhs)
        direct = (solvers.solve_linear(target.matrix, target.rhs, "direct")[0]
                  if target is not sol else reference)
        truth = problem.exact(*points.points[target.unknowns].T)
        rows.append(dict(row, total_seconds=float(np.median(runs)), iterations=iterations,
                         residual=residual, note=note,
                         algebraic_over_discretisation=float(np.linalg.norm(x - direct)
                                                             / np.linalg.norm(direct - truth))))
    return rows


def _solver_case(args):
    return solver_comparison(*args)


def run_solver_comparison(nodes, repeats):
    """:func:`solver_comparison` on the rectangle and on the disc, each in a fresh process."""
    context = multiprocessing.get_context("spawn")
    rows = []
    for domain in DOMAINS:
        with ProcessPoolExecutor(max_workers=1, mp_context=context) as pool:
            try:
                rows += pool.submit(_solver_case, (domain, nodes, repeats)).result()
            except BrokenProcessPool:
                rows.append(dict(domain=domain, nodes=nodes, note="its process died (most "
                                 "likely killed for running out of memory)"))
            except Exception as exc:   # the system could not be built: the study goes on
                rows.append(dict(domain=domain, nodes=nodes,
                                 note=f"failed: {type(exc).__name__}: {exc}"))
    return pd.DataFrame(rows).reindex(columns=SOLVER_COLUMNS)


def solver_lines(solvers_frame):
    if solvers_frame is None or solvers_frame.empty:
        return []
    rows = [[r.domain, f"{int(r.nodes):,}", r.solver, _seconds(r.total_seconds),
             "—" if pd.isna(r.iterations) else f"{int(r.iterations)}", fmt(r.residual, 1),
             fmt(r.algebraic_over_discretisation, 1), "" if pd.isna(r.note) else r.note]
            for r in solvers_frame.itertuples()]
    return (["## Linear solvers on one SSPH system", "",
             "The SSPH RSGF system of exp_xy (d = 2) on the rectangle's grid and on the disc's "
             "scattered nodes, solved by each solver in one process (wall time, median over "
             "the repeats, setup included). Algebraic error: the distance to SuperLU's "
             "solution over SuperLU's distance to the exact solution at the unknowns (below "
             "1e-3: the solve does not limit the error).", ""]
            + markdown_table(["domain", "nodes", "solver", "seconds", "iterations",
                              "relative residual", "algebraic / discretisation error",
                              "note"], rows) + [""])


def report(frame, out, solvers_frame=None):
    """Write performance.md from the study's rows, finished and not."""
    everything, failures = frame, frame[frame.failure.notna()]
    frame = finished(frame)
    ssph = frame[frame.method == "ssph"]
    search = ", ".join(f"{kind} ({count} of {len(ssph)} SSPH cases)"
                       for kind, count in ssph.search_structure.value_counts().items())
    top = frame[frame.nodes == frame.nodes.max()]
    first = "; ".join(f"{_name(r)} {r.first_run_seconds:.2f} s (median "
                      f"{r.end_to_end_seconds:.2f} s)" for r in top.itertuples())
    lines = run_header("Performance: SSPH against scikit-fem and NGSolve on the same nodes",
                       "performance")
    lines += [
        f"Problem {PROBLEM} (T = e^(xy)) on nx × (2nx − 1) grids of [0, 1] × [0, 2], and "
        f"({CURVED_PROBLEM}) on scattered nodes of the unit disc (sspheat.scattered_nodes, "
        "seed 0). Each case "
        "runs in a fresh process; times are medians over the repeats; peak RSS is the "
        "process's maximum resident memory (it includes about "
        f"{BASELINE_MB:.0f} MB of Python and imported libraries). "
        "Setup and solve are those of every study's result contract (studies._measure): SSPH "
        "setup is search + weights + matrices + assembly, FEM setup mesh + basis + assembly. "
        "SSPH end to end starts from the coordinates (building the NodeSet, its neighbour "
        "search structure and spacing included: the nodes step; on the disc, generating the "
        "nodes too); FEM from its mesh (its "
        "case builds the same NodeSet outside its timings, as every method is given its "
        "nodes). The "
        "error is measured at the nodes by the common measuring step. "
        f"Neighbour search structure used: {search}. AMG: SSPH Ruge–Stüben (grids) or smoothed "
        "aggregation (scattered nodes), built by sspheat.equations.multigrid from pyamg's kernels, "
        "its V-cycle in single precision, + BiCGStab to "
        "relative residual 1e-10 and on to the discretisation target "
        "(sspheat.equations.solvers.discretisation_target); FEM "
        "smoothed aggregation + CG to 1e-10 (P1) or 1e-12 (P2). NGSolve (an optional peer, "
        f"`pip install sspheat[peers]`): P1 on the same triangles, CG with its "
        f"'{NGSOLVE_PRECONDITIONER}' preconditioner to {NGSOLVE_RTOL:g}, its true residual "
        "checked as every method's is (a single level: see "
        "studies.performance.NGSOLVE_PRECONDITIONER).",
        "",
        f"Threads: on this {os.cpu_count()}-core machine the SSPH neighbour search and weights "
        "(numba `prange`) and NGSolve use every core; scikit-fem's assembly, SuperLU and "
        "pyamg run on one, and so does the SSPH solve (pyamg's kernels). Before a case runs, "
        "its peak "
        f"memory is estimated and compared with {MEMORY_FRACTION:.0%} of the memory then "
        f"available, and its time extrapolated and compared with {CASE_SECONDS:.0f} s: cases "
        "beyond either are listed below as not run, with the estimate. Each run's CPU "
        "seconds (every thread) over its end to end are recorded, in user code and in the "
        "kernel (system CPU: on this machine mostly the first writes to memory fresh from "
        "the operating system, whose cost moved from run to run; docs/scale.md measures "
        "it). First runs at the "
        f"largest size: {first}.",
        "",
    ]
    lines += goals(everything)
    lines += ratios(frame)
    lines += solver_agreement(frame)
    lines += stall_lines(frame)
    lines += solver_lines(solvers_frame)
    lines += step_table(frame)
    exps = growth_exponents(frame)
    if len(exps):
        lines += ["## Growth of time with N", "",
                  "Least-squares slope of log time against log N over each window's sizes "
                  "(1 is linear).", ""]
        lines += markdown_table(["method", "window", "nodes", "setup exponent",
                                 "end-to-end exponent"],
                                [[name(r.method, r.variant, r.solver_setting, r.domain),
                                  r.window, r.nodes, f"{r.setup:.2f}", f"{r.total:.2f}"]
                                 for r in exps.itertuples()]) + [""]
    if len(failures):
        lines += ["## Cases that did not finish or were not run", ""]
        lines += markdown_table(["method", "nodes", "what happened"],
                                [[_name(r), f"{int(r.nodes):,}", r.failure]
                                 for r in failures.itertuples()]) + [""]
    lines += ["## All runs", "", "![performance](figures/performance.png)", ""]
    rows = []
    for r in frame.sort_values([*GROUP, "nodes"]).itertuples():
        if r.method == "ssph":
            steps = (f"nodes {r.step_nodes:.3g}, search {r.step_search:.3g}, weights "
                     f"{r.step_weights:.3g}, matrices {r.step_matrices:.3g}, assembly "
                     f"{r.step_assembly:.3g}")
        else:
            steps = (f"mesh {r.step_mesh:.3g}, basis {r.step_basis:.3g}, assembly "
                     f"{r.step_assembly:.3g}")
        rows.append([_name(r), f"{int(r.nodes):,}",
                     f"{int(r.dofs):,}", steps, f"{r.solve_seconds:.3g}",
                     f"{r.end_to_end_seconds:.3g}", _seconds(r.system_cpu_seconds),
                     f"{r.solver} ({int(r.iterations)})", f"{r.peak_rss_mb:.0f}",
                     fmt(r.l2_nodal_percent)])
    lines += markdown_table(["method", "nodes", "DOFs", "setup steps (s)", "solve (s)",
                             "end to end (s)", "system CPU (s)", "solver (iterations)",
                             "peak RSS (MB)", "Eq. (15) error (%)"], rows) + [""]
    write_text(out / "performance.md", "\n".join(lines))


def main(argv=None):
    parser = study_parser("performance", __doc__.split("\n")[0])
    parser.add_argument("--max-nodes", type=float, default=1.05e6,
                        help="largest size, in nodes (default 1e6; at most 1e7)")
    parser.add_argument("--min-nodes", type=float, default=1e3, help="smallest size (default 1e3)")
    parser.add_argument("--repeats", type=int, default=3, help="runs per case (default 3)")
    parser.add_argument("--solver-nodes", type=float, default=SOLVER_NODES,
                        help=f"size of the solver comparison (default {SOLVER_NODES:g}, at "
                             "most the largest size; 0 skips it)")
    args = parser.parse_args(argv)
    for option, value in (("--min-nodes", args.min_nodes), ("--max-nodes", args.max_nodes)):
        if not (math.isfinite(value) and value >= MIN_NODES):   # NaN fails too
            parser.error(f"{option} must be a finite number of nodes, at least {MIN_NODES:g}; got "
                         f"{value:g}")
    if args.min_nodes > args.max_nodes:
        parser.error(f"--min-nodes {args.min_nodes:g} is more than --max-nodes "
                     f"{args.max_nodes:g}; give a smallest size at most the largest")
    if not 1 <= args.repeats <= MAX_REPEATS:
        parser.error(f"--repeats must be from 1 to {MAX_REPEATS}, got {args.repeats}")
    if args.max_nodes > TARGET_NODES[-1] * 1.05:
        parser.error(f"--max-nodes must be at most {TARGET_NODES[-1]:g}, the largest size the "
                     f"study runs, got {args.max_nodes:g}")
    if not (args.solver_nodes == 0 or MIN_NODES <= args.solver_nodes <= 1.05e6):
        parser.error(f"--solver-nodes must be 0 (no comparison) or from {MIN_NODES:g} to 1e6 "
                     f"(SuperLU solves it), got {args.solver_nodes:g}")
    sizes = [n for n in TARGET_NODES if args.min_nodes <= n <= args.max_nodes]
    if not sizes:
        parser.error(f"no size of {', '.join(f'{n:g}' for n in TARGET_NODES)} lies in "
                     "[--min-nodes, --max-nodes]")
    out = prepare_out(parser, args.out)
    with staged_output(parser, out) as stage:
        frame = run_study(sizes, METHODS, args.repeats, curved_methods=CURVED_METHODS)
        write_csv(stage / "performance.csv", frame)   # data first: plots cannot lose them
        # never at a size above the study's own largest
        solver_nodes = min(args.solver_nodes, max(sizes))
        solvers_frame = (run_solver_comparison(solver_nodes, args.repeats)
                         if args.solver_nodes else None)
        if solvers_frame is not None:
            write_csv(stage / "performance_solvers.csv", solvers_frame)
        report(frame, stage, solvers_frame)
        plot(finished(frame), stage)
    print(f"wrote {out / 'performance.md'} and {out / 'performance.csv'}")


if __name__ == "__main__":
    sys.exit(main())
