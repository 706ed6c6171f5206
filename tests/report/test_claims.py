"""The claim judges of invland_lib.report.claims, at the edges of their bands (docs/reference.md §8)."""

from __future__ import annotations

import importlib
import json
import math

import pandas as pd
import pytest

from invland_lib.facts import PUBLISHED
from invland_lib.report import claims as claims_mod
from invland_lib.report.claims import CLAIMS, VERDICTS, Band, claims, load_measured, ratio_choice_verdicts

IDS = [c.id for c in CLAIMS]


def verdict(measured: dict, claim_id: str) -> str:
    return claims(measured).set_index("id").loc[claim_id, "verdict"]


# ------------------------------------------------------------------------------ bands
def test_band_contains_and_text():
    closed = Band(0.58, 0.72)
    assert 0.58 in closed and 0.72 in closed and 0.579 not in closed and 0.721 not in closed
    assert closed.text() == "in [0.58, 0.72]"
    assert Band(0.5, lo_open=True).text() == "> 0.5" and 0.5 not in Band(0.5, lo_open=True)
    assert Band(hi=0.35).text(" s") == "<= 0.35 s" and -5.0 in Band(hi=0.35)
    assert Band(0.76).text() == ">= 0.76" and 1e9 in Band(0.76)
    below = Band(hi=0.25, hi_open=True)  # "fewer than 25 %"
    assert below.text() == "< 0.25" and 0.25 not in below and 0.249 in below
    assert Band(0.1, 0.2, hi_open=True).text() == "in [0.1, 0.2)" and 0.2 not in Band(0.1, 0.2, hi_open=True)


# (claim id, measured key, value, verdict): just inside and just outside each band edge.
BAND_CASES = [
    # two-sided around the published 0.81: holds within 0.05, partly within 0.15
    ("reward_3000", "reward_at_3000", 0.76, "holds"),
    ("reward_3000", "reward_at_3000", 0.86, "holds"),
    ("reward_3000", "reward_at_3000", 0.759, "partly"),
    ("reward_3000", "reward_at_3000", 0.861, "partly"),
    ("reward_3000", "reward_at_3000", 0.66, "partly"),
    ("reward_3000", "reward_at_3000", 0.96, "partly"),
    ("reward_3000", "reward_at_3000", 0.659, "does not hold"),
    ("reward_3000", "reward_at_3000", 0.961, "does not hold"),
    ("tau_trg", "tau_trg_mean", 0.21, "holds"),
    ("tau_trg", "tau_trg_mean", 0.26, "holds"),
    ("tau_trg", "tau_trg_mean", 0.209, "partly"),
    ("tau_trg", "tau_trg_mean", 0.261, "partly"),
    ("tau_trg", "tau_trg_mean", 0.15, "partly"),
    ("tau_trg", "tau_trg_mean", 0.149, "does not hold"),
    ("tau_trg", "tau_trg_mean", 0.30, "partly"),
    ("tau_trg", "tau_trg_mean", 0.301, "does not hold"),
    ("my", "my_mean", 7.1, "holds"),
    ("my", "my_mean", 8.0, "holds"),
    ("my", "my_mean", 7.099, "partly"),
    ("my", "my_mean", 6.0, "partly"),
    ("my", "my_mean", 5.999, "does not hold"),
    ("rate_mean", "rate_mean", 0.58, "holds"),
    ("rate_mean", "rate_mean", 0.72, "holds"),
    ("rate_mean", "rate_mean", 0.579, "partly"),
    ("rate_mean", "rate_mean", 0.721, "partly"),
    ("rate_mean", "rate_mean", 0.50, "partly"),
    ("rate_mean", "rate_mean", 0.80, "partly"),
    ("rate_mean", "rate_mean", 0.499, "does not hold"),
    ("rate_mean", "rate_mean", 0.801, "does not hold"),
    ("rate_median", "rate_median", 0.68, "holds"),
    ("rate_median", "rate_median", 0.82, "holds"),
    ("rate_median", "rate_median", 0.679, "partly"),
    ("rate_median", "rate_median", 0.821, "partly"),
    ("rate_median", "rate_median", 0.60, "partly"),
    ("rate_median", "rate_median", 0.90, "partly"),
    ("rate_median", "rate_median", 0.599, "does not hold"),
    ("rate_median", "rate_median", 0.901, "does not hold"),
    ("slow_steep", "slow_steep_mean", 0.0, "holds"),
    ("slow_steep", "slow_steep_mean", 0.35, "holds"),
    ("slow_steep", "slow_steep_mean", 0.351, "partly"),
    ("slow_steep", "slow_steep_mean", 0.50, "partly"),
    ("slow_steep", "slow_steep_mean", 0.501, "does not hold"),
    ("slow_shallow", "slow_shallow_mean", 0.95, "holds"),  # the published 0.75-0.95, two-sided
    ("slow_shallow", "slow_shallow_mean", 0.951, "partly"),
    ("slow_shallow", "slow_shallow_mean", 1.0, "partly"),
    ("slow_shallow", "slow_shallow_mean", 0.75, "holds"),
    ("slow_shallow", "slow_shallow_mean", 0.749, "partly"),
    ("slow_shallow", "slow_shallow_mean", 0.60, "partly"),
    ("slow_shallow", "slow_shallow_mean", 0.599, "does not hold"),
    ("fast", "fast_mean", 0.70, "holds"),
    ("fast", "fast_mean", 1.0, "holds"),
    ("fast", "fast_mean", 0.699, "partly"),
    ("fast", "fast_mean", 0.55, "partly"),
    ("fast", "fast_mean", 0.549, "does not hold"),
    ("two_leg_failures", "two_leg_share_of_failures", 0.501, "holds"),
    ("two_leg_failures", "two_leg_share_of_failures", 0.5, "partly"),  # "mostly" = more than half
    ("two_leg_failures", "two_leg_share_of_failures", 0.30, "partly"),
    ("two_leg_failures", "two_leg_share_of_failures", 0.299, "does not hold"),
    # the paper's two stated conclusions (docs/reference.md §8.3)
    ("low_angles_robust", "low_minus_steep_at_low_v", 0.001, "holds"),
    ("low_angles_robust", "low_minus_steep_at_low_v", 0.0, "does not hold"),
    ("low_angles_robust", "low_minus_steep_at_low_v", -0.3, "does not hold"),
]


