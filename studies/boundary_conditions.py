"""SSPH against FEM with insulated, heat-flux, convective and mixed edges: errors, rates, goals.

    python -m studies.boundary_conditions --jobs 2   # the full default study
    python -m studies.boundary_conditions --quick    # two coarse spacings and 2 seeds

Each problem of ``--problems`` with each set of boundary conditions of :data:`SETUPS` it
takes: a manufactured solution ``mms:EXPR`` (T = EXPR, source and boundary data derived by
``sspheat.problems.manufactured``) on the unit square, the unit disc and the annulus
0.5 < r < 1, with the conditions of every setup of those domains; the insulated pipe and the
convective plate (``sspheat.problems.BOUNDARY_PROBLEMS``) with their own. Scattered nodes
refined in the spacing from several seeds, solved by every method of :data:`METHODS` on the
same nodes (SSPH with the default flux rows, both kernels; FEM P1 and P2; the SSPH flux-row
ablation) and measured by one step (``studies._measure.measure``). Tables and rates are of
the mean over the seeds. Writes ``boundary_conditions.csv``, ``boundary_conditions.md`` and
``figures/boundary_conditions_*.png`` into ``--out`` (``reports/`` by default).
"""

import functools
import sys
from dataclasses import dataclass, replace

import numpy as np
import pandas as pd

import sspheat
from sspheat import domains, problems
from sspheat.equations.conditions import Convection, HeatFlux

from . import _measure
from ._common import (check_case_count, check_spacing_nodes, failure_lines, file_stem, finished,
                      fitted_rate, fmt, markdown_table, measured_rows, nodal_errors, p1_ratios,
                      palette, parse_problems, prepare_out, rate_text, run_cases, run_header,
                      save_figure, staged_output, study_parser, verdict, write_csv, write_text)
from .geometry import parse_seeds, parse_spacings

DEFAULT_FORMULA = "exp(x*y)*sin(y)"
"""The default manufactured solution (smooth and not separable on every domain here)."""
DOMAINS = {"square": lambda: domains.rectangle(1.0, 1.0), "disc": lambda: domains.disc(1.0),
           "annulus": lambda: domains.annulus(0.5, 1.0)}
"""The domains of the manufactured problems: tags bottom, right, top, left; circle; inner,
outer."""
CONDUCTIVITY = 2.0
"""k of the heat-flux and convection conditions (not 1, so that k enters the data)."""
FILM = 2.0
"""h of the convection conditions (Biot number h L / k = 1 on the unit square)."""
D, N, Q, C = "dirichlet", "neumann", "flux", "convection"
SETUPS = {
    ("square", "insulated"): {"left": D, "bottom": D, "right": N, "top": N},
    ("square", "flux"): {"bottom": D, "right": Q, "top": Q, "left": Q},
    ("square", "convection"): {"bottom": C, "right": C, "top": C, "left": C},
    ("square", "mixed"): {"left": D, "bottom": N, "right": Q, "top": C},
    ("disc", "convection"): {"circle": C},
    ("annulus", "insulated"): {"inner": D, "outer": N},
    ("annulus", "flux"): {"outer": D, "inner": Q},
    ("annulus", "convection"): {"inner": D, "outer": C},
    ("annulus", "mixed"): {"inner": Q, "outer": C},
    ("square", "dirichlet"): {"bottom": D, "right": D, "top": D, "left": D},
    ("disc", "dirichlet"): {"circle": D},
    ("annulus", "dirichlet"): {"inner": D, "outer": D},
}
"""The manufactured problems' conditions, ``(domain, kind) -> {tag: condition kind}``:
Dirichlet; Neumann (dT/dn = g, the insulated edge with data); a heat flux
(``HeatFlux(q, k)``, q = k dT/dn); convection (``Convection(h, T_inf, k)``, T_inf = T +
(k / h) dT/dn). The disc has one boundary tag: alone a Neumann or flux condition there leaves
the temperature level free (a singular problem), so the disc has convection only. The
all-Dirichlet setups are the reference: what the same formula gives on the same nodes without
flux conditions (not judged by the goals)."""
BENCHMARKS = {"insulated_pipe": ("annulus", "convection"), "convective_plate": ("plate", "mixed")}
"""The exact benchmarks, each with its domain and kind of conditions (its own conditions:
inner wall T_in, outer convecting; base held, one edge convecting, two insulated)."""
SMOOTH_BENCHMARKS = ("insulated_pipe",)
"""The benchmarks whose solution is smooth (the convective plate's gradient jumps at the
corner where the hot base meets the cooled edge)."""
DEFAULT_PROBLEMS = (f"mms:{DEFAULT_FORMULA}", *BENCHMARKS)
METHODS = ("ssph-rsgf", "ssph-rgf", "fem-P1", "fem-P2",
           *_measure.FLUX_ROW_METHODS[1:])
