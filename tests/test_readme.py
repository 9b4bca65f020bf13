"""The README's example runs as written and prints the numbers it promises.

Its errors are checked against the measured values of tests/regression_thresholds.csv
(the same case: example3, RSGF, d = 2, 17x37, and FEM P2 on the same nodes), inside the
band that file allows; the numbers it has no row for were measured on 2026-12-13 and may
grow by the same margin, ``thresholds.ERROR_MARGIN`` (5 %).
"""

import ast
import contextlib
import io
import math
import re
import time

import pandas as pd
import pytest

from studies import convergence, thresholds
from studies._common import REPO

FLOAT = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
EXACT_T = math.exp(0.5) + math.e          # T = e^x + e^y at (0.5, 1)
EXACT_GRAD = (math.exp(0.5), math.e)
# measured on 2026-12-13 (SuperLU, d = 2, nodal Dirichlet rows)
MEASURED = {"max nodal error": 1.608232e-04, "T error": 1.467e-04,
            "dT/dx error": 1.0958e-03, "dT/dy error": 1.4637e-03}
SSPH_STEPS = {"operators", "assembly", "solve", "search", "weights", "matrices"}
FEM_STEPS = {"mesh", "basis", "assembly", "solve", "errors"}


@pytest.fixture(scope="module")
def run():
    """The README's python blocks, executed in order: (printed lines by label, wall seconds)."""
    text = (REPO / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert blocks, "README.md has no python example"
    out = io.StringIO()
    start = time.perf_counter()
    with contextlib.redirect_stdout(out):
        for block in blocks:
            exec(compile(block, "README.md", "exec"), {})
    wall = time.perf_counter() - start
    lines = {}
    for line in out.getvalue().splitlines():
        label, sep, value = line.partition(": ")
        assert sep, f"README prints an unlabelled line: {line!r}"
        lines[label] = value
    return lines, wall


def numbers(text):
    return [float(v) for v in re.findall(FLOAT, text)]


def limits(problem, method, variant, nx, ny):
    """Measured value and allowed maximum per error, from the regression thresholds."""
    table = pd.read_csv(thresholds.THRESHOLDS)
    rows = table[(table.problem == problem) & (table.method == method)
                 & (table.variant == variant) & (table.nx == nx) & (table.ny == ny)
                 & (table.kind == "max_error")].set_index("error")
    assert set(convergence.ERRORS) <= set(rows.index), f"no thresholds for {method} {variant}"
    return rows


def assert_in_band(value, measured, allowed, what):
    assert measured / thresholds.ERROR_MARGIN <= value <= allowed, (
        f"{what}: {value:.6e} outside [{measured / thresholds.ERROR_MARGIN:.6e}, {allowed:.6e}] "
        f"(measured {measured:.6e})")


def test_readme_prints_the_eq15_error_of_the_regression_case(run):
    lines, _ = run
    (err,) = numbers(lines["Eq. (15) error (%)"])
    row = limits("example3", "ssph", "rsgf", 17, 37).loc["l2_nodal_percent"]
    assert_in_band(err, row.measured, row.allowed, "README Eq. (15) error")


def test_readme_prints_field_values_close_to_the_exact_solution(run):
    lines, _ = run
    (max_err,) = numbers(lines["max nodal error"])
    assert 0 < max_err <= thresholds.ERROR_MARGIN * MEASURED["max nodal error"]
    (value,) = numbers(lines["T(0.5, 1)"])
    assert abs(value - EXACT_T) <= thresholds.ERROR_MARGIN * MEASURED["T error"]
    grad = numbers(lines["grad T(0.5, 1)"])
    assert len(grad) == 2
    for got, exact, name in zip(grad, EXACT_GRAD, ("dT/dx error", "dT/dy error")):
        assert abs(got - exact) <= thresholds.ERROR_MARGIN * MEASURED[name], name


def assert_timings(timings, steps, wall):
    assert set(timings) == steps
    assert all(math.isfinite(t) and t > 0 for t in timings.values()), timings
    assert sum(timings[s] for s in steps & {"mesh", "basis", "operators", "assembly", "solve",
                                            "errors"}) <= wall


def test_readme_prints_timings_and_the_solver_used(run):
    lines, wall = run
    timings = ast.literal_eval(lines["seconds"])
    assert_timings(timings, SSPH_STEPS, wall)
    assert timings["search"] + timings["weights"] + timings["matrices"] <= timings["operators"]
    info = lines["solver"]
    assert re.search(r"solver='direct'", info), info
    (residual,) = numbers(re.search(rf"residual=({FLOAT})", info).group(1))
    assert residual < 1e-12


def test_readme_prints_the_fem_errors_of_the_regression_case(run):
    lines, wall = run
    l2, h1, nodal = numbers(lines["FEM P2 continuous L2, H1 seminorm, Eq. (15) %"])
    rows = limits("example3", "fem", "P2", 17, 37)
    for value, error in ((l2, "l2_continuous"), (h1, "h1_seminorm"), (nodal, "l2_nodal_percent")):
        assert_in_band(value, rows.loc[error].measured, rows.loc[error].allowed, f"FEM P2 {error}")
    dofs, _, timings = lines["FEM P2 dofs"].partition(" seconds: ")
    assert int(dofs) == (2 * 17 - 1) * (2 * 37 - 1)   # P2 on the 17x37 vertices: one dof a node
    assert_timings(ast.literal_eval(timings), FEM_STEPS, wall)


DOCUMENTS = ["README.md", *sorted(f"docs/{p.name}" for p in (REPO / "docs").glob("*.md"))]


@pytest.mark.parametrize("document", DOCUMENTS)
def test_documents_link_only_to_files_of_the_project(document):
    # a clone has nothing outside the repository (the paper's notes once lived in ../shared)
    path = REPO / document
    text = path.read_text()
    assert "../shared" not in text and "shared/paper" not in text
    targets = re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", text)
    local = [t for t in targets if not re.match(r"[a-z]+:", t)]
    assert local, f"{document} links to nothing in the project"
    missing = [t for t in local if not (path.parent / t).resolve().is_file()]
    assert not missing, f"{document} links to missing files: {missing}"
    assert all((path.parent / t).resolve().is_relative_to(REPO) for t in local)


def test_readme_prints_fem_on_scattered_nodes_of_the_annulus(run):
    lines, _ = run
    error, count = numbers(lines["annulus FEM P1 Eq. (15) error (%)"])
    # measured: 1.550e-2 % on 1,034 Poisson-disk nodes (seed 0); 5 % margin each way
    assert count == 1034 and 1.550e-2 / 1.05 <= error <= 1.550e-2 * 1.05



def test_readme_prints_the_boundary_condition_examples(run):
    lines, _ = run
    # measured on 2026-12-13 on 1,034 Poisson-disk nodes of the annulus (seed 0): insulated pipe
    # 2.928e-2 %; manufactured (Robin outer edge) SSPH 7.580e-2 %, FEM P1 2.812e-2 %; 5 % margin
    for label, measured in (("insulated pipe Eq. (15) error (%)", 2.928e-2),
                            ("manufactured Eq. (15) error (%), SSPH", 7.580e-2),
                            ("manufactured Eq. (15) error (%), FEM P1 on the same nodes",
                             2.812e-2)):
        (error,) = numbers(lines[label])
        assert measured / 1.05 <= error <= measured * 1.05, (label, error)

