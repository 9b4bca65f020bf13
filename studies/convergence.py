"""SSPH against scikit-fem on the same problems and nodes: errors, rates and timings.

    python -m studies.convergence            # the full default study
    python -m studies.convergence --quick    # a small set, well under a minute

Writes ``convergence.csv``, ``convergence.md`` and ``figures/convergence_<problem>.png``
into ``--out`` (``reports/`` by default).
"""

import sys
import time
from dataclasses import dataclass

import numpy as np
import pandas as pd

import fem_reference
import sspheat
from fem_reference import ErrorQuadrature, tensor_mesh
from sspheat import problems

from ._common import (DEFAULT_OUT, REPO, fitted_rate, fmt, markdown_table, parse_grids, parse_names, prepare_out,
                      run_cases, run_header, save_figure, study_parser, write_csv, write_text)

METHODS = {
    "ssph-rsgf": ("ssph", "rsgf"),
    "ssph-rgf": ("ssph", "rgf"),
    "fem-P1": ("fem", "P1"),
    "fem-P2": ("fem", "P2"),
    "fem-Q1": ("fem", "Q1"),
    "fem-Q2": ("fem", "Q2"),
}
DEFAULT_PROBLEMS = ("example1", "example2", "example3", "exp_xy", "sin_sinh", "disc_jump",
                    "disc_kink")
PAPER_GRIDS = [(5, 10), (9, 18), (17, 37)]
DEFAULT_GRIDS = PAPER_GRIDS + [(33, 73), (65, 145), (129, 289)]
QUICK_GRIDS = PAPER_GRIDS + [(33, 73)]
SUPPORT_FACTOR = 2.0
ERROR_INTORDER = 6
"""Quadrature degree of the continuous error integrals, the same for every method."""
ROUND_OFF = {"l2_nodal_percent": 1e-9}
"""Errors below these on every grid are round-off: no rate is fitted to them."""
COLUMNS = ["problem", "method", "variant", "nx", "ny", "nodes", "dofs", "spacing",
           "support_factor", "l2_nodal_percent", "l2_continuous", "h1_seminorm", "max_error",
           "setup_seconds", "solve_seconds", "total_seconds", "solver", "iterations",
           "grown_nodes"]


@dataclass(frozen=True)
class Case:
    problem: str
    method: str
    nx: int
    ny: int


def run_ssph(problem, kernel, nx, ny):
    nodes = sspheat.uniform_grid(nx, ny, problem.a, problem.b)
    start = time.perf_counter()
    sol = sspheat.solve_poisson(nodes, problem.source, problem.dirichlet, kernel=kernel,
                                support_factor=SUPPORT_FACTOR)
    total = time.perf_counter() - start
    exact = problem.exact(*nodes.points.T)
    # the SSPH approximant Q1 and its derivative estimates at the quadrature points of the
    # triangle mesh on the same nodes; points near edges and corners need grown supports
    quad = ErrorQuadrature(tensor_mesh(nx, ny, problem.a, problem.b, "tri"), ERROR_INTORDER)
    ops = sol.operators(quad.points, ("value", "dx", "dy"), stencil_policy="grow")
    values = ops["value"] @ sol.temperature
    gradients = np.column_stack([ops["dx"] @ sol.temperature, ops["dy"] @ sol.temperature])
    return dict(
        nodes=len(nodes), dofs=len(nodes), support_factor=SUPPORT_FACTOR,
        l2_nodal_percent=sspheat.l2_error_percent(sol.temperature, exact),
        l2_continuous=quad.l2_error(values, problem),
        h1_seminorm=quad.h1_seminorm_error(gradients, problem),
        max_error=sspheat.max_error(sol.temperature, exact),
        setup_seconds=sol.timings["operators"] + sol.timings["assembly"],
        solve_seconds=sol.timings["solve"], total_seconds=total,
        solver=sol.solve_info.solver, iterations=sol.solve_info.iterations,
        grown_nodes=sol.grown.size)


def run_fem(problem, element, nx, ny):
    res = fem_reference.solve_poisson(problem, nx, ny, element=element, intorder=ERROR_INTORDER)
    t = res.timings
    return dict(
        nodes=nx * ny, dofs=res.dofs, support_factor=np.nan,
        l2_nodal_percent=res.l2_nodal_percent, l2_continuous=res.l2_error,
        h1_seminorm=res.h1_seminorm_error, max_error=res.max_nodal_error,
        setup_seconds=t["mesh"] + t["basis"] + t["assembly"], solve_seconds=t["solve"],
        total_seconds=t["mesh"] + t["basis"] + t["assembly"] + t["solve"],
        solver=res.solver, iterations=res.iterations, grown_nodes=0)