@pytest.mark.parametrize("claim_id, key, value, expected", BAND_CASES)
def test_band_judges_at_their_edges(claim_id, key, value, expected):
    assert verdict({key: value}, claim_id) == expected


@pytest.mark.parametrize(
    "rewards, expected",
    [
        ([0.82, 0.90], "holds"),  # every run inside [0.84 - 0.02, 0.88 + 0.02]
        ([0.819, 0.85], "partly"),  # one run outside, mean 0.8345 inside [0.78, 0.94]
        ([0.901, 0.86], "partly"),
        ([0.78, 0.78], "partly"),
        ([0.94], "partly"),
        ([0.779, 0.779], "does not hold"),
        ([0.941], "does not hold"),
    ],
)
def test_final_reward_every_run_or_the_mean(rewards, expected):
    assert verdict({"final_rewards": rewards}, "final_reward") == expected


@pytest.mark.parametrize("mean, expected", [(0.82, "holds"), (0.819, "partly"), (0.779, "does not hold")])
def test_final_reward_mean_alone_is_judged_as_one_run(mean, expected):
    assert verdict({"final_reward": mean}, "final_reward") == expected


@pytest.mark.parametrize(
    "episodes, lengths, expected",
    [
        ([3000, 1200], [5000, 5000], "holds"),  # every seed reaches 0.8 by episode 3000
        ([3000, 3001], [5000, 5000], "partly"),  # some do
        ([3500, 4000], [5000, 5000], "partly"),  # all do, later
        ([None, 2500], [5000, 5000], "partly"),
        ([None, None], [5000, 5000], "does not hold"),  # none did in runs long enough to tell
        ([None], [3000], "does not hold"),  # a run of exactly 3000 episodes can tell
        ([None, None], [600, 2999], "not tested"),  # every run that never did was too short
        ([None, None], [600, 5000], "does not hold"),
        ([None, None], None, "does not hold"),  # lengths unknown: never counts as never
    ],
)
def test_convergence(episodes, lengths, expected):
    measured = {"episodes_to_0p8": episodes}
    if lengths is not None:
        measured["run_lengths"] = lengths
    assert verdict(measured, "convergence") == expected


