"""SSPH against FEM P1 on one grid in alternating rounds: issue 12's speed ratio, measured so that
a machine whose speed drifts over minutes moves both sides alike.

    python -m studies.head_to_head                          # 10^6 nodes, 5 rounds
    python -m studies.head_to_head --nodes 3e5 --rounds 3

``studies.performance`` runs each case's repeats one after another, so on a machine whose
speed changes from one minute to the next, SSPH and FEM are timed at different moments. Here
each round runs every method once, each run in a fresh process of its own (as every
performance case), in an order rotated from one round to the next; a round's ratio is each
SSPH method's end to end over the best FEM P1 end to end of the same round, and the verdict
is the median of the rounds' ratios against :data:`studies.performance.RATIO_TARGET`. Writes
``head_to_head.csv`` and ``head_to_head.md``.
"""

import math
import sys
from dataclasses import replace

import numpy as np
import pandas as pd

from ._common import (markdown_table, prepare_out, run_header, staged_output, study_parser,
                      write_csv, write_text)
from .performance import (COLUMNS, GROUP, MAX_REPEATS, MIN_NODES, PROBLEM, RATIO_TARGET, Case,
                          _seconds, in_fresh_process, name, run_case)

METHODS = ("ssph-rsgf-amg", "ssph-rgf", "fem-tensor-P1-amg", "fem-tensor-P1-direct")
"""The SSPH methods of issue 12's ratio and FEM P1 with each of its solvers (the ratio is to
FEM P1's best)."""
NODES = 1e6
"""The size of issue 12's ratio (``--nodes``)."""
ROUNDS = 5
"""Rounds by default (``--rounds``)."""
KEY = [column for column in GROUP if column != "domain"]
"""The columns that name a method's rows (the grid is the one domain here)."""
MIN_ROUNDS = 3
"""Rounds with a ratio that a verdict needs: with fewer, one slow moment decides it."""
MAX_NODES = 4e6
"""The largest ``--nodes``: FEM P1 with SuperLU needs about 15 GB there."""
WARM_UP_NODES = 3e4
"""Before its timed run, each process runs its method once on a grid of about this many
nodes (or of the timed run's size, if smaller; rows record it as ``warm_up_nodes``),
untimed: loading compiled code and imports is a cost per process, not per solve (at 1,035
nodes a cold run of SSPH took 0.34-0.47 s, FEM P1 with AMG 0.21-0.31 s). Above
:data:`sspheat._parallel.PARALLEL_MIN`, so that the kernels' multi-core variants are loaded
(and, on a fresh clone, compiled) in the warm-up too, not in the timed run."""


def warm_then_run(case):
    """``run_case(case)`` after one untimed run of the same method at :data:`WARM_UP_NODES`
    (or the case's size, if smaller), with ``warm_up_nodes`` the nodes of that run."""
    warm = run_case(replace(case, target=min(case.target, WARM_UP_NODES)))
    return dict(run_case(case), warm_up_nodes=warm["nodes"])


def order_of(round_number, methods=METHODS):
    """The methods in the order round ``round_number`` (from 0) runs them: rotated by one
    each round, so that each method runs first, second, ... equally often.

    >>> order_of(1, ("a", "b", "c"))
    ('b', 'c', 'a')
    """
    shift = round_number % len(methods)
    return tuple(methods[shift:] + methods[:shift])


def run_rounds(nodes, rounds, methods=METHODS, worker=warm_then_run):
    """Every method once per round, each run in a fresh process (``worker``, by default
    :func:`warm_then_run`), in :func:`order_of`'s order.

    A run that raises, dies or is not run (its estimated peak above the memory available)
    gives a row with its ``failure``; the rounds go on. Returns the rows, with ``round`` (from
    1), ``position`` (from 1) and ``warm_up_nodes`` besides the columns of ``performance.csv``.
    """
    from tqdm import tqdm

    plan = [(r, position, method) for r in range(rounds)
            for position, method in enumerate(order_of(r, methods))]
    rows = []
    for r, position, method in tqdm(plan, desc="head to head", disable=None, leave=False):
        row = in_fresh_process(Case(method, nodes, repeats=1), worker)
        rows.append(dict(row, round=r + 1, position=position + 1))
    return pd.DataFrame(rows).reindex(columns=["round", "position", *COLUMNS, "warm_up_nodes"])


