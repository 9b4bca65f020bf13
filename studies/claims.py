"""The paper's claims (docs/paper.md), checked against the measured studies.

    python -m studies.claims

Reads ``convergence.csv``, ``support_sweep.csv`` and ``support_sweep_timing.csv``
from ``--out`` (run ``studies.convergence`` and ``studies.support_sweep`` first)
and writes ``claims.md`` there. Every verdict is computed from those numbers. Claim 5 also
reports the measured effect of averaging the source (issue 11) from ``work_precision.csv``
(``studies.work_precision``) where ``--out`` has it, and says so where it has not.
"""

import sys
from pathlib import Path

import numpy as np
import pandas as pd

from sspheat import problems

from ._measure import METHODS
from ._common import (SUPPORT_FACTOR, describe_failure, finished, fmt, markdown_table,
                      prepare_out, rate_text, run_header, staged_output, study_parser, write_text)
from .convergence import asymptotic_rate
from .support_sweep import KERNELS, d_label
from . import work_precision

HOLDS, PARTLY, FAILS, NOT_CHECKED = "holds", "holds partly", "does not hold", "not checked"
QUADRATIC = 2.0
"""The rate of claim 4."""
RATE_TOLERANCE = 0.2
"""A fitted rate within this of the claimed one counts as that rate."""
SMOOTH_HOMOGENEOUS = ("sin_sinh",)
SMOOTH_NONHOMOGENEOUS = ("example2", "example3", "exp_xy")
NON_SMOOTH_SOURCE = ("disc_kink", "disc_jump")
CSV_COLUMNS = {
    # file: (study that writes it, text columns, whole-number columns, number columns)
    "convergence": ("convergence", ("problem", "method", "variant"), ("nx", "ny", "nodes"),
                    ("spacing", "l2_nodal_percent", "l2_continuous")),
    "support_sweep": ("support_sweep", ("problem", "kernel", "status"), ("nx", "ny", "nodes"),
                      ("support_factor", "l2_nodal_percent")),
    "support_sweep_timing": ("support_sweep", ("kernel", "status"), ("nx", "ny"),
                             ("support_factor", "basis_seconds")),
}
"""The columns claims reads from each CSV; each also needs its ``failure`` column."""
CASE_COLUMNS = {
    "convergence": ("problem", "method", "variant", "nx", "ny"),
    "support_sweep": ("problem", "kernel", "nx", "ny", "support_factor"),
    "support_sweep_timing": ("kernel", "nx", "ny", "support_factor"),
}
"""The columns that name a case in each CSV: a case appears once (a repeated one would be
counted twice in a claim's tally)."""
SWEEP_STATUSES = ("ok", "too few neighbours", "failed")
ERROR_COLUMNS = {"convergence": ("l2_nodal_percent", "l2_continuous"),
                 "support_sweep": ("l2_nodal_percent",)}
"""The measured errors of each CSV: a run in which every one of a column is 0 was not measured
(round-off alone leaves more), and no claim can rest on it."""


def load(out):
    """The three CSVs as data frames, and ``work_precision.csv`` (None if missing: see
    :func:`load_remedy`); ValueError naming the file and what is wrong with it.

    Each must be readable, hold the columns of CSV_COLUMNS and at least one row; whole-number
    and number columns must hold numbers (numbers may be empty only for failed runs), and no
    case may appear twice (:data:`CASE_COLUMNS`). Failed
    runs stay in the convergence frame: no claim rests on them, and rates leave them out.
    """
    frames = {}
    for name, (study, text, whole, numbers) in CSV_COLUMNS.items():
        path = Path(out) / f"{name}.csv"
        if not path.exists():
            raise FileNotFoundError(f"{path} is missing: run python -m studies.{study} "
                                    f"--out {out} first")
        rerun = f"rerun python -m studies.{study} --out {out}"
        frames[name] = checked_table(path, read_table(path, rerun), text, whole, numbers, rerun)
        refuse_repeated_cases(path, frames[name], CASE_COLUMNS[name], rerun)
        unknown = set(frames[name].get("status", SWEEP_STATUSES)) - set(SWEEP_STATUSES)
        if unknown:
            raise ValueError(f"{path}: unknown status {sorted(unknown)[0]!r} (expected one of "
                             f"{', '.join(SWEEP_STATUSES)}); {rerun}")
        refuse_unmeasured(path, frames[name], ERROR_COLUMNS.get(name, ()), rerun)
    if finished(frames["convergence"]).empty:
        raise ValueError(f"{Path(out) / 'convergence.csv'}: no case finished; rerun "
                         f"python -m studies.convergence --out {out}")
    frames[REMEDY_CSV] = load_remedy(out)
    return frames


