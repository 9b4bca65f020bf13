"""SSPH against FEM on the same scattered nodes of general domains: errors, rates and goals.

    python -m studies.geometry --jobs 2   # the full default study: 128 node sets, about 5 min
    python -m studies.geometry --quick    # two coarse spacings and 2 seeds: about a minute

Every problem of :data:`STUDY_PROBLEMS` (Example 1 and ``sspheat.problems.DOMAIN_PROBLEMS``)
on scattered nodes of its domain, uniform and graded (:func:`graded_spacing`), each from
several seeds, refined in the spacing, solved by every method of ``studies._measure.NODE_SET_METHODS``
on the same nodes and measured by one step (``studies._measure.measure``); tables and rates
are of the mean over the seeds, and the spread over the seeds is reported beside them. Also
compares the two spacing rules of ``sspheat.NodeSet`` on the same nodes. Writes
``geometry.csv``, ``geometry_spacing_rules.csv``, ``geometry.md``
and ``figures/geometry_*.png`` into ``--out`` (``reports/`` by default).
"""

import math
import sys
from dataclasses import dataclass

import numpy as np
import pandas as pd

import sspheat
from fem_reference import node_mesh
from sspheat import problems

from . import _measure
from ._common import (MMS_HELP, cached_problem, check_case_count, check_spacing_nodes,
                      describe_failure, failure_lines, file_stem, finished, fitted_rate, fmt,
                      markdown_table, measured_rows, nodal_errors, p1_ratios, palette, parse_names,
                      parse_problems, prepare_out, rate_text, run_cases, run_header, save_figure,
                      staged_output, study_parser, verdict, write_csv, write_text, _items)

STUDY_PROBLEMS = (*problems.DOMAIN_PROBLEMS, "example1")
"""The problems on other domains, and Example 1 of the paper (its boundary data jump at its
two hot corners)."""
NODE_KINDS = ("uniform", "graded", "mesh")
"""Scattered nodes at a constant spacing, scattered nodes graded toward a focus, and the
vertices of a scikit-fem mesh (only where scikit-fem makes one of the domain: :data:`MESHES`)."""
DEFAULT_SPACINGS = (0.1, 0.0707, 0.05, 0.0354)
"""Base spacings h (a factor sqrt 2 apart): about 100 to 5,000 nodes per node set."""
QUICK_SPACINGS = (0.1, 0.0707)
MESH_LEVELS = (2, 3, 4, 5)
"""Refinements of the scikit-fem meshes: 41 to 2,113 vertices (disc), 65 to 3,201 (L-shape)."""
SMALL_MESH_LEVELS = (2, 3)
"""The refinements of a run with --quick or --spacings."""
MAX_CASE_NODES = 200_000
"""Most nodes per node set: FEM P2 and both SSPH kernels on each stay within minutes."""
NODES_FIGURE_LEVEL = 3
SEED = 0
"""Seed of the node sets drawn and of the spacing-rule comparison: the same run gives the
same nodes."""
SEEDS = 3
"""Scattered node sets per problem, kind and spacing, from seeds 0, 1, ...: their spread says
how much of a difference between two numbers is the nodes' chance."""
QUICK_SEEDS = 2
MAX_SEEDS = 10
MAX_CASES = 200
"""The most node sets (problem, kind, spacing, seed) one run takes. The default has 128
(5 problems x 2 scattered kinds x 4 spacings x 3 seeds, and 8 meshes): measured 5 min 20 s
with --jobs 2 on the project's 2-core machine shared with other runs (load 5 to 6), against
65-72 s for --quick (44 node sets)."""
GRADING_FOCUS = {
    "example1": ((0.0, 2.0), (1.0, 2.0)),   # the hot corners, where the boundary data jump
    "l_shape_corner": (0.0, 0.0),       # the re-entrant corner, where T is singular
    "annulus_smooth": (0.5, 0.0),       # a point of the inner circle
    "disc_exp_xy": (0.5 ** 0.5, 0.5 ** 0.5),   # where e^(xy) is largest on the circle
    "plate_hole_smooth": (0.75, 0.5),   # a point of the hole
}
"""The point (or points: then toward the nearest) each problem's graded nodes are refined
toward. Example 1's are the corners (0, b) and (a, b) of its default a = 1, b = 2, where
T = T0 on the top edge meets T = 0 on the sides. Other problems (``mms:EXPR``) are graded
toward the lower left corner of their domain's bounding box (:func:`grading_focus`)."""


def grading_focus(problem):
    """The focus of a problem's graded nodes: its :data:`GRADING_FOCUS`, else the lower left
    corner of its domain's bounding box ((0, 0) for a manufactured problem's rectangle)."""
    if problem.name in GRADING_FOCUS:
        return GRADING_FOCUS[problem.name]
    x0, y0, _, _ = problem.domain.bounding_box
    return (x0, y0)
GRADING_EXPONENT = 0.5
"""Exponent a of :func:`graded_spacing`. Measured on l_shape_corner (SSPH RSGF, Eq. (15),
h = 0.1 to 0.035, the distance floored at h^(1/(1-a)) instead of h): a = 1/3 gave a rate of
1.4 in N^(-1/2), a = 1/2 gave 2.6, and a = 2/3 made node generation 50 times slower. With the
floor at h, a = 1/2 gave about the same errors (0.0122 % against 0.0120 % at h = 0.0354) and
generated the nodes 20 times faster at h = 0.025 (0.6 s against 13 s)."""
GRADING_LENGTH = 1.0
"""Length R of :func:`graded_spacing`: at distance R from the focus the spacing is h."""
RULES_SPACING = 0.05
"""Spacing of the node sets on which the two spacing rules are compared."""
MAP_SPACING = 0.05
"""Spacing of the error maps."""
NODES_FIGURE_SPACING = 0.1
"""Spacing of the node sets drawn (finer ones are a grey blur)."""
SSPH_RATE_GOAL = 1.8
"""Issue 9: SSPH's rate in N^(-1/2) on smooth problems, and on the L-shape with graded nodes."""
CORNER_RATE = 4.0 / 3.0
CORNER_RATE_TOLERANCE = 0.25
"""Issue 9 expects "about 4/3" on the L-shape with uniform nodes: within this of 4/3."""
SMOOTH = ("annulus_smooth", "disc_exp_xy", "plate_hole_smooth")
SSPH_METHODS = ("ssph-rsgf", "ssph-rgf")
ERRORS = {"l2_nodal_percent": "Eq. (15) (%)", "l2_continuous": "continuous L2",
          "h1_seminorm": "H1 seminorm"}
