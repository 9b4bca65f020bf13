"""numpy's global generator at a fixed seed while a library draws from it."""

from contextlib import contextmanager

import numpy as np


@contextmanager
def seeded_global_generator(seed):
    """Seed numpy's global generator with ``seed`` inside the block, and restore its state
    after: scipy's ``onenormest`` and pyamg's spectral-radius estimates draw their start
    vectors from it, so their results otherwise differ from run to run.

    >>> before = np.random.get_state()[1].copy()
    >>> with seeded_global_generator(0):
    ...     first = np.random.rand()
    >>> with seeded_global_generator(0):
    ...     again = np.random.rand()
    >>> first == again, bool((np.random.get_state()[1] == before).all())
    (True, True)
    """
    state = np.random.get_state()
    np.random.seed(seed)
    try:
        yield
    finally:
        np.random.set_state(state)