def test_convergence_run_lengths_from_per_seed():
    measured = {"episodes_to_0p8": [None], "per_seed": [{"episodes": 600}]}
    assert verdict(measured, "convergence") == "not tested"
    row = claims(measured).set_index("id").loc["convergence"]
    assert row["measured"] == "episode reaching 0.8: never (runs of 600 episodes)"


@pytest.mark.parametrize(
    "phi, share, expected",
    [
        (30.0, None, "holds"),
        (30.0, 0.75, "holds"),
        (30.0, 0.749, "partly"),  # weakest column, but not the lowest cell at enough speeds
        (45.0, 0.5, "partly"),  # another column is weakest on average
        (45.0, 0.499, "does not hold"),
        (45.0, None, "does not hold"),
        (30.0 + 1e-9, 1.0, "holds"),
    ],
)
def test_weakest_column(phi, share, expected):
    measured = {"weakest_phi": phi}
    if share is not None:
        measured["phi30_weakest_share"] = share
    assert verdict(measured, "phi30") == expected


def trial(outcome: str, rate: float, v: float = 2.5, phi: float = 40.0) -> dict:
    return {"trial_id": "t", "V_mps": v, "phi_deg": phi, "outcome": outcome, "sim_four_leg_rate": rate}


@pytest.mark.parametrize(
    "trials, expected",
    [
        ([trial("four_leg", 0.5), trial("four_leg", 0.9), trial("two_leg", 0.499)], "holds"),  # 0.5 counts as high
        ([trial("four_leg", 0.9), trial("four_leg", 0.8), trial("two_leg", 0.5)], "partly"),  # 2 of 3 agree
        ([trial("four_leg", 0.9), trial("two_leg", 0.95)], "partly"),  # half agree, not ordered
        ([trial("four_leg", 0.45), trial("four_leg", 0.4), trial("two_leg", 0.3)], "partly"),  # ordered
        ([trial("four_leg", 0.3), trial("four_leg", 0.2), trial("two_leg", 0.3)], "does not hold"),
        ([trial("four_leg", 0.1), trial("failure", 0.9), trial("two_leg", 0.2)], "does not hold"),  # 1 of 3
    ],
)
def test_fig6_trials(trials, expected):
    assert verdict({"experiment_trials": trials}, "fig6_trials") == expected


def test_fig6_trials_text_lists_each_trial():
    text = claims({"experiment_trials": [trial("four_leg", 0.93, 2.75, 40.0)]}).set_index("id").loc["fig6_trials"]
    assert text["measured"] == "2.75 m/s 40 deg: four-leg vs sim 0.93"


@pytest.mark.parametrize("missing", [None, math.nan, [], float("nan")])
def test_missing_keys_are_not_tested(missing):
    table = claims({})
    assert list(table.columns) == ["claim", "paper", "source", "source_kind", "measured", "verdict", "rule", "id"]
    assert list(table["id"]) == IDS
    assert set(table["verdict"]) == {"not tested"} and set(table["measured"]) == {""}
    keys = {k for c in CLAIMS for alt in c.keys for k in alt.split("|")}
    assert set(claims(dict.fromkeys(keys, missing))["verdict"]) == {"not tested"}


# The paper's 14 %: holds within a factor 1.5 ([9.33, 21] %), partly within a factor 3 ([4.67, 42] %).
@pytest.mark.parametrize(
    "ratio, expected",
    [
        (0.14, "holds"),
        (0.0933, "holds"),
        (0.0932, "partly"),
        (0.21, "holds"),
        (0.2101, "partly"),
        (0.0467, "partly"),
        (0.0466, "does not hold"),
        (0.42, "partly"),
        (0.4201, "does not hold"),
    ],
)
def test_rollout_ratio_at_its_band_edges(ratio, expected):
    assert verdict({"pgpe_rollout_ratio": ratio}, "pgpe_rollouts") == expected


