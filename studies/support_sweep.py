"""The paper's Figs. 4-6: SSPH L2 error (Eq. 15) and basis CPU time against the support factor d.

    python -m studies.support_sweep

Writes ``support_sweep.csv``, ``support_sweep_timing.csv``, ``support_sweep.md`` and
``figures/support_sweep_<example>.png`` into ``--out`` (``reports/`` by default).
Where d leaves a particle with too few neighbours (or a singular C) the run is
recorded with status ``too few neighbours`` and marked in table and plot.
"""

import sys
import time
from dataclasses import dataclass

import numpy as np
import pandas as pd

import sspheat
from sspheat import problems

from ._common import (fmt, markdown_table, parse_grids, parse_names, prepare_out, run_cases,
                      run_header, save_figure, study_parser, write_csv, write_text)

EXAMPLES = ("example1", "example2", "example3")
KERNELS = ("rsgf", "rgf")
PAPER_GRIDS = [(5, 10), (9, 18), (17, 37)]
D_MIN, D_MAX, D_STEP = 1.5, 4.0, 0.1
TIMING_GRID = (129, 289)
TIMING_REPEATS = 5
COLUMNS = ["problem", "kernel", "nx", "ny", "nodes", "support_factor", "status",
           "l2_nodal_percent", "basis_seconds", "first_bad_node", "sufficient_support_factor"]
TIMING_COLUMNS = ["kernel", "nx", "ny", "nodes", "support_factor", "status", "basis_seconds",
                  "nonzeros_per_row"]
OK, TOO_FEW = "ok", "too few neighbours"


@dataclass(frozen=True)
class Case:
    problem: str
    kernel: str
    nx: int
    ny: int
    support_factor: float


def run_case(case):
    problem = problems.get_problem(case.problem)
    nodes = sspheat.uniform_grid(case.nx, case.ny, problem.a, problem.b)
    row = dict(problem=case.problem, kernel=case.kernel, nx=case.nx, ny=case.ny,
               nodes=len(nodes), support_factor=case.support_factor)
    try:
        sol = sspheat.solve_poisson(nodes, problem.source, problem.dirichlet,
                                    kernel=case.kernel, support_factor=case.support_factor)
    except sspheat.StencilError as error:
        return dict(row, status=TOO_FEW, l2_nodal_percent=np.nan, basis_seconds=np.nan,
                    first_bad_node=error.index,
                    sufficient_support_factor=error.sufficient_support_factor)
    exact = problem.exact(*nodes.points.T)
    return dict(row, status=OK, l2_nodal_percent=sspheat.l2_error_percent(sol.temperature, exact),
                basis_seconds=sol.timings["operators"], first_bad_node=-1,
                sufficient_support_factor=np.nan)


def time_basis(case):
    """Median wall time of the interior SSPH Laplacian on a larger grid, for the cost panel."""
    nodes = sspheat.uniform_grid(case.nx, case.ny, 1.0, 2.0)
    row = dict(kernel=case.kernel, nx=case.nx, ny=case.ny, nodes=len(nodes),
               support_factor=case.support_factor)
    times = []
    try:
        for _ in range(TIMING_REPEATS):
            start = time.perf_counter()
            ops = sspheat.ssph_operators(nodes, nodes.points[nodes.interior],
                                         derivatives=("laplacian",), kernel=case.kernel,
                                         support_factor=case.support_factor)
            times.append(time.perf_counter() - start)
    except sspheat.StencilError:
        return dict(row, status=TOO_FEW, basis_seconds=np.nan, nonzeros_per_row=np.nan)
    nnz = ops["laplacian"].nnz / ops["laplacian"].shape[0]
    return dict(row, status=OK, basis_seconds=float(np.median(times)), nonzeros_per_row=nnz)


def support_factors(d_min=D_MIN, d_max=D_MAX, step=D_STEP):
    return [round(d, 10) for d in np.arange(d_min, d_max + step / 2, step)]