COLUMNS = (["problem", "node_kind", "method", "spacing", "level", "seed", "nodes",
            "boundary_nodes"]
           + list(_measure.ROW_COLUMNS) + ["failure"])
RULE_COLUMNS = ["problem", "node_kind", "spacing", "nodes", "spacing_rule", "raise_outcome",
                "grown_nodes", "grow_outcome", "l2_nodal_percent", "condition"]
JITTERED = ("exp_xy", 17, 33, 0.3)
"""The jittered grid on which the spacing rules are compared too: problem, nodes along x
and y of [0, 1] x [0, 2], and the largest offset in grid steps (issue 9 measured 24 % of the
paper's stencils singular at 30 % jitter)."""
KIND_STYLES = {"uniform": ("o", "-"), "graded": ("s", "--"), "mesh": ("^", ":")}
COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown",
           "tab:pink")


def graded_spacing(h, focus, exponent=GRADING_EXPONENT, length=GRADING_LENGTH):
    """The spacing function of graded nodes: ``h * (max(r, h) / length) ** exponent``.

    r is the distance to ``focus``, a point (x, y) or a sequence of points (then the
    distance to the nearest). At r = ``length`` the spacing is h; toward a focus it
    shrinks like r^exponent, down to ``h * (h / length) ** exponent`` within h of it (the
    floor keeps the node count of order (1/h)^2 and node generation fast).

    >>> s = graded_spacing(0.04, (0.0, 0.0))
    >>> [round(float(v), 4) for v in s(np.array([1.0, 0.25, 0.0]), np.zeros(3))]
    [0.04, 0.02, 0.008]
    >>> two = graded_spacing(0.04, ((0.0, 0.0), (2.0, 0.0)))
    >>> [round(float(v), 4) for v in two(np.array([0.25, 1.75, 2.0]), np.zeros(3))]
    [0.02, 0.02, 0.008]
    """
    foci = np.atleast_2d(np.asarray(focus, float))

    def spacing(x, y):
        x, y = np.asarray(x, float), np.asarray(y, float)
        r = np.min([np.hypot(x - fx, y - fy) for fx, fy in foci], axis=0)
        return h * (np.maximum(r, h) / length) ** exponent
    return spacing


def _l_shape_mesh(level):
    from skfem import MeshTri

    base = MeshTri.init_lshaped()
    # scikit-fem's L-shape lacks the quadrant x > 0 > y turned by 90 degrees: turning its
    # vertices by -90 degrees, (x, y) -> (y, -x), gives domains.l_shape() exactly
    return MeshTri(np.array([base.p[1], -base.p[0]]), base.t).refined(level)


def _disc_mesh(level):
    from skfem import MeshTri

    return MeshTri.init_circle(level)


MESHES = {"l_shape_corner": _l_shape_mesh, "disc_exp_xy": _disc_mesh}
"""The problems whose domain scikit-fem meshes (no mesh generator is a dependency):
``mesh(level)`` with ``level`` uniform refinements."""


def median_edge(mesh):
    """The median edge length of a mesh: the spacing of its vertices."""
    ends = mesh.p[:, mesh.facets]
    return float(np.median(np.hypot(*(ends[:, 0] - ends[:, 1]))))


def make_nodes(problem_name, kind, size, seed=SEED):
    """The problem and node set of one case: scattered nodes from ``seed``, uniform at
    spacing ``size`` or graded toward the problem's :data:`GRADING_FOCUS` with base spacing
    ``size``; or the vertices of its :data:`MESHES` mesh refined ``size`` times (``seed``
    unused)."""
    problem = cached_problem(problem_name)
    if kind == "mesh":
        return problem, sspheat.mesh_nodes(MESHES[problem_name](size))
    spacing = size if kind == "uniform" else graded_spacing(size, grading_focus(problem))
    return problem, sspheat.scattered_nodes(problem.domain, spacing, seed=seed)


@dataclass(frozen=True)
class Case:
    """One node set; every method runs on it."""

    problem: str
    node_kind: str
    size: float
    """The spacing h of scattered nodes, the refinement level of a mesh."""
    methods: tuple
    seed: int = None
    """The seed of scattered nodes; None for a mesh's."""

    def columns(self, method):
        """The columns that say which case a row is: known before it runs, or fails."""
        if self.node_kind == "mesh":
            return dict(problem=self.problem, node_kind=self.node_kind, method=method,
                        spacing=median_edge(MESHES[self.problem](self.size)), level=self.size)
        return dict(problem=self.problem, node_kind=self.node_kind, method=method,
                    spacing=self.size, seed=self.seed)


def run_case(case):
    """The rows of one node set, one per method; a method that raises gives a failure row."""
    problem, nodes = make_nodes(case.problem, case.node_kind, case.size, case.seed)
    size = dict(nodes=len(nodes), boundary_nodes=int(nodes.boundary.sum()))
    return measured_rows(problem, nodes, case.methods, case.columns, size)


