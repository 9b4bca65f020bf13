"""Sparse linear solvers for the collocation system, and the checks of what they return.

``"direct"`` is SuperLU (:func:`scipy.sparse.linalg.splu`); ``"amg"`` is BiCGStab (the SSPH
collocation matrix is not symmetric, so CG does not apply) preconditioned by an algebraic
multigrid V-cycle (:mod:`sspheat.equations.multigrid`): Ruge-Stueben when the matrix has a
positive diagonal and no positive off-diagonal entry (the condensed interior system on grids:
4 iterations to 1e-10 at 250,000 nodes), smoothed aggregation otherwise (scattered nodes,
SSPH boundary rows; Ruge-Stueben diverged on the full system with SSPH boundary rows in our
trials, and took 45 to 61 iterations on scattered nodes of the disc at 10^5 nodes, against
11); ``"auto"`` picks the direct solver up to ``AUTO_DIRECT_LIMIT`` unknowns and AMG above.

An AMG solve stops at ``rtol`` or, on large systems, later: where ``rtol``
would let the algebraic error approach the discretisation error, it goes on
to the residual :func:`discretisation_target` sets from the system's size and
condition (a fixed rtol of 1e-10 left an algebraic error of more than 1 % of the
discretisation error on 10^6 scattered nodes of the disc, see
:data:`DISCRETISATION_FRACTION`, and would exceed it at 10^7).

Every solve checks its result before returning it: finite values, a relative
residual within :data:`MAX_DIRECT_RESIDUAL` (direct) or ``10 * rtol`` (AMG),
and a condition number below :data:`MAX_CONDITION`. It raises
:class:`SolveError` otherwise, carrying the :class:`SolveInfo`.
"""

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numba import njit

from .._random import seeded_global_generator
from .._validation import (field_values, warn_caller, integer_at_least, one_of, refuse_booleans,
                          relative_tolerance)
from ._bicgstab import bicgstab
from .multigrid import AMG_MAX_COARSE, _unit_scale, amg_hierarchy, single_precision_cycle

SOLVERS = ("direct", "amg", "auto")
AUTO_DIRECT_LIMIT = 20_000
"""Unknowns above which ``solver="auto"`` uses AMG: measured crossover on grids, where
SuperLU took 0.09 s and AMG 0.07 s at 20,000 nodes, 0.73 s and 0.29 s at 100,000."""
MAX_CONDITION = 1e12
"""Largest accepted 1-norm condition number of a collocation system: with it, round-off
alone may cost about 1e-4 relative accuracy. Measured on [0, 1] x [0, 2]: uniform and
moderately perturbed grids from 17x33 to 65x129 gave 3e2-4e5 (it grows like the node
count); perturbed grids whose stencils made the matrix singular gave 3e16-7e21."""
MAX_DIRECT_RESIDUAL = 1e-9
"""Largest accepted relative residual ``||A x - b|| / ||b||`` of a direct solve: SuperLU
leaves 1e-15-1e-14 on sound systems, and 8e-9-7e-6 was measured on singular ones."""
DISCRETISATION_FRACTION = 1e-3
"""``eta`` of :func:`discretisation_target`. Measured algebraic error over discretisation
error (exp_xy, RSGF, d = 2, against a direct solve) at the relative residual this sets:
1e-4 on 10^6 scattered nodes of the unit disc (residual 6.7e-13; 1.2e-2 at 1e-10), 6e-6
on 10^5 of them (2.2e-11), 2.7e-5 on the 10^6-node grid of [0, 1] x [0, 2] (9e-13)."""
TARGET_FLOOR = 1e-13
"""Tightest relative residual :func:`discretisation_target` asks for: BiCGStab reached
2e-14 on 10^6 scattered nodes (at 1e-13 requested), and round-off keeps the true residual
above about 1e-15."""
CONTINUATION_ITERATIONS = 4
"""Iterations per round when an AMG solve goes on from ``rtol`` to the discretisation
target: a round that does not reduce the residual tenfold ends the solve (stagnation at
round-off), so a target that cannot be reached costs one round."""
TARGET_SLACK = 100.0
"""An AMG solve that ends above this many times its :func:`discretisation_target` warns
(round-off can hold the residual a little above a target at the floor; the measured solves
ended below it: 8e-14 on 10^7 scattered disc nodes for a target of 1e-13)."""
WARN_RTOL = 1e-8
"""AMG tolerances above this get a warning: at 10^6 nodes rtol = 1e-8 already left an
algebraic error of 0.6 % of the discretisation error, and rtol = 10 gave a 79 % error."""


