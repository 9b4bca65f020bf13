"""Work-precision: error against unknowns and wall time, SSPH orders 2 and 4 against FEM P1-P3.

    python -m studies.work_precision --jobs 2   # the default study
    python -m studies.work_precision --quick    # three coarse levels a setup

Every setup of :data:`SETUPS` (a problem on a kind of nodes, refined over levels) is solved by
each of its methods (entries of ``studies._measure.METHODS``), one case per level and method,
and measured by one step (``studies._measure.measure``). The error is the relative continuous
L2 error ||T_h - T|| / ||T||, both by quadrature (each method with its own field, FEM on its
own mesh at degree 2p + 2); the work is the number of unknowns and the wall time of setup and
solve (not of measuring). Writes ``work_precision.csv``, ``work_precision.md`` and
``figures/work_precision_<setup>.png`` into ``--out`` (``reports/`` by default).
"""

import sys
from dataclasses import dataclass

import numpy as np
import pandas as pd

import sspheat

from . import _measure
from ._common import (cached_problem, check_case_count, failure_lines, finished, fitted_rate,
                      fmt, markdown_table, parse_names, prepare_out, rate_text, run_cases,
                      run_header, save_figure, staged_output, study_parser, verdict, write_csv,
                      write_text)

KERNELS = ("rsgf", "rgf")
ORDER2 = tuple(f"ssph-{k}" for k in KERNELS)
ORDER4 = tuple(f"ssph4-{k}" for k in KERNELS)
FORCING_METHODS = tuple(name for name, entry in _measure.METHODS.items()
                        if getattr(entry, "forcing", "nodal") != "nodal"
                        and entry.solver == "auto")
"""The SSPH entries that average the source (``forcing="cell"`` or ``"kernel"``); empty in a
build whose ``solve_poisson`` has no forcing modes (the report then says the forcing goal was
not checked)."""


@dataclass(frozen=True)
class Setup:
    """A problem on one kind of nodes, refined over levels, and the methods that solve it."""

    problem: str
    node_kind: str
    """``"grid"``: ``sspheat.uniform_grid(n, 2n - 1)`` of [0, 1] x [0, 2] (square cells);
    ``"scattered"``: ``sspheat.scattered_nodes`` of the problem's domain at spacing h."""
    smooth: bool
    methods: tuple
    levels: tuple
    quick_levels: tuple
    title: str


GRID_LEVELS = (9, 17, 33, 65, 129)
"""Nodes along x of the grids (2n - 1 along y): 153 to 33,153 nodes."""
QUICK_GRID_LEVELS = (5, 9, 17)
SCATTERED_LEVELS = (0.1, 0.05, 0.025, 0.0125)
"""Spacings of the scattered nodes of the unit disc: about 340 to 20,000 nodes."""
QUICK_SCATTERED_LEVELS = (0.2, 0.1, 0.05)
SEED = 0
"""Seed of the scattered nodes: the same run gives the same nodes."""
SMOOTH_PROBLEM = "mms:exp(x*y)*sin(y)"
"""The issue's smooth non-separable problem T = e^(xy) sin y on [0, 1] x [0, 2]."""
SETUPS = {
    "rectangle": Setup(SMOOTH_PROBLEM, "grid", True,
                       (*ORDER2, *ORDER4, "fem-tensor-P1", "fem-tensor-P2", "fem-tensor-P3"),
                       GRID_LEVELS, QUICK_GRID_LEVELS,
                       "T = e^(xy) sin y on [0, 1] x [0, 2], uniform grids"),
    "disc": Setup("disc_exp_xy", "scattered", True,
                  (*ORDER2, *ORDER4, "fem-P1", "fem-P2", "fem-P3"),
                  SCATTERED_LEVELS, QUICK_SCATTERED_LEVELS,
                  "T = e^(xy) on the unit disc, scattered nodes (seed 0)"),
    # P3 is left out where the source is not smooth: T is C1 with a jump or kink in its second
    # derivatives on a circle, which limits P2 and P3 alike
    **{name: Setup(name, "grid", False,
                   (*ORDER2, *FORCING_METHODS, "ssph4-rsgf", "fem-tensor-P1", "fem-tensor-P2"),
                   GRID_LEVELS, QUICK_GRID_LEVELS, f"{name}: {what}, uniform grids")
       for name, what in (("disc_jump", "p jumps from 1 to 0 across a circle"),
                          ("disc_kink", "p has a kink on a circle"))},
}
"""The setups of the study, by name."""
TARGETS = (1e-4, 1e-6, 1e-8)
"""The relative errors of the "to reach" table."""
ORDER4_RATE_GOAL = 3.8
PRECISION_GOAL = 1e-6
"""Issue 11: order-4 SSPH reaches this relative error with fewer DOFs and less time than P2."""
FORCING_RATE_GOAL = 1.8
FORCING_PROBLEM = "disc_jump"
MAX_CASES = 200
COLUMNS = (["setup", "problem", "node_kind", "method", "label", "level", "nodes",
            "relative_l2", "norm_l2"] + list(_measure.ROW_COLUMNS) + ["failure"])