def study_cases(problem_names, kinds, spacings, methods, levels=MESH_LEVELS, seeds=SEEDS):
    """Every node set of a run: scattered ones from seeds 0 to ``seeds`` - 1, the mesh kind
    (one node set a level) only for the problems of :data:`MESHES`."""
    cases = []
    for p in problem_names:
        for k in kinds:
            if k == "mesh":
                cases += [Case(p, k, level, tuple(methods)) for level in levels if p in MESHES]
            else:
                cases += [Case(p, k, h, tuple(methods), seed) for h in spacings
                          for seed in range(seeds)]
    return cases


def run_study(problem_names, kinds, spacings, methods, jobs=1, levels=MESH_LEVELS, seeds=SEEDS):
    """All rows, one per node set and method, as a data frame with :data:`COLUMNS`; failed
    node sets and methods are rows."""
    cases = study_cases(problem_names, kinds, spacings, methods, levels, seeds)
    results = run_cases(run_case, cases, jobs, "geometry")
    rows = []
    for case, result in zip(cases, results):
        if isinstance(result, dict):   # the node set itself could not be made or meshed
            rows += [dict(case.columns(m), **result) for m in case.methods]
        else:
            rows += result
    frame = pd.DataFrame(rows, columns=COLUMNS)
    return frame.astype({c: "Int64" for c in INTEGER_COLUMNS})


INTEGER_COLUMNS = ("level", "seed", "nodes", "boundary_nodes", "dofs", "iterations",
                   "grown_nodes")
CASE_KEYS = ["problem", "node_kind", "method", "spacing", "level"]
"""The columns that name a case up to its seed."""


def mean_over_seeds(frame):
    """One row per case up to its seed: the mean of every number over the seeds (node counts
    rounded), with :data:`COLUMNS` but ``seed``. A case fails if any of its seeds failed:
    its failure names them, and it enters no table value or rate."""
    numbers = [c for c in COLUMNS if c not in CASE_KEYS + ["seed", "solver", "failure"]]
    rows = []
    for key, group in frame.groupby(CASE_KEYS, sort=False, dropna=False):
        row = dict(zip(CASE_KEYS, key))
        row.update({c: pd.to_numeric(group[c], errors="coerce").astype(float).mean()
                    for c in numbers})
        row["solver"] = "/".join(dict.fromkeys(group.solver.dropna()))
        failed = group[group.failure.notna()]
        if len(failed):
            seeds = ", ".join(str(s) for s in failed.seed.dropna())
            row["failure"] = (f"failed for seed(s) {seeds} of {len(group)}: "
                              if seeds else "") + str(failed.failure.iloc[0])
        rows.append(row)
    mean = pd.DataFrame(rows, columns=[c for c in COLUMNS if c != "seed"])
    integers = [c for c in INTEGER_COLUMNS if c != "seed"]
    mean[integers] = mean[integers].round()
    return mean.astype({c: "Int64" for c in integers})


def rule_nodes(problem_name, kind, h):
    """The nodes of a spacing-rule case: uniform scattered, or the :data:`JITTERED` grid."""
    if kind == "uniform":
        return make_nodes(problem_name, kind, h)
    _, nx, ny, jitter = JITTERED
    return (cached_problem(problem_name),
            sspheat.perturbed_grid(nx, ny, 1.0, 2.0, fraction=jitter, seed=SEED))


def rule_case(case):
    """The two spacing rules on the same nodes of one problem, stencils refused or grown."""
    problem_name, kind, h = case
    problem, base = rule_nodes(problem_name, kind, h)
    exact = problem.exact(*base.points.T)
    rows = []
    for rule in sspheat.geometry.nodes.SPACING_RULES:
        nodes = base.replace(spacing_rule=rule)
        # the interior stencils that fail (and are grown), counted apart from any solve
        grown = sspheat.ssph_operators(nodes, at_nodes=nodes.interior,
                                       derivatives=("laplacian",), kernel="rsgf",
                                       stencil_policy="grow").grown
        row = dict(problem=problem_name, node_kind=kind, spacing=h, nodes=len(nodes),
                   spacing_rule=rule, grown_nodes=int(grown.size))
        outcomes = {}
        for policy in ("raise", "grow"):
            try:
                sol = sspheat.solve_poisson(nodes, problem.source, problem.dirichlet,
                                            kernel="rsgf", stencil_policy=policy)
                outcomes[policy] = "ok"
            except (sspheat.StencilError, sspheat.SolveError) as exc:
                outcomes[policy], sol = describe_failure(exc), None
        row.update(raise_outcome=outcomes["raise"], grow_outcome=outcomes["grow"])
        if sol is not None:
            row.update(condition=sol.solve_info.condition,
                       l2_nodal_percent=sspheat.l2_error_percent(sol.temperature, exact))
        rows.append(row)
    return rows


def run_rules(problem_names, h, jobs=1):
    """The spacing-rule rows: each problem's uniform scattered nodes at spacing h, and the
    :data:`JITTERED` grid."""
    name, nx, _, jitter = JITTERED
    cases = [(p, "uniform", h) for p in problem_names] + [
        (name, f"grid, {jitter:.0%} jitter", 1.0 / (nx - 1))]
    results = run_cases(rule_case, cases, jobs, "spacing rules")
    rows = []
    for (problem, kind, spacing), result in zip(cases, results):
        rows += ([dict(problem=problem, node_kind=kind, spacing=spacing,
                       raise_outcome=result["failure"])]
                 if isinstance(result, dict) else result)
    return pd.DataFrame(rows, columns=RULE_COLUMNS).astype({"nodes": "Int64",
                                                            "grown_nodes": "Int64"})


