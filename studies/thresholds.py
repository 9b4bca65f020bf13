"""Derive the CI regression thresholds from a measured run of the quick convergence study.

    python -m studies.thresholds

Runs ``studies.convergence --quick`` in memory and writes
``tests/regression_thresholds.csv``: per problem, method, variant, grid and
error, the largest allowed error (measured times ``ERROR_MARGIN``, and never
below ``ROUND_OFF_FLOOR`` for errors at round-off level); per problem, method,
variant and error, the smallest allowed fitted rate (measured minus
``RATE_MARGIN``). ``tests/test_regression.py`` checks a fresh run against it.
A change of thresholds is then a reviewable diff of that file.
"""

import sys

import numpy as np
import pandas as pd

from . import convergence
from ._common import REPO, study_parser, write_csv

THRESHOLDS = REPO / "tests" / "regression_thresholds.csv"
ERROR_MARGIN = 1.05
"""Errors are deterministic up to round-off; 5 % covers other BLAS builds, not a change of method."""
RATE_MARGIN = 0.05
ROUND_OFF_FLOOR = {"l2_nodal_percent": 1e-9, "l2_continuous": 1e-12, "h1_seminorm": 1e-10}
ERRORS = tuple(ROUND_OFF_FLOOR)


def measured_quick_run(jobs=1):
    """The quick convergence study and its rates, as (runs, rates) data frames."""
    frame = convergence.run_study(convergence.DEFAULT_PROBLEMS, list(convergence.METHODS),
                                  convergence.QUICK_GRIDS, jobs)
    return frame, convergence.all_rates(frame)


def derive(frame, rates):
    rows = []
    for r in frame.itertuples():
        for error in ERRORS:
            value = getattr(r, error)
            if np.isfinite(value):
                rows.append(dict(problem=r.problem, method=r.method, variant=r.variant,
                                 nx=r.nx, ny=r.ny, error=error, kind="max_error",
                                 measured=value,
                                 allowed=max(ERROR_MARGIN * value, ROUND_OFF_FLOOR[error])))
    for r in rates.itertuples():
        if np.isfinite(r.fitted_rate):
            rows.append(dict(problem=r.problem, method=r.method, variant=r.variant, nx=0, ny=0,
                             error=r.error, kind="min_rate", measured=r.fitted_rate,
                             allowed=r.fitted_rate - RATE_MARGIN))
    return pd.DataFrame(rows)


def check(frame, rates, thresholds):
    """Messages naming every case over its threshold (an empty list when all pass)."""
    failures = []
    runs = frame.set_index(["problem", "method", "variant", "nx", "ny"])
    fits = rates.set_index(["problem", "method", "variant", "error"])
    for t in thresholds.itertuples():
        if t.kind == "max_error":
            value = runs.loc[(t.problem, t.method, t.variant, t.nx, t.ny), t.error]
            if not value <= t.allowed:
                failures.append(f"{t.problem} {t.method}-{t.variant} {t.nx}x{t.ny} {t.error}: "
                                f"measured {value:.6e} > allowed {t.allowed:.6e}")
        else:
            value = fits.loc[(t.problem, t.method, t.variant, t.error), "fitted_rate"]
            if not value >= t.allowed:
                failures.append(f"{t.problem} {t.method}-{t.variant} fitted rate of {t.error}: "
                                f"measured {value:.3f} < allowed {t.allowed:.3f}")
    return failures


def main(argv=None):
    parser = study_parser("thresholds", __doc__.split("\n")[0], writes_reports=False)
    parser.add_argument("--jobs", type=int, default=1, help="parallel processes (default 1)")
    args = parser.parse_args(argv)
    if args.jobs < 1:
        parser.error(f"--jobs must be at least 1, got {args.jobs}")
    frame, rates = measured_quick_run(args.jobs)
    thresholds = derive(frame, rates)
    write_csv(THRESHOLDS, thresholds)
    print(f"wrote {len(thresholds)} thresholds to {THRESHOLDS}")


if __name__ == "__main__":
    sys.exit(main())
