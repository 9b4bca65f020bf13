"""Speed and memory of SSPH against scikit-fem on the same nodes, from 10^3 to 10^6 nodes.

    python -m studies.performance                  # up to about 10^6 nodes
    python -m studies.performance --max-nodes 4e6  # further, where memory allows

Every case runs in a fresh process (so its peak RSS is its own), ``--repeats``
times, and the median of each step is reported with the error reached. A case
whose process dies (such as FEM P2 running out of memory far above 10^6 nodes)
is listed in the report as not finished, and its method is not tried at larger
sizes. Writes ``performance.csv``, ``performance.md`` and ``figures/performance_*.png``.
"""

import math
import multiprocessing
import os
import resource
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass

import numpy as np
import pandas as pd

import sspheat

from . import _measure
from ._common import (attempt, finished, fitted_rate, fmt, markdown_table, prepare_out, run_header,
                      save_figure, staged_output, study_parser, write_csv, write_text)

PROBLEM = "exp_xy"
"""Smooth and not separable, so nodal errors are a fair yardstick for both methods: the
continuous errors (quadrature at every size) are left to the convergence study."""
TARGET_NODES = (1e3, 3e3, 1e4, 3e4, 1e5, 3e5, 1e6, 2e6, 4e6)
MIN_NODES = 1e2
"""The smallest size --min-nodes and --max-nodes take."""
MAX_REPEATS = 20
"""Most runs per case: medians of more gain nothing, and the study's time grows with them."""
METHODS = ("ssph-rsgf-direct", "ssph-rsgf-amg", "ssph-rgf", "fem-tensor-P1-direct",
           "fem-tensor-P1-amg", "fem-tensor-P2")
"""The methods of :data:`studies._measure.METHODS` this study times: SSPH and FEM on the
tensor mesh of the same nodes, with the direct and the AMG solver or ``auto``."""
COLUMNS = (["method", "variant", "solver_setting", "nx", "ny", "nodes", "repeats"]
           + list(_measure.ROW_COLUMNS) + ["step_nodes", *_measure.STEP_COLUMNS,
                                           "end_to_end_seconds", "first_run_seconds",
                                           "search_structure", "peak_rss_mb", "failure"])
"""The columns of performance.csv: the case (``method`` and ``variant`` as in convergence.csv,
the solver it asks for), the measuring step's columns (``solver`` is the solver used), the
steps, end to end (SSPH: from the coordinates, building the NodeSet included), memory."""


@dataclass(frozen=True)
class Case:
    method: str
    """Its name in :data:`studies._measure.METHODS`."""
    nx: int
    ny: int
    repeats: int

    @property
    def nodes(self):
        return self.nx * self.ny

    def columns(self):
        """The CSV columns that say which case a row is."""
        entry = _measure.METHODS[self.method]
        return dict(method=entry.kind, variant=entry.variant, solver_setting=entry.solver,
                    nx=self.nx, ny=self.ny, nodes=self.nodes, repeats=self.repeats)


def grid_for(nodes):
    """An nx by (2 nx - 1) grid of [0, 1] x [0, 2] with about ``nodes`` nodes."""
    nx = max(3, int(round((1 + np.sqrt(1 + 8 * nodes)) / 4)))
    return nx, 2 * nx - 1


def _once(problem, case):
    """One run from the coordinates: the NodeSet (timed for SSPH, which needs its neighbour
    search; FEM builds its mesh from nx and ny), the solve, the errors at the nodes."""
    start = time.perf_counter()
    nodes = sspheat.uniform_grid(case.nx, case.ny, problem.a, problem.b)
    built = time.perf_counter() - start
    result = _measure.solve(case.method, problem, nodes)
    row = dict(_measure.measure(problem, nodes, result, None), **result.steps)
    if _measure.METHODS[case.method].kind == "ssph":
        row.update(step_nodes=built, end_to_end_seconds=built + row["total_seconds"],
                   search_structure=type(nodes.search).__name__)
    else:
        row["end_to_end_seconds"] = row["total_seconds"]
    return row