def group_rate(group, error):
    """Rate of ``error`` in N^(-1/2) over one problem, node kind and method: a least-squares
    fit over every finished node set but the coarsest when there are 3 or more (NaN with
    fewer than 2 finished, or a node count given twice)."""
    group = group.sort_values("spacing", ascending=False)
    fit = finished(group.iloc[1:] if len(group) >= 3 else group)
    return fitted_rate(fit.nodes.astype(float) ** -0.5, fit[error].astype(float))


def rate_table(frame):
    rows = []
    for (problem, kind, method), group in frame.groupby(["problem", "node_kind", "method"],
                                                        sort=False):
        rows.append(dict(problem=problem, node_kind=kind, method=method,
                         **{e: group_rate(group, e) for e in ERRORS}))
    return pd.DataFrame(rows, columns=["problem", "node_kind", "method", *ERRORS])


def monotone(frame, problem, kind, method, error="l2_nodal_percent"):
    """True if the finished errors decrease with every refinement (more nodes)."""
    sub = finished(frame[(frame.problem == problem) & (frame.node_kind == kind)
                         & (frame.method == method)]).sort_values("nodes")
    return bool(np.all(np.diff(sub[error].to_numpy(float)) < 0))


def rate_of(rates, problem, kind, method, error="l2_nodal_percent"):
    hit = rates[(rates.problem == problem) & (rates.node_kind == kind) & (rates.method == method)]
    return float(hit[error].iloc[0]) if len(hit) else float("nan")


NOT_MONOTONE = "†"
"""Marks a rate whose Eq. (15) errors do not decrease at every refinement."""


def rate_cell(frame, rates, problem, kind, method):
    """The Eq. (15) rate, the continuous L2 rate in brackets, and :data:`NOT_MONOTONE`."""
    mark = "" if monotone(frame, problem, kind, method) else f" {NOT_MONOTONE}"
    return (f"{rate_text(rate_of(rates, problem, kind, method))}{mark} "
            f"({rate_text(rate_of(rates, problem, kind, method, 'l2_continuous'))})")


def at_least(rate, goal):
    return verdict(np.isfinite(rate) and rate >= goal)


def goal_lines(frame, rates):
    """The issue's goals, each judged from the measured rates and errors."""
    lines = ["## Goals of issue 9, as measured", "",
             "Rates are of the Eq. (15) error, the continuous L2 rate in brackets; "
             f"{NOT_MONOTONE} marks a rate whose Eq. (15) errors do not decrease at every "
             "refinement (a fitted slope through scattered values: read it with the table).", ""]
    problems_run, methods_run = set(frame.problem), set(frame.method)
    ssph = [m for m in SSPH_METHODS if m in methods_run]
    smooth = [p for p in SMOOTH if p in problems_run]
    if smooth and ssph and "uniform" in set(frame.node_kind):
        lines += [f"**Smooth problems, uniform scattered nodes: SSPH rate ≥ {SSPH_RATE_GOAL} in "
                  "N^(-1/2), and Eq. (15) error at most FEM P1's on the same nodes (ratio "
                  "SSPH / P1 over the node sets).**", ""]
        rows = []
        for p in smooth:
            for m in ssph:
                uniform = frame[(frame.problem == p) & (frame.node_kind == "uniform")]
                ratios = p1_ratios(uniform, m)
                rows.append([p, m, rate_cell(frame, rates, p, "uniform", m),
                             at_least(rate_of(rates, p, "uniform", m), SSPH_RATE_GOAL),
                             f"{ratios.min():.2f}–{ratios.max():.2f}" if ratios.size else "—",
                             verdict(ratios.size > 0 and ratios.max() <= 1.0)])
        lines += markdown_table(["problem", "method", "rate", "rate goal", "SSPH / P1",
                                 "error goal"], rows) + [""]
    if "l_shape_corner" in problems_run and ssph:
        lines += ["**L-shape: uniform nodes give about 4/3 (here: within "
                  f"{CORNER_RATE_TOLERANCE} of it); graded nodes restore SSPH's rate to "
                  f"≥ {SSPH_RATE_GOAL}. FEM beside it for comparison.**", ""]
        # mesh vertices are uniform nodes too, regular ones: judged against 4/3 as well
        kinds = [k for k in ("uniform", "mesh", "graded")
                 if ((frame.problem == "l_shape_corner") & (frame.node_kind == k)).any()]
        rows = []
        for m in ssph + [m for m in ("fem-P1", "fem-P2") if m in methods_run]:
            cells = [m]
            for kind in kinds:
                rate = rate_of(rates, "l_shape_corner", kind, m)
                cells.append(rate_cell(frame, rates, "l_shape_corner", kind, m))
                if m not in SSPH_METHODS:
                    cells.append("")
                elif kind == "graded":
                    cells.append(at_least(rate, SSPH_RATE_GOAL))
                else:
                    cells.append(verdict(abs(rate - CORNER_RATE) <= CORNER_RATE_TOLERANCE))
            rows.append(cells)
        header = ["method"]
        for kind in kinds:
            goal = f"≥ {SSPH_RATE_GOAL}" if kind == "graded" else "about 4/3"
            header += [f"{KIND_NAMES[kind]}: rate", goal]
        lines += markdown_table(header, rows) + [""]
    lines += ratio_lines(frame, smooth, ssph)
    lines += ["A rate is fitted only from finished node sets of distinct node counts; a dash is "
              "a rate that could not be fitted, and a goal without a rate is not met.", ""]
    return lines


KIND_NAMES = {"uniform": "uniform scattered", "graded": "graded scattered",
              "mesh": "mesh vertices"}


def range_text(values, digits=2):
    """``"min–max"`` of the finite values, a dash if there are none."""
    values = np.asarray(values, float)
    values = values[np.isfinite(values)]
    if not values.size:
        return "—"
    return f"{values.min():.{digits}f}–{values.max():.{digits}f}"