INTEGER_COLUMNS = ("nodes", "dofs", "iterations", "grown_nodes")


def level_label(setup, level):
    """A level as the report names it: ``"33x65"`` for a grid, ``"h = 0.05"`` else.

    >>> level_label(SETUPS["rectangle"], 33), level_label(SETUPS["disc"], 0.05)
    ('33x65', 'h = 0.05')
    """
    return f"{level}x{2 * level - 1}" if setup.node_kind == "grid" else f"h = {level:g}"


def make_nodes(setup, level):
    """The problem and node set of one level of a setup."""
    problem = cached_problem(setup.problem)
    if setup.node_kind == "grid":
        return problem, sspheat.uniform_grid(level, 2 * level - 1, 1.0, 2.0)
    return problem, sspheat.scattered_nodes(problem.domain, level, seed=SEED)


@dataclass(frozen=True)
class Case:
    setup: str
    level: float
    method: str

    def columns(self):
        """The columns that say which case a row is: known before it runs, or fails."""
        setup = SETUPS[self.setup]
        return dict(setup=self.setup, problem=setup.problem, node_kind=setup.node_kind,
                    method=self.method, label=_measure.METHODS[self.method].label,
                    level=level_label(setup, self.level))


def run_case(case):
    """One method on one level: the measured columns and the relative continuous L2 error
    (over ||T||_L2 by the same quadrature)."""
    problem, nodes = make_nodes(SETUPS[case.setup], case.level)
    result = _measure.solve(case.method, problem, nodes)
    quadrature = _measure.quadrature_of(result, nodes, problem.domain)
    row = _measure.measure(problem, nodes, result, quadrature)
    norm = quadrature.l2_error(np.zeros(len(quadrature.points)), problem)
    return dict(row, nodes=len(nodes), norm_l2=norm, relative_l2=row["l2_continuous"] / norm)


def study_cases(setup_names, quick):
    return [Case(name, level, method) for name in setup_names
            for level in (SETUPS[name].quick_levels if quick else SETUPS[name].levels)
            for method in SETUPS[name].methods]


def run_study(setup_names, quick=False, jobs=1):
    """Every case's row, as a data frame with :data:`COLUMNS`; failed cases are rows."""
    cases = study_cases(setup_names, quick)
    results = run_cases(run_case, cases, jobs, "work_precision")
    frame = pd.DataFrame([dict(c.columns(), **r) for c, r in zip(cases, results)],
                         columns=COLUMNS)
    return frame.astype({c: "Int64" for c in INTEGER_COLUMNS})