REMEDY_CSV = "work_precision"
"""The CSV of the work-precision study, whose non-smooth setups measure the remedy of claim 5."""
REMEDY_COLUMNS = (("setup", "method", "level"), ("nodes",), ("relative_l2",))
"""Its text, whole-number and number columns that claims reads (and ``failure``)."""


def load_remedy(out):
    """``work_precision.csv`` as a data frame, or None if ``out`` has none; ValueError naming
    the file and what is wrong with it (as :func:`load` for the other CSVs), or a setup or
    method the study does not know."""
    path = Path(out) / f"{REMEDY_CSV}.csv"
    if not path.exists():
        return None
    rerun = f"rerun python -m studies.{REMEDY_CSV} --out {out}"
    frame = checked_table(path, read_table(path, rerun), *REMEDY_COLUMNS, rerun)
    refuse_repeated_cases(path, frame, REMEDY_COLUMNS[0], rerun)
    for column, known in (("setup", work_precision.SETUPS), ("method", METHODS)):
        unknown = frame.index[~frame[column].isin(list(known))]
        if len(unknown):
            raise ValueError(f"{path}: {column} {frame.at[unknown[0], column]!r} in row "
                             f"{unknown[0] + 2} is not one of the study's ({', '.join(known)}); "
                             f"{rerun}")
    refuse_unmeasured(path, frame.drop(columns="problem", errors="ignore"), ("relative_l2",),
                      rerun)
    return frame


def refuse_unmeasured(path, frame, errors, rerun):
    """ValueError if a problem is not one the grid studies run, or if every error of one of
    the ``errors`` columns is 0 (the claims would judge numbers nobody measured)."""
    if "problem" in frame:
        known = list(problems.GRID_PROBLEMS)
        unknown = [p for p in frame.problem if p not in known and not str(p).startswith("mms:")]
        if unknown:
            row = frame.index[frame.problem == unknown[0]][0]
            raise ValueError(f"{path}: problem {unknown[0]!r} in row {row + 2} is not one the "
                             f"studies run ({', '.join(known)} or mms:EXPR); {rerun}")
    done = finished(frame)
    for column in errors:
        values = done[column].dropna()
        if len(values) and (values == 0).all():
            raise ValueError(f"{path}: every {column} of the finished cases is 0, which no "
                             f"solve measures (round-off alone leaves more); {rerun}")


def read_table(path, rerun):
    try:
        return pd.read_csv(path)
    except pd.errors.EmptyDataError:
        raise ValueError(f"{path} is empty; {rerun}") from None
    except (pd.errors.ParserError, UnicodeDecodeError, OSError) as exc:
        raise ValueError(f"cannot read {path} as CSV ({describe_failure(exc)}); {rerun}") from None


def checked_table(path, frame, text, whole, numbers, rerun):
    """``frame`` with its number columns as numbers, or ValueError naming what is wrong."""
    missing = [c for c in (*text, *whole, *numbers, "failure") if c not in frame.columns]
    if missing:
        raise ValueError(f"{path} lacks the column(s) {', '.join(missing)}; {rerun}")
    if frame.empty:
        raise ValueError(f"{path} has no rows; {rerun}")
    for column in text:
        if frame[column].isna().any():
            raise ValueError(f"{path}: column {column} is empty in row "
                             f"{frame.index[frame[column].isna()][0] + 2}; {rerun}")
    for column in (*whole, *numbers):
        values = pd.to_numeric(frame[column], errors="coerce")
        bad = values.isna() & frame[column].notna()
        if column in whole:
            bad |= ~np.isfinite(values) | (values % 1 != 0)
        else:   # measured errors, times and support factors: finite and not negative, or blank
            bad |= values.notna() & ~(np.isfinite(values) & (values >= 0))
        if bad.any():
            row = frame.index[bad][0]
            raise ValueError(f"{path}: column {column} holds '{frame[column][row]}' in row "
                             f"{row + 2}, not a {'whole' if column in whole else 'finite, non-negative'} "
                             "number; "
                             f"{rerun}")
        frame[column] = values
    return frame