def equal_n_gains(frame, problem, method, error="l2_nodal_percent"):
    """Error on uniform over graded scattered nodes at the same node count: at each finished
    graded node set whose N lies within the finished uniform ones', the uniform error
    interpolated linearly in log N, log error, over the graded error. Empty without overlap."""
    sub = finished(frame[(frame.problem == problem) & (frame.method == method)])
    sub = sub[np.isfinite(sub[error].astype(float)) & (sub[error].astype(float) > 0)]
    uniform = sub[sub.node_kind == "uniform"].sort_values("nodes")
    graded = sub[sub.node_kind == "graded"]
    if len(uniform) < 2 or graded.empty:
        return np.array([])
    log_n = np.log(uniform.nodes.to_numpy(float))
    log_e = np.log(uniform[error].to_numpy(float))
    at = np.log(graded.nodes.to_numpy(float))
    inside = (at >= log_n[0]) & (at <= log_n[-1])
    return np.exp(np.interp(at[inside], log_n, log_e)) / graded[error].to_numpy(float)[inside]


def example1_lines(frame, rates):
    """Example 1 on uniform and on graded scattered nodes: rates and the gain at equal N."""
    sub = frame[frame.problem == "example1"]
    if not {"uniform", "graded"} <= set(sub.node_kind):
        return []
    rows = []
    for m in dict.fromkeys(sub.method):
        cells = [m]
        for error in ("l2_nodal_percent", "l2_continuous"):
            cells += [rate_text(rate_of(rates, "example1", kind, m, error))
                      for kind in ("uniform", "graded")]
            cells.append(range_text(equal_n_gains(frame, "example1", m, error)))
        rows.append(cells)
    focus = " and ".join(f"({x:g}, {y:g})" for x, y in GRADING_FOCUS["example1"])
    return ([f"**Example 1 (T = 0 on three edges, T0 on y = b; a = 1, b = 2), nodes graded "
             f"toward its hot corners {focus}, where the boundary data jump: rates in "
             "N^(-1/2) on uniform and on graded scattered nodes, and the gain of graded nodes "
             "at equal N (uniform error over graded error, the uniform one interpolated in "
             "log N; range over the graded node sets within the uniform ones' N). Eq. (15) weighs "
             "every node alike, so on graded nodes it weighs the corners' neighbourhood, "
             "where T is large and least accurate, more than on uniform ones: the continuous "
             "L2 error is the one comparable between the two kinds. Issue 9 asks to measure "
             "the gain; no goal is set.**", ""]
            + markdown_table(["method", "Eq. (15): uniform rate", "graded rate", "gain",
                              "continuous L2: uniform rate", "graded rate", "gain"], rows)
            + [""])


def seed_rate_range(frame, problem, kind, method, error):
    """The rates fitted to each seed's node sets, as ``"min–max"``."""
    sub = frame[(frame.problem == problem) & (frame.node_kind == kind) & (frame.method == method)]
    return range_text([group_rate(group, error) for _, group in sub.groupby("seed")])


def spread_lines(frame, rates):
    """How far apart the seeds' numbers lie, per problem, scattered node kind and method."""
    scattered = frame[frame.seed.notna()]
    seeds = scattered.seed.nunique()
    if seeds < 2:
        return []
    rows = []
    for (problem, kind, method), group in scattered.groupby(["problem", "node_kind", "method"],
                                                            sort=False):
        done = finished(group)
        ratio = done.groupby("spacing").l2_nodal_percent.agg(
            lambda v: v.max() / v.min() if len(v) > 1 and v.min() > 0 else np.nan)
        rows.append([problem, KIND_NAMES[kind], method,
                     f"{ratio.max():.2f}" if np.isfinite(ratio.max()) else "—",
                     rate_text(rate_of(rates, problem, kind, method)),
                     seed_rate_range(frame, problem, kind, method, "l2_nodal_percent"),
                     rate_text(rate_of(rates, problem, kind, method, "l2_continuous")),
                     seed_rate_range(frame, problem, kind, method, "l2_continuous")])
    return ([f"## How much is the nodes' chance: {seeds} seeds", "",
             f"Each scattered node set was made from seeds 0 to {seeds - 1}; the tables above "
             "and their rates are of the mean over the seeds. Here: the largest ratio of the "
             "largest to the smallest Eq. (15) error over the seeds at one spacing, and the "
             "rate of the mean errors beside the range of the rates fitted to each seed's "
             "node sets alone. A difference between two methods or node kinds smaller than "
             "this spread is not a finding.", ""]
            + markdown_table(["problem", "nodes", "method", "Eq. (15) max/min", "rate (mean)",
                              "rate per seed", "L2 rate (mean)", "L2 rate per seed"], rows)
            + [""])


def ratio_lines(frame, smooth, ssph):
    """Eq. (15) of SSPH over FEM P1's on every node kind of the smooth problems."""
    rows = []
    for p in smooth:
        for kind in dict.fromkeys(frame[frame.problem == p].node_kind):
            for m in ssph:
                ratios = p1_ratios(frame[(frame.problem == p) & (frame.node_kind == kind)], m)
                if ratios.size:
                    rows.append([p, KIND_NAMES[kind], m,
                                 f"{ratios.min():.2f}–{ratios.max():.2f}"])
    if not rows or "fem-P1" not in set(frame.method):
        return []
    return (["**Eq. (15) error of SSPH over FEM P1's on the same nodes, every node kind of the "
             "smooth problems (range over the node sets; below 1: SSPH is the more accurate "
             "at the nodes).**", ""]
            + markdown_table(["problem", "nodes", "method", "SSPH / P1"], rows) + [""])