def to_reach(cost, error, target):
    """The cost (DOFs or seconds) at which ``error`` first falls to ``target``.

    ``cost`` and ``error`` are the measured cases of one method, in the order of refinement.
    Between the last case above the target and the first at or below it, log cost is
    interpolated linearly in log error (exact for a power law error = C cost^-k); nothing is
    extrapolated. Returns ``(value, how)``: ``how`` is ``"interpolated"``, ``"coarsest"`` (the
    first case is already at or below the target: value is its cost, an upper bound), or
    ``"not reached"`` (value NaN: no case reached it).

    >>> dofs = np.array([100.0, 400.0, 1600.0])
    >>> value, how = to_reach(dofs, 1e-2 * (dofs / 100) ** -2.0, 1e-4)
    >>> round(value, 6), how
    (1000.0, 'interpolated')
    >>> to_reach(dofs, [1e-2, 1e-3, 1e-4], 1e-6)
    (nan, 'not reached')
    """
    cost, error = np.asarray(cost, float), np.asarray(error, float)
    if cost.shape != error.shape or cost.ndim != 1:
        raise ValueError(f"cost and error must be 1-D of one length, got shapes {cost.shape} "
                         f"and {error.shape}")
    if not (np.all(np.isfinite(error)) and np.all(error > 0) and np.all(cost > 0)):
        raise ValueError("to_reach takes the finished cases only: positive, finite costs and "
                         "errors")
    below = np.flatnonzero(error <= target)
    if below.size == 0:
        return float("nan"), "not reached"
    i = int(below[0])
    if i == 0:
        return float(cost[0]), "coarsest"
    le, lc = np.log(error[i - 1:i + 1]), np.log(cost[i - 1:i + 1])
    return float(np.exp(lc[0] + (np.log(target) - le[0]) * (lc[1] - lc[0]) / (le[1] - le[0]))), \
        "interpolated"


def reach_text(value, how, unit=""):
    """A cell of the "to reach" table.

    >>> reach_text(1234.5, "interpolated"), reach_text(153.0, "coarsest")
    ('1.23e+03', '≤ 1.53e+02 (coarsest)')
    >>> reach_text(float("nan"), "not reached")
    'not reached'
    """
    if how == "not reached":
        return how
    text = f"{value:.3g}{unit}" if unit else fmt(value, 2)
    return f"≤ {text} (coarsest)" if how == "coarsest" else text


def series(frame, setup, method):
    """The finished cases of one method in one setup, coarsest first."""
    sub = finished(frame[(frame.setup == setup) & (frame.method == method)])
    return sub.sort_values("nodes")


def reach_table(frame):
    """One row per setup, method and target: DOFs and seconds to reach it (:func:`to_reach`)."""
    rows = []
    for setup in dict.fromkeys(frame.setup):
        for method in dict.fromkeys(frame[frame.setup == setup].method):
            s = series(frame, setup, method)
            for target in TARGETS:
                row = dict(setup=setup, method=method, target=target)
                if s.empty:
                    row.update(dofs=np.nan, dofs_how="not reached", seconds=np.nan,
                               seconds_how="not reached")
                else:
                    error = s.relative_l2.to_numpy(float)
                    for key, cost in (("dofs", s.dofs), ("seconds", s.total_seconds)):
                        row[key], row[f"{key}_how"] = to_reach(cost.to_numpy(float), error, target)
                rows.append(row)
    return pd.DataFrame(rows)


def rate_table(frame):
    """The fitted rate of each setup's methods: relative L2 error against N^(-1/2) (N the
    nodes), over the finished cases of every level but the setup's coarsest."""
    rows = []
    for setup in dict.fromkeys(frame.setup):
        sub = frame[frame.setup == setup]
        coarsest = sub.nodes.min()
        for method in dict.fromkeys(sub.method):
            s = series(frame, setup, method)
            s = s[s.nodes > coarsest]
            rows.append(dict(setup=setup, method=method, cases=len(s),
                             rate=fitted_rate(s.nodes.to_numpy(float) ** -0.5,
                                              s.relative_l2.to_numpy(float))))
    return pd.DataFrame(rows, columns=["setup", "method", "cases", "rate"])


def _rate(rates, setup, method):
    hit = rates[(rates.setup == setup) & (rates.method == method)].rate
    return float(hit.iloc[0]) if len(hit) else float("nan")


