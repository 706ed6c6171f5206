"""The recounts of the authors_gazebo trials (invland_lib.analysis.whatif), on constructed trials."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from synthetic import whatif_rows

from invland_lib.analysis import whatif
from invland_lib.analysis.fidelity import TARGETS

V = np.round(np.linspace(1.5, 3.5, 20), 3)
PHI = np.round(np.linspace(30.0, 90.0, 20), 3)
N = 20  # trials per cell, the authors' count


def _trials(four=lambda v, phi, i: True, strike=lambda v, phi, i: False) -> pd.DataFrame:
    rows = [
        {
            "v_mps": v,
            "phi_deg": phi,
            "trial": i,
            "four_leg": bool(four(v, phi, i)),
            "two_leg": not four(v, phi, i),
            "prop_contact": bool(strike(v, phi, i)),
        }
        for v in V
        for phi in PHI
        for i in range(N)
    ]
    return pd.DataFrame(rows)


def _value(table, counting, loss, trend):
    row = table[(table.counting == counting) & (table.loss == loss) & (table.trend == trend)]
    assert len(row) == 1
    return row.iloc[0]


def test_a_random_loss_thins_every_cell_by_its_share():
    table = whatif.whatif_table(_trials(), losses=(0.0, 0.1), draws=20, seed=3)
    assert len(table) == 2 * len(whatif.COUNTINGS) * len(TARGETS)
    at0 = _value(table, whatif.AS_COUNTED, 0.0, "mean_four_leg_rate")
    assert at0.value == 1.0 and at0.value_sd == 0.0 and at0.draws == 1  # no loss needs no draw
    assert _value(table, whatif.AS_COUNTED, 0.0, "all_or_nothing_share").value == 1.0
    mean = _value(table, whatif.AS_COUNTED, 0.1, "mean_four_leg_rate")
    # 400 cells x 20 trials x 20 draws: the mean's standard error is sqrt(0.09 / 160000) = 0.00075
    assert mean.value == pytest.approx(0.9, abs=0.003) and mean.draws == 20
    assert _value(table, whatif.AS_COUNTED, 0.1, "median_four_leg_rate").value == pytest.approx(0.9)
    # a cell stays at exactly 1 when none of its 20 trials is lost: 0.9 ** 20 = 0.1216 (SE over draws 0.004)
    share = _value(table, whatif.AS_COUNTED, 0.1, "all_or_nothing_share")
    assert share.value == pytest.approx(0.9**20, abs=0.015) and share.value_sd > 0
    assert share.met == (share.value < 0.25)


def test_prop_strike_landings_count_as_failures_in_the_second_counting():
    # Every trial lands; in the slow and steep cells (V <= 2.0, phi >= 60) every other one after a strike.
    def strike(v, phi, i):
        return v <= 2.0 and phi >= 60.0 and i % 2 == 0

    trials = _trials(strike=strike)
    slow_steep = (trials.v_mps <= 2.0) & (trials.phi_deg >= 60.0)
    table = whatif.whatif_table(trials, losses=(0.0,))
    assert _value(table, whatif.AS_COUNTED, 0.0, "slow_steep_mean").value == 1.0
    assert _value(table, whatif.STRIKES_FAIL, 0.0, "slow_steep_mean").value == 0.5
    n_cells = len(V) * len(PHI)
    n_ss = int(slow_steep.sum()) // N
    assert _value(table, whatif.STRIKES_FAIL, 0.0, "mean_four_leg_rate").value == pytest.approx(
        1 - 0.5 * n_ss / n_cells
    )
    strikes = whatif.strike_landings(trials)
    assert strikes["slow_steep_share"] == 0.5
    assert strikes["share"] == pytest.approx(0.5 * slow_steep.sum() / len(trials))
    assert (table["strike_share"] == strikes["share"]).all()
    assert (table["slow_steep_strike_share"] == 0.5).all()


def test_the_same_seed_gives_the_same_table():
    trials = _trials(four=lambda v, phi, i: i % 4 != 0)
    a = whatif.whatif_table(trials, losses=(0.0, 0.05, 0.2), draws=5, seed=7)
    pd.testing.assert_frame_equal(a, whatif.whatif_table(trials, losses=(0.0, 0.05, 0.2), draws=5, seed=7))
    b = whatif.whatif_table(trials, losses=(0.0, 0.05, 0.2), draws=5, seed=8)
    assert not np.allclose(a["value"], b["value"])
    assert np.allclose(a.loc[a.loss == 0.0, "value"], b.loc[b.loss == 0.0, "value"])  # no draw at no loss


def test_bad_input_is_named():
    trials = _trials()
    with pytest.raises(ValueError, match="prop_contact"):
        whatif.whatif_table(trials.drop(columns="prop_contact"))
    with pytest.raises(ValueError, match=r"losses must be shares in \[0, 1\), got \[1.0\]"):
        whatif.whatif_table(trials, losses=(0.0, 1.0))
    with pytest.raises(ValueError, match="draws must be an integer >= 1"):
        whatif.whatif_table(trials, draws=0)
    with pytest.raises(ValueError, match="no trials"):
        whatif.whatif_table(trials.iloc[:0])
    with pytest.raises(ValueError, match="lacks column"):
        whatif.describe_whatif(pd.DataFrame({"loss": [0.0]}))


MADE_UP = {
    whatif.AS_COUNTED: {
        "mean_four_leg_rate": [0.80, 0.75, 0.70, 0.65],  # on target (0.58-0.72) at 10 and 15 %
        "median_four_leg_rate": [0.90, 0.85, 0.80, 0.75],  # on target (0.65-0.85) from 5 %
        "slow_steep_mean": [0.70, 0.68, 0.66, 0.64],  # never (<= 0.35)
        "all_or_nothing_share": [0.40, 0.20, 0.10, 0.05],  # from 5 % (< 0.25)
    },
    whatif.STRIKES_FAIL: {
        "mean_four_leg_rate": [0.45, 0.43, 0.41, 0.39],
        "median_four_leg_rate": [0.40, 0.38, 0.36, 0.34],
        "slow_steep_mean": [0.37, 0.35, 0.33, 0.31],
        "all_or_nothing_share": [0.17, 0.12, 0.10, 0.09],
    },
}


def test_the_losses_that_meet_each_target():
    table = whatif_rows(MADE_UP)
    assert whatif.met_losses(table, "mean_four_leg_rate") == [0.1, 0.15]
    assert whatif.met_losses(table, "median_four_leg_rate") == [0.05, 0.1, 0.15]
    assert whatif.met_losses(table, "slow_steep_mean") == []
    assert whatif.met_losses(table, "slow_steep_mean", whatif.STRIKES_FAIL) == [0.05, 0.1, 0.15]
    trends = ["mean_four_leg_rate", "median_four_leg_rate", "all_or_nothing_share"]
    assert whatif.all_met_losses(table, whatif.AS_COUNTED, trends) == [0.1, 0.15]
    assert whatif.all_met_losses(table, whatif.AS_COUNTED) == []


def test_the_paragraph_reads_the_table():
    text = whatif.describe_whatif(whatif_rows(MADE_UP))
    assert "the grid mean from 10.0 % up to the 15.0 % tried" in text
    assert "the grid median from 5.0 % up to the 15.0 % tried" in text
    assert "the share of cells at exactly 0 or 1 from 5.0 % up to the 15.0 % tried would be on target" in text
    assert "the slow and steep (V <= 2.0 m/s, phi >= 60 deg) would not, at any loss up to 15.0 %" in text
    assert "those 3 together from 10.0 % up to the 15.0 % tried" in text
    assert "Prop strikes: 40.0 % of our four-leg trials came with a prop strike, and 50.0 % of those" in text
    assert (
        "the grid mean 0.45 (off target)" in text
        and "the slow and steep (V <= 2.0 m/s, phi >= 60 deg) 0.37 (off" in text
    )
    assert "the share of cells at exactly 0 or 1 17.0 % (on target)" in text
    # With strikes as failures, the mean and median never meet theirs: no loss meets all four.
    assert text.endswith(
        "No loss up to 15.0 % puts all four trends on target under either counting: with prop strikes as failures, "
        "the grid mean and grid median stay off target at every loss."
    )
    # A run inside the grid is a span, and a lone loss at the grid's end is named alone.
    inside = {c: dict(v) for c, v in MADE_UP.items()}
    inside[whatif.AS_COUNTED] = {**MADE_UP[whatif.AS_COUNTED], "mean_four_leg_rate": [0.80, 0.70, 0.65, 0.75]}
    inside[whatif.AS_COUNTED]["median_four_leg_rate"] = [0.90, 0.88, 0.86, 0.85]
    text = whatif.describe_whatif(whatif_rows(inside))
    assert "the grid mean at 5.0-10.0 %, the grid median at 15.0 % and" in text
    assert "those 3 together at no loss up to 15.0 %" in text


def test_the_paragraph_has_nothing_to_explain_when_every_trend_holds():
    on = {c: {t: [0.65, 0.75, 0.3, 0.1][i : i + 1] * 2 for i, t in enumerate(MADE_UP[c])} for c in MADE_UP}
    text = whatif.describe_whatif(whatif_rows(on, (0.0, 0.05)))
    assert "As counted, all four trends meet their targets" in text and "Lost rollouts" not in text


def test_the_figure_has_a_panel_per_trend():
    import matplotlib

    matplotlib.use("Agg")
    fig = whatif.whatif_figure(whatif_rows(MADE_UP), title="t")
    axes = fig.axes
    assert len(axes) == len(TARGETS)
    assert len(axes[0].get_lines()) == len(whatif.COUNTINGS)
    x, y = axes[0].get_lines()[0].get_data()
    assert list(x) == [0.0, 5.0, 10.0, 15.0] and list(y) == MADE_UP[whatif.AS_COUNTED]["mean_four_leg_rate"]
    assert not math.isnan(axes[3].get_lines()[1].get_data()[1][0])


def test_the_paragraph_says_when_each_trend_can_hold_but_not_all_at_once():
    # With strikes as failures every trend meets its target at some loss, never all four at one:
    # the mean and median only without loss, the share of 0-or-1 cells only with one.
    values = {c: dict(v) for c, v in MADE_UP.items()}
    values[whatif.STRIKES_FAIL] = {
        "mean_four_leg_rate": [0.62, 0.57, 0.52, 0.47],
        "median_four_leg_rate": [0.70, 0.60, 0.55, 0.50],
        "slow_steep_mean": [0.31, 0.30, 0.29, 0.28],
        "all_or_nothing_share": [0.40, 0.30, 0.20, 0.15],
    }
    text = whatif.describe_whatif(whatif_rows(values))
    assert (
        "the grid mean 0.62 (on target)" in text and "the share of cells at exactly 0 or 1 40.0 % (off target)" in text
    )
    assert text.endswith(
        "No loss up to 15.0 % puts all four trends on target under either counting: each meets its target at some "
        "loss, but not all four at one."
    )