def problem_lines(frame, rates, problem):
    sub = frame[frame.problem == problem]
    methods = list(dict.fromkeys(sub.method))
    lines = [f"## {problem}", ""]
    if not finished(sub).empty:
        lines += [f"![{problem}](figures/geometry_convergence_{file_stem(problem)}.png)", ""]
    for error, title in ERRORS.items():
        rows = []
        for (kind, h), group in sub.groupby(["node_kind", "spacing"], sort=False):
            cells = [kind, f"{h:g}", str(group.nodes.iloc[0]) if pd.notna(group.nodes.iloc[0])
                     else "—"]
            for m in methods:
                hit = group[group.method == m]
                cells.append("*failed*" if hit.failure.notna().any() else fmt(hit[error].iloc[0]))
            rows.append(cells)
        for kind in dict.fromkeys(sub.node_kind):
            rows.append([kind, "rate", ""] + [
                f"**{rate_text(rate_of(rates, problem, kind, m, error))}**" for m in methods])
        lines += [f"**{title}**", ""] + markdown_table(["nodes", "h", "N"] + methods, rows) + [""]
    return lines


def rule_lines(rules):
    if rules.empty:
        return []
    lines = ["## The two spacing rules on the same nodes", "",
             "SSPH RSGF, d = 2, on the uniform scattered nodes of each problem and on a jittered "
             "grid of the rectangle [0, 1] × [0, 2]. *nearest* is the paper's Δ (the distance to "
             "the nearest node), *neighbours* the default (the 8th-neighbour distance / √2). "
             "*failed stencils*: interior nodes whose Laplacian stencil is unsound at d = 2 (too "
             "few particles with positive weight, or a singular C). *raise*: the solve with "
             "stencil_policy=\"raise\"; *grow*: with those supports grown until sound.",
             ""]
    for kind, group in rules.groupby("node_kind", sort=False):
        parts = []
        for rule, sub in group.groupby("spacing_rule", sort=False):
            refused = int((sub.raise_outcome != "ok").sum())
            parts.append(f"*{rule}*: {refused} of {len(sub)} solve(s) refused with "
                         f"stencil_policy=\"raise\", {int(sub.grown_nodes.sum())} failed "
                         f"stencil(s) of {int(sub.nodes.sum())} nodes, Eq. (15) "
                         f"{_error_range(sub.l2_nodal_percent)}")
        lines += [f"- {kind} nodes: " + "; ".join(parts) + "."]
    lines += [""]
    rows = [[r.problem, r.node_kind, f"{r.spacing:.3g}", r.nodes, r.spacing_rule,
             "" if pd.isna(r.grown_nodes) else r.grown_nodes, r.raise_outcome, r.grow_outcome,
             fmt(r.l2_nodal_percent), fmt(r.condition, 1)] for r in rules.itertuples()]
    return lines + markdown_table(["problem", "nodes", "h", "N", "rule", "failed stencils",
                                   "raise", "grow", "Eq. (15) (%)", "condition"], rows) + [""]


def _error_range(values):
    values = values.dropna()
    if values.empty:
        return "not measured (no solve finished)"
    return f"{fmt(values.min(), 2)} to {fmt(values.max(), 2)} %"


def report(frame, mean, rates, rules, out, figures):
    """``geometry.md``: ``frame`` has a row per node set and method, ``mean`` the means over
    the seeds (:func:`mean_over_seeds`), ``rates`` their rates (:func:`rate_table`)."""
    lines = run_header("SSPH against FEM on scattered nodes of general domains", "geometry")
    levels = sorted(int(v) for v in frame.level.dropna().unique())
    seeds = sorted(int(v) for v in frame.seed.dropna().unique())
    lines += [
        "Each problem on scattered (Poisson-disk) nodes of its domain, from seed(s) "
        f"{', '.join(map(str, seeds)) or '—'}: *uniform* at spacing h, and *graded* with "
        f"spacing h · (max(r, h) / {GRADING_LENGTH:g})^{GRADING_EXPONENT:g}, r the distance "
        "to a focus (the L-shape: its re-entrant corner; Example 1: the nearer of its two hot "
        "corners; the smooth problems: a boundary point, to show that graded nodes work); and "
        "*mesh*: the vertices of a scikit-fem mesh of the domain, refined "
        f"{', '.join(map(str, levels)) or 'no'} times (h: its median edge; only the disc and "
        "the L-shape, which scikit-fem meshes without a mesh generator). Tables, rates and "
        "plots are of the mean over the seeds (in the plots, a bar spans the seeds' range); "
        "their spread is reported at the end. SSPH: "
        "collocation at d = 2 with the 'neighbours' spacing rule, nodal Dirichlet rows, "
        "stencils that fail refused. FEM: P1 and P2 on exactly the same nodes: the mesh's "
        "own triangles for mesh vertices, the Delaunay triangulation of the scattered nodes "
        "in the domain.",
        "",
        "- **Eq. (15)** is the paper's nodal L2 error in percent, over all nodes.",
        "- **continuous L2** and **H1 seminorm** are absolute errors integrated by a degree-"
        f"{_measure.ERROR_INTORDER} rule on the triangulation of the nodes (the FEM mesh), each "
        "method with its own field: FEM its basis, SSPH its kernel estimate and derivative "
        "estimates (supports of quadrature points near the boundary grown until sound).",
        "- Rates are least-squares slopes of log error against log N^(-1/2) (N the number of "
        "nodes) over every node set but the coarsest, from those that finished.",
        "",
    ]
    lines += goal_lines(mean, rates) + example1_lines(mean, rates) + failure_lines(
        frame, ["problem", "nodes", "h", "seed", "method"],
        lambda r: [r.problem, r.node_kind, f"{r.spacing:g}",
                   "" if pd.isna(r.seed) else r.seed, r.method])
    for name, title in figures:
        lines += [f"**{title}**", "", f"![{title}](figures/{name})", ""]
    for problem in dict.fromkeys(mean.problem):
        lines += problem_lines(mean, rates, problem)
    lines += spread_lines(frame, rates) + rule_lines(rules)
    write_text(out / "geometry.md", "\n".join(lines))