def _reach(reach, setup, method, target):
    hit = reach[(reach.setup == setup) & (reach.method == method)
                & np.isclose(reach.target, target)]
    return hit.iloc[0] if len(hit) else None


def fem_of(setup, element):
    """The FEM method of ``element`` in a setup, or None."""
    for name in SETUPS[setup].methods:
        entry = _measure.METHODS[name]
        if entry.kind == "fem" and entry.variant == element:
            return name
    return None


def order4_rate_goal(frame, rates):
    """Goal: every order-4 entry converges at >= 3.8 on each smooth setup that ran."""
    setups = [s for s in dict.fromkeys(frame.setup) if SETUPS[s].smooth]
    measured = [(s, m, _rate(rates, s, m)) for s in setups for m in ORDER4
                if m in SETUPS[s].methods]
    if not measured:
        return ["- Order-4 SSPH rate ≥ 3.8 on smooth problems: **not checked** (no smooth "
                "setup in this run)."]
    met = all(np.isfinite(r) and r >= ORDER4_RATE_GOAL for *_, r in measured)
    kinds = sorted({SETUPS[s].node_kind for s in setups})
    return [f"- Order-4 SSPH rate ≥ {ORDER4_RATE_GOAL} on smooth problems ({' and '.join(kinds)} "
            f"nodes): {verdict(met)}: " + ", ".join(f"{s} {m} {rate_text(r)}"
                                                     for s, m, r in measured) + "."]


def precision_goal(frame, reach):
    """Goal: order-4 SSPH reaches 1e-6 with fewer DOFs and less time than FEM P2."""
    lines, verdicts = [], []
    for setup in (s for s in dict.fromkeys(frame.setup) if SETUPS[s].smooth):
        p2 = fem_of(setup, "P2")
        fem = _reach(reach, setup, p2, PRECISION_GOAL)
        for method in ORDER4:
            ssph = _reach(reach, setup, method, PRECISION_GOAL)
            if ssph is None or fem is None:
                continue
            parts, ok = [], True
            for key, word in (("dofs", "DOFs"), ("seconds", "s")):
                mine, theirs = ssph[key], fem[f"{key}"]
                # a cost known only as an upper bound ("coarsest") cannot be said to be
                # larger than another's; one that was not reached is larger than any reached
                if ssph[f"{key}_how"] == "not reached":
                    better = False
                elif fem[f"{key}_how"] == "not reached":
                    better = True
                elif fem[f"{key}_how"] == "coarsest":
                    better = ssph[f"{key}_how"] == "coarsest" and mine < theirs
                else:
                    better = mine < theirs
                ok &= better
                parts.append(f"{reach_text(mine, ssph[f'{key}_how'])} against "
                             f"{reach_text(theirs, fem[f'{key}_how'])} {word}")
            verdicts.append(ok)
            lines.append(f"{setup} {method} vs {p2}: {'; '.join(parts)}")
    if not verdicts:
        return [f"- Order-4 SSPH reaches {PRECISION_GOAL:g} with fewer DOFs and less wall time "
                "than FEM P2: **not checked** (no smooth setup with both in this run)."]
    return [f"- Order-4 SSPH reaches {PRECISION_GOAL:g} with fewer DOFs and less wall time than "
            f"FEM P2 on the same domain: {verdict(all(verdicts))}: " + "; ".join(lines) + "."]


def finest_error(frame, setup, method):
    """The relative L2 error on the setup's finest level, NaN if the method did not finish it."""
    sub = frame[frame.setup == setup]
    at = finished(sub[(sub.method == method) & (sub.nodes == sub.nodes.max())])
    return float(at.relative_l2.iloc[0]) if len(at) else float("nan")


