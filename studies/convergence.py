"""SSPH against scikit-fem on the same problems and nodes: errors, rates and timings.

    python -m studies.convergence            # the full default study
    python -m studies.convergence --quick    # a small set, well under a minute

Writes ``convergence.csv``, ``convergence.md`` and ``figures/convergence_<problem>.png``
(a manufactured problem's file name: ``studies._common.file_stem``)
into ``--out`` (``reports/`` by default).
"""

import sys
from dataclasses import dataclass

import numpy as np
import pandas as pd

import sspheat
from sspheat import problems

from . import _measure
from ._common import (DEFAULT_OUT, MMS_HELP, PAPER_GRIDS, REPO, SUPPORT_FACTOR, cached_problem,
                      check_case_count, failure_lines, file_stem, finished, fitted_rate, fmt,
                      markdown_table, palette, parse_grids, parse_names, parse_problems,
                      prepare_out, rate_text, run_cases, run_header, save_figure,
                      staged_output, study_parser, write_csv, write_text)

METHODS = ("ssph-rsgf", "ssph-rgf", "fem-tensor-P1", "fem-tensor-P2", "fem-tensor-Q1",
           "fem-tensor-Q2")
"""The methods of :data:`studies._measure.METHODS` this study runs, in the order of its
tables: SSPH and FEM on the tensor mesh whose vertices are the SSPH nodes. Their (kind,
kernel or element) pairs, the ``method`` and ``variant`` of convergence.csv, are distinct."""
DEFAULT_PROBLEMS = ("example1", "example2", "example3", "exp_xy", "sin_sinh", "disc_jump",
                    "disc_kink")
DEFAULT_GRIDS = PAPER_GRIDS + [(33, 73), (65, 145), (129, 289)]
QUICK_GRIDS = PAPER_GRIDS + [(33, 73)]
MAX_CASES = 500
"""The most cases (problem, method, grid) one run takes; the default study has 252."""
ROUND_OFF = {"l2_nodal_percent": 1e-9, "l2_continuous": 1e-12, "h1_seminorm": 1e-10}
"""Round-off level of each error: no rate is fitted to errors below it on every grid, and
the regression thresholds (studies.thresholds) never go below it."""
ERRORS = tuple(ROUND_OFF)
MARKERS = "os^vDxP*"
"""Plot markers of the methods, reused in turn if there are more methods than markers."""
COLUMNS = (["problem", "method", "variant", "nx", "ny", "nodes", "spacing", "support_factor"]
           + list(_measure.ROW_COLUMNS) + ["failure"])
"""The columns of convergence.csv: the case, then the measuring step's columns. ``method``
and ``variant`` are the registry entry's kind (ssph, fem) and kernel or element."""


@dataclass(frozen=True)
class Case:
    problem: str
    method: str
    nx: int
    ny: int

    def columns(self):
        """The CSV columns that say which case a row is: known before it runs, or fails."""
        problem = cached_problem(self.problem)
        entry = _measure.METHODS[self.method]
        return dict(problem=self.problem, method=entry.kind, variant=entry.variant, nx=self.nx,
                    ny=self.ny, nodes=self.nx * self.ny,
                    spacing=min(problem.a / (self.nx - 1), problem.b / (self.ny - 1)),
                    support_factor=getattr(entry, "support_factor", np.nan))


def run_case(case):
    """The measured columns of one row of convergence.csv (``case.columns()`` are the rest):
    each method measured on its own mesh, SSPH on the triangle mesh of its nodes."""
    problem = cached_problem(case.problem)
    nodes = sspheat.uniform_grid(case.nx, case.ny, problem.a, problem.b)
    result = _measure.solve(case.method, problem, nodes)
    return _measure.measure(problem, nodes, result,
                            _measure.quadrature_of(result, nodes, problem.domain))


def asymptotic_rate(group, error):
    """Fitted rate of ``error`` over the runs of one problem and method (rows of
    convergence.csv): every grid but the coarsest when there are 3 or more.

    Only finished runs enter the fit, and it needs 2 of them. NaN if a spacing appears twice
    in ``group`` (a repeated case) or if fewer than 2 finished runs remain.
    """
    if group.spacing.duplicated().any():
        return float("nan")
    group = group.sort_values("spacing", ascending=False)
    fit = finished(group.iloc[1:] if len(group) >= 3 else group)
    return fitted_rate(fit.spacing, fit[error])


