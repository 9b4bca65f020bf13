import gc
import os

import numpy as np
import pytest
from hypothesis import settings

# Property tests (tests/test_properties.py) run a fixed, derandomised set of examples in CI, so
# a failure reproduces on every machine; HYPOTHESIS_PROFILE=explore searches further at random.
settings.register_profile("ci", max_examples=25, deadline=None, derandomize=True, database=None,
                          print_blob=True)
settings.register_profile("explore", max_examples=500, deadline=None, database=None,
                          print_blob=True)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))


def fitted_rate(spacing, errors):
    """Least-squares slope of log(error) against log(spacing)."""
    return float(np.polyfit(np.log(spacing), np.log(errors), 1)[0])


@pytest.fixture
def rng():
    return np.random.default_rng(20121213)


@pytest.fixture
def without_cyclic_collector():
    """Python's cyclic garbage collector off for the test, after one full collection, and
    back to its previous state after: objects in reference cycles stay until collected by
    hand, as a leak would keep them."""
    enabled = gc.isenabled()
    gc.collect()
    gc.disable()
    yield
    if enabled:
        gc.enable()