def test_rollout_ratio_text_and_rule_name_the_grid():
    """PGPE, the method the paper names, is judged; EPHE's ratio and PGPE's 2 x 2 are shown beside."""
    measured = {
        "pgpe_rollout_ratio": 1000 / 20000,
        "pgpe_rollouts": {
            "per_condition_rollouts": 20000.0,
            "sac_rollouts": 1000.0,
            "level": 0.8,
            "measured_runs": 30,
            "capped_share": 1.0,
        },
        "ephe_rollout_ratio": 1000 / 16000,
        "ephe_rollouts": {"per_condition_rollouts": 16000.0, "sac_rollouts": 1000.0, "measured_runs": 30},
        "rollout_ratio_choices": [
            {"method": "pgpe", "runs_per_cell": 3, "sac_source": "paper", "ratio": 3000 / 20000},
            {"method": "pgpe", "runs_per_cell": 1, "sac_source": "convergence", "ratio": 3000 / 20000},
            {"method": "pgpe", "runs_per_cell": 3, "sac_source": "convergence", "ratio": 1000 / 20000},
            {"method": "pgpe", "runs_per_cell": 1, "sac_source": "paper", "ratio": 9000 / 20000},
            {"method": "ephe", "runs_per_cell": 1, "sac_source": "paper", "ratio": 0.9},
        ],
    }
    row = claims(measured).set_index("id").loc["pgpe_rollouts"]
    assert row["verdict"] == "partly"  # 5.0 % in [4.67, 42]
    assert row["measured"] == (
        "PGPE 5.0% (SAC 1000 / 20000 rollouts, from 30 measured runs, 100% of them stopped at the episode cap) "
        "over 21x17, 3 runs per cell (authors); beside it, EPHE 6.2% (SAC 1000 / 16000 rollouts, from 30 measured "
        "runs); over the unstated choices, PGPE 1/cell, SAC's own count: 15.0% (holds), 1/cell, the paper's 3000: "
        "45.0% (does not hold), 3/cell, SAC's own count: 5.0% (partly), 3/cell, the paper's 3000: 15.0% (holds); "
        "direction at the claim's choice: SAC more efficient than claimed"
    )
    assert "21x17, 3 runs per cell (authors) grid" in row["rule"] and "trailing-mean reward reached 0.8" in row["rule"]
    assert "is in [9.33, 21]%; partly if in [4.67, 42]%" in row["rule"]
    assert "100 x SAC's rollouts / PGPE's" in row["rule"] and "EPHE (the method the authors' code ran)" in row["rule"]
    # EPHE alone is shown but not judged.
    only_ephe = claims({"ephe_rollout_ratio": 0.0198}).set_index("id").loc["pgpe_rollouts"]
    assert only_ephe["verdict"] == "not tested"
    assert only_ephe["measured"] == "PGPE not measured over 21x17, 3 runs per cell (authors); beside it, EPHE 2.0%"


def test_ratio_choice_verdicts_use_the_claims_bands():
    choices = pd.DataFrame({"method": ["pgpe"] * 3, "ratio": [0.14, 0.03, math.nan]})
    out = ratio_choice_verdicts(choices)
    assert out["ratio_pct"].iloc[0] == pytest.approx(14.0)
    assert out["verdict"].tolist() == ["holds", "does not hold", "not tested"]
    with pytest.raises(ValueError, match="lacks 'ratio'"):
        ratio_choice_verdicts(choices.drop(columns="ratio"))


@pytest.mark.parametrize("low, expected", [(0.4201, "does not hold"), (0.42, "not tested"), (0.05, "not tested")])
def test_rollout_ratio_when_sac_never_reached_the_level(low, expected):
    """Only a lower bound (SAC's run length / PGPE's rollouts): decisive only above the partly band."""
    row = claims({"pgpe_rollout_ratio_min": low}).set_index("id").loc["pgpe_rollouts"]
    assert row["verdict"] == expected
    assert row["measured"].startswith(f"PGPE > {100 * low:.1f}% (no SAC seed converged within its run)")


def test_a_measured_ratio_wins_over_its_lower_bound():
    assert verdict({"pgpe_rollout_ratio": 0.14, "pgpe_rollout_ratio_min": 0.9}, "pgpe_rollouts") == "holds"
    # EPHE's ratio never decides the verdict.
    assert verdict({"pgpe_rollout_ratio": 0.14, "ephe_rollout_ratio": 0.01}, "pgpe_rollouts") == "holds"