class SolveError(RuntimeError):
    """A linear solve whose result cannot be vouched for; ``info`` says what was measured."""

    def __init__(self, message, info):
        super().__init__(message)
        self.info = info


@dataclass(frozen=True)
class SolveInfo:
    """How a linear system was solved, and how far its result can be trusted.

    Attributes
    ----------
    solver : str
        "direct", "amg-rs" (Ruge-Stueben) or "amg-sa" (smoothed aggregation).
    iterations : int
        BiCGStab iterations (0 for direct).
    residual : float
        Final relative residual ``||A x - b|| / ||b||``.
    condition : float
        Estimate of the 1-norm condition number of A: Hager-Higham's estimate
        of ``||A^-1||_1`` through the LU factors (direct), or the lower bound
        ``||A||_1 ||x||_1 / ||b||_1`` that the solution itself gives (AMG,
        where another estimate would cost several more solves).
    condition_kind : str
        "estimate" or "lower bound", as above.
    target : float
        The relative residual an AMG solve aimed at: ``rtol``, or the tighter
        :func:`discretisation_target` (0 for direct).
    """

    solver: str
    iterations: int
    residual: float
    condition: float
    condition_kind: str
    target: float = 0.0


def discretisation_target(rtol, unknowns, condition):
    """The relative residual at which an AMG solve stops: ``rtol``, or tighter on large systems.

    The algebraic error of a solve is about ``condition * residual`` relative to the
    solution, and the discretisation error of a second-order method on ``unknowns``
    nodes in 2D falls like ``1 / unknowns``; the target keeps the first a fraction
    of the second: ``min(rtol, max(TARGET_FLOOR, eta / (condition * unknowns)))``,
    eta = :data:`DISCRETISATION_FRACTION`, measured to keep the algebraic error
    below 1e-4 of the discretisation error (``condition`` is the lower bound
    ``||A||_1 ||x||_1 / ||b||_1`` of the solution at ``rtol``).

    The ``1 / unknowns`` is that of second order. At order 4 the error falls like
    ``unknowns^-2``, so on large systems the target keeps a larger fraction than ``eta``
    (order 4 starts from rtol 1e-12, measured up to 51,000 nodes: docs/orders.md). From
    about 10^7 unknowns the floor binds (the disc's wanted residual is about 7e-15 there).

    >>> discretisation_target(1e-10, 10_000, 100.0)   # small systems keep rtol
    1e-10
    >>> print(f"{discretisation_target(1e-10, 10**6, 1e3):.0e}")
    1e-12
    >>> discretisation_target(1e-10, 10**8, 1e4)      # never below the floor
    1e-13
    """
    wanted = DISCRETISATION_FRACTION / (max(condition, 1.0) * unknowns)
    return float(min(rtol, max(TARGET_FLOOR, wanted)))


def check_solver_options(solver, rtol, maxiter):
    """Validate the solver options up front (the rtol warning waits for the solver that
    is used: see :func:`solve_checked`)."""
    one_of(solver, SOLVERS, "solver")
    rtol = relative_tolerance(rtol, "rtol")
    return solver, rtol, integer_at_least(maxiter, 1, "maxiter")


def solve_linear(A, rhs, solver="auto", rtol=1e-10, maxiter=200):
    """Solve ``A x = rhs``; return ``(x, SolveInfo)`` or raise :class:`SolveError`.

    Parameters
    ----------
    A : sparse matrix, shape (n, n)
    rhs : ndarray, shape (n,)
    solver : {"direct", "amg", "auto"}
    rtol : float
        Relative residual the AMG solver must reach, in (0, 1).
    maxiter : int
        Largest number of AMG-preconditioned BiCGStab iterations.

    Examples
    --------
    >>> import numpy as np, scipy.sparse as sp
    >>> x, info = solve_linear(sp.diags([2.0, 4.0]).tocsr(), np.array([2.0, 2.0]))
    >>> x.tolist(), info.solver, info.condition
    ([1.0, 0.5], 'direct', 2.0)
    """
    options = check_solver_options(solver, rtol, maxiter)
    A, rhs = _linear_system(A, rhs)
    return solve_checked(A, rhs, *options)