def forcing_goal(frame, rates):
    """Goal: on disc_jump, the best averaging's error is at most FEM P1's on the finest grid,
    and its rate is >= 1.8."""
    title = (f"- Forcing goal on {FORCING_PROBLEM} (the best averaging at most FEM P1's error "
             f"on the finest grid, rate ≥ {FORCING_RATE_GOAL})")
    if FORCING_PROBLEM not in set(frame.setup):
        return [f"{title}: **not checked** ({FORCING_PROBLEM} was not run)."]
    averaged = [m for m in SETUPS[FORCING_PROBLEM].methods if m in FORCING_METHODS]
    if not averaged:
        return [f"{title}: **not checked**: this build's studies._measure.METHODS has no "
                "averaged-forcing entry (forcing='cell' or 'kernel'), so only nodal forcing ran."]
    errors = {m: finest_error(frame, FORCING_PROBLEM, m) for m in averaged}
    done = {m: e for m, e in errors.items() if np.isfinite(e)}
    p1 = finest_error(frame, FORCING_PROBLEM, fem_of(FORCING_PROBLEM, "P1"))
    if not done or not np.isfinite(p1):
        return [f"{title}: **not checked** (no averaged case or no FEM P1 finished the finest "
                "grid)."]
    best = min(done, key=done.get)
    rate = _rate(rates, FORCING_PROBLEM, best)
    nodal = {m: (finest_error(frame, FORCING_PROBLEM, m), _rate(rates, FORCING_PROBLEM, m))
             for m in ORDER2}
    met = done[best] <= p1 and np.isfinite(rate) and rate >= FORCING_RATE_GOAL
    return [f"{title}: {verdict(met)}: best averaging {best} {fmt(done[best], 2)} (rate "
            f"{rate_text(rate)}) against FEM P1 {fmt(p1, 2)}, ratio {done[best] / p1:.2f}; nodal "
            "forcing " + ", ".join(f"{m} {fmt(e, 2)} (rate {rate_text(r)})"
                                   for m, (e, r) in nodal.items()) + "."]


def setup_lines(frame, reach, rates, setup):
    """A setup's section: the "to reach" table and the rates."""
    s = SETUPS[setup]
    sub = frame[frame.setup == setup]
    levels = ", ".join(dict.fromkeys(sub.level))
    lines = [f"## {setup}: {s.title}", "", f"Levels: {levels}.", ""]
    header = ["method", "rate"] + [f"{what} to {t:g}" for t in TARGETS for what in ("DOFs", "s")]
    rows = []
    for method in dict.fromkeys(sub.method):
        cells = [method, rate_text(_rate(rates, setup, method))]
        for target in TARGETS:
            r = _reach(reach, setup, method, target)
            cells += [reach_text(r.dofs, r.dofs_how), reach_text(r.seconds, r.seconds_how)]
        rows.append(cells)
    lines += markdown_table(header, rows) + [""]
    measured = [[r.method, r.level, r.dofs, fmt(r.relative_l2), fmt(r.l2_nodal_percent / 100),
                 f"{r.total_seconds:.3g}", r.solver] for r in finished(sub).itertuples()]
    lines += ["<details><summary>measured cases</summary>", ""]
    lines += markdown_table(["method", "level", "DOFs", "relative L2", "Eq. (15) / 100", "s",
                             "solver"], measured) + ["", "</details>", ""]
    return lines