"""The methods run on every node set: SSPH (both kernels, default flux rows), FEM P1 and P2,
and the ablation entries (RSGF with the other flux rows)."""
ABLATION = _measure.FLUX_ROW_METHODS
SSPH_METHODS = ("ssph-rsgf", "ssph-rgf")
DEFAULT_SPACINGS = (0.1, 0.0707, 0.05, 0.0354)
"""A factor sqrt 2 apart: about 100 to 2,300 nodes per node set."""
QUICK_SPACINGS = (0.1, 0.0707)
SEEDS = 3
QUICK_SEEDS = 2
MAX_CASES = 300
"""The most node sets (setup, spacing, seed) one run takes; the default has 168."""
MAX_CASE_NODES = 50_000
"""Most nodes per node set (six methods on each stay within a minute)."""
MAP_SPACING = 0.05
"""Spacing of the error maps."""
MAP_SETUPS = (("insulated_pipe", "annulus", "convection"), (None, "annulus", "mixed"),
              (None, "square", "mixed"), (None, "disc", "convection"))
"""The setups drawn in the error maps (None: the first manufactured problem of the run)."""
RATE_GOAL = 1.8
"""Issue 10: SSPH's rate in N^(-1/2) on smooth problems with insulated, flux or convective
edges."""
ERRORS = {"l2_nodal_percent": "Eq. (15) (%)", "l2_continuous": "continuous L2"}
KEYS = ["problem", "domain", "conditions", "method", "spacing"]
"""The columns that name a case up to its seed."""
COLUMNS = (KEYS + ["seed", "nodes", "boundary_nodes", "flux_nodes"]
           + list(_measure.ROW_COLUMNS) + ["failure"])
INTEGER_COLUMNS = ("seed", "nodes", "boundary_nodes", "flux_nodes", "dofs", "iterations",
                   "grown_nodes")
COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown")


MANUFACTURED_KIND = {D: D, N: N, Q: N, C: ("robin", FILM / CONDUCTIVITY)}
"""The kind ``sspheat.problems.manufactured`` derives each condition from."""


def _heat_form(kind, condition):
    """The heat-flux or convection form of a manufactured Neumann or Robin condition."""
    if kind == Q:   # k dT/dn = q
        return HeatFlux(lambda x, y: CONDUCTIVITY * condition.data(x, y), CONDUCTIVITY)
    # dT/dn + alpha T = g with alpha = h / k is -k dT/dn = h (T - T_inf) with T_inf = g / alpha
    return Convection(FILM, lambda x, y: condition.data(x, y) / condition.alpha, CONDUCTIVITY)


@functools.lru_cache(maxsize=64)
def setup_problem(problem, domain, conditions):
    """The problem of one setup: a benchmark by name, or ``mms:EXPR`` on ``domain`` with the
    conditions :data:`SETUPS` gives ``(domain, conditions)`` (cached: sympy takes about a
    second to derive a manufactured problem)."""
    if problem in BENCHMARKS:
        return problems.get_problem(problem)
    kinds = SETUPS[domain, conditions]
    p = problems.get_problem(problem, domain=DOMAINS[domain](),
                             boundary={t: MANUFACTURED_KIND[k] for t, k in kinds.items()})
    boundary = {t: (c if kinds[t] in (D, N) else _heat_form(kinds[t], c))
                for t, c in p.boundary.items()}
    return replace(p, boundary=boundary)


def setups_of(problem_names):
    """``(problem, domain, conditions)`` of every setup of the run, in order."""
    setups = []
    for name in problem_names:
        if name in BENCHMARKS:
            setups.append((name, *BENCHMARKS[name]))
        else:
            setups += [(name, d, c) for d, c in SETUPS]
    return setups


@dataclass(frozen=True)
class Case:
    """One node set of one setup; every method runs on it."""

    problem: str
    domain: str
    conditions: str
    spacing: float
    seed: int
    methods: tuple

    def columns(self, method):
        return dict(problem=self.problem, domain=self.domain, conditions=self.conditions,
                    method=method, spacing=self.spacing, seed=self.seed)