def round_ratios(frame):
    """Each finished SSPH run's end to end over the best finished FEM P1 end to end of its
    round; a round in which no FEM P1 run finished has no ratio.

    >>> rows = pd.DataFrame(dict(round=[1, 1, 1, 2, 2], method=["ssph", "fem", "fem", "ssph",
    ...     "fem"], variant=["rsgf", "P1", "P1", "rsgf", "P1"], solver_setting=["amg", "amg",
    ...     "direct", "amg", "amg"], end_to_end_seconds=[2.0, 8.0, 10.0, 3.0, 10.0],
    ...     failure=[None, None, None, None, "MemoryError: ..."]))
    >>> round_ratios(rows)[["round", "ratio"]].values.tolist()
    [[1.0, 0.25]]
    """
    done = frame[frame.failure.isna()]
    fem = done[(done.method == "fem") & (done.variant == "P1")]
    best = fem.groupby("round").end_to_end_seconds.min().rename("fem_p1_best_seconds")
    ssph = done[done.method == "ssph"].join(best, on="round", how="inner")
    return ssph.assign(ratio=ssph.end_to_end_seconds / ssph.fem_p1_best_seconds)


def labels_of(frame):
    """Each method of ``frame`` (its :data:`KEY`) and its name, in the order of the rows."""
    return {m: name(*m) for m in frame[KEY].drop_duplicates().itertuples(index=False, name=None)}


def verdicts(frame):
    """Per SSPH method: the rounds with a ratio, their median and range, the ratio of the
    medians (SSPH's median end to end over the median of the rounds' best FEM P1, a check
    that the verdict does not hang on how the rounds pair up), and the verdict: the median
    ratio against :data:`RATIO_TARGET` (not checked with fewer than :data:`MIN_ROUNDS`
    rounds, or at a size other than the target's 10^6 nodes)."""
    rows = []
    ratios = dict(tuple(round_ratios(frame).groupby(KEY, sort=False)))
    at_target = bool(((frame.nodes >= 0.9e6) & (frame.nodes <= 1.1e6)).all())
    for m, label in labels_of(frame).items():
        if m[0] != "ssph":
            continue
        g = ratios.get(m)
        rounds = 0 if g is None else len(g)
        if rounds < MIN_ROUNDS:
            rows.append([label, f"{rounds}", "—", "—", "—",
                         f"not checked ({rounds} round(s) with a ratio; a verdict needs "
                         f"{MIN_ROUNDS})"])
            continue
        median = float(g.ratio.median())
        of_medians = g.end_to_end_seconds.median() / g.fem_p1_best_seconds.median()
        met = "met" if median <= RATIO_TARGET else "**not met**"
        rows.append([label, f"{len(g)}", f"{median:.2f}",
                     f"{g.ratio.min():.2f}–{g.ratio.max():.2f}", f"{of_medians:.2f}",
                     f"{met}: median {median:.2f} (target ≤ {RATIO_TARGET})" if at_target
                     else "not checked (the target is at 10^6 nodes)"])
    return rows