def rate_table(frame, error):
    """Fitted and pairwise rates of ``error`` per problem and method (rows of convergence.csv).

    Failed runs enter no rate: a pairwise rate with a failed grid on either side is NaN.
    A problem and method with a spacing given twice (a repeated case) gets NaN rates only.
    """
    rows = []
    for (problem, method, variant), group in frame.groupby(["problem", "method", "variant"],
                                                           sort=False):
        group = group.sort_values("spacing", ascending=False)
        errors = group[error].where(group.failure.isna())
        repeated = group.spacing.duplicated().any()
        pairwise = [float("nan") if repeated else
                    fitted_rate(group.spacing.iloc[i:i + 2], errors.iloc[i:i + 2])
                    for i in range(len(group) - 1)]
        # errors at round-off level have no rate to speak of
        round_off = bool(errors.max() < ROUND_OFF.get(error, 0.0))
        rows.append(dict(problem=problem, method=method, variant=variant, error=error,
                         fitted_rate=np.nan if round_off else asymptotic_rate(group, error),
                         pairwise=pairwise, round_off=round_off))
    return pd.DataFrame(rows, columns=["problem", "method", "variant", "error", "fitted_rate",
                                       "pairwise", "round_off"])


def label(method, variant):
    return f"SSPH {variant.upper()}" if method == "ssph" else f"FEM {variant}"


def methods_in(frame):
    """The (method, variant) pairs that have rows in ``frame``, in the order of METHODS."""
    pairs = [(_measure.METHODS[m].kind, _measure.METHODS[m].variant) for m in METHODS]
    return [(m, v) for m, v in pairs if ((frame.method == m) & (frame.variant == v)).any()]


