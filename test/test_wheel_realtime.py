"""bench/wheel_realtime.py's arithmetic: the block standard error against independent samples'
and against a series whose neighbours are correlated, and the comparison with the smallest dt."""
from __future__ import annotations

import math

import numpy as np
import pytest

from impetus_ros.bench import wheel_realtime as wr


def test_block_error_is_the_standard_error_for_independent_samples():
    rng = np.random.default_rng(3)
    errors = [wr.block_error(rng.normal(0.0, 2.0, 2000)) for _ in range(400)]
    # sigma / sqrt(n) = 2 / sqrt(2000); ten block means estimate it (their spread, not a constant)
    assert np.sqrt(np.mean(np.square(errors))) == pytest.approx(2.0 / math.sqrt(2000), rel=0.1)


def test_block_error_sees_correlation_that_the_naive_error_misses():
    rng = np.random.default_rng(4)
    # a random walk reset every 100 samples: neighbours strongly correlated, blocks of 200 not
    series = np.concatenate([np.cumsum(rng.normal(0.0, 1.0, 100)) for _ in range(20)])
    naive = series.std(ddof=1) / math.sqrt(len(series))
    assert wr.block_error(series) > 3 * naive
    assert math.isnan(wr.block_error([1.0]))


def row(dt, slip, dp, se):
    return {"dt": dt, "slip": slip, "drawbar_pull": dp, "drawbar_pull_se": se, "torque": 1.0,
            "torque_se": 0.0, "sinkage": 0.01, "sinkage_se": 0.001}


def test_each_row_is_set_against_the_smallest_dt_at_its_own_slip():
    rows = [row(5e-5, 0.2, -1.0, 0.03), row(5e-5, 0.5, -0.5, 0.04), row(1e-4, 0.2, -0.9, 0.04),
            row(1e-4, 0.5, -0.5, 0.03)]
    d = {(x["dt"], x["slip"]): x for x in wr.against_reference(rows)}
    assert d[(1e-4, 0.2)]["drawbar_pull"] == pytest.approx(0.1)
    assert d[(1e-4, 0.2)]["drawbar_pull_z"] == pytest.approx(0.1 / 0.05)
    assert d[(1e-4, 0.2)]["drawbar_pull_rel"] == pytest.approx(0.1)
    assert d[(1e-4, 0.5)]["drawbar_pull"] == 0.0 and d[(5e-5, 0.2)]["drawbar_pull_z"] == 0.0
    assert d[(1e-4, 0.5)]["torque_z"] == 0.0  # equal with no error: no change, not a division by zero


def test_a_travel_longer_than_the_bed_ahead_is_refused(capsys):
    with pytest.raises(SystemExit) as exc:
        wr.main(["--length", "1", "--travel", "0.5", "--device", "cpu"])
    assert exc.value.code == 2 and "--travel: must be in (0, " in capsys.readouterr().err


def test_too_few_blocks_give_no_verdict_rather_than_infinity():
    a, b = row(5e-5, 0.2, -1.0, float("nan")), row(1e-4, 0.2, -0.9, 0.04)
    d = {x["dt"]: x for x in wr.against_reference([a, b])}
    assert math.isnan(d[1e-4]["drawbar_pull_z"])
    c = row(1e-4, 0.5, -0.9, 0.04)  # a slip without a reference row
    assert math.isnan(wr.against_reference([a, c])[1]["drawbar_pull_z"])


def test_a_step_past_the_stable_limit_is_refused_before_any_run(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        wr.main(["--length", "1", "--dts", "5e-5", "2e-4", "--travel", "0.05", "--device", "cpu",
                 "--out", str(tmp_path)])
    err = capsys.readouterr()
    assert exc.value.code == 2 and "--dts: 0.0002 s exceeds the stable limit" in err.err
    assert "dt 5e-05: slip" not in err.out and not list(tmp_path.iterdir())  # nothing ran first