def make_nodes(problem, spacing, seed):
    return sspheat.scattered_nodes(problem.domain, spacing, seed=seed)


def flux_nodes(problem, nodes):
    """Boundary nodes whose tag carries a Neumann or Robin condition."""
    flux_tags = [t for t, c in problem.boundary.items() if c.kind != "dirichlet"]
    return int(np.isin(nodes.tags[nodes.boundary], flux_tags).sum())


def run_case(case):
    """The rows of one node set, one per method; a method that raises gives a failure row."""
    problem = setup_problem(case.problem, case.domain, case.conditions)
    nodes = make_nodes(problem, case.spacing, case.seed)
    size = dict(nodes=len(nodes), boundary_nodes=int(nodes.boundary.sum()),
                flux_nodes=flux_nodes(problem, nodes))
    return measured_rows(problem, nodes, case.methods, case.columns, size)


def study_cases(setups, spacings, methods, seeds):
    return [Case(*s, h, seed, tuple(methods)) for s in setups for h in spacings
            for seed in range(seeds)]


def run_study(setups, spacings, methods, seeds, jobs=1):
    """All rows, one per node set and method (:data:`COLUMNS`); failures are rows."""
    cases = study_cases(setups, spacings, methods, seeds)
    rows = []
    for case, result in zip(cases, run_cases(run_case, cases, jobs, "boundary conditions")):
        rows += ([dict(case.columns(m), **result) for m in case.methods]
                 if isinstance(result, dict) else result)
    return pd.DataFrame(rows, columns=COLUMNS).astype({c: "Int64" for c in INTEGER_COLUMNS})


def mean_over_seeds(frame):
    """One row per case up to its seed: the mean of every number over the seeds. A case
    fails if any seed failed (its failure names them): it enters no table value or rate."""
    numbers = [c for c in COLUMNS if c not in KEYS + ["seed", "solver", "failure"]]
    rows = []
    for key, group in frame.groupby(KEYS, sort=False):
        row = dict(zip(KEYS, key))
        row.update({c: pd.to_numeric(group[c], errors="coerce").astype(float).mean()
                    for c in numbers})
        failed = group[group.failure.notna()]
        if len(failed):
            seeds = ", ".join(str(s) for s in failed.seed)
            row["failure"] = f"failed for seed(s) {seeds} of {len(group)}: {failed.failure.iloc[0]}"
        rows.append(row)
    return pd.DataFrame(rows, columns=[c for c in COLUMNS if c not in ("seed", "solver")])


SETUP_KEYS = ["problem", "domain", "conditions"]


def setup_rate(group, error):
    """Rate of ``error`` in N^(-1/2) over one setup and method (means over the seeds): a
    least-squares fit over every finished spacing but the coarsest when there are 3 or more;
    NaN with fewer than 2 finished or a node count given twice."""
    group = group.sort_values("spacing", ascending=False)
    fit = finished(group.iloc[1:] if len(group) >= 3 else group)
    return fitted_rate(fit.nodes.astype(float) ** -0.5, fit[error].astype(float))


def rate_table(mean):
    rows = [dict(zip(SETUP_KEYS + ["method"], key), **{e: setup_rate(g, e) for e in ERRORS})
            for key, g in mean.groupby(SETUP_KEYS + ["method"], sort=False)]
    return pd.DataFrame(rows, columns=SETUP_KEYS + ["method", *ERRORS])


def select(frame, setup, method=None):
    hit = (frame.problem == setup[0]) & (frame.domain == setup[1]) & (frame.conditions == setup[2])
    return frame[hit & (frame.method == method)] if method else frame[hit]


def rate_of(rates, setup, method, error="l2_nodal_percent"):
    hit = select(rates, setup, method)
    return float(hit[error].iloc[0]) if len(hit) else float("nan")


def monotone(mean, setup, method, error="l2_nodal_percent"):
    """True if every spacing finished and the errors decrease at every refinement."""
    sub = select(mean, setup, method).sort_values("nodes")
    return (len(sub) >= 2 and sub.failure.isna().all()
            and bool(np.all(np.diff(sub[error].to_numpy(float)) < 0)))


def setup_label(setup):
    problem, domain, conditions = setup
    return problem if problem in BENCHMARKS else f"{problem} on the {domain}, {conditions}"