def test_every_claim_gets_its_expected_verdict():
    """A measured dict built so that each claim's verdict is known, one of each kind."""
    measured = {
        "reward_at_3000": 0.70,  # >= 0.66 but < 0.76
        "episodes_to_0p8": [2100, 2800, 2950],
        "run_lengths": [4000, 4000, 4000],
        "final_rewards": [0.70, 0.72],  # mean 0.71 < 0.78
        "tau_trg_mean": 0.236,
        "tau_trg_per_seed": [0.22, 0.25],
        "my_mean": 7.9,
        "actions_source": "landing sweep",
        "rate_mean": 0.30,
        "rate_median": 0.62,
        "slow_steep_mean": 0.10,
        "slow_shallow_mean": 0.65,
        "fast_mean": 0.40,
        "weakest_phi": 30.0,
        "phi30_weakest_share": 0.6,
        "two_leg_share_of_failures": 0.8,
        "experiment_trials": [trial("four_leg", 0.9), trial("two_leg", 0.2, 2.25, 70.0)],
        "trigger_boundary_tau_median": 0.32,  # shown beside tau_trg, never judged
        "pgpe_rollout_ratio": 0.5,
        "rate_v_spearman": 0.5,
        "rate_phi_spearman": -0.6,  # larger in magnitude than with V
        "fast_minus_slow": 0.25,  # but the fast rows gain >= 0.2: partly
        "low_minus_steep_at_low_v": 0.1,
    }
    expected = {
        "reward_3000": "partly",
        "convergence": "holds",
        "final_reward": "does not hold",
        "tau_trg": "holds",
        "my": "holds",
        "rate_mean": "does not hold",
        "rate_median": "partly",
        "slow_steep": "holds",
        "slow_shallow": "partly",
        "fast": "does not hold",
        "phi30": "partly",
        "velocity_dominant": "partly",
        "low_angles_robust": "holds",
        "two_leg_failures": "holds",
        "fig6_trials": "holds",
        "pgpe_rollouts": "does not hold",
    }
    table = claims(measured).set_index("id")
    assert table["verdict"].to_dict() == expected
    assert table.loc["tau_trg", "measured"] == (
        "0.236 s (landing sweep); end of training 0.220-0.250 s (mean 0.235, 2 runs); "
        "policy-region trigger boundary 0.320 s (shown, not judged)"
    )
    assert table.loc["final_reward", "measured"] == "0.70-0.72 (mean 0.71, 2 runs)"
    assert set(table["verdict"]) <= set(VERDICTS)


# ------------------------------------------------------------------------------ one source for the numbers
def test_rule_texts_show_the_judges_bands():
    rules = claims({}).set_index("id")["rule"]
    assert "in [0.58, 0.72]; partly if in [0.5, 0.8]" in rules["rate_mean"]
    assert "in [0.21, 0.26] s; partly if in [0.15, 0.3] s" in rules["tau_trg"]
    assert "is in (0.5, 1]; partly if in [0.3, 1]" in rules["two_leg_failures"]
    assert "is in [0.76, 0.86]; partly if in [0.66, 0.96]" in rules["reward_3000"]
    assert "is in [0, 0.35]; partly if in [0, 0.5]" in rules["slow_steep"]
    assert "is in [0.75, 0.95]; partly if in [0.6, 1]" in rules["slow_shallow"]


def test_bands_follow_the_published_numbers(monkeypatch):
    """Change a published number and the judge and its rule text move with it."""
    monkeypatch.setitem(PUBLISHED, "rate_mean", 0.50)
    monkeypatch.setitem(PUBLISHED, "fast_band", (0.8, 1.0))
    try:
        mod = importlib.reload(claims_mod)
        table = mod.claims({"rate_mean": 0.43, "fast_mean": 0.79}).set_index("id")
        assert table.loc["rate_mean", "verdict"] == "holds"
        assert "in [0.43, 0.57]" in table.loc["rate_mean", "rule"] and table.loc["rate_mean", "paper"] == "about 0.5"
        assert table.loc["fast", "verdict"] == "partly" and "in [0.8, 1];" in table.loc["fast", "rule"]
    finally:
        monkeypatch.undo()
        importlib.reload(claims_mod)
    assert claims_mod.claims({"rate_mean": 0.43}).set_index("id").loc["rate_mean", "verdict"] == "does not hold"


# ------------------------------------------------------------------------------ load_measured
def test_load_measured(tmp_path):
    good = tmp_path / "m.json"
    good.write_text(json.dumps({"rate_mean": 0.6}))
    assert load_measured(good) == {"rate_mean": 0.6}
    with pytest.raises(FileNotFoundError, match="measured_json not found"):
        load_measured(tmp_path / "nope.json")
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(ValueError, match="is not valid JSON"):
        load_measured(bad)
    bad.write_text("[1, 2]")
    with pytest.raises(ValueError, match="must hold a JSON object, got list"):
        load_measured(bad)