def run_case(case):
    """All repeats of one case in this (fresh) process; medians and the peak RSS."""
    problem = sspheat.problems.get_problem(PROBLEM)
    runs = [_once(problem, case) for _ in range(case.repeats)]
    row = case.columns()
    for key in runs[0]:
        values = [r[key] for r in runs]
        row[key] = values[0] if isinstance(values[0], str) else float(np.median(values))
    row["first_run_seconds"] = runs[0]["end_to_end_seconds"]
    row["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return row


def run_study(sizes, methods, repeats, progress=True, worker=run_case):
    """Every method (names in :data:`studies._measure.METHODS`) at every size, each case in a
    fresh process.

    A case that raises is recorded with its ``failure``, and so is a case whose process dies
    (most likely killed for running out of memory), whose method is then not tried at larger
    sizes; the study goes on.
    """
    from tqdm import tqdm

    cases = [Case(m, *grid_for(n), repeats) for n in sizes for m in methods]
    context = multiprocessing.get_context("spawn")
    rows, failed = [], {}
    for case in tqdm(cases, desc="performance", disable=None if progress else True,
                     leave=False):
        if case.method in failed:
            rows.append(dict(case.columns(),
                             failure=f"not run: failed at {failed[case.method]:,} nodes"))
            continue
        # one fresh process per case: peak memory is per case, and no case warms another's
        # caches; a pool of its own, so that a killed process does not end the study
        with ProcessPoolExecutor(max_workers=1, mp_context=context) as pool:
            try:
                rows.append(dict(case.columns(), **pool.submit(attempt, worker, case).result()))
            except BrokenProcessPool:
                failed[case.method] = case.nodes
                rows.append(dict(case.columns(), failure="its process died (most likely "
                                                          "killed for running out of memory)"))
    return pd.DataFrame(rows).reindex(columns=COLUMNS)


GROUP = ["method", "variant", "solver_setting"]
"""The columns that name a method of this study in its rows."""


def growth_exponents(frame, low=1e4, high=1e6):
    rows = []
    for (method, variant, solver), g in frame.groupby(GROUP, sort=False):
        g = g[(g.nodes >= 0.9 * low) & (g.nodes <= 1.1 * high)]
        if len(g) >= 2:
            rows.append(dict(method=method, variant=variant, solver_setting=solver,
                             setup=fitted_rate(g.nodes, g.setup_seconds),
                             total=fitted_rate(g.nodes, g.end_to_end_seconds),
                             nodes=f"{int(g.nodes.min())}–{int(g.nodes.max())}"))
    return pd.DataFrame(rows)


def name(method, variant, solver):
    return f"{'SSPH' if method == 'ssph' else 'FEM'} {variant.upper() if method == 'ssph' else variant} ({solver})"


def plot(frame, out):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_n, ax_e) = plt.subplots(1, 2, figsize=(12, 4.8))
    for (method, variant, solver), g in frame.groupby(GROUP, sort=False):
        g = g.sort_values("nodes")
        style = dict(marker="o" if method == "ssph" else "s",
                     linestyle="-" if method == "ssph" else "--", label=name(method, variant, solver))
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
    ax_e.set_title(f"work-precision ({PROBLEM}: T = e^(xy))")
    save_figure(out / "figures" / "performance.png", fig, (ax_n, ax_e), legend_size=7)


def ratios(frame):
    """SSPH against FEM P1 at the largest size FEM P1 finished: the targets of the
    performance issue."""
    fem_sizes = frame.nodes[(frame.method == "fem") & (frame.variant == "P1")]
    lines = []
    if fem_sizes.empty:
        return lines
    top = frame[frame.nodes == fem_sizes.max()]
    fem = top[(top.method == "fem") & (top.variant == "P1")]
    fem_setup = fem.setup_seconds.min()
    fem_best = fem.loc[fem.end_to_end_seconds.idxmin()]
    rows = []
    for r in top[top.method == "ssph"].itertuples():
        operators = r.step_nodes + r.step_search + r.step_weights + r.step_matrices
        rows.append([name(r.method, r.variant, r.solver_setting), f"{operators:.2f}",
                     f"{operators / fem_setup:.2f}", f"{r.end_to_end_seconds:.2f}",
                     f"{r.end_to_end_seconds / fem_best.end_to_end_seconds:.2f}",
                     f"{r.peak_rss_mb:.0f}"])
    lines += [f"## SSPH against FEM P1 at {int(top.nodes.iloc[0]):,} nodes", "",
              f"FEM P1 mesh + basis + assembly: {fem_setup:.2f} s; best FEM P1 end to end: "
              f"{fem_best.end_to_end_seconds:.2f} s ({fem_best.solver_setting} solver), peak "
              f"{fem_best.peak_rss_mb:.0f} MB. Targets: operators at most 0.5 of FEM setup, "
              "end to end at most 0.5 of best FEM, peak memory at most 1,500 MB.", ""]
    lines += markdown_table(["SSPH", "operators (s): nodes + search + weights + matrices",
                             "ratio to FEM setup", "end to end (s)", "ratio to best FEM",
                             "peak RSS (MB)"], rows) + [""]
    return lines


def solver_agreement(frame):
    """Does AMG's tolerance limit the error? Its Eq. (15) error against the direct solver's,
    for every method run with both, at every size."""
    rows = []
    for (method, variant), g in frame.groupby(["method", "variant"], sort=False):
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
             "only with solver auto have no such pair).", ""]
            + markdown_table(["method", "nodes", "largest relative difference", "at nodes"],
                             rows) + [""])