def _pyplot():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def plot_nodes(problem_names, kinds, path):
    """One panel per domain and node kind: boundary nodes coloured by tag."""
    plt = _pyplot()
    fig, axes = plt.subplots(len(kinds), len(problem_names), squeeze=False,
                             figsize=(3.4 * len(problem_names), 3.4 * len(kinds)))
    for row, kind in zip(axes, kinds):
        for ax, name in zip(row, problem_names):
            if kind == "mesh" and name not in MESHES:
                ax.axis("off")
                ax.text(0.5, 0.5, f"{name}: no mesh\n(scikit-fem has no generator for it)",
                        ha="center", transform=ax.transAxes, fontsize=9)
                continue
            size = NODES_FIGURE_LEVEL if kind == "mesh" else NODES_FIGURE_SPACING
            _, nodes = make_nodes(name, kind, size)
            inside = ~nodes.boundary
            ax.plot(*nodes.points[inside].T, ".", color="0.55", ms=2.5)
            tags = list(dict.fromkeys(nodes.tags[nodes.boundary]))
            colours = palette(tags, COLOURS)
            for tag in tags:
                ax.plot(*nodes.points[nodes.tags == tag].T, "o", ms=3.5, color=colours[tag],
                        label=tag)
            ax.set_aspect("equal")
            ax.set_title(f"{name}, {kind}: {len(nodes)} nodes", fontsize=9)
            ax.legend(fontsize=7, loc="upper right")
    save_figure(path, fig)


def plot_error_maps(problem_names, h, path):
    """|T_h - T| at the nodes of SSPH RSGF and FEM P1 side by side, on the nodes' mesh."""
    plt = _pyplot()
    fig, axes = plt.subplots(len(problem_names), 2, squeeze=False,
                             figsize=(9, 3.8 * len(problem_names)))
    for (ax_s, ax_f), name in zip(axes, problem_names):
        problem, nodes = make_nodes(name, "uniform", h)
        mesh = node_mesh(nodes, problem.domain)
        errors = nodal_errors(problem, nodes, ("ssph-rsgf", "fem-P1"))
        top = max([e.max() for e in errors.values() if not isinstance(e, str)], default=1.0)
        for ax, (method, error) in zip((ax_s, ax_f), errors.items()):
            ax.set_aspect("equal")
            if isinstance(error, str):
                ax.set_title(f"{name}, {method}: failed", fontsize=9)
                ax.text(0.5, 0.5, error[:80], transform=ax.transAxes, ha="center", fontsize=7,
                        wrap=True)
                continue
            image = ax.tripcolor(*mesh.p, mesh.t.T, error, shading="gouraud", vmin=0.0,
                                 vmax=top, cmap="viridis")
            fig.colorbar(image, ax=ax, shrink=0.8, label="|T_h − T| at the nodes")
            ax.set_title(f"{name}, {method}: max {error.max():.2e} ({len(nodes)} nodes)",
                         fontsize=9)
    save_figure(path, fig)


def plot_convergence(frame, problem, path, seeds=None):
    """Eq. (15) and continuous L2 error against N, per method; a line style per node kind.

    ``frame`` holds the means over the seeds; with ``seeds``, the rows of every seed, a
    vertical bar at each point spans the seeds' smallest to largest error.
    """
    plt = _pyplot()
    sub = finished(frame[frame.problem == problem])
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.6))
    colours = palette(list(dict.fromkeys(frame.method)), COLOURS)
    for ax, error in zip(axes, ("l2_nodal_percent", "l2_continuous")):
        for (kind, method), group in sub.groupby(["node_kind", "method"], sort=False):
            group = group.sort_values("nodes")
            marker, line = KIND_STYLES[kind]
            ax.loglog(group.nodes, group[error], marker=marker, linestyle=line,
                      color=colours[method],
                      label=f"{method}, {kind}")
            if seeds is not None:
                low, high = seed_extremes(seeds, problem, kind, method, error, group.spacing)
                ax.vlines(group.nodes, low, high, color=colours[method], alpha=0.6, lw=1.5)
        if len(sub):
            n = np.array([sub.nodes.min(), sub.nodes.max()], float)
            anchor = sub[error].median()
            ax.loglog(n, anchor * (n / n[0]) ** -1.0, ":", color="0.5", label="rate 2 (N^-1)")
        ax.set_xlabel("nodes N")
        ax.set_ylabel(ERRORS[error])
        ax.set_title(f"{problem}: {ERRORS[error]}")
    save_figure(path, fig, axes, legend_size=7)


def seed_extremes(frame, problem, kind, method, error, spacings):
    """The smallest and the largest ``error`` over the finished seeds at each of ``spacings``
    (NaN where none finished)."""
    sub = finished(frame[(frame.problem == problem) & (frame.node_kind == kind)
                         & (frame.method == method)])
    by_spacing = sub.groupby("spacing")[error].agg(["min", "max"]).reindex(spacings)
    return by_spacing["min"].to_numpy(float), by_spacing["max"].to_numpy(float)


def parse_spacings(text, option="--spacings"):
    """``"0.1, 0.05"`` -> [0.1, 0.05]; ValueError naming a bad or repeated value.

    >>> parse_spacings("0.1, 0.05")
    [0.1, 0.05]
    >>> parse_spacings("0.1,-1")
    Traceback (most recent call last):
    ...
    ValueError: spacing '-1' in --spacings must be a positive number, such as 0.05
    """
    values = []
    for item in _items(text, option):
        try:
            value = float(item)
        except ValueError:
            value = math.nan
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f"spacing {item!r} in {option} must be a positive number, such as "
                             "0.05")
        if value in values:
            raise ValueError(f"spacing {item} is given twice in {option}; give each once")
        values.append(value)
    return values