def run_case(case):
    """One row of convergence.csv."""
    problem = problems.get_problem(case.problem)
    kind, variant = METHODS[case.method]
    run = run_ssph if kind == "ssph" else run_fem
    row = run(problem, variant, case.nx, case.ny)
    spacing = min(problem.a / (case.nx - 1), problem.b / (case.ny - 1))
    return dict(problem=case.problem, method=kind, variant=variant, nx=case.nx, ny=case.ny,
                spacing=spacing, **row)


def asymptotic_rate(group, error):
    """Fitted rate of ``error`` over the runs of ``group``: every grid but the coarsest (of 3+)."""
    group = group.sort_values("spacing", ascending=False)
    fit = group.iloc[1:] if len(group) >= 3 else group
    return fitted_rate(fit.spacing, fit[error])


def rate_table(frame, error):
    """Fitted and pairwise rates of ``error`` per problem and method."""
    rows = []
    for (problem, method, variant), group in frame.groupby(["problem", "method", "variant"],
                                                           sort=False):
        group = group.sort_values("spacing", ascending=False)
        pairwise = [fitted_rate(group.spacing.iloc[i:i + 2], group[error].iloc[i:i + 2])
                    for i in range(len(group) - 1)]
        # errors at round-off level have no rate to speak of
        round_off = bool(group[error].max() < ROUND_OFF.get(error, 0.0))
        rows.append(dict(problem=problem, method=method, variant=variant, error=error,
                         fitted_rate=np.nan if round_off else asymptotic_rate(group, error),
                         pairwise=pairwise, round_off=round_off))
    return pd.DataFrame(rows)


def label(method, variant):
    return f"SSPH {variant.upper()}" if method == "ssph" else f"FEM {variant}"