def is_smooth(setup):
    return setup[0] in SMOOTH_BENCHMARKS or setup[0] not in BENCHMARKS


def goal_rows(mean, rates, setups, methods):
    """The goal table's rows of ``setups`` and the number of (setup, method) pairs meeting
    both goals."""
    rows, met_count = [], 0
    for s in setups:
        for m in methods:
            rate, ratios = rate_of(rates, s, m), p1_ratios(select(mean, s), m)
            down = monotone(mean, s, m)
            rate_met = down and np.isfinite(rate) and rate >= RATE_GOAL
            error_met = ratios.size > 0 and ratios.max() <= 1.0
            met_count += rate_met and error_met
            rows.append([setup_label(s), m,
                         f"{rate_text(rate)} ({rate_text(rate_of(rates, s, m, 'l2_continuous'))})",
                         "yes" if down else "no", verdict(rate_met),
                         f"{ratios.min():.2f}–{ratios.max():.2f}" if ratios.size else "—",
                         verdict(error_met)])
    return rows, met_count


def goal_lines(mean, rates, setups):
    """Issue 10's goals, judged per setup and SSPH method from the measured numbers."""
    methods = [m for m in SSPH_METHODS if m in set(mean.method)]
    judged = [s for s in setups if is_smooth(s) and s[2] != "dirichlet"]
    reference = [s for s in setups if s[2] == "dirichlet"]
    lines = ["## Goals of issue 10, as measured", "",
             f"*SSPH converges monotonically at rate ≥ {RATE_GOAL} on smooth problems with "
             "insulated, flux or convective edges, and its Eq. (15) error is at most FEM P1's "
             "on the same nodes, the insulated pipe included.* Judged on every smooth setup "
             "(the manufactured ones and the insulated pipe; the convective plate is not "
             "smooth and is reported below without a goal), from the means over the seeds: "
             "*rate* is the fitted Eq. (15) rate in N^(-1/2) (continuous L2 in brackets), "
             "*monotone* whether the error fell at every refinement, *SSPH / P1* the range of "
             "the ratio of the Eq. (15) errors over the spacings.", ""]
    if not methods or "fem-P1" not in set(mean.method):
        return lines + ["Not judged: the run has no SSPH or no FEM P1 method.", ""]
    header = ["setup", "method", "rate", "monotone", "rate goal", "SSPH / P1", "error goal"]
    rows, met_count = goal_rows(mean, rates, judged, methods)
    lines += markdown_table(header, rows) + [""]
    lines += [f"Both goals met in {met_count} of {len(rows)} (setup, method) pairs. A rate is "
              "fitted only from finished spacings of distinct node counts; a dash is a rate "
              "that could not be fitted, and a goal without a rate is not met.", ""]
    if reference:
        rows, _ = goal_rows(mean, rates, reference, methods)
        lines += ["**Reference, not judged: the same formula with Dirichlet conditions on every "
                  "edge, on the same nodes.** Where SSPH / P1 is above 1 here too, the gap to "
                  "FEM P1 is not the flux rows' doing.", ""]
        lines += markdown_table(header, rows) + [""]
    return lines


def ablation_lines(mean, rates, setups):
    """Eq. (15) of the SSPH flux rows on each setup: per spacing, and the fitted rates."""
    methods = [m for m in ABLATION if m in set(mean.method)]
    if len(methods) < 2:
        return []
    names = [_measure.METHODS[m].flux_rows for m in methods]
    setups = [s for s in setups if s[2] != "dirichlet"]   # no flux rows: the three agree
    lines = ["## Ablation of the SSPH flux rows", "",
             "SSPH RSGF on the same nodes with each treatment of the Neumann and Robin nodes "
             "(``flux_rows`` of ``sspheat.solve_poisson``): *constrained* (the default: the "
             "gradient of a Taylor fit constrained by the PDE at the node), *ghost* (a "
             "fictitious node outside each flux node, which carries a PDE row and the boundary "
             "row), *plain* (the gradient of the one-sided order-2 fit). Eq. (15) in %, mean "
             "over the seeds; the last row of a setup is the fitted rate († where the errors do "
             "not fall at every refinement).", ""]
    rows = []
    for s in setups:
        sub = select(mean, s)
        for h, group in sub.groupby("spacing", sort=False):
            cells = [setup_label(s), f"{h:g}", str(int(group.nodes.iloc[0]))
                     if pd.notna(group.nodes.iloc[0]) else "—"]
            for m in methods:
                hit = group[group.method == m]
                cells.append("*failed*" if hit.failure.notna().any() else
                             fmt(hit.l2_nodal_percent.iloc[0], 2))
            rows.append(cells)
        rows.append([setup_label(s), "rate", ""] + [
            f"**{rate_text(rate_of(rates, s, m))}**{'' if monotone(mean, s, m) else ' †'}"
            for m in methods])
    lines += markdown_table(["setup", "h", "N", *names], rows) + [""]
    best = {n: 0 for n in names}
    for s in setups:
        errors = [finished(select(mean, s, m)).sort_values("nodes").l2_nodal_percent
                  for m in methods]
        finest = [e.iloc[-1] if len(e) else np.inf for e in errors]
        if np.isfinite(min(finest)):
            best[names[int(np.argmin(finest))]] += 1
    lines += ["Smallest Eq. (15) error at the finest finished spacing: "
              + ", ".join(f"*{n}* on {k} of {len(setups)} setups" for n, k in best.items())
              + ".", ""]
    return lines