def plot_example(frame, timing, example, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_e, ax_t) = plt.subplots(1, 2, figsize=(12, 4.8))
    colours = dict(zip(sorted(frame.nodes.unique()), ("tab:blue", "tab:orange", "tab:green",
                                                      "tab:red", "tab:purple")))
    for (nx, ny, kernel), group in frame.groupby(["nx", "ny", "kernel"]):
        group = group.sort_values("support_factor")
        ok = group[group.status == OK]
        style = dict(color=colours[nx * ny], linestyle="-" if kernel == "rsgf" else "--",
                     marker="o" if kernel == "rsgf" else "s", markersize=3)
        name = f"{nx}×{ny} {kernel.upper()}"
        ax_e.semilogy(ok.support_factor, ok.l2_nodal_percent, label=name, **style)
        bad = group[group.status == TOO_FEW]
        if len(bad) and kernel == "rsgf":
            # shade the unsound d and mark them along the bottom axis, not at an error value
            ax_e.axvspan(bad.support_factor.min() - D_STEP / 2, bad.support_factor.max() + D_STEP / 2,
                         color=colours[nx * ny], alpha=0.08)
            ax_e.plot(bad.support_factor, np.full(len(bad), 0.03), "x", color=colours[nx * ny],
                      transform=ax_e.get_xaxis_transform())
    for kernel, group in timing.groupby("kernel"):
        ok = group[group.status == OK].sort_values("support_factor")
        ax_t.plot(ok.support_factor, 1e3 * ok.basis_seconds, marker="o" if kernel == "rsgf" else "s",
                  markersize=3, linestyle="-" if kernel == "rsgf" else "--", label=kernel.upper())
    ax_e.axvline(2.0, color="0.5", lw=0.8, linestyle=":")
    ax_e.set_xlabel("support factor d (support radius in units of Δ; d = 2 is h = Δ)")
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
        at2 = group[np.isclose(group.support_factor, 2.0)]
        rows.append(dict(problem=problem, nx=nx, ny=ny, kernel=kernel,
                         best_d=best.support_factor, best_error=best.l2_nodal_percent,
                         error_at_2=at2.l2_nodal_percent.iloc[0] if len(at2) else np.nan,
                         smallest_sound_d=group.support_factor.min()))
    return pd.DataFrame(rows)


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
        "## Basis cost against d",
        "",
    ]
    rows = [[f"{r.support_factor:.1f}", r.kernel,
             "*few*" if r.status == TOO_FEW else f"{r.nonzeros_per_row:.1f}",
             "" if r.status == TOO_FEW else f"{1e3 * r.basis_seconds:.1f}"]
            for r in timing.sort_values(["kernel", "support_factor"]).itertuples()]
    lines += markdown_table(["d", "kernel", "stencil size (nonzeros per row)", "time (ms)"], rows)
    lines += [
        "",
        "## Optimum d per example, grid and kernel",
        "",
    ]
    best = optimum_table(frame)
    rows = [[r.problem, f"{r.nx}×{r.ny}", r.kernel, f"{r.smallest_sound_d:.1f}",
             f"{r.best_d:.1f}", fmt(r.best_error), fmt(r.error_at_2)] for r in best.itertuples()]
    lines += markdown_table(["example", "grid", "kernel", "smallest sound d", "best d",
                             "L2 at best d (%)", "L2 at d = 2 (%)"], rows) + [""]
    for example in frame.problem.unique():
        sub = frame[frame.problem == example]
        cols = [(nx, ny, k) for nx, ny in sub[["nx", "ny"]].drop_duplicates().itertuples(index=False)
                for k in KERNELS if ((sub.kernel == k) & (sub.nx == nx)).any()]
        lines += [f"## {example}", "", f"![{example}](figures/support_sweep_{example}.png)", "",
                  "Eq. (15) L2 error (%); *few* = too few neighbours", ""]
        rows = []
        for d in sorted(sub.support_factor.unique()):
            cells = [f"{d:.1f}"]
            for nx, ny, k in cols:
                hit = sub[(sub.support_factor == d) & (sub.nx == nx) & (sub.kernel == k)]
                if not len(hit):
                    cells.append("")
                elif hit.status.iloc[0] == TOO_FEW:
                    cells.append("*few*")
                else:
                    cells.append(fmt(hit.l2_nodal_percent.iloc[0]))
            rows.append(cells)
        lines += markdown_table(["d"] + [f"{nx}×{ny} {k.upper()}" for nx, ny, k in cols], rows)
        lines += [""]
    write_text(out / "support_sweep.md", "\n".join(lines))


def run_study(examples, grids, factors, timing_grid=TIMING_GRID, jobs=1):
    """(errors, basis timings) as data frames."""
    cases = [Case(p, k, nx, ny, d) for p in examples for nx, ny in grids for k in KERNELS
             for d in factors]
    frame = pd.DataFrame(run_cases(run_case, cases, jobs, "support sweep"))[COLUMNS]
    # timed one at a time, so parallel runs do not disturb each other's clocks
    timing_cases = [Case("", k, *timing_grid, d) for k in KERNELS for d in factors]
    timing = pd.DataFrame(run_cases(time_basis, timing_cases, 1, "basis timing"))
    return frame, timing[TIMING_COLUMNS]


def main(argv=None):
    parser = study_parser("support_sweep", __doc__.split("\n")[0])
    parser.add_argument("--grids", default="5x10,9x18,17x37", help="comma-separated NXxNY grids")
    parser.add_argument("--problems", default=",".join(EXAMPLES),
                        help=f"comma-separated, from: {', '.join(problems.CATALOGUE)}")
    parser.add_argument("--timing-grid", default="129x289",
                        help="one NXxNY grid on which the basis cost is timed")
    parser.add_argument("--step", type=float, default=D_STEP, help="step in d (at most 0.1)")
    parser.add_argument("--jobs", type=int, default=1, help="parallel processes (default 1)")
    args = parser.parse_args(argv)
    try:
        grids = parse_grids(args.grids)
        timing_grid = parse_grids(args.timing_grid)
        if len(timing_grid) != 1:
            raise ValueError("--timing-grid takes one grid")
        examples = parse_names(args.problems, list(problems.CATALOGUE), "problem")
    except ValueError as exc:
        parser.error(str(exc))
    if not 0 < args.step <= D_STEP:
        parser.error(f"--step must be in (0, {D_STEP}], got {args.step}")
    if args.jobs < 1:
        parser.error(f"--jobs must be at least 1, got {args.jobs}")
    out = prepare_out(parser, args.out)

    frame, timing = run_study(examples, grids, support_factors(step=args.step), timing_grid[0],
                              args.jobs)
    for example in frame.problem.unique():
        plot_example(frame[frame.problem == example], timing, example,
                     out / "figures" / f"support_sweep_{example}.png")
    write_csv(out / "support_sweep.csv", frame)
    write_csv(out / "support_sweep_timing.csv", timing)
    report(frame, timing, out)
    print(f"wrote {out / 'support_sweep.md'} and {out / 'support_sweep.csv'}")


if __name__ == "__main__":
    sys.exit(main())