def report(frame, out):
    """Write head_to_head.md from the rounds' rows, finished and not."""
    nodes = int(frame.nodes.iloc[0])
    rounds = int(frame["round"].max())
    warm = " or ".join(f"{n:,}" for n in sorted(set(frame.warm_up_nodes.dropna().astype(int))))
    lines = run_header("Head to head: SSPH against FEM P1 in alternating rounds", "head_to_head")
    lines += [
        f"Problem {PROBLEM} (T = e^(xy)) on the {nodes:,}-node grid of [0, 1] × [0, 2], the "
        "cases of studies.performance (the same methods, solvers, steps and end to end), "
        f"in {rounds} rounds. Each round runs every method once, each run in a fresh process, "
        "in an order rotated by one from round to round; each process first runs its method "
        f"once on {warm or 'fewer'} nodes, untimed (loading compiled code and "
        "imports), then the timed run at the full size. A round's ratio is each SSPH "
        "method's end to end over the best FEM P1 end to end (of its solvers) in the same "
        "round, so that a machine "
        "whose speed drifts between rounds moves both sides of it; the verdict is the "
        f"median of the rounds' ratios (issue 12: at most {RATIO_TARGET} at 10^6 nodes), "
        f"and needs {MIN_ROUNDS} rounds with a ratio. Beside it, the ratio of the medians "
        "(SSPH's median end to end over the median of the rounds' best FEM P1): where the "
        "two differ much, the verdict hangs on how the rounds pair up.",
        "",
        "## The ratio", "",
    ]
    lines += markdown_table(["SSPH", "rounds with a ratio", "median ratio to best FEM P1",
                             "range over the rounds", "ratio of the medians", "verdict"],
                            verdicts(frame)) + [""]
    labels = labels_of(frame)
    ratios = round_ratios(frame)
    rows = []
    for r, g in frame.groupby("round", sort=True):
        g = g.sort_values("position")
        order = list(g[KEY].itertuples(index=False, name=None))
        seconds = {m: "failed" if isinstance(failure, str) else f"{t:.3g}"
                   for m, failure, t in zip(order, g.failure, g.end_to_end_seconds)}
        of_round = ratios[ratios["round"] == r].set_index(KEY).ratio
        rows.append([f"{r}", ", ".join(labels[m] for m in order),
                     *(seconds.get(m, "—") for m in labels),
                     *(f"{of_round[m]:.2f}" if m in of_round.index else "—"
                       for m in labels if m[0] == "ssph")])
    lines += ["## Every round", "", "End to end (s) of each run, in the order of the round, "
              "and each SSPH method's ratio to the round's best FEM P1.", ""]
    lines += markdown_table(["round", "order", *labels.values(),
                             *(f"{labels[m]} ratio" for m in labels if m[0] == "ssph")],
                            rows) + [""]
    done = frame[frame.failure.isna()]
    spread = []
    for m, g in done.groupby(KEY, sort=False):
        t = g.end_to_end_seconds
        system = g.system_cpu_seconds
        spread.append([labels[m], f"{len(g)}", f"{t.min():.3g}–{t.max():.3g}",
                       f"{t.max() / t.min():.2f}",
                       f"{_seconds(system.min())}–{_seconds(system.max())}",
                       f"{g.iterations.median():.0f}",
                       f"{g.peak_rss_mb.max():.0f}", f"{g.l2_nodal_percent.median():.4g}"])
    lines += ["## How much each method's time moved", "",
              "The same run of the same code, from round to round: the machine's drift, which "
              "the ratios of one round share as far as it slows both sides alike. System CPU: "
              "the seconds the run's process spent in the kernel over its end to end (on this "
              "machine mostly the first writes to memory fresh from the operating system, "
              "whose cost moves from minute to minute and weighs on the method that writes "
              "more fresh memory: docs/scale.md).", ""]
    lines += markdown_table(["method", "runs finished", "end to end (s)", "largest over "
                             "smallest", "system CPU (s)", "iterations", "peak RSS (MB)",
                             "Eq. (15) error (%)"], spread) + [""]
    failures = frame[frame.failure.notna()]
    if len(failures):
        lines += ["## Runs that did not finish or were not run", ""]
        methods = failures[KEY].itertuples(index=False, name=None)
        lines += markdown_table(["round", "method", "what happened"],
                                [[f"{r}", labels[m], failure] for r, m, failure
                                 in zip(failures["round"], methods, failures.failure)]) + [""]
    write_text(out / "head_to_head.md", "\n".join(lines))


def main(argv=None):
    parser = study_parser("head_to_head", __doc__.split("\n")[0])
    parser.add_argument("--nodes", type=float, default=NODES,
                        help=f"about this many grid nodes (default {NODES:g}, the size of "
                             f"issue 12's ratio; from {MIN_NODES:g} to {MAX_NODES:g})")
    parser.add_argument("--rounds", type=int, default=ROUNDS,
                        help=f"rounds (default {ROUNDS}; a verdict needs {MIN_ROUNDS}, at most "
                             f"{MAX_REPEATS})")
    args = parser.parse_args(argv)
    if not (math.isfinite(args.nodes) and MIN_NODES <= args.nodes <= MAX_NODES):
        parser.error(f"--nodes must be a finite number of nodes from {MIN_NODES:g} to "
                     f"{MAX_NODES:g} (FEM P1 with SuperLU runs in every round), got "
                     f"{args.nodes:g}")
    if not 1 <= args.rounds <= MAX_REPEATS:
        parser.error(f"--rounds must be from 1 to {MAX_REPEATS}, got {args.rounds}")
    out = prepare_out(parser, args.out)
    with staged_output(parser, out) as stage:
        frame = run_rounds(args.nodes, args.rounds)
        write_csv(stage / "head_to_head.csv", frame)
        report(frame, stage)
    print(f"wrote {out / 'head_to_head.md'} and {out / 'head_to_head.csv'}")


if __name__ == "__main__":
    sys.exit(main())