def report(frame, out):
    """Write performance.md from the study's rows, finished and not."""
    failures = frame[frame.failure.notna()]
    frame = finished(frame)
    ssph = frame[frame.method == "ssph"]
    search = ", ".join(f"{kind} ({count} of {len(ssph)} SSPH cases)"
                       for kind, count in ssph.search_structure.value_counts().items())
    top = frame[frame.nodes == frame.nodes.max()]
    first = "; ".join(f"{name(r.method, r.variant, r.solver_setting)} {r.first_run_seconds:.2f} "
                      f"s (median {r.end_to_end_seconds:.2f} s)" for r in top.itertuples())
    lines = run_header("Performance: SSPH against scikit-fem on the same nodes", "performance")
    lines += [
        f"Problem {PROBLEM} (T = e^(xy)) on nx × (2nx − 1) grids of [0, 1] × [0, 2]. Each case "
        "runs in a fresh process; times are medians over the repeats; peak RSS is the "
        "process's maximum resident memory (it includes about 150 MB of imported libraries). "
        "Setup and solve are those of every study's result contract (studies._measure): SSPH "
        "setup is search + weights + matrices + assembly, FEM setup mesh + basis + assembly. "
        "SSPH end to end starts from the coordinates (building the NodeSet, its neighbour "
        "search structure and spacing included: the nodes step); FEM from its mesh (its "
        "case builds the same NodeSet outside its timings, as every method is given its "
        "nodes: that loads the compiled neighbour search, about 45 MB of the peak RSS of "
        "small FEM cases). The "
        "error is measured at the nodes by the common measuring step. SSPH steps: nodes "
        "(NodeSet), search (supports), weights (kernel and compiled SSPH weights), matrices "
        "(sparse operator), assembly (condensed system), solve; SSPH operator construction "
        "is nodes + search + weights + matrices, against FEM's mesh + basis + assembly. "
        f"Neighbour search structure used: {search}. FEM steps: mesh, basis, assembly (with "
        "Dirichlet data), solve. AMG: SSPH Ruge–Stüben + BiCGStab to relative residual 1e-10; FEM "
        "smoothed aggregation + CG to 1e-10 (P1) or 1e-12 (P2), tolerances chosen so that the "
        "solve does not limit the error (the section after the ratios checks this against the "
        "direct solver).",
        "",
        f"Threads: on this {os.cpu_count()}-core machine the SSPH neighbour search and weights "
        "(numba `prange`) use every core; scikit-fem's assembly, SuperLU and pyamg run on "
        "one, and so does the SSPH solve (pyamg). The first run of a process also loads "
        "libraries and, for SSPH, the compiled kernels from numba's cache; with 3 or more "
        "repeats the median leaves that one-off cost out. First runs at the largest size: "
        f"{first}.",
        "",
    ]
    lines += ratios(frame)
    lines += solver_agreement(frame)
    exps = growth_exponents(frame)
    if len(exps):
        lines += ["## Growth of time with N", "",
                  "Least-squares slope of log time against log N between 10^4 and 10^6 nodes "
                  "(1 is linear).", ""]
        lines += markdown_table(["method", "nodes", "setup exponent", "end-to-end exponent"],
                                [[name(r.method, r.variant, r.solver_setting), r.nodes, f"{r.setup:.2f}",
                                  f"{r.total:.2f}"] for r in exps.itertuples()]) + [""]
    if len(failures):
        lines += ["## Cases that did not finish", ""]
        lines += markdown_table(["method", "nodes", "what happened"],
                                [[name(r.method, r.variant, r.solver_setting),
                                  f"{int(r.nodes):,}",
                                  r.failure] for r in failures.itertuples()]) + [""]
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
        rows.append([name(r.method, r.variant, r.solver_setting), f"{int(r.nodes):,}",
                     f"{int(r.dofs):,}", steps, f"{r.solve_seconds:.3g}",
                     f"{r.end_to_end_seconds:.3g}", f"{r.solver} ({int(r.iterations)})",
                     f"{r.peak_rss_mb:.0f}",
                     fmt(r.l2_nodal_percent)])
    lines += markdown_table(["method", "nodes", "DOFs", "setup steps (s)", "solve (s)",
                             "end to end (s)", "solver (iterations)", "peak RSS (MB)",
                             "Eq. (15) error (%)"], rows) + [""]
    write_text(out / "performance.md", "\n".join(lines))


def main(argv=None):
    parser = study_parser("performance", __doc__.split("\n")[0])
    parser.add_argument("--max-nodes", type=float, default=1.05e6,
                        help="largest size, in nodes (default 1e6)")
    parser.add_argument("--min-nodes", type=float, default=1e3, help="smallest size (default 1e3)")
    parser.add_argument("--repeats", type=int, default=3, help="runs per case (default 3)")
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
    sizes = [n for n in TARGET_NODES if args.min_nodes <= n <= args.max_nodes]
    if not sizes:
        parser.error(f"no size of {', '.join(f'{n:g}' for n in TARGET_NODES)} lies in "
                     "[--min-nodes, --max-nodes]")
    out = prepare_out(parser, args.out)
    with staged_output(parser, out) as stage:
        frame = run_study(sizes, METHODS, args.repeats)
        write_csv(stage / "performance.csv", frame)   # data first: plots cannot lose them
        report(frame, stage)
        plot(finished(frame), stage)
    print(f"wrote {out / 'performance.md'} and {out / 'performance.csv'}")


if __name__ == "__main__":
    sys.exit(main())