def setup_table_lines(mean, rates, setup, figure):
    methods = list(dict.fromkeys(select(mean, setup).method))
    lines = [f"### {setup_label(setup)}", "", conditions_text(setup), ""]
    if figure:
        lines += [f"![{setup_label(setup)}](figures/{figure})", ""]
    for error, title in ERRORS.items():
        rows = []
        for h, group in select(mean, setup).groupby("spacing", sort=False):
            cells = [f"{h:g}", str(int(group.nodes.iloc[0])) if pd.notna(group.nodes.iloc[0])
                     else "—"]
            for m in methods:
                hit = group[group.method == m]
                cells.append("*failed*" if hit.failure.notna().any() else fmt(hit[error].iloc[0]))
            rows.append(cells)
        rows.append(["rate", ""] + [f"**{rate_text(rate_of(rates, setup, m, error))}**"
                                    for m in methods])
        lines += [f"**{title}**", ""] + markdown_table(["h", "N", *methods], rows) + [""]
    return lines


def conditions_text(setup):
    """The conditions of a setup, tag by tag, as the problem holds them."""
    problem = setup_problem(*setup)
    parts = []
    for tag, c in problem.boundary.items():
        name = type(c).__name__
        if isinstance(c, Convection):
            name += f" (h = {c.h:g}, k = {c.conductivity:g})"
        elif isinstance(c, HeatFlux):
            name += f" (k = {c.conductivity:g})"
        elif c.kind == "robin":
            name += f" (alpha = {c.alpha:g})"
        parts.append(f"{tag}: {name}")
    return "Conditions: " + "; ".join(parts) + "."


def _pyplot():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def plot_convergence(mean, frame, setup, path):
    """Eq. (15) and continuous L2 against N per method, bars spanning the seeds."""
    plt = _pyplot()
    sub = finished(select(mean, setup))
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.6))
    colours = palette(list(dict.fromkeys(mean.method)), COLOURS)
    for ax, error in zip(axes, ERRORS):
        for method, group in sub.groupby("method", sort=False):
            group = group.sort_values("nodes")
            style = "--" if method in ABLATION[1:] else "-"
            ax.loglog(group.nodes, group[error], marker="o", linestyle=style,
                      color=colours[method], label=method)
            seeds = finished(select(frame, setup, method)).groupby("spacing")[error]
            spread = seeds.agg(["min", "max"]).reindex(group.spacing)
            ax.vlines(group.nodes, spread["min"], spread["max"], color=colours[method],
                      alpha=0.6, lw=1.5)
        if len(sub):
            n = np.array([sub.nodes.min(), sub.nodes.max()], float)
            ax.loglog(n, sub[error].median() * (n / n[0]) ** -1.0, ":", color="0.5",
                      label="rate 2 (N^-1)")
        ax.set_xlabel("nodes N")
        ax.set_ylabel(ERRORS[error])
        ax.set_title(f"{setup_label(setup)}: {ERRORS[error]}", fontsize=9)
    save_figure(path, fig, axes, legend_size=7)