def plot_problem(frame, problem, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_h, ax_t) = plt.subplots(1, 2, figsize=(12, 4.8))
    markers = dict(zip(METHODS, "os^vDx"))
    for name, (method, variant) in METHODS.items():
        group = frame[(frame.method == method) & (frame.variant == variant)].sort_values("spacing")
        if group.empty or not np.isfinite(group.l2_continuous).any():
            continue
        style = dict(marker=markers[name], linestyle="-" if method == "ssph" else "--",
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


def report(frame, rates, out, grids):
    lines = run_header("SSPH against FEM: convergence on the same nodes", "convergence")
    lines += [
        "SSPH: strong-form collocation with support factor d = 2 (h = Δ), nodal Dirichlet rows, "
        "SuperLU. FEM: scikit-fem on the triangle (P1, P2) or quadrilateral (Q1, Q2) tensor mesh "
        "whose vertices are the SSPH nodes. Domain [0, 1] × [0, 2].",
        "",
        "- **Eq. (15)** is the paper's nodal L2 error in percent, over all nodes (FEM: vertices).",
        "- **continuous L2** and **H1 seminorm** are absolute errors integrated by a degree-"
        f"{ERROR_INTORDER} rule on the triangle mesh (FEM: its own mesh) of each method's own "
        "field: FEM its interpolant, SSPH its kernel estimate Q1 and its derivative estimates "
        "Q2, Q3 (the supports of quadrature points near edges are grown until sound).",
        "- Fitted rates are least-squares slopes of log error against log Δ over every grid but "
        "the coarsest; pairwise rates are between successive grids.",
        "- Examples 2 and 3 are separable, so FEM Q1 (and almost P1) is nodally exact on tensor "
        "meshes: compare the continuous norms, and the non-separable problems (NOTES.md).",
        "- Example 1's solution is not in H1 (its boundary data jump at two corners): no H1 error.",
        "",
    ]
    for problem in frame.problem.unique():
        sub = frame[frame.problem == problem]
        methods = [(m, v) for m, v in METHODS.values()
                   if ((sub.method == m) & (sub.variant == v)).any()]
        header = ["grid", "nodes"] + [label(m, v) for m, v in methods]
        lines += [f"## {problem}", "", f"![{problem}](figures/convergence_{problem}.png)", ""]
        for error, title in (("l2_nodal_percent", "Eq. (15) nodal L2 error (%)"),
                             ("l2_continuous", "continuous L2 error"),
                             ("h1_seminorm", "H1-seminorm error")):
            if not np.isfinite(sub[error]).any():
                continue
            rows = []
            for nx, ny in grids:
                cells = [f"{nx}×{ny}", str(nx * ny)]
                for m, v in methods:
                    hit = sub[(sub.method == m) & (sub.variant == v) & (sub.nx == nx) & (sub.ny == ny)]
                    cells.append(fmt(hit[error].iloc[0]) if len(hit) else "")
                rows.append(cells)
            rate_cells = ["fitted rate", ""]
            for m, v in methods:
                r = rates[(rates.problem == problem) & (rates.method == m) & (rates.variant == v)
                          & (rates.error == error)]
                if not len(r):
                    rate_cells.append("")
                elif r.round_off.iloc[0]:
                    rate_cells.append("round-off")
                else:
                    rate_cells.append(f"**{r.fitted_rate.iloc[0]:.2f}**")
            lines += [f"**{title}**", ""] + markdown_table(header, rows + [rate_cells]) + [""]
        rows = []
        for m, v in methods:
            r = rates[(rates.problem == problem) & (rates.method == m) & (rates.variant == v)
                      & (rates.error == "l2_continuous")]
            rows.append([label(m, v), ", ".join(f"{x:.2f}" for x in r.pairwise.iloc[0])])
        lines += ["**pairwise rates of the continuous L2 error, coarse to fine**", ""]
        lines += markdown_table(["method", "rates"], rows) + [""]
        rows = []
        for nx, ny in grids:
            cells = [f"{nx}×{ny}"]
            for m, v in methods:
                hit = sub[(sub.method == m) & (sub.variant == v) & (sub.nx == nx) & (sub.ny == ny)]
                cells.append(f"{hit.total_seconds.iloc[0]:.3g}" if len(hit) else "")
            rows.append(cells)
        lines += ["**wall time, setup + solve (s)**", ""]
        lines += markdown_table(["grid"] + [label(m, v) for m, v in methods], rows) + [""]
    write_text(out / "convergence.md", "\n".join(lines))


README_START, README_END = "<!-- headline:start -->", "<!-- headline:end -->"


def headline(frame, rates):
    """Markdown lines: the continuous L2 error on the finest grid and its fitted rate."""
    finest = frame[frame.nodes == frame.nodes.max()]
    nx, ny = finest.nx.iloc[0], finest.ny.iloc[0]
    methods = [(m, v) for m, v in METHODS.values()
               if ((frame.method == m) & (frame.variant == v)).any()]
    rows = []
    for problem in frame.problem.unique():
        cells = [problem]
        for m, v in methods:
            hit = finest[(finest.problem == problem) & (finest.method == m) & (finest.variant == v)]
            r = rates[(rates.problem == problem) & (rates.method == m) & (rates.variant == v)
                      & (rates.error == "l2_continuous")]
            cells.append(f"{fmt(hit.l2_continuous.iloc[0], 2)} ({r.fitted_rate.iloc[0]:.2f})"
                         if len(hit) and len(r) else "")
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
    """All cases as a data frame with the columns of convergence.csv."""
    cases = [Case(p, m, nx, ny) for p in problem_names for m in method_names for nx, ny in grids]
    rows = run_cases(run_case, cases, jobs, "convergence")
    return pd.DataFrame(rows)[COLUMNS]


def all_rates(frame):
    return pd.concat([rate_table(frame, e) for e in ("l2_nodal_percent", "l2_continuous",
                                                      "h1_seminorm")], ignore_index=True)


def main(argv=None):
    parser = study_parser("convergence", __doc__.split("\n")[0])
    parser.add_argument("--grids", help="comma-separated NXxNY grids (default: the paper's "
                        "5x10, 9x18, 17x37 refined to 129x289)")
    parser.add_argument("--quick", action="store_true", help=f"grids "
                        f"{', '.join(f'{a}x{b}' for a, b in QUICK_GRIDS)} only")
    parser.add_argument("--problems", default=",".join(DEFAULT_PROBLEMS),
                        help=f"comma-separated, from: {', '.join(problems.CATALOGUE)}")
    parser.add_argument("--methods", default=",".join(METHODS),
                        help=f"comma-separated, from: {', '.join(METHODS)}")
    parser.add_argument("--jobs", type=int, default=1, help="parallel processes (default 1)")
    args = parser.parse_args(argv)
    try:
        grids = parse_grids(args.grids) if args.grids else (QUICK_GRIDS if args.quick
                                                            else DEFAULT_GRIDS)
        problem_names = parse_names(args.problems, list(problems.CATALOGUE), "problem")
        method_names = parse_names(args.methods, list(METHODS), "method")
    except ValueError as exc:
        parser.error(str(exc))
    if args.grids and args.quick:
        parser.error("give --grids or --quick, not both")
    if args.jobs < 1:
        parser.error(f"--jobs must be at least 1, got {args.jobs}")
    out = prepare_out(parser, args.out)

    frame = run_study(problem_names, method_names, grids, args.jobs)
    rates = all_rates(frame)
    for problem in frame.problem.unique():
        plot_problem(frame[frame.problem == problem], problem,
                     out / "figures" / f"convergence_{problem}.png")
    write_csv(out / "convergence.csv", frame)
    report(frame, rates, out, grids)
    if out.resolve() == DEFAULT_OUT.resolve() and args.grids is None and not args.quick:
        update_readme(frame, rates)   # the committed reports' headline
    print(f"wrote {out / 'convergence.md'}, {out / 'convergence.csv'} and "
          f"{frame.problem.nunique()} figures")


if __name__ == "__main__":
    sys.exit(main())