def refuse_repeated_cases(path, frame, columns, rerun):
    """ValueError naming the first row that repeats an earlier row's case (``columns``)."""
    columns = list(columns)
    repeats = frame.index[frame.duplicated(columns)]
    if len(repeats):
        again = repeats[0]
        same = (frame[columns] == frame.loc[again, columns]).all(axis=1)
        case = ", ".join(f"{c} {frame.at[again, c]}" for c in columns)
        raise ValueError(f"{path}: row {again + 2} repeats the case of row "
                         f"{frame.index[same][0] + 2} ({case}); each case must appear once, "
                         f"{rerun}")


def ssph(frame):
    """The SSPH runs of convergence.csv, failed ones included (rates leave them out)."""
    return frame[frame.method == "ssph"]


def fit_grids(group):
    """'5×10 to 17×37': the finished grids an asymptotic rate of ``group`` is fitted over."""
    group = group.sort_values("spacing", ascending=False)
    fit = finished(group.iloc[1:] if len(group) >= 3 else group)
    return (f"{fit.nx.iloc[0]}×{fit.ny.iloc[0]} to {fit.nx.iloc[-1]}×{fit.ny.iloc[-1]}"
            if len(fit) else "no grid")


def claim_convergence(conv, sweep):
    """Claim 1: the L2 error decreases as the number of particles increases."""
    bad, total = [], 0
    for (problem, kernel), g in finished(ssph(conv)).groupby(["problem", "variant"]):
        if g.nx.nunique() < 2:
            continue
        e = g.sort_values("nodes").l2_nodal_percent.to_numpy()
        total += 1
        if np.any(np.diff(e) >= 0):
            bad.append(f"convergence study, {problem} {kernel.upper()}")
    ok = sweep[sweep.status == "ok"]
    for (problem, kernel, d), g in ok.groupby(["problem", "kernel", "support_factor"]):
        if g.nx.nunique() < 2:
            continue
        total += 1
        e = g.sort_values("nodes").l2_nodal_percent.to_numpy()
        if np.any(np.diff(e) >= 0):
            bad.append(f"sweep, {problem} {kernel.upper()} d = {d_label(d)}")
    if not total:
        return NOT_CHECKED, ["No SSPH series with 2 or more finished grids in convergence.csv "
                             "or support_sweep.csv."]
    verdict = HOLDS if not bad else PARTLY
    text = [f"Of {total} series (SSPH problem and kernel over the convergence grids, and each "
            f"example, kernel and d of the sweep over the paper's grids), {total - len(bad)} "
            "decrease monotonically with refinement."]
    if bad:
        text.append(f"Not monotone ({len(bad)}): " + "; ".join(bad[:12])
                    + (" …" if len(bad) > 12 else "") + ".")
    return verdict, text


