"""The paper's Figs. 4-6: SSPH L2 error (Eq. 15) and basis CPU time against the support factor d.

    python -m studies.support_sweep

Writes ``support_sweep.csv``, ``support_sweep_timing.csv``, ``support_sweep.md`` and
``figures/support_sweep_<example>.png`` into ``--out`` (``reports/`` by default).
Where d leaves a particle with too few neighbours (or a singular C) the run is
recorded with status ``too few neighbours`` and marked in table and plot; a run that
fails otherwise is recorded with status ``failed`` and its ``failure``, and listed.
"""

import sys
import time
from dataclasses import dataclass

import numpy as np
import pandas as pd

import sspheat
from sspheat import problems

from . import _measure
from ._common import (MMS_HELP, PAPER_GRIDS, SUPPORT_FACTOR, cached_problem, check_case_count,
                      file_stem, fmt, format_grids, markdown_table, palette, parse_grids,
                      parse_problems, prepare_out, run_cases, run_header, save_figure,
                      staged_output, study_parser, write_csv, write_text)

EXAMPLES = ("example1", "example2", "example3")
SWEPT_METHODS = ("ssph-rsgf", "ssph-rgf")
"""The methods of :data:`studies._measure.METHODS` whose support factor is swept."""
KERNELS = tuple(_measure.METHODS[m].kernel for m in SWEPT_METHODS)
D_MIN, D_MAX, D_STEP = 1.5, 4.0, 0.1
D_STEP_MIN = 0.01
"""The finest step in d: 251 values, 4,518 cases and 502 timings on the default grids."""
MAX_CASES = 6000
"""The most cases (solves and timings) one sweep takes; the default sweep has 520."""
TIMING_GRID = (129, 289)
TIMING_REPEATS = 5
COLUMNS = (["problem", "kernel", "nx", "ny", "nodes", "support_factor", "status"]
           + list(_measure.ROW_COLUMNS) + ["first_bad_node", "sufficient_support_factor",
                                           "failure"])
"""The columns of support_sweep.csv: the case, its status, the measuring step's columns (at
the nodes only: Eq. (15) is what the paper's Figs. 4-6 show), and where a d was too small."""
TIMING_COLUMNS = ["kernel", "nx", "ny", "nodes", "support_factor", "status", "basis_seconds",
                  "nonzeros_per_row", "failure"]
OK, TOO_FEW, FAILED = "ok", "too few neighbours", "failed"
COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown",
           "tab:pink", "tab:gray", "tab:olive", "tab:cyan")
"""Plot colours of the grids, reused in turn if there are more grids than colours."""


@dataclass(frozen=True)
class Case:
    problem: str
    method: str
    nx: int
    ny: int
    support_factor: float

    @property
    def kernel(self):
        return _measure.METHODS[self.method].kernel

    def columns(self):
        """The CSV columns that say which case a row is: known before it runs, or fails."""
        return dict(problem=self.problem, kernel=self.kernel, nx=self.nx, ny=self.ny,
                    nodes=self.nx * self.ny, support_factor=self.support_factor)


def run_case(case):
    """The measured columns of one row of support_sweep.csv."""
    problem = cached_problem(case.problem)
    nodes = sspheat.uniform_grid(case.nx, case.ny, problem.a, problem.b)
    try:
        result = _measure.solve(case.method, problem, nodes, support_factor=case.support_factor)
    except sspheat.StencilError as error:
        return dict(status=TOO_FEW, first_bad_node=error.index,
                    sufficient_support_factor=error.sufficient_support_factor)
    return dict(status=OK, **_measure.measure(problem, nodes, result, None), first_bad_node=-1,
                sufficient_support_factor=np.nan)


def time_basis(case):
    """Median wall time of the interior SSPH Laplacian on a larger grid, for the cost panel."""
    nodes = sspheat.uniform_grid(case.nx, case.ny, 1.0, 2.0)
    times = []
    try:
        for _ in range(TIMING_REPEATS):
            start = time.perf_counter()
            ops = sspheat.ssph_operators(nodes, nodes.points[nodes.interior],
                                         derivatives=("laplacian",), kernel=case.kernel,
                                         support_factor=case.support_factor)
            times.append(time.perf_counter() - start)
    except sspheat.StencilError:
        return dict(status=TOO_FEW, basis_seconds=np.nan, nonzeros_per_row=np.nan)
    nnz = ops["laplacian"].nnz / ops["laplacian"].shape[0]
    return dict(status=OK, basis_seconds=float(np.median(times)), nonzeros_per_row=nnz)


