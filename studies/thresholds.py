"""Derive the CI regression thresholds from a measured run of the quick convergence study.

    python -m studies.thresholds

Runs ``studies.convergence --quick`` in memory and writes
``tests/regression_thresholds.csv``: per problem, method, variant, grid and
error, the largest allowed error (measured times ``ERROR_MARGIN``, and never
below the round-off level ``convergence.ROUND_OFF``); per problem, method,
variant and error, the smallest allowed fitted rate (measured minus
``RATE_MARGIN``). ``tests/test_regression.py`` checks a fresh run against it.
A change of thresholds is then a reviewable diff of that file. A run in which
a case failed gives no thresholds: the command names the cases and exits 1.
While it runs it holds the lock of the file's folder, as the other studies hold
their ``--out``: a second run at the same time exits 2, naming the first.
"""

import sys

import numpy as np
import pandas as pd

from . import convergence
from ._common import REPO, run_lock, study_parser, write_csv

THRESHOLDS = REPO / "tests" / "regression_thresholds.csv"
ERROR_MARGIN = 1.05
"""Errors are deterministic up to round-off; 5 % covers other BLAS builds, not a change of method."""
RATE_MARGIN = 0.05


def measured_quick_run(jobs=1):
    """The quick convergence study and its rates, as (runs, rates) data frames."""
    frame = convergence.run_study(convergence.DEFAULT_PROBLEMS, list(convergence.METHODS),
                                  convergence.QUICK_GRIDS, jobs)
    return frame, convergence.all_rates(frame)


def case_name(r):
    return f"{r.problem} {r.method}-{r.variant} {r.nx}x{r.ny}"


def failed_cases(frame):
    """A message per case of ``frame`` that did not finish, naming it and why."""
    return [f"{case_name(r)} did not finish: {r.failure}"
            for r in frame[frame.failure.notna()].itertuples()]


def derive(frame, rates):
    """The thresholds of a measured run; ValueError naming its failed cases if it has any."""
    failures = failed_cases(frame)
    if failures:
        raise ValueError("no thresholds from a run with failed cases:\n" + "\n".join(failures))
    rows = []
    for r in frame.itertuples():
        for error in convergence.ERRORS:
            value = getattr(r, error)
            if np.isfinite(value):
                rows.append(dict(problem=r.problem, method=r.method, variant=r.variant,
                                 nx=r.nx, ny=r.ny, error=error, kind="max_error",
                                 measured=value, allowed=max(ERROR_MARGIN * value,
                                                             convergence.ROUND_OFF[error])))
    for r in rates.itertuples():
        if np.isfinite(r.fitted_rate):
            rows.append(dict(problem=r.problem, method=r.method, variant=r.variant, nx=0, ny=0,
                             error=r.error, kind="min_rate", measured=r.fitted_rate,
                             allowed=r.fitted_rate - RATE_MARGIN))
    return pd.DataFrame(rows)


def check(frame, rates, thresholds):
    """Messages naming every failed case and every case over its threshold (empty: all pass)."""
    failures = failed_cases(frame)
    runs = frame.set_index(["problem", "method", "variant", "nx", "ny"])
    fits = rates.set_index(["problem", "method", "variant", "error"])
    for t in thresholds.itertuples():
        if t.kind == "max_error":
            key = (t.problem, t.method, t.variant, t.nx, t.ny)
            value = runs.loc[key, t.error] if key in runs.index else np.nan
            if not value <= t.allowed:
                failures.append(f"{case_name(t)} {t.error}: "
                                f"measured {value:.6e} > allowed {t.allowed:.6e}")
        else:
            key = (t.problem, t.method, t.variant, t.error)
            value = fits.loc[key, "fitted_rate"] if key in fits.index else np.nan
            if not value >= t.allowed:
                failures.append(f"{t.problem} {t.method}-{t.variant} fitted rate of {t.error}: "
                                f"measured {value:.3f} < allowed {t.allowed:.3f}")
    return failures


def main(argv=None):
    parser = study_parser("thresholds", __doc__.split("\n")[0], writes_reports=False, jobs=True)
    args = parser.parse_args(argv)
    # one run at a time, as for the other studies: a second one exits 2 at once
    with run_lock(parser, THRESHOLDS.parent, name=f"the folder of {THRESHOLDS.name}"):
        frame, rates = measured_quick_run(args.jobs)
        try:
            thresholds = derive(frame, rates)
        except ValueError as exc:
            print(f"{parser.prog}: {exc}", file=sys.stderr)
            return 1
        write_csv(THRESHOLDS, thresholds)
    print(f"wrote {len(thresholds)} thresholds to {THRESHOLDS}")


if __name__ == "__main__":
    sys.exit(main())
