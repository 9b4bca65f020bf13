"""studies.head_to_head: alternating rounds, per-round ratios, and the verdict drawn from them."""

import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from studies import head_to_head, performance
from studies._common import REPO


def _rounds(ssph_seconds, fem_seconds, fem_failure=None):
    """Rows of rounds of SSPH RSGF (amg) and FEM P1 (amg), with the given end to end."""
    rows = []
    for r, (s, f) in enumerate(zip(ssph_seconds, fem_seconds), start=1):
        for method in ("ssph-rsgf-amg", "fem-tensor-P1-amg"):
            seconds = s if method.startswith("ssph") else f
            failure = fem_failure if method.startswith("fem") and np.isnan(f) else None
            rows.append(dict(performance.Case(method, 1e6, 1).columns(), round=r,
                             position=1 + method.startswith("fem"), end_to_end_seconds=seconds,
                             iterations=5.0, peak_rss_mb=300.0, l2_nodal_percent=1e-3,
                             failure=failure, warm_up_nodes=None if failure else 30135))
    return pd.DataFrame(rows).reindex(columns=["round", "position", *performance.COLUMNS,
                                               "warm_up_nodes"])


def test_each_method_runs_once_in_each_position():
    orders = [head_to_head.order_of(r) for r in range(len(head_to_head.METHODS))]
    assert all(sorted(o) == sorted(head_to_head.METHODS) for o in orders)
    for position in range(len(head_to_head.METHODS)):
        assert sorted(o[position] for o in orders) == sorted(head_to_head.METHODS)


def test_the_verdict_is_the_median_of_the_rounds_ratios():
    # the machine slows 4 times in the third round, for both sides: its ratio is like the others
    frame = _rounds([2.0, 2.2, 8.0], [10.0, 10.0, 40.0])
    assert head_to_head.round_ratios(frame).ratio.tolist() == pytest.approx([0.2, 0.22, 0.2])
    [row] = head_to_head.verdicts(frame)
    # beside it the ratio of the medians, 2.2 / 10, which pairing the rounds up does not enter
    assert row[1:5] == ["3", "0.20", "0.20–0.22", "0.22"]
    assert row[5].startswith("met: median 0.20")
    [row] = head_to_head.verdicts(_rounds([3.0, 2.0, 3.0], [10.0, 10.0, 10.0]))
    assert row[5] == f"**not met**: median 0.30 (target ≤ {performance.RATIO_TARGET})"
    # the target is at 10^6 nodes: at another size, the ratio without a verdict
    smaller = frame.assign(nodes=300_000)
    assert head_to_head.verdicts(smaller)[0][5] == "not checked (the target is at 10^6 nodes)"


def test_a_round_without_fem_has_no_ratio_and_too_few_rounds_no_verdict(tmp_path):
    frame = _rounds([2.0, 2.0, 2.0], [10.0, np.nan, 10.0], fem_failure="MemoryError: ...")
    assert head_to_head.round_ratios(frame)["round"].tolist() == [1, 3]
    [row] = head_to_head.verdicts(frame)
    assert row[5] == "not checked (2 round(s) with a ratio; a verdict needs 3)"
    head_to_head.report(frame, tmp_path)
    text = (tmp_path / "head_to_head.md").read_text()
    assert "| 2 | SSPH RSGF (amg), FEM P1 (amg) | 2 | failed | — |" in text
    assert "| 2 | FEM P1 (amg) | MemoryError: ... |" in text


def test_a_small_run_writes_its_rows_and_report(tmp_path):
    result = subprocess.run([sys.executable, "-m", "studies.head_to_head", "--nodes", "1e3",
                             "--rounds", "1", "--out", str(tmp_path)],
                            cwd=REPO, capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    frame = pd.read_csv(tmp_path / "head_to_head.csv")
    assert frame.failure.isna().all()
    assert list(zip(frame.position, frame.method + "-" + frame.variant)) == [
        (1, "ssph-rsgf"), (2, "ssph-rgf"), (3, "fem-P1"), (4, "fem-P1")]
    assert (frame.nodes == 1035).all() and (frame.end_to_end_seconds > 0).all()
    # one timed run per process (after the untimed warm-up)
    assert (frame.repeats == 1).all()
    assert np.allclose(frame.first_run_seconds, frame.end_to_end_seconds)
    # each run's CPU seconds over its end to end, in user code and in the kernel
    assert (frame.user_cpu_seconds > 0).all() and (frame.system_cpu_seconds >= 0).all()
    text = (tmp_path / "head_to_head.md").read_text()
    assert "not checked (1 round(s) with a ratio; a verdict needs 3)" in text
    fem = frame[frame.method == "fem"].end_to_end_seconds.min()
    ratio = frame.end_to_end_seconds[0] / fem
    assert f"| {ratio:.2f} |" in text.split("## Every round")[1].split("\n\n")[2]


@pytest.mark.parametrize("args, message", [
    (["--nodes", "nan"], "--nodes must be a finite number of nodes from 100 to 4e+06"),
    (["--nodes", "1e7"], "--nodes must be a finite number"),
    (["--rounds", "0"], "--rounds must be from 1 to 20, got 0"),
    (["--out", ""], "--out is empty"),
])
def test_bad_arguments_exit_2_with_one_line(args, message, capsys):
    with pytest.raises(SystemExit) as exit_:
        head_to_head.main(args)
    err = capsys.readouterr().err
    assert exit_.value.code == 2 and len(err.strip().splitlines()) == 1 and message in err, err