def claim_rsgf_better(conv, sweep):
    """Claim 2: the revised super Gauss function always gives the smaller L2 error."""
    lines, worse, total = [], [], 0
    s = finished(ssph(conv))
    for error in ("l2_nodal_percent", "l2_continuous"):
        pivot = s.pivot_table(index=["problem", "nx", "ny"], columns="variant",
                              values=error).reindex(columns=list(KERNELS)).dropna()
        total += len(pivot)
        for (problem, nx, ny), r in pivot.iterrows():
            if r.rgf < r.rsgf:
                worse.append(f"{problem} {nx}×{ny} ({error}: RGF {fmt(r.rgf)} < RSGF {fmt(r.rsgf)})")
    pivot = sweep[sweep.status == "ok"].pivot_table(
        index=["problem", "nx", "ny", "support_factor"], columns="kernel",
        values="l2_nodal_percent").reindex(columns=list(KERNELS)).dropna()
    total += len(pivot)
    if not total:
        return NOT_CHECKED, ["No run has both kernels on the same nodes (and d) in "
                             "convergence.csv or support_sweep.csv."]
    sweep_worse = pivot[pivot.rgf < pivot.rsgf]
    for (problem, nx, ny, d), r in sweep_worse.iterrows():
        worse.append(f"{problem} {nx}×{ny} d = {d_label(d)} "
                     f"(RGF {fmt(r.rgf)} < RSGF {fmt(r.rsgf)})")
    ratio = (pivot.rgf / pivot.rsgf)
    lines.append(f"RSGF is smaller in {total - len(worse)} of {total} paired comparisons "
                 "(convergence study: nodal and continuous L2 per problem and grid; sweep: per "
                 "example, grid and d).")
    at2 = ratio[np.isclose(ratio.index.get_level_values("support_factor"), SUPPORT_FACTOR)]
    spans = [f"{problem} {g.min():.4f}–{g.max():.4f}"
             for problem, g in at2.groupby(level="problem")]
    lines.append("RGF/RSGF error ratios at d = 2 on the sweep's grids, per example: "
                 + ", ".join(spans) + ".")
    if worse:
        lines.append(f"Counter-examples ({len(worse)}): " + "; ".join(worse[:10])
                     + (" …" if len(worse) > 10 else "") + ".")
    return (HOLDS if not worse else PARTLY), lines