def plot_error_maps(setups, spacing, path):
    """|T_h - T| at the nodes of SSPH RSGF and FEM P1 side by side, flux nodes ringed."""
    from fem_reference import node_mesh

    plt = _pyplot()
    fig, axes = plt.subplots(len(setups), 2, squeeze=False, figsize=(9, 3.8 * len(setups)))
    for (ax_s, ax_f), setup in zip(axes, setups):
        problem = setup_problem(*setup)
        nodes = make_nodes(problem, spacing, 0)
        mesh = node_mesh(nodes, problem.domain)
        flux_tags = [t for t, c in problem.boundary.items() if c.kind != "dirichlet"]
        ring = nodes.boundary & np.isin(nodes.tags, flux_tags)
        errors = nodal_errors(problem, nodes, ("ssph-rsgf", "fem-P1"))
        top = max([e.max() for e in errors.values() if not isinstance(e, str)], default=1.0)
        for ax, (method, error) in zip((ax_s, ax_f), errors.items()):
            ax.set_aspect("equal")
            if isinstance(error, str):
                ax.set_title(f"{method}: failed", fontsize=9)
                ax.text(0.5, 0.5, error[:80], transform=ax.transAxes, ha="center", fontsize=7)
                continue
            image = ax.tripcolor(*mesh.p, mesh.t.T, error, shading="gouraud", vmin=0.0,
                                 vmax=top, cmap="viridis")
            ax.plot(*nodes.points[ring].T, "o", mfc="none", mec="white", ms=3, mew=0.6)
            fig.colorbar(image, ax=ax, shrink=0.8, label="|T_h − T| at the nodes")
            ax.set_title(f"{setup_label(setup)}\n{method}: max {error.max():.2e} "
                         f"({len(nodes)} nodes)", fontsize=8)
    save_figure(path, fig)


def map_setups(setups):
    """The setups of :data:`MAP_SETUPS` that this run has."""
    mms = next((s[0] for s in setups if s[0] not in BENCHMARKS), None)
    wanted = [(p or mms, d, c) for p, d, c in MAP_SETUPS]
    return [s for s in wanted if s in setups]


def report(frame, mean, rates, setups, out, figures, map_figure, seconds):
    lines = run_header("Boundary conditions: SSPH against FEM with insulated, flux and "
                       "convective edges", "boundary_conditions")
    seeds = sorted(int(v) for v in frame.seed.dropna().unique())
    lines += [
        f"Every setup on scattered (Poisson-disk) nodes from seed(s) {', '.join(map(str, seeds))}"
        f", refined in the spacing h; {len(frame)} cases (node sets × methods) in "
        f"{seconds:.0f} s. Manufactured problems: T = EXPR, source and boundary data derived "
        "symbolically (``sspheat.problems.manufactured``), on the unit square, the unit disc "
        f"and the annulus 0.5 < r < 1; heat flux and convection with k = {CONDUCTIVITY:g}, "
        f"h = {FILM:g} (their data derived from T). Benchmarks: the insulated pipe (annulus "
        "0.5–1, inner wall T = 1, outer wall convecting, h = 2, T_inf = 0) and the convective "
        "plate ([0, 1] × [0, 2], base T = 1, right edge convecting with h = 2, left and top "
        "insulated), exact solutions. SSPH: collocation at d = 2, nodal Dirichlet rows, the "
        "library's flux rows (constrained) unless named, stencils that fail refused. FEM: "
        "P1 and P2 on the Delaunay triangulation of the same nodes, Neumann and Robin "
        "conditions by facet forms.",
        "",
        "- **Eq. (15)** is the paper's nodal L2 error in percent, over all nodes.",
        "- **continuous L2** is the absolute error integrated by a degree-"
        f"{_measure.ERROR_INTORDER} rule on the triangulation of the nodes, each method with "
        "its own field (FEM its basis, SSPH its kernel estimate).",
        "- Rates are least-squares slopes of log error against log N^(-1/2) over every "
        "spacing but the coarsest, of the means over the seeds, from finished cases only.",
        "",
    ]
    lines += goal_lines(mean, rates, setups) + ablation_lines(mean, rates, setups)
    lines += failure_lines(frame, ["setup", "h", "seed", "method"],
                           lambda r: [setup_label((r.problem, r.domain, r.conditions)),
                                      f"{r.spacing:g}", r.seed, r.method])
    if map_figure:
        name, title = map_figure
        lines += ["## Error maps", "", f"**{title}**", "", f"![{title}](figures/{name})", ""]
    lines += ["## Every setup", ""]
    for s in setups:
        lines += setup_table_lines(mean, rates, s, figures.get(s))
    write_text(out / "boundary_conditions.md", "\n".join(lines))