def _linear_system(A, rhs):
    """``A`` as CSR and ``rhs`` as a float vector, checked to be a real square system."""
    if not sp.issparse(A):
        raise TypeError(f"A must be a scipy sparse matrix, got {type(A).__name__}")
    if A.ndim != 2 or A.shape[0] != A.shape[1] or A.shape[0] == 0:
        raise ValueError(f"A must be a non-empty square matrix, got shape {A.shape}")
    if np.iscomplexobj(A.data):
        raise TypeError("A must be real, got complex entries")
    refuse_booleans(A, "A")
    refuse_booleans(rhs, "rhs")
    rhs = field_values(rhs, A.shape[0], "rhs")
    return A.tocsr(), rhs


def solve_checked(A, rhs, solver, rtol, maxiter):
    """:func:`solve_linear` with options already validated by :func:`check_solver_options`.

    Systems no larger than AMG's coarsest level (:data:`AMG_MAX_COARSE` unknowns) are
    solved directly even with ``solver="amg"``, and ``SolveInfo.solver`` says so: there the
    hierarchy has one level, and BiCGStab can break down on its exact preconditioner. An
    AMG solve with ``rtol`` above :data:`WARN_RTOL` warns (a direct one does not use it).
    """
    refuse_booleans(A, "A")
    refuse_booleans(rhs, "rhs")
    if not np.all(np.isfinite(rhs)):
        raise ValueError("the right-hand side overflows (it has non-finite values): the source "
                         "or boundary data are too large for double precision; rescale them")
    if solver == "auto":
        solver = "direct" if A.shape[0] <= AUTO_DIRECT_LIMIT else "amg"
    if A.shape[0] <= AMG_MAX_COARSE:
        solver = "direct"
    A = A.tocsr()
    if solver == "direct":
        return _checked(A, rhs, *_direct(A, rhs), MAX_DIRECT_RESIDUAL)
    if rtol > WARN_RTOL:
        warn_caller(f"rtol={rtol:g} is above {WARN_RTOL:g}: the AMG solve may then limit "
                    "the accuracy, not the discretisation")
    return _checked(A, rhs, *_amg(A, rhs, rtol, maxiter), 10 * rtol)


def _one_norm(A):
    """``||A||_1`` of a CSR matrix without the copy of A that ``scipy.sparse.linalg.norm``
    makes (2 GB at 10^7 disc nodes, with the AMG hierarchy alive)."""
    return float(_column_abs_sums(A.indices, A.data, A.shape[1]).max())


@njit(cache=True)
def _column_abs_sums(indices, data, n):
    sums = np.zeros(n)
    for k in range(indices.size):
        sums[indices[k]] += abs(data[k])
    return sums


def _direct(A, rhs):
    try:
        lu = spla.splu(A.tocsc())
    except RuntimeError as exc:   # SuperLU: "Factor is exactly singular"
        return np.full(A.shape[0], np.nan), "direct", 0, np.inf, f" ({exc})", 0.0
    x = lu.solve(rhs)
    if not np.all(np.isfinite(x)):
        return x, "direct", 0, np.inf, "", 0.0
    inverse = spla.LinearOperator(A.shape, matvec=lu.solve, rmatvec=lambda v: lu.solve(v, "T"),
                                  dtype=float)
    return x, "direct", 0, _seeded_norm_estimate(inverse) * _one_norm(A), "", 0.0


CONDITION_SEED = 0
"""Seed of the random start vectors of the estimate of ``||A^-1||_1``."""


def _seeded_norm_estimate(operator):
    """``scipy.sparse.linalg.onenormest(operator)`` from fixed start vectors: it draws them
    from numpy's global generator, which made the condition column of the reports differ
    from run to run; the generator's state is restored after."""
    with seeded_global_generator(CONDITION_SEED):
        return spla.onenormest(operator)


def _amg(A, rhs, rtol, maxiter):
    """BiCGStab with the :func:`amg_hierarchy` to ``rtol``, then on to the
    :func:`discretisation_target` in rounds of :data:`CONTINUATION_ITERATIONS` until it is
    reached, the residual stagnates or ``maxiter`` iterations are spent."""
    A = A.astype(float, copy=False)   # the products sum in the matrix's type
    hierarchy, kind = amg_hierarchy(A)
    preconditioner = single_precision_cycle(hierarchy)
    del hierarchy   # the cycle has its own copy, in single precision
    # pyamg squares the entries of its vectors in norms: solved for rhs scaled near 1 (by a
    # power of two, which changes no digit), data of 1e-300 or 1e300 solve alike
    scale = _unit_scale(rhs)
    x, used, target = _preconditioned_solve(A, scale * rhs, rtol, maxiter, preconditioner)
    return x / scale, kind, used, 0.0, "", target