def plot_problem(frame, problem, path):
    """The error and work-precision figure of one problem, from its finished runs."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    frame = finished(frame)
    fig, (ax_h, ax_t) = plt.subplots(1, 2, figsize=(12, 4.8))
    methods = methods_in(frame)
    markers = palette(methods, MARKERS)
    for method, variant in methods:
        group = frame[(frame.method == method) & (frame.variant == variant)].sort_values("spacing")
        if not np.isfinite(group.l2_continuous).any():
            continue
        style = dict(marker=markers[method, variant], linestyle="-" if method == "ssph" else "--",
                     label=label(method, variant))
        ax_h.loglog(group.spacing, group.l2_continuous, **style)
        ax_t.loglog(group.total_seconds, group.l2_continuous, **style)
    spacing = np.sort(frame.spacing.unique())
    anchor = frame.l2_continuous[frame.spacing == spacing[-1]].min()
    for order in (1, 2, 3):
        ax_h.loglog(spacing, anchor * (spacing / spacing[-1]) ** order, color="0.6", lw=0.8,
                    linestyle=":")
        ax_h.annotate(f"slope {order}", (spacing[0], anchor * (spacing[0] / spacing[-1]) ** order),
                      fontsize=8, color="0.4")
    ax_h.set_xlabel("node spacing Δ = min(Δx, Δy) (length units of the domain)")
    ax_h.set_ylabel("continuous L2 error ‖T_h − T‖ (temperature × length)")
    ax_h.set_title(f"{problem}: error against spacing")
    ax_t.set_xlabel("wall time: setup + solve (s)")
    ax_t.set_ylabel("continuous L2 error ‖T_h − T‖")
    ax_t.set_title(f"{problem}: work-precision")
    save_figure(path, fig, (ax_h, ax_t))


def find_rate(rates, problem, method, variant, error):
    """The row of ``rates`` for one problem, method and error (empty if there is none)."""
    return rates[(rates.problem == problem) & (rates.method == method)
                 & (rates.variant == variant) & (rates.error == error)]


def grid_rows(sub, methods, grids, column, text):
    """Table rows, one per grid: ``text(value)`` of ``column`` per method, or *failed*."""
    rows = []
    for nx, ny in grids:
        cells = [f"{nx}×{ny}"]
        for m, v in methods:
            hit = sub[(sub.method == m) & (sub.variant == v) & (sub.nx == nx) & (sub.ny == ny)]
            if not len(hit):
                cells.append("")
            elif pd.notna(hit.failure.iloc[0]):
                cells.append("*failed*")
            else:
                cells.append(text(hit[column].iloc[0]))
        rows.append(cells)
    return rows


def report(frame, rates, out, grids):
    lines = run_header("SSPH against FEM: convergence on the same nodes", "convergence")
    lines += [
        f"SSPH: strong-form collocation with support factor d = {SUPPORT_FACTOR:g} (h = Δ), "
        "nodal Dirichlet rows, SuperLU. FEM: scikit-fem on the triangle (P1, P2) or "
        "quadrilateral (Q1, Q2) tensor mesh whose vertices are the SSPH nodes. Domain "
        "[0, 1] × [0, 2].",
        "",
        "- **Eq. (15)** is the paper's nodal L2 error in percent, over all nodes (FEM: vertices).",
        "- **continuous L2** and **H1 seminorm** are absolute errors integrated by a degree-"
        f"{_measure.ERROR_INTORDER} rule on the triangle mesh (FEM: its own mesh) of each "
        "method's own field: FEM its interpolant, SSPH its kernel estimate Q1 and its derivative estimates "
        "Q2, Q3 (the supports of quadrature points near edges are grown until sound).",
        "- Fitted rates are least-squares slopes of log error against log Δ over every grid but "
        "the coarsest, from the cases that finished (at least 2, of distinct Δ); pairwise rates "
        "are between successive grids.",
        "- Examples 2 and 3 are separable, so FEM Q1 (and almost P1) is nodally exact on tensor "
        "meshes: compare the continuous norms, and the non-separable problems (docs/paper.md).",
        "- Example 1's solution is not in H1 (its boundary data jump at two corners): no H1 error.",
        "",
    ]
    lines += failure_lines(frame, ["problem", "method", "grid"],
                           lambda r: [r.problem, label(r.method, r.variant), f"{r.nx}×{r.ny}"])
    for problem in frame.problem.unique():
        sub = frame[frame.problem == problem]
        methods = methods_in(sub)
        header = ["grid", "nodes"] + [label(m, v) for m, v in methods]
        lines += [f"## {problem}", ""]
        if finished(sub).empty:
            lines += ["No case of this problem finished.", ""]
        else:
            lines += [f"![{problem}](figures/convergence_{file_stem(problem)}.png)", ""]
        for error, title in (("l2_nodal_percent", "Eq. (15) nodal L2 error (%)"),
                             ("l2_continuous", "continuous L2 error"),
                             ("h1_seminorm", "H1-seminorm error")):
            if not np.isfinite(sub[error]).any():
                continue
            rows = [[cells[0], str(nx * ny), *cells[1:]] for (nx, ny), cells in
                    zip(grids, grid_rows(sub, methods, grids, error, fmt))]
            rate_cells = ["fitted rate", ""]
            for m, v in methods:
                r = find_rate(rates, problem, m, v, error)
                if not len(r):
                    rate_cells.append("")
                elif r.round_off.iloc[0]:
                    rate_cells.append("round-off")
                else:
                    rate_cells.append(f"**{rate_text(r.fitted_rate.iloc[0])}**")
            lines += [f"**{title}**", ""] + markdown_table(header, rows + [rate_cells]) + [""]
        rows = [[label(m, v), ", ".join(map(rate_text, find_rate(
            rates, problem, m, v, "l2_continuous").pairwise.iloc[0]))] for m, v in methods]
        lines += ["**pairwise rates of the continuous L2 error, coarse to fine**", ""]
        lines += markdown_table(["method", "rates"], rows) + [""]
        lines += ["**wall time, setup + solve (s)**", ""]
        lines += markdown_table(["grid"] + [label(m, v) for m, v in methods],
                                grid_rows(sub, methods, grids, "total_seconds",
                                          lambda t: f"{t:.3g}")) + [""]
    write_text(out / "convergence.md", "\n".join(lines))


README_START, README_END = "<!-- headline:start -->", "<!-- headline:end -->"


def headline(frame, rates):
    """Markdown lines: the continuous L2 error on the finest grid and its fitted rate."""
    frame = finished(frame)
    finest = frame[frame.nodes == frame.nodes.max()]
    nx, ny = finest.nx.iloc[0], finest.ny.iloc[0]
    methods = methods_in(frame)
    rows = []
    for problem in frame.problem.unique():
        cells = [problem]
        for m, v in methods:
            hit = finest[(finest.problem == problem) & (finest.method == m) & (finest.variant == v)]
            r = find_rate(rates, problem, m, v, "l2_continuous")
            cells.append(f"{fmt(hit.l2_continuous.iloc[0], 2)} "
                         f"({rate_text(r.fitted_rate.iloc[0])})" if len(hit) and len(r) else "")
        rows.append(cells)
    return ([f"Continuous L2 error on the {nx}×{ny} grid and, in brackets, the fitted rate "
             "(from [reports/convergence.md](reports/convergence.md), generated by "
             "`python -m studies.convergence`):", ""]
            + markdown_table(["problem"] + [label(m, v) for m, v in methods], rows))


def update_readme(frame, rates, readme=REPO / "README.md"):
    """Replace the headline table between the README's markers."""
    text = readme.read_text()
    if README_START not in text or README_END not in text:
        raise RuntimeError(f"{readme} lacks the {README_START} and {README_END} markers")
    before, rest = text.split(README_START, 1)
    after = rest.split(README_END, 1)[1]
    write_text(readme, before + README_START + "\n" + "\n".join(headline(frame, rates))
               + "\n" + README_END + after)