def _sweep(rates: list[float], two_leg_failures: bool = True):
    """A 2 x 2 sweep (V 1.5, 3.0 m/s; phi 30, 60 deg) of 4 trials per cell: the rates and trials;
    the failures two-leg landings or body contacts."""
    from synthetic import sweep_trials

    from invland_lib.eval.sweep import landing_rates

    four = [round(4 * r) for r in rates]
    two = [4 - n if two_leg_failures else 0 for n in four]
    trials = sweep_trials([(1.5, 30.0), (1.5, 60.0), (3.0, 30.0), (3.0, 60.0)], four, two, 4, tau_trg_s=0.23)
    return landing_rates(trials), trials


def test_seed_verdicts_judge_each_seeds_sweep():
    from invland_lib.report.claims import SWEEP_CLAIMS, over_seeds, seed_verdicts

    good = _sweep([0.75, 0.25, 1.0, 0.75])  # mean 0.6875, slow and steep 0.25, phi = 60 the weakest
    bad = _sweep([0.0, 1.0, 1.0, 1.0], two_leg_failures=False)  # phi = 30 weakest; failures body contacts
    v = seed_verdicts([(0, True, *good), (3, False, *bad)])
    assert list(v.columns) == ["id", "seed", "chosen", "value", "measured", "verdict"]
    assert set(v["id"]) == set(SWEEP_CLAIMS) and len(v) == 2 * len(SWEEP_CLAIMS)
    by = v.set_index(["id", "seed"])["verdict"]
    assert by[("rate_mean", 0)] == "holds" and by[("rate_mean", 3)] == "partly"  # 0.6875; 0.75
    assert by[("slow_steep", 0)] == "holds" and by[("slow_steep", 3)] == "does not hold"  # 0.25; 1.0
    assert by[("phi30", 0)] == "does not hold" and by[("phi30", 3)] == "holds"
    assert by[("two_leg_failures", 0)] == "holds" and by[("two_leg_failures", 3)] == "does not hold"
    # The chosen seed's verdicts are those of the claims table of its own sweep.
    from invland_lib.report.summary import sweep_measures

    table = claims(sweep_measures(*good)).set_index("id")["verdict"]
    assert all(by[(i, 0)] == table[i] for i in SWEEP_CLAIMS)
    spread = over_seeds(v)
    assert spread["slow_steep"] == "0.25 to 1 over 2 seeds: holds 1, does not hold 1"  # the range leads
    assert spread["tau_trg"] == "0.23 over 2 seeds: holds 2"
    # ... and the same verdicts from the seeds' per-cell rates alone (no trial tables)
    same = seed_verdicts([(0, True, good[0], None), (3, False, bad[0], None)])
    assert same["verdict"].tolist() == v["verdict"].tolist() and same["value"].equals(v["value"])
    with pytest.raises(ValueError, match="at least one run"):
        seed_verdicts([])
    with pytest.raises(ValueError, match=r"a seed is given twice: \[0\]"):
        seed_verdicts([(0, True, *good), (0, False, *bad)])


def test_with_over_seeds_fills_the_sweep_claims_only():
    from invland_lib.report.claims import SWEEP_CLAIMS, seed_verdicts, with_over_seeds

    table = claims({"rate_mean": 0.65})
    v = seed_verdicts([(0, True, *_sweep([0.75, 0.25, 0.75, 1.0]))])
    full = with_over_seeds(table, v).set_index("id")
    out = full["over_seeds"]
    assert out["rate_mean"] == "0.688 over 1 seed: holds 1" and out["convergence"] == ""
    assert (out[list(SWEEP_CLAIMS)] != "").all()
    assert full.loc["rate_mean", "seeds_n"] == 1 and full.loc["rate_mean", "seeds_holds"] == 1
    assert full.loc["slow_steep", "seeds_holds"] == 1 and full.loc["phi30", "seeds_holds"] == 0
    assert full.loc["convergence", "seeds_n"] == 0
    plain = with_over_seeds(table, None)
    assert (plain["over_seeds"] == "").all() and (plain["seeds_n"] == 0).all()