def _preconditioned_solve(A, rhs, rtol, maxiter, preconditioner):
    """The iterate, iterations and target of :func:`_amg`'s BiCGStab rounds."""
    norm_rhs = np.linalg.norm(rhs)
    x, used, residual = _bicgstab(A, preconditioner, rhs, None, rtol, maxiter, norm_rhs)
    target = rtol
    if np.all(np.isfinite(x)) and norm_rhs > 0:
        lower_bound = _one_norm(A) * np.abs(x).sum() / np.abs(rhs).sum()
        target = discretisation_target(rtol, A.shape[0], lower_bound)
        # BiCGStab's recurrence can drift from the true residual on ill-conditioned systems:
        # the rounds decide on the true one
        residual = _true_residual(A, x, rhs)
    # each round either reaches the target, reduces the residual tenfold, or ends the loop;
    # a round that does worse (a breakdown, NaN) leaves the iterate it started from
    for _ in range(maxiter):
        if not (residual > target and used < maxiter):
            break
        candidate, more, _ = _bicgstab(A, preconditioner, rhs, x, target,
                                       min(CONTINUATION_ITERATIONS, maxiter - used), norm_rhs)
        used += more
        reached = _true_residual(A, candidate, rhs)
        if reached < residual:
            x = candidate
        stalled = not reached <= 0.1 * residual
        residual = min(residual, reached)
        if stalled:
            break
    if TARGET_SLACK * target < residual <= 10 * rtol:   # above 10 rtol, _checked refuses it
        warn_caller(f"the AMG solve stopped at a relative residual of {residual:.2g}, above "
                    f"{TARGET_SLACK:g} times the {target:.2g} that keeps the algebraic error "
                    "far below the discretisation error (discretisation_target); the system may "
                    "be nearly singular: compare with solver='direct'")
    return x, used, target


def _true_residual(A, x, rhs):
    """``||rhs - A x|| / ||rhs||`` (inf where x is not finite), both norms of the vectors
    divided by their largest entry: squared, values above 1e154 overflow."""
    if not np.all(np.isfinite(x)):
        return np.inf
    return _norm(rhs - A @ x) / _norm(rhs)


def _norm(v):
    """The 2-norm of ``v`` without overflow or underflow in its squares."""
    scale = _unit_scale(v)
    return float(np.linalg.norm(scale * v)) / scale


def _bicgstab(A, preconditioner, rhs, x0, rtol, maxiter, norm_rhs):
    """BiCGStab (pyamg's iteration, :mod:`._bicgstab`) from ``x0`` to relative residual
    ``rtol``; returns the iterate, the iterations and its relative residual as the
    recurrence measured it."""
    with np.errstate(all="ignore"):   # a breakdown shows in the checks of _checked
        x, norms = bicgstab(A, rhs, x0, rtol, maxiter, preconditioner)
    reached = norms[-1] / norm_rhs if norm_rhs > 0 else 0.0
    return x, len(norms) - 1, reached


def _checked(A, rhs, x, kind, iterations, condition, detail, target, max_residual):
    """The solution and its SolveInfo, or SolveError if it cannot be vouched for."""
    finite = bool(np.all(np.isfinite(x)))
    norm_rhs = np.abs(rhs).sum()
    if finite and norm_rhs > 0:
        with np.errstate(over="ignore"):
            residual = _true_residual(A, x, rhs)
            lower_bound = float(_one_norm(A) * np.abs(x).sum() / norm_rhs)
    else:
        residual, lower_bound = (0.0, 0.0) if finite else (np.inf, np.inf)
    estimate = kind == "direct"
    info = SolveInfo(kind, iterations, residual, float(max(condition, lower_bound)),
                     "estimate" if estimate else "lower bound", target)
    if not finite:
        raise SolveError(f"the {kind} solve returned non-finite values{detail}: the collocation "
                         "matrix is singular", info)
    if not residual <= max_residual:
        hint = ("use solver='direct' or raise maxiter" if not estimate else
                "the collocation matrix is numerically singular")
        raise SolveError(f"the {kind} solve reached a relative residual of {residual:.3g} "
                         f"(after {iterations} iterations), above {max_residual:g}; {hint}", info)
    if not info.condition <= MAX_CONDITION:
        raise SolveError(f"the collocation matrix has a condition number of about "
                         f"{info.condition:.3g} ({info.condition_kind}), above {MAX_CONDITION:g}: "
                         "the system is nearly singular and its solution cannot be trusted", info)
    return x, info