def support_factors(d_min=D_MIN, d_max=D_MAX, step=D_STEP):
    """The swept d: ``d_min`` to ``d_max`` in the whole number of steps nearest to ``step``.

    Counted in steps rather than added up, so that a step accepted within round-off
    (``0.05000000001``) still ends at ``d_max`` exactly, not beyond the measured range.

    >>> support_factors(step=0.05000000001)[-3:]
    [3.9, 3.95, 4.0]
    """
    count = int(round((d_max - d_min) / step))
    return [round(d_min + k * (d_max - d_min) / count, 10) for k in range(count + 1)]


def check_step(step):
    """ValueError unless ``step`` lies in [D_STEP_MIN, D_STEP] and divides 0.5.

    Dividing 0.5 puts the paper's d = 2 and both ends of [1.5, 4] among the swept values.
    """
    parts = 0.5 / step if np.isfinite(step) and step > 0 else np.nan
    if not (D_STEP_MIN <= step <= D_STEP and abs(parts - round(parts)) < 1e-9 * parts):
        raise ValueError(f"--step must be in [{D_STEP_MIN}, {D_STEP}] and divide 0.5 (so that "
                         f"d = {SUPPORT_FACTOR:g} is swept), e.g. 0.1, 0.05, 0.025, 0.02, 0.01; "
                         f"got {step}")


def d_label(d):
    """A support factor as the reports write it: 2.0, 1.55, 1.5125."""
    text = f"{d:.10g}"
    return text if "." in text else f"{text}.0"


def plot_example(frame, timing, example, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_e, ax_t) = plt.subplots(1, 2, figsize=(12, 4.8))
    grids = sorted(set(zip(frame.nx, frame.ny)), key=lambda g: (g[0] * g[1], g))
    colours = palette(grids, COLOURS)
    factors = np.sort(frame.support_factor.unique())
    half_step = np.diff(factors).min() / 2 if len(factors) > 1 else D_STEP / 2
    for (nx, ny, kernel), group in frame.groupby(["nx", "ny", "kernel"]):
        group = group.sort_values("support_factor")
        ok = group[group.status == OK]
        style = dict(color=colours[nx, ny], linestyle="-" if kernel == "rsgf" else "--",
                     marker="o" if kernel == "rsgf" else "s", markersize=3)
        name = f"{nx}×{ny} {kernel.upper()}"
        ax_e.semilogy(ok.support_factor, ok.l2_nodal_percent, label=name, **style)
        bad = group[group.status == TOO_FEW]
        if len(bad) and kernel == "rsgf":
            # shade the unsound d and mark them along the bottom axis, not at an error value
            ax_e.axvspan(bad.support_factor.min() - half_step, bad.support_factor.max() + half_step,
                         color=colours[nx, ny], alpha=0.08)
            ax_e.plot(bad.support_factor, np.full(len(bad), 0.03), "x", color=colours[nx, ny],
                      transform=ax_e.get_xaxis_transform())
    for kernel, group in timing.groupby("kernel"):
        ok = group[group.status == OK].sort_values("support_factor")
        ax_t.plot(ok.support_factor, 1e3 * ok.basis_seconds, marker="o" if kernel == "rsgf" else "s",
                  markersize=3, linestyle="-" if kernel == "rsgf" else "--", label=kernel.upper())
    ax_e.axvline(SUPPORT_FACTOR, color="0.5", lw=0.8, linestyle=":")
    ax_e.set_xlabel(f"support factor d (support radius in units of Δ; d = {SUPPORT_FACTOR:g} "
                    "is h = Δ)")
    ax_e.set_ylabel("Eq. (15) L2 error of T (%)")
    ax_e.set_title(f"{example}: error against d (× and shading: too few neighbours)")
    ax_t.set_xlabel("support factor d")
    ax_t.set_ylabel(f"wall time of the SSPH Laplacian (ms, median of {TIMING_REPEATS})")
    nx, ny = timing.nx.iloc[0], timing.ny.iloc[0]
    ax_t.set_title(f"basis cost against d ({nx}×{ny} grid, {nx * ny} nodes)")
    save_figure(path, fig, (ax_e, ax_t), legend_size=7)


