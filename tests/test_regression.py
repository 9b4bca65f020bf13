"""CI regression: the quick convergence study against tests/regression_thresholds.csv.

The thresholds come from a measured run (``python -m studies.thresholds``), with the
margins stated in studies/thresholds.py: 5 % on errors, 0.05 on fitted rates.
"""

import pandas as pd
import pytest

from studies import thresholds


@pytest.fixture(scope="module")
def quick_run():
    return thresholds.measured_quick_run()


@pytest.fixture(scope="module")
def limits():
    return pd.read_csv(thresholds.THRESHOLDS)


def test_quick_study_is_within_thresholds(quick_run, limits):
    failures = thresholds.check(*quick_run, limits)
    assert not failures, f"{len(failures)} case(s) over threshold:\n" + "\n".join(failures)


def test_thresholds_cover_every_quick_case(quick_run, limits):
    frame, _ = quick_run
    covered = set(map(tuple, limits[limits.kind == "max_error"][
        ["problem", "method", "variant", "nx", "ny"]].to_numpy()))
    assert covered == set(map(tuple, frame[["problem", "method", "variant", "nx", "ny"]].to_numpy()))


def test_check_names_a_case_over_its_threshold(quick_run, limits):
    frame, rates = quick_run
    worse = frame.copy()
    hit = (worse.problem == "example3") & (worse.variant == "rsgf") & (worse.nx == 17)
    worse.loc[hit, "l2_nodal_percent"] *= 1.2
    slower = rates.copy()
    slower.loc[(slower.problem == "exp_xy") & (slower.variant == "P2"), "fitted_rate"] -= 0.5
    failures = thresholds.check(worse, slower, limits)
    assert any(f.startswith("example3 ssph-rsgf 17x37 l2_nodal_percent: measured") for f in failures)
    assert any(f.startswith("exp_xy fem-P2 fitted rate of") for f in failures)