def figure_name(setup):
    return f"boundary_conditions_{file_stem(setup[0])}_{setup[1]}_{setup[2]}.png"


def check_spacings(spacings, setups):
    """ValueError if a spacing does not fit a setup's domain or makes too many nodes."""
    for s in setups:
        domain = setup_problem(*s).domain
        for h in spacings:
            try:
                domain.check_spacing(np.array([h]))
            except ValueError as exc:
                raise ValueError(f"--spacings {h:g} on {setup_label(s)}: {exc}") from None
            check_spacing_nodes(domain.area, h, MAX_CASE_NODES,
                                f"--spacings {h:g} on {setup_label(s)}")


def main(argv=None):
    import time

    parser = study_parser("boundary_conditions", __doc__.split("\n")[0], jobs=True)
    parser.add_argument("--quick", action="store_true",
                        help=f"spacings {', '.join(map(str, QUICK_SPACINGS))} and "
                             f"{QUICK_SEEDS} seeds")
    parser.add_argument("--problems", default=",".join(DEFAULT_PROBLEMS),
                        help=f"comma-separated, each once, from: {', '.join(BENCHMARKS)}, or "
                             "mms:EXPR, a manufactured solution T = EXPR run on the unit square, "
                             "the unit disc and the annulus 0.5 < r < 1 with every set of "
                             f"conditions of each (default: {','.join(DEFAULT_PROBLEMS)})")
    parser.add_argument("--spacings", help="comma-separated spacings h of the scattered nodes, "
                        f"each once (default {','.join(map(str, DEFAULT_SPACINGS))})")
    parser.add_argument("--seeds", help=f"node sets per setup and spacing, from seeds 0, 1, ... "
                        f"(default {SEEDS}, {QUICK_SEEDS} with --quick)")
    args = parser.parse_args(argv)
    if args.spacings is not None and args.quick:
        parser.error("give --spacings or --quick, not both")
    try:
        names = parse_problems(args.problems, list(BENCHMARKS))
        setups = setups_of(names)
        spacings = (parse_spacings(args.spacings) if args.spacings is not None
                    else list(QUICK_SPACINGS if args.quick else DEFAULT_SPACINGS))
        seeds = (parse_seeds(args.seeds) if args.seeds is not None
                 else QUICK_SEEDS if args.quick else SEEDS)
        check_spacings(spacings, setups)
    except ValueError as exc:
        parser.error(str(exc))
    check_case_count(parser, len(study_cases(setups, spacings, (), seeds)), MAX_CASES,
                     "--problems, --spacings and --seeds")
    out = prepare_out(parser, args.out)
    detail = MAP_SPACING if MAP_SPACING in spacings else max(spacings)

    with staged_output(parser, out) as stage:
        start = time.perf_counter()
        frame = run_study(setups, spacings, METHODS, seeds, args.jobs)
        seconds = time.perf_counter() - start
        mean = mean_over_seeds(frame)
        rates = rate_table(mean)
        write_csv(stage / "boundary_conditions.csv", frame)   # data first: plots cannot lose them
        figures = {s: figure_name(s) for s in setups if not finished(select(mean, s)).empty}
        maps = map_setups(setups)
        map_figure = (("boundary_conditions_error_maps.png",
                       f"|T_h − T| at the nodes (seed 0, h = {detail:g}): SSPH RSGF (left) and "
                       "FEM P1 (right), one colour scale a row; the flux (Neumann and Robin) "
                       "nodes ringed") if maps else None)
        report(frame, mean, rates, setups, stage, figures, map_figure, seconds)
        for s, name in figures.items():
            plot_convergence(mean, frame, s, stage / "figures" / name)
        if maps:
            plot_error_maps(maps, detail, stage / "figures" / map_figure[0])
    print(f"wrote {out / 'boundary_conditions.md'}, {out / 'boundary_conditions.csv'} and "
          f"{len(figures) + bool(maps)} figures")
    failed = frame.failure.notna().sum()
    if failed:
        print(f"{failed} of {len(frame)} cases (node sets and methods) did not finish: listed in "
              f"{out / 'boundary_conditions.md'}", file=sys.stderr)


if __name__ == "__main__":
    # the main of the module as imported, not of this copy named __main__: the cases it
    # sends to Dask workers (--scheduler) then name functions and classes they can import
    import studies.boundary_conditions

    sys.exit(studies.boundary_conditions.main())