def test_seed_headline_counts_claims_holding_for_every_seed_some_and_none():
    from invland_lib.report.claims import seed_headline, seed_verdicts, with_over_seeds

    v = seed_verdicts([(0, True, *_sweep([0.75, 0.25, 1.0, 0.75])), (1, False, *_sweep([0.0, 1.0, 1.0, 1.0]))])
    table = with_over_seeds(claims({}), v)
    head = seed_headline(table)
    judged = table[table["seeds_n"] > 0]
    assert head["claims"] == len(judged) == 11 and head["n_seeds"] == 2 and head["pending"] == 0
    assert head["every"] == int((judged["seeds_holds"] == 2).sum())
    assert head["some"] == int((judged["seeds_holds"] == 1).sum()) >= 1  # slow_steep: seed 0 only
    assert head["every"] + head["some"] + head["none"] == 11
    assert seed_headline(claims({}))["claims"] == 0


# ------------------------------------------------------------------------------ sources
def test_every_claim_has_a_source_with_its_reference_entry():
    from invland_lib.report.claims import SOURCE_KINDS, Source

    table = claims({}).set_index("id")
    assert set(table["source_kind"]) == set(SOURCE_KINDS)
    assert all("docs/reference.md §" in t for t in table["source"])
    kinds = table["source_kind"].to_dict()
    # the paper's two stated conclusions are its text; phi30 and slow_shallow readings of the authors' data
    assert kinds["velocity_dominant"] == kinds["low_angles_robust"] == "paper text"
    assert kinds["phi30"] == kinds["slow_shallow"] == "authors' data"
    assert kinds["slow_steep"] == kinds["fast"] == "paper figure"
    assert table.loc["velocity_dominant", "source"] == "paper text, Sec. IV (docs/reference.md §8.3)"
    with pytest.raises(ValueError, match="source kind must be one of"):
        Source("blog", "x", "§1")
    with pytest.raises(ValueError, match="docs/reference.md entry"):
        Source("paper text", "Sec. IV", "8.3")


def test_tensions_pair_the_authors_data_readings_with_the_text():
    from invland_lib.report.claims import tensions
    from invland_lib.report.sentences import sentence

    table = claims({"weakest_phi": 30.0, "low_minus_steep_at_low_v": 0.2, "slow_shallow_mean": 0.5})
    pairs = {(t["claim"], t["against"]): (t["claim_verdict"], t["against_verdict"]) for t in tensions(table)}
    assert pairs == {
        ("slow_shallow", "low_angles_robust"): ("does not hold", "holds"),
        ("phi30", "low_angles_robust"): ("holds", "holds"),
    }
    text = sentence("tensions", tensions=tensions(table))
    source = table.set_index("id").loc["phi30", "source"]  # the sentence's words come from the table's cells
    assert f"`phi30` ({source}; holds) pulls against `low_angles_robust`" in text
    assert tensions(table[table["id"] != "low_angles_robust"]) == []


# ------------------------------------------------------------------------------ the paper's conclusions
@pytest.mark.parametrize(
    "rho_v, rho_phi, gain, expected",
    [
        (0.5, -0.3, 0.2, "holds"),  # V ranks stronger and the fast rows gain >= 0.2
        (-0.5, 0.3, 0.25, "holds"),  # magnitudes compare
        (0.5, -0.3, 0.199, "partly"),
        (0.3, -0.3, 0.3, "partly"),  # a tie in magnitude is not "more strongly"
        (0.2, 0.6, 0.1, "does not hold"),
    ],
)
def test_velocity_dominant(rho_v, rho_phi, gain, expected):
    m = {"rate_v_spearman": rho_v, "rate_phi_spearman": rho_phi, "fast_minus_slow": gain}
    assert verdict(m, "velocity_dominant") == expected


def _grid(rate_of):
    """The paper's 21 x 17 grid with a rate per cell from ``rate_of(v, phi)``."""
    import numpy as np
    import pandas as pd

    v, phi = np.meshgrid(np.round(np.linspace(1.5, 3.5, 21), 3), np.round(np.linspace(30, 90, 17), 3), indexing="ij")
    r = np.vectorize(rate_of)(v, phi)
    return pd.DataFrame({"v_mps": v.ravel(), "phi_deg": phi.ravel(), "n": 30, "four_leg_rate": r.ravel()}).assign(
        two_leg_rate=lambda d: 1 - d.four_leg_rate
    )