def report(frame, reach, rates, out, figures):
    lines = run_header("Work-precision: SSPH orders 2 and 4 against FEM P1, P2, P3",
                       "work_precision")
    forcing = ", ".join(FORCING_METHODS) or "none in this build"
    lines += [
        "Each setup is refined over its levels; every method solves every level once (one case). "
        "**Error**: the relative continuous L2 error ||T_h − T|| / ||T||, both integrated by "
        "the same quadrature: FEM on its own mesh at degree 2p + 2 (8 for P3), SSPH on the "
        f"triangulation of its nodes at degree {_measure.ERROR_INTORDER}, with its own kernel "
        "estimate. **DOFs**: unknowns of the linear system (SSPH: the nodes; FEM Pk: the "
        "vertices, edge and cell DOFs of its mesh of the same nodes). **Seconds**: wall time of "
        "setup and solve (SSPH: stencils, weights, assembly, solve; FEM: mesh, basis, assembly, "
        "solve), not of measuring, once per case on a machine that other work shares: read them "
        "to a factor of about 2.",
        "",
        "- SSPH order 2: the paper's d = 2; order 4: its default support (d = 2.5, supports "
        "grown where a stencil is not sound, see docs/orders.md); both kernels. Averaged "
        f"forcing entries: {forcing}.",
        "- **To reach** a target: log DOFs (and log seconds) interpolated linearly in log error "
        "between the last measured case above the target and the first at or below it (exact "
        "for a power law); never extrapolated: *not reached* where no case reached it, "
        "*≤ x (coarsest)* where the coarsest case already did.",
        "- **Rate**: least-squares slope of log relative L2 error against log N^(-1/2) (N the "
        "nodes, so the rate is in the node spacing), over the finished cases of every level but "
        "the coarsest.",
        "",
        "## Goals (issue 11)",
        "",
    ]
    lines += order4_rate_goal(frame, rates) + precision_goal(frame, reach)
    lines += forcing_goal(frame, rates) + [""]
    lines += failure_lines(frame, ["setup", "level", "method"],
                           lambda r: [r.setup, r.level, r.method])
    for setup in dict.fromkeys(frame.setup):
        lines += setup_lines(frame, reach, rates, setup)
        if setup in figures:
            lines += [f"![{setup}: error against DOFs and seconds](figures/{figures[setup]})", ""]
    write_text(out / "work_precision.md", "\n".join(lines))


def plot_setup(frame, setup, path):
    """Relative L2 error against DOFs (left) and seconds (right), a line per method."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(12, 4.6))
    for method in SETUPS[setup].methods:
        s = series(frame, setup, method)
        if s.empty:
            continue
        style = "--" if _measure.METHODS[method].kind == "fem" else "-"
        for ax, cost in zip(axes, ("dofs", "total_seconds")):
            ax.loglog(s[cost].astype(float), s.relative_l2, "o" + style, label=method, ms=4)
    for ax, xlabel in zip(axes, ("DOFs", "wall time of setup and solve (s)")):
        for target in TARGETS:
            ax.axhline(target, color="0.6", lw=0.8, ls=":")
        ax.set_xlabel(xlabel)
        ax.set_ylabel("relative L2 error")
        ax.set_title(f"{setup}: {SETUPS[setup].title}", fontsize=9)
    save_figure(path, fig, axes, legend_size=7)


def main(argv=None):
    parser = study_parser("work_precision", __doc__.split("\n")[0], jobs=True)
    parser.add_argument("--quick", action="store_true",
                        help="the three coarsest levels of each setup only")
    parser.add_argument("--setups", default=",".join(SETUPS),
                        help=f"comma-separated, each once, from: {', '.join(SETUPS)}")
    args = parser.parse_args(argv)
    try:
        names = parse_names(args.setups, list(SETUPS), "setup")
    except ValueError as exc:
        parser.error(str(exc))
    check_case_count(parser, len(study_cases(names, args.quick)), MAX_CASES, "--setups")
    out = prepare_out(parser, args.out)
    with staged_output(parser, out) as stage:
        frame = run_study(names, args.quick, args.jobs)
        write_csv(stage / "work_precision.csv", frame)   # data first: plots cannot lose them
        reach, rates = reach_table(frame), rate_table(frame)
        figures = {s: f"work_precision_{s}.png" for s in names
                   if not finished(frame[frame.setup == s]).empty}
        report(frame, reach, rates, stage, figures)
        for setup, name in figures.items():
            plot_setup(frame, setup, stage / "figures" / name)
    print(f"wrote {out / 'work_precision.md'}, {out / 'work_precision.csv'} and "
          f"{len(figures)} figures")
    failed = int(frame.failure.notna().sum())
    if failed:
        print(f"{failed} of {len(frame)} cases did not finish: listed in "
              f"{out / 'work_precision.md'}", file=sys.stderr)


if __name__ == "__main__":
    # the main of the module as imported, not of this copy named __main__: the cases it
    # sends to Dask workers (--scheduler) then name functions and classes they can import
    import studies.work_precision

    sys.exit(studies.work_precision.main())