def claim_optimum_d(sweep, timing):
    """Claim 3: d = 2 is optimal; larger d costs more CPU time and raises the error."""
    ok = sweep[sweep.status == "ok"]
    t = timing[timing.status == "ok"]
    t2 = t[np.isclose(t.support_factor, SUPPORT_FACTOR)].set_index("kernel").basis_seconds
    t4 = t[np.isclose(t.support_factor, t.support_factor.max())].set_index("kernel").basis_seconds
    if t2.empty or t.support_factor.max() <= SUPPORT_FACTOR:
        return (NOT_CHECKED, [f"support_sweep_timing.csv has no sound timing at d = "
                              f"{d_label(SUPPORT_FACTOR)} and at a larger d."], [])
    rows, best_is_2, within_1, within_5, total, without_2 = [], 0, 0, 0, 0, 0
    for (problem, nx, ny, kernel), g in ok.groupby(["problem", "nx", "ny", "kernel"]):
        best = g.loc[g.l2_nodal_percent.idxmin()]
        at2 = g[np.isclose(g.support_factor, SUPPORT_FACTOR)].l2_nodal_percent
        if at2.empty:
            without_2 += 1
            continue
        e2 = at2.iloc[0]
        total += 1
        best_is_2 += bool(np.isclose(best.support_factor, SUPPORT_FACTOR))
        within_1 += bool(e2 <= 1.01 * best.l2_nodal_percent)
        within_5 += bool(e2 <= 1.05 * best.l2_nodal_percent)
        rows.append([problem, f"{nx}×{ny}", kernel.upper(), d_label(best.support_factor),
                     fmt(best.l2_nodal_percent), fmt(e2), f"{e2 / best.l2_nodal_percent:.3f}"])
    at_2 = ok[np.isclose(ok.support_factor, SUPPORT_FACTOR)]
    larger = ok[ok.support_factor > SUPPORT_FACTOR + 1e-9].merge(
        at_2[["problem", "nx", "ny", "kernel", "l2_nodal_percent"]],
        on=["problem", "nx", "ny", "kernel"], suffixes=("", "_at_2"))
    raised = int((larger.l2_nodal_percent > larger.l2_nodal_percent_at_2).sum())
    if not total:
        return (NOT_CHECKED, [f"support_sweep.csv has no sound run at d = "
                              f"{d_label(SUPPORT_FACTOR)}."], [])
    too_few = sweep[sweep.status == "too few neighbours"]
    corr = t.groupby("kernel").apply(lambda g: np.corrcoef(g.support_factor, g.basis_seconds)[0, 1],
                                     include_groups=False)
    text = [
        f"The smallest error sits at d = 2 in {best_is_2} of {total} (example, grid, kernel) "
        f"series; d = 2 is within 1 % of the smallest error in {within_1} and within 5 % in "
        f"{within_5} of {total}.",
        f"Every d > 2 raises the error over d = 2 in {raised} of {len(larger)} runs.",
        "d below 2 is sound on these uniform grids down to d = "
        f"{d_label(ok.support_factor.min())}; "
        f"{len(too_few)} runs with smaller d had too few neighbours.",
        f"Basis cost on the {t.nx.iloc[0]}×{t.ny.iloc[0]} timing grid: "
        + ", ".join(f"{k.upper()} {1e3 * t2[k]:.0f} ms at d = 2 and {1e3 * t4[k]:.0f} ms at "
                    f"d = {d_label(t.support_factor.max())} (correlation of time with d "
                    f"{corr[k]:.2f})"
                    for k in t2.index) + ".",
    ]
    if without_2:
        text.append(f"{without_2} (example, grid, kernel) series have no sound run at d = 2 "
                    "and are left out.")
    # the claim has three parts: d = 2 optimal, cost grows with d, error grows with d
    optimum = HOLDS if best_is_2 == total else PARTLY if within_5 >= total / 2 else FAILS
    cost_grows = bool((corr > 0.5).all() and (t4 > t2).all())
    error_grows = raised == len(larger)
    text.append(f"Parts of the claim: d = 2 optimal: {optimum}; cost grows with d: "
                f"{HOLDS if cost_grows else FAILS}; error grows for d > 2: "
                f"{HOLDS if error_grows else PARTLY}.")
    if optimum == HOLDS and cost_grows and error_grows:
        verdict = HOLDS
    elif optimum == FAILS and not (cost_grows or error_grows):
        verdict = FAILS
    else:
        verdict = PARTLY
    if optimum != HOLDS:
        text.append("So d = 2 is not the optimum everywhere: where the error is flat for d ≤ 2 "
                    "(the same 9-point stencil) it is the largest d of that plateau; where it is "
                    "not, a smaller d does better. Larger d does cost more and raise the error.")
    table = markdown_table(["example", "grid", "kernel", "best d", "L2 at best (%)",
                            "L2 at d = 2 (%)", "ratio"], rows)
    return verdict, text, table


def claim_quadratic(conv):
    """Claim 4: quadratic convergence (Example 3, Fig. 7)."""
    s = ssph(conv)
    text, rates = [], []
    for kernel, g in s[s.problem == "example3"].groupby("variant"):
        for error in ("l2_nodal_percent", "l2_continuous"):
            r = asymptotic_rate(g, error)
            rates.append(r)
            text.append(f"Example 3, {kernel.upper()}, {error}: fitted rate {rate_text(r)} over "
                        f"the grids {fit_grids(g)}.")
    if not rates or not np.isfinite(rates).all():
        return NOT_CHECKED, text + ["convergence.csv needs SSPH runs of example3 on 3 or more "
                                    "grids, all finished beyond the coarsest, for a rate."]
    others = []
    for problem in SMOOTH_NONHOMOGENEOUS + SMOOTH_HOMOGENEOUS:
        g = s[(s.problem == problem) & (s.variant == "rsgf")]
        if len(g) >= 3:
            others.append(f"{problem} {rate_text(asymptotic_rate(g, 'l2_continuous'))}")
    if others:
        text.append("Continuous L2 rates (RSGF) on the other smooth problems: "
                    + ", ".join(others) + ".")
    ok = all(abs(r - QUADRATIC) <= RATE_TOLERANCE for r in rates)
    return (HOLDS if ok else FAILS), text