def parse_seeds(text, option="--seeds"):
    """The number of seeds, an integer from 1 to :data:`MAX_SEEDS`; ValueError otherwise.

    >>> parse_seeds("3")
    3
    >>> parse_seeds("0")
    Traceback (most recent call last):
    ...
    ValueError: --seeds '0' must be a whole number from 1 to 10 (node sets per spacing)
    """
    value = text.strip()
    if not (value.isdigit() and 1 <= int(value) <= MAX_SEEDS):
        raise ValueError(f"{option} {text!r} must be a whole number from 1 to {MAX_SEEDS} "
                         "(node sets per spacing)")
    return int(value)


def check_spacings(spacings, problem_names):
    """ValueError if a spacing does not fit a chosen domain, before any work is done."""
    for name in problem_names:
        domain = cached_problem(name).domain
        for h in spacings:
            try:
                domain.check_spacing(np.array([h]))
            except ValueError as exc:
                raise ValueError(f"--spacings {h:g} on {name}: {exc}") from None
            # the finest graded set has about 2.5 times the uniform one's nodes
            check_spacing_nodes(domain.area, h, MAX_CASE_NODES, f"--spacings {h:g} on {name}",
                                factor=2.5)


def main(argv=None):
    parser = study_parser("geometry", __doc__.split("\n")[0], jobs=True)
    parser.add_argument("--quick", action="store_true",
                        help=f"spacings {', '.join(map(str, QUICK_SPACINGS))} and mesh "
                             f"refinements {', '.join(map(str, SMALL_MESH_LEVELS))} only")
    parser.add_argument("--problems", default=",".join(STUDY_PROBLEMS),
                        help=f"comma-separated, each once, from: {', '.join(STUDY_PROBLEMS)}, "
                             f"{MMS_HELP} (its graded nodes refined toward the corner (0, 0))")
    parser.add_argument("--spacings", help="comma-separated base spacings h of the scattered "
                        f"nodes, each once (default {','.join(map(str, DEFAULT_SPACINGS))}); "
                        f"meshes are then refined {', '.join(map(str, SMALL_MESH_LEVELS))} times")
    parser.add_argument("--node-kinds", default=",".join(NODE_KINDS),
                        help=f"comma-separated, each once, from: {', '.join(NODE_KINDS)}")
    parser.add_argument("--seeds",
                        help=f"scattered node sets per problem, kind and spacing, from seeds 0, "
                             f"1, ... (1 to {MAX_SEEDS}; default {SEEDS}, {QUICK_SEEDS} with "
                             "--quick)")
    args = parser.parse_args(argv)
    if args.spacings is not None and args.quick:
        parser.error("give --spacings or --quick, not both")
    try:
        problem_names = parse_problems(args.problems, list(STUDY_PROBLEMS))
        kinds = parse_names(args.node_kinds, list(NODE_KINDS), "node kind", "--node-kinds")
        spacings = (parse_spacings(args.spacings) if args.spacings is not None
                    else list(QUICK_SPACINGS if args.quick else DEFAULT_SPACINGS))
        check_spacings(spacings, problem_names)
        seeds = (parse_seeds(args.seeds) if args.seeds is not None
                 else QUICK_SEEDS if args.quick else SEEDS)
    except ValueError as exc:
        parser.error(str(exc))
    small = args.quick or args.spacings is not None
    levels = SMALL_MESH_LEVELS if small else MESH_LEVELS
    check_case_count(parser, len(study_cases(problem_names, kinds, spacings, (), levels, seeds)),
                     MAX_CASES, "--problems, --node-kinds, --spacings and --seeds")
    out = prepare_out(parser, args.out)
    detail = max(spacings) if small else MAP_SPACING
    rules_h = max(spacings) if small else RULES_SPACING

    with staged_output(parser, out) as stage:
        frame = run_study(problem_names, kinds, spacings, list(_measure.NODE_SET_METHODS), args.jobs,
                          levels, seeds)
        mean = mean_over_seeds(frame)
        rules = run_rules(problem_names, rules_h, args.jobs)
        rates = rate_table(mean)
        write_csv(stage / "geometry.csv", frame)   # data first: plots cannot lose them
        write_csv(stage / "geometry_spacing_rules.csv", rules)
        figures = [("geometry_nodes.png", f"The node sets (scattered at h = "
                    f"{NODES_FIGURE_SPACING:g}, meshes refined {NODES_FIGURE_LEVEL} times): "
                    "boundary nodes coloured by tag, interior nodes grey"),
                   ("geometry_error_maps.png", f"|T_h − T| at the nodes, uniform nodes at h = "
                    f"{detail:g}: SSPH RSGF (left) and FEM P1 (right), one colour scale a row")]
        report(frame, mean, rates, rules, stage, figures)
        plot_nodes(problem_names, kinds, stage / "figures" / "geometry_nodes.png")
        plot_error_maps(problem_names, detail, stage / "figures" / "geometry_error_maps.png")
        plotted = finished(mean).problem.unique()
        for problem in plotted:
            plot_convergence(mean, problem,
                             stage / "figures" / f"geometry_convergence_{file_stem(problem)}.png",
                             frame)
    print(f"wrote {out / 'geometry.md'}, {out / 'geometry.csv'}, "
          f"{out / 'geometry_spacing_rules.csv'} and {len(plotted) + 2} figures")
    failed = frame.failure.notna().sum()
    if failed:
        print(f"{failed} of {len(frame)} cases (node sets and methods) did not finish: listed in {out / 'geometry.md'}",
              file=sys.stderr)


if __name__ == "__main__":
    # the main of the module as imported, not of this copy named __main__: the cases it
    # sends to Dask workers (--scheduler) then name functions and classes they can import
    import studies.geometry

    sys.exit(studies.geometry.main())