def test_conclusion_measures_on_the_paper_grid():
    from invland_lib.eval.stats import spearman
    from invland_lib.report.summary import conclusion_measures

    # rate rises with V only: rank correlation 1 with V (over distinct ranks), none with phi
    m = conclusion_measures(_grid(lambda v, phi: (v - 1.5) / 2))
    assert m["rate_v_spearman"] == pytest.approx(1.0) and abs(m["rate_phi_spearman"]) < 1e-12
    # cells at V >= 3.0 (3.0..3.5) average 0.875, at V <= 2.0 (1.5..2.0) 0.125
    assert m["fast_minus_slow"] == pytest.approx(0.875 - 0.125)
    assert m["low_minus_steep_at_low_v"] == pytest.approx(0.0)
    # at low speed, lower angles land more: phi <= 52.5 at 0.9, phi >= 67.5 at 0.3
    m = conclusion_measures(_grid(lambda v, phi: 0.9 if phi <= 52.5 else 0.3 if phi >= 67.5 else 0.6))
    assert m["low_minus_steep_at_low_v"] == pytest.approx(0.6)
    assert abs(m["rate_v_spearman"]) < 1e-12 and m["rate_phi_spearman"] < -0.9  # varies with phi only
    assert spearman([1, 2, 3], [3, 2, 1]) == pytest.approx(-1.0) and math.isnan(spearman([1, 1], [1, 2]))
    with pytest.raises(ValueError, match="one length"):
        spearman([1, 2], [1, 2, 3])


def test_trigger_measures_from_rates_equal_those_from_trials():
    from invland_lib.report.summary import cell_trigger_measures, sweep_measures

    rates, trials = _sweep([0.75, 0.25, 1.0, 0.5], two_leg_failures=False)
    trials.loc[trials.index % 3 == 0, "two_leg"] = ~trials.loc[trials.index % 3 == 0, "four_leg"]
    trials.loc[trials.index % 4 == 1, ["triggered", "tau_trg_s", "my_nmm"]] = [False, math.nan, math.nan]
    from invland_lib.eval.sweep import landing_rates

    rates = landing_rates(trials)
    by_trials, by_rates = sweep_measures(rates, trials), cell_trigger_measures(rates)
    for key in ("tau_trg_mean", "my_mean", "two_leg_share_of_failures"):
        assert by_rates[key] == pytest.approx(by_trials[key], abs=1e-12)
    assert 0 < by_trials["two_leg_share_of_failures"] < 1


def test_seed_cells_and_their_verdicts():
    from invland_lib.report.claims import seed_verdicts, seed_verdicts_of_cells
    from invland_lib.report.summary import seed_cells

    a, b = _sweep([0.75, 0.25, 1.0, 0.75]), _sweep([0.0, 1.0, 1.0, 1.0])
    cells = seed_cells([("paper", 0, True, a[0]), ("paper", 1, False, b[0]), ("authors_gazebo", 0, True, b[0])])
    assert len(cells) == 12 and list(cells.columns[:3]) == ["preset", "seed", "chosen"]
    v = seed_verdicts_of_cells(cells, "paper")
    direct = seed_verdicts([(0, True, a[0], None), (1, False, b[0], None)])
    assert v["verdict"].tolist() == direct["verdict"].tolist()
    assert seed_verdicts_of_cells(cells, "other") is None
    with pytest.raises(ValueError, match="exactly one chosen seed"):
        seed_cells([("paper", 0, True, a[0]), ("paper", 1, True, b[0])])
    with pytest.raises(ValueError, match="given twice"):
        seed_cells([("paper", 0, True, a[0]), ("paper", 0, False, b[0])])
    with pytest.raises(ValueError, match=r"lacks column\(s\) \['trigger_rate'"):
        seed_cells([("paper", 0, True, a[0].drop(columns="trigger_rate"))])


def test_seed_headline_counts_the_sweep_claims_not_yet_judged_over_seeds():
    from invland_lib.report.claims import SWEEP_CLAIMS, seed_headline

    table = claims({}).assign(seeds_n=0, seeds_holds=0)
    table.loc[table["id"].isin(["rate_mean", "fast"]), ["seeds_n", "seeds_holds"]] = [5, 5]
    head = seed_headline(table)
    assert head["claims"] == 2 and head["every"] == 2 and head["pending"] == len(SWEEP_CLAIMS) - 2