def remedy_lines(remedy, out):
    """What averaging the source did on the non-smooth setups of ``work_precision.csv``
    (``remedy``, None where ``out`` has none): per setup, nodal SSPH RSGF, the best averaged
    forcing and FEM P1, relative L2 error on the finest grid and rate."""
    if remedy is None:
        return [f"The remedy of issue 11 (averaging the source) is not measured here: "
                f"{Path(out) / (REMEDY_CSV + '.csv')} is missing; run python -m "
                f"studies.{REMEDY_CSV} --out {out} for it."]
    rates = work_precision.rate_table(remedy)
    lines = []
    for setup in dict.fromkeys(remedy.setup):
        if work_precision.SETUPS[setup].smooth:
            continue
        rate = dict(zip(rates[rates.setup == setup].method, rates[rates.setup == setup].rate))

        def text(method):
            error = work_precision.finest_error(remedy, setup, method)
            return f"{method} {fmt(error, 2)} (rate {rate_text(rate.get(method, np.nan))})"

        averaged = [m for m in dict.fromkeys(remedy[remedy.setup == setup].method)
                    if m in work_precision.FORCING_METHODS]
        errors = {m: work_precision.finest_error(remedy, setup, m) for m in averaged}
        errors = {m: e for m, e in errors.items() if np.isfinite(e)}
        nodal = text("ssph-rsgf")
        p1 = text(work_precision.fem_of(setup, "P1"))
        if not errors:
            why = "none of its averaged-forcing cases finished" if averaged else \
                "it has no averaged-forcing case (forcing='cell' or 'kernel')"
            lines.append(f"Remedy on {setup} (work_precision.csv, relative L2 on the finest "
                         f"grid): {why}; nodal {nodal}, {p1}.")
            continue
        best = min(errors, key=errors.get)
        gain = work_precision.finest_error(remedy, setup, "ssph-rsgf") / errors[best]
        lines.append(f"Remedy on {setup} (work_precision.csv, relative L2 on the finest grid): "
                     f"nodal forcing {nodal}; the best averaging {text(best)}, {gain:.3g} times "
                     f"smaller; FEM {p1}.")
    return lines or ["work_precision.csv has no non-smooth setup: the remedy was not measured."]


def claim_non_homogeneous(conv, remedy=None, out="."):
    """Claim 5: SSPH errors grow for non-homogeneous problems, especially non-smooth forcing.
    The lines of :func:`remedy_lines` say what averaging the source does about it."""
    s = ssph(conv)
    fem = conv[(conv.method == "fem") & (conv.variant == "P1")]
    finest = conv.nodes.max()

    def on_finest(runs):
        value = finished(runs[runs.nodes == finest]).l2_continuous
        return value.iloc[0] if len(value) else np.nan

    def summary(problem):
        g = s[(s.problem == problem) & (s.variant == "rsgf")]
        rate = asymptotic_rate(g, "l2_continuous")
        if len(g) < 3 or not np.isfinite(rate):
            return None
        return dict(problem=problem, rate=rate, ssph=on_finest(g),
                    p1=on_finest(fem[fem.problem == problem]))

    groups = {"smooth, homogeneous": SMOOTH_HOMOGENEOUS,
              "smooth, non-homogeneous": SMOOTH_NONHOMOGENEOUS,
              "non-smooth source": NON_SMOOTH_SOURCE}
    rows, rates = [], {}
    for name, members in groups.items():
        for problem in members:
            r = summary(problem)
            if r is None:
                continue
            rates.setdefault(name, []).append(r["rate"])
            rows.append([name, problem, f"{r['rate']:.2f}", fmt(r["ssph"]), fmt(r["p1"]),
                         f"{r['ssph'] / r['p1']:.3g}"])
    table = markdown_table(["kind", "problem", "SSPH RSGF rate (continuous L2)",
                            "SSPH L2 on finest grid", "FEM P1 L2 on finest grid", "SSPH / P1"], rows)
    missing = [name for name in groups if name not in rates]
    if missing:
        return (NOT_CHECKED, [f"convergence.csv has no SSPH rate for: {', '.join(missing)}; "
                              "rerun studies.convergence with its default problems"], table)
    homogeneous = min(rates["smooth, homogeneous"])
    smooth = min(rates["smooth, non-homogeneous"])
    rough = min(rates["non-smooth source"])
    smooth_degrades = smooth < homogeneous - RATE_TOLERANCE
    rough_degrades = rough < min(homogeneous, smooth) - RATE_TOLERANCE
    text = [f"Lowest fitted rates: smooth homogeneous {homogeneous:.2f}, smooth non-homogeneous "
            f"{smooth:.2f}, non-smooth source {rough:.2f}."]
    text.append("A smooth source does not slow SSPH's convergence." if not smooth_degrades else
                "A smooth source already slows SSPH's convergence.")
    rough_rates = dict(zip([r[1] for r in rows if r[0] == "non-smooth source"],
                           rates["non-smooth source"]))
    slowed = [p for p, r in rough_rates.items() if r < min(homogeneous, smooth) - RATE_TOLERANCE]
    text.append(f"Non-smooth sources lower the rate by more than {RATE_TOLERANCE} for: "
                f"{', '.join(slowed) or 'none'} (rates "
                + ", ".join(f"{p} {r:.2f}" for p, r in rough_rates.items()) + "). This fits the "
                "paper's explanation (SSPH samples p at the nodes only), which the study does "
                "not test on its own.")
    text.append("The last column sets SSPH against FEM P1 on the same nodes, whose load vector "
                "integrates p over the elements.")
    text += remedy_lines(remedy, out)
    if rough_degrades and not smooth_degrades:
        verdict = PARTLY
        text.append("So the claim holds for the non-smooth source and not for smooth "
                    "non-homogeneous ones.")
    elif rough_degrades and smooth_degrades:
        verdict = HOLDS
    else:
        verdict = FAILS
    return verdict, text, table


