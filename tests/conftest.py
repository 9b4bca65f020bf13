import numpy as np
import pytest


def fitted_rate(spacing, errors):
    """Least-squares slope of log(error) against log(spacing)."""
    return float(np.polyfit(np.log(spacing), np.log(errors), 1)[0])


@pytest.fixture
def rng():
    return np.random.default_rng(20121213)
