"""When the compiled kernels spread their points over the cores."""

PARALLEL_MIN = 20_000
"""Fewest points a kernel spreads over the cores. Below, waking the threads costs more than
the work: at 1,000 points the parallel search and weights took from 0.2 to 70 ms, most often
several ms, when pyamg or SuperLU had just run, against 0.2 and 0.5 ms on one core."""


def in_blocks(kernel_range, kernel_blocks, n, *args):
    """Run a kernel over points 0..n-1.

    ``kernel_range(first, last, *args)`` handles points first..last-1 on one
    core; ``kernel_blocks(n, *args)`` runs it over blocks on every core. The
    blocks are used from :data:`PARALLEL_MIN` points on.
    """
    if n >= PARALLEL_MIN:
        kernel_blocks(n, *args)
    else:
        kernel_range(0, n, *args)