def run_study(problem_names, method_names, grids, jobs=1):
    """All cases as a data frame with the columns of convergence.csv.

    A case that raises becomes a row with its ``failure`` and NaN errors; the others go on.
    """
    cases = [Case(p, m, nx, ny) for p in problem_names for m in method_names for nx, ny in grids]
    results = run_cases(run_case, cases, jobs, "convergence")
    frame = pd.DataFrame([dict(c.columns(), **r) for c, r in zip(cases, results)],
                         columns=COLUMNS)
    # counts stay whole numbers beside the empty cells of failed cases
    return frame.astype({c: "Int64" for c in ("dofs", "iterations", "grown_nodes")})


def all_rates(frame):
    return pd.concat([rate_table(frame, e) for e in ERRORS], ignore_index=True)


def main(argv=None):
    parser = study_parser("convergence", __doc__.split("\n")[0], jobs=True)
    parser.add_argument("--grids", help="comma-separated NXxNY grids, each once (default: the "
                        "paper's 5x10, 9x18, 17x37 refined to 129x289)")
    parser.add_argument("--quick", action="store_true", help=f"grids "
                        f"{', '.join(f'{a}x{b}' for a, b in QUICK_GRIDS)} only")
    parser.add_argument("--problems", default=",".join(DEFAULT_PROBLEMS),
                        help=f"comma-separated, each once, from: {', '.join(problems.GRID_PROBLEMS)}, "
                             f"{MMS_HELP}")
    parser.add_argument("--methods", default=",".join(METHODS),
                        help=f"comma-separated, each once, from: {', '.join(METHODS)}; "
                             f"problems x methods x grids must make at most {MAX_CASES} cases")
    args = parser.parse_args(argv)
    if args.grids is not None and args.quick:
        parser.error("give --grids or --quick, not both")
    try:
        grids = (parse_grids(args.grids) if args.grids is not None
                 else QUICK_GRIDS if args.quick else DEFAULT_GRIDS)
        problem_names = parse_problems(args.problems, list(problems.GRID_PROBLEMS))
        method_names = parse_names(args.methods, list(METHODS), "method")
    except ValueError as exc:
        parser.error(str(exc))
    check_case_count(parser, len(problem_names) * len(method_names) * len(grids), MAX_CASES,
                     "--problems, --methods and --grids",
                     len(problem_names) * len(method_names) * sum(nx * ny for nx, ny in grids))
    out = prepare_out(parser, args.out)

    with staged_output(parser, out) as stage:
        frame = run_study(problem_names, method_names, grids, args.jobs)
        rates = all_rates(frame)
        write_csv(stage / "convergence.csv", frame)   # data first: plots cannot lose them
        report(frame, rates, stage, grids)
        plotted = finished(frame).problem.unique()
        for problem in plotted:
            plot_problem(frame[frame.problem == problem], problem,
                         stage / "figures" / f"convergence_{file_stem(problem)}.png")
    if out.resolve() == DEFAULT_OUT.resolve() and args.grids is None and not args.quick:
        update_readme(frame, rates)   # the committed reports' headline
    print(f"wrote {out / 'convergence.md'}, {out / 'convergence.csv'} and {len(plotted)} figures")
    failed = frame.failure.notna().sum()
    if failed:
        print(f"{failed} of {len(frame)} cases did not finish: listed in "
              f"{out / 'convergence.md'}", file=sys.stderr)


if __name__ == "__main__":
    # the main of the module as imported, not of this copy named __main__: the cases it
    # sends to Dask workers (--scheduler) then name functions and classes they can import
    import studies.convergence

    sys.exit(studies.convergence.main())