def optimum_table(frame):
    rows = []
    for (problem, nx, ny, kernel), group in frame[frame.status == OK].groupby(
            ["problem", "nx", "ny", "kernel"], sort=False):
        best = group.loc[group.l2_nodal_percent.idxmin()]
        at2 = group[np.isclose(group.support_factor, SUPPORT_FACTOR)]
        rows.append(dict(problem=problem, nx=nx, ny=ny, kernel=kernel,
                         best_d=best.support_factor, best_error=best.l2_nodal_percent,
                         error_at_2=at2.l2_nodal_percent.iloc[0] if len(at2) else np.nan,
                         smallest_sound_d=group.support_factor.min()))
    return pd.DataFrame(rows, columns=["problem", "nx", "ny", "kernel", "best_d", "best_error",
                                       "error_at_2", "smallest_sound_d"])


def status_cell(row, text):
    """A table cell: *few* or *failed* for a run that did not give a value, else ``text()``."""
    return {TOO_FEW: "*few*", FAILED: "*failed*"}.get(row.status) or text()


def failure_lines(frame, timing):
    """The report's account of the runs that failed other than by too few neighbours."""
    rows = [[r.problem, f"{r.nx}×{r.ny}", r.kernel, d_label(r.support_factor), r.failure]
            for r in frame[frame.status == FAILED].itertuples()]
    rows += [["(basis timing)", f"{r.nx}×{r.ny}", r.kernel, d_label(r.support_factor), r.failure]
             for r in timing[timing.status == FAILED].itertuples()]
    if not rows:
        return []
    return ([f"## Runs that failed ({len(rows)})", "",
             "Not for too few neighbours: they raised another error, and enter no table value.",
             ""]
            + markdown_table(["example", "grid", "kernel", "d", "what happened"], rows) + [""])


def report(frame, timing, out):
    lines = run_header("Support factor sweep (the paper's Figs. 4-6)", "support_sweep")
    lines += [
        "SSPH collocation on uniform grids of [0, 1] × [0, 2], nodal Dirichlet rows, "
        "stencil_policy='raise': a d that leaves some particle with fewer than 6 positively "
        "weighted neighbours (or a singular C) is recorded as *too few neighbours*, not grown. "
        "Basis cost is the wall time of neighbour search and SSPH weights for the interior "
        f"Laplacian on a {timing.nx.iloc[0]}×{timing.ny.iloc[0]} grid (the paper's grids build "
        f"in milliseconds, too short to time), median of {TIMING_REPEATS} runs.",
        "",
    ]
    lines += failure_lines(frame, timing)
    lines += ["## Basis cost against d", ""]
    rows = [[d_label(r.support_factor), r.kernel,
             status_cell(r, lambda: f"{r.nonzeros_per_row:.1f}"),
             f"{1e3 * r.basis_seconds:.1f}" if r.status == OK else ""]
            for r in timing.sort_values(["kernel", "support_factor"]).itertuples()]
    lines += markdown_table(["d", "kernel", "stencil size (nonzeros per row)", "time (ms)"], rows)
    lines += [
        "",
        "## Optimum d per example, grid and kernel",
        "",
    ]
    best = optimum_table(frame)
    rows = [[r.problem, f"{r.nx}×{r.ny}", r.kernel, d_label(r.smallest_sound_d),
             d_label(r.best_d), fmt(r.best_error), fmt(r.error_at_2)] for r in best.itertuples()]
    lines += markdown_table(["example", "grid", "kernel", "smallest sound d", "best d",
                             "L2 at best d (%)", f"L2 at d = {SUPPORT_FACTOR:g} (%)"], rows) + [""]
    for example in frame.problem.unique():
        sub = frame[frame.problem == example]
        grids = sub[["nx", "ny"]].drop_duplicates().itertuples(index=False)
        cols = [(nx, ny, k) for nx, ny in grids for k in KERNELS
                if ((sub.kernel == k) & (sub.nx == nx) & (sub.ny == ny)).any()]
        lines += [f"## {example}", "", f"![{example}](figures/support_sweep_{file_stem(example)}.png)", "",
                  "Eq. (15) L2 error (%); *few* = too few neighbours", ""]
        rows = []
        for d in sorted(sub.support_factor.unique()):
            cells = [d_label(d)]
            for nx, ny, k in cols:
                hit = sub[(sub.support_factor == d) & (sub.nx == nx) & (sub.ny == ny)
                          & (sub.kernel == k)]
                cells.append(status_cell(hit.iloc[0], lambda: fmt(hit.l2_nodal_percent.iloc[0]))
                             if len(hit) else "")
            rows.append(cells)
        lines += markdown_table(["d"] + [f"{nx}×{ny} {k.upper()}" for nx, ny, k in cols], rows)
        lines += [""]
    write_text(out / "support_sweep.md", "\n".join(lines))