def report(frames, out, source="."):
    """``claims.md`` in ``out`` from the CSVs of :func:`load` read from ``source``."""
    conv, sweep, timing = (frames[k] for k in ("convergence", "support_sweep",
                                               "support_sweep_timing"))
    lines = run_header("The paper's claims, checked", "claims")
    lines += ["Evidence: `convergence.csv` and `support_sweep*.csv` in this folder, from the "
              "commands in `convergence.md` and `support_sweep.md`, and for the remedy of claim "
              "5 `work_precision.csv` (`work_precision.md`) where it is there. Every number "
              "below is computed from them by `studies/claims.py`.", ""]
    summary = []
    sections = []
    items = [
        ("1. The L2 error decreases as the number of particles increases.",
         claim_convergence(conv, sweep)),
        ("2. The revised super Gauss function always gives a smaller L2 error than the revised "
         "Gauss function.", claim_rsgf_better(conv, sweep)),
        ("3. The optimum scaling factor is d = 2; larger d costs more CPU time and increases "
         "the error.", claim_optimum_d(sweep, timing)),
        ("4. Quadratic convergence (Example 3, Fig. 7).", claim_quadratic(conv)),
        ("5. SSPH errors grow for non-homogeneous problems, especially with a non-smooth "
         "forcing term.", claim_non_homogeneous(conv, frames.get(REMEDY_CSV), source)),
    ]
    for title, result in items:
        verdict, text = result[0], result[1]
        summary.append([title, f"**{verdict}**"])
        sections += [f"## {title}", "", f"**Verdict: {verdict}.**", ""]
        sections += [f"- {t}" for t in text] + [""]
        if len(result) > 2:
            sections += result[2] + [""]
    lines += markdown_table(["claim", "verdict"], summary) + [""] + sections
    write_text(Path(out) / "claims.md", "\n".join(lines))


def main(argv=None):
    parser = study_parser("claims", __doc__.split("\n")[0])
    args = parser.parse_args(argv)
    out = prepare_out(parser, args.out)
    with staged_output(parser, out) as stage:   # the studies cannot replace the CSVs meanwhile
        try:
            frames = load(out)
        except (FileNotFoundError, ValueError) as exc:
            parser.error(str(exc))
        report(frames, stage, out)
    print(f"wrote {out / 'claims.md'}")


if __name__ == "__main__":
    sys.exit(main())