def rows_of(cases, results, columns):
    """The data frame of a sweep's cases: a case that raised has status ``failed``."""
    frame = pd.DataFrame([dict(c.columns(), **r) for c, r in zip(cases, results)],
                         columns=columns)
    frame.loc[frame.failure.notna(), "status"] = FAILED
    # counts and node numbers stay whole numbers beside the empty cells of failed cases
    return frame.astype({c: "Int64" for c in ("first_bad_node", "dofs", "iterations",
                                              "grown_nodes") if c in columns})


def sweep_cases(examples, grids, factors, timing_grid=TIMING_GRID):
    """(sweep cases, timing cases) of a run."""
    cases = [Case(p, m, nx, ny, d) for p in examples for nx, ny in grids for m in SWEPT_METHODS
             for d in factors]
    return cases, [Case("", m, *timing_grid, d) for m in SWEPT_METHODS for d in factors]


def run_study(examples, grids, factors, timing_grid=TIMING_GRID, jobs=1):
    """(errors, basis timings) as data frames; a case that raises becomes a failed row."""
    cases, timing_cases = sweep_cases(examples, grids, factors, timing_grid)
    frame = rows_of(cases, run_cases(run_case, cases, jobs, "support sweep"), COLUMNS)
    # timed one at a time, so parallel runs do not disturb each other's clocks
    timing = rows_of(timing_cases, run_cases(time_basis, timing_cases, 1, "basis timing"),
                     TIMING_COLUMNS)
    return frame, timing


def main(argv=None):
    parser = study_parser("support_sweep", __doc__.split("\n")[0], jobs=True)
    parser.add_argument("--grids", default=format_grids(PAPER_GRIDS),
                        help="comma-separated NXxNY grids, each once")
    parser.add_argument("--problems", default=",".join(EXAMPLES),
                        help=f"comma-separated, each once, from: {', '.join(problems.GRID_PROBLEMS)}, "
                             f"{MMS_HELP}")
    parser.add_argument("--timing-grid", default=format_grids([TIMING_GRID]),
                        help="one NXxNY grid on which the basis cost is timed")
    parser.add_argument("--step", type=float, default=D_STEP,
                        help=f"step in d, from {D_STEP_MIN} to {D_STEP}, dividing 0.5; "
                             f"problems x grids x kernels x values of d, plus the timings, "
                             f"must make at most {MAX_CASES:,} cases")
    args = parser.parse_args(argv)
    try:
        grids = parse_grids(args.grids)
        timing_grid = parse_grids(args.timing_grid, "--timing-grid")
        if len(timing_grid) != 1:
            raise ValueError("--timing-grid takes one grid")
        examples = parse_problems(args.problems, list(problems.GRID_PROBLEMS))
        check_step(args.step)
    except ValueError as exc:
        parser.error(str(exc))
    factors = support_factors(step=args.step)
    cases, timing_cases = sweep_cases(examples, grids, factors, timing_grid[0])
    check_case_count(parser, len(cases) + len(timing_cases), MAX_CASES,
                     f"--problems, --grids, --timing-grid and --step {args.step} "
                     f"({len(factors)} values of d)",
                     sum(c.nx * c.ny for c in cases)
                     + TIMING_REPEATS * sum(c.nx * c.ny for c in timing_cases))
    out = prepare_out(parser, args.out)

    with staged_output(parser, out) as stage:
        frame, timing = run_study(examples, grids, factors, timing_grid[0], args.jobs)
        write_csv(stage / "support_sweep.csv", frame)   # data first: plots cannot lose them
        write_csv(stage / "support_sweep_timing.csv", timing)
        report(frame, timing, stage)
        for example in frame.problem.unique():
            plot_example(frame[frame.problem == example], timing, example,
                         stage / "figures" / f"support_sweep_{file_stem(example)}.png")
    print(f"wrote {out / 'support_sweep.md'} and {out / 'support_sweep.csv'}")
    failed = (frame.status == FAILED).sum() + (timing.status == FAILED).sum()
    if failed:
        print(f"{failed} runs failed: listed in {out / 'support_sweep.md'}", file=sys.stderr)


if __name__ == "__main__":
    # the main of the module as imported, not of this copy named __main__: the cases it
    # sends to Dask workers (--scheduler) then name functions and classes they can import
    import studies.support_sweep

    sys.exit(studies.support_sweep.main())
