"""The fidelity ablation (invland_lib.experiments.ablation): factors from the presets, the variant
design, the trend table and the effects, and the reach limit."""

from __future__ import annotations

import math
import re

import numpy as np
import pandas as pd
import pytest

from invland_lib.envs.presets import DEFAULTS, PRESETS, SWEEP_PRESETS
from invland_lib.eval.stats import wilson_interval
from invland_lib.experiments import ablation as A
from invland_lib.learn.policies import ScriptedPolicy
from invland_lib.report.sentences import sentence


# ------------------------------------------------------------------------------ factors and variants
def test_factors_cover_exactly_the_preset_differences():
    env_diff = {
        k for k in DEFAULTS if PRESETS["authors_gazebo"].get(k, DEFAULTS[k]) != PRESETS["paper"].get(k, DEFAULTS[k])
    }
    sweep_env_diff = set(SWEEP_PRESETS["authors_gazebo"]["env"]) ^ set(SWEEP_PRESETS["paper"]["env"])
    mode_diff = (
        {"policy_mode"}
        if SWEEP_PRESETS["paper"]["policy_mode"] != SWEEP_PRESETS["authors_gazebo"]["policy_mode"]
        else set()
    )
    expected = env_diff | sweep_env_diff | mode_diff
    union = set().union(*(set(kv) for kv in A.FACTORS.values()))
    assert union == expected == set(A.preset_differences())
    # No key is in two factors, and the values are the presets' own.
    assert sum(len(kv) for kv in A.FACTORS.values()) == len(union)
    assert A.FACTORS["approach"] == {"approach": ("constant_velocity", "gtc"), "tau0_s": (0.4, 0.5)}
    assert A.FACTORS["policy sampled"] == {"policy_mode": ("mean", "sampled")}
    assert A.FACTORS["contact"]["hip_axis_rotation_rad"] == (0.0, 0.786)


def test_a_grouped_key_that_does_not_differ_is_an_error(monkeypatch):
    monkeypatch.setitem(A.FACTOR_KEYS, "timing", ("observation_age", "decision_phase"))
    with pytest.raises(RuntimeError, match=r"factor 'timing': key\(s\) \['decision_phase'\] do not differ"):
        A._build_factors()


def test_variants_design():
    names = A.variant_names()
    n = len(A.FACTORS)
    assert len(names) == 2 + 2 * n + 2 * len(A.SENSITIVITIES)
    assert "approach pitch" not in A.FACTORS  # inferred, in no preset: a sensitivity (docs/reference.md §10.4)
    assert names[0] == "paper" and names[n + 1] == "authors_gazebo"
    by = {v.name: v for v in A.variants()}
    paper, authors = A.preset_settings("paper"), A.preset_settings("authors_gazebo")
    assert by["paper"].settings == paper and by["authors_gazebo"].settings == authors
    # One factor alone differs from paper in that factor's keys only; left out, from authors in its keys only.
    for factor, kv in A.FACTORS.items():
        alone = by[f"paper + {factor}"].settings
        assert {k for k in paper if alone[k] != paper[k]} == set(kv)
        left = by[f"authors_gazebo - {factor}"].settings
        assert {k for k in authors if left[k] != authors[k]} == set(kv)
    assert by["paper + mass"].settings["mass_properties"] == "authors_gazebo"
    assert by["authors_gazebo - approach"].settings["tau0_s"] == 0.4
    assert by["authors_gazebo - policy sampled"].policy_mode == "mean"
    assert by["paper + landing classes"].landing_class == "authors"
    # Only the landing class separates these pairs, so they share one simulation.
    assert by["paper + landing classes"].simulation_key() == by["paper"].simulation_key()
    assert by["authors_gazebo - landing classes"].simulation_key() == by["authors_gazebo"].simulation_key()
    assert len({v.simulation_key() for v in A.variants()}) == len(names) - 2
    # The inferred pitch, added to each preset: 1.02 deg at phi = 30 on both, with the velocity hold it was fitted with.
    assert A.SENSITIVITIES == {"approach pitch": {"approach": "velocity_hold", "approach_pitch_deg": 1.02}}
    assert names[-2:] == ["paper + approach pitch", "authors_gazebo + approach pitch"]
    for preset, base in (("paper", paper), ("authors_gazebo", authors)):
        sens = by[f"{preset} + approach pitch"]
        assert sens.kind == A.SENSITIVITY and sens.factor == "approach pitch"
        changed = {k: v for k, v in sens.settings.items() if base[k] != v}
        # the velocity hold is a change from the paper's constant velocity and from the authors'
        # controller alike (docs/reference.md §10.4, §10.5)
        assert changed == {"approach": "velocity_hold", "approach_pitch_deg": 1.02}
        assert base["approach_pitch_deg"] == 0.0
    with pytest.raises(ValueError, match=re.escape("unknown variant 'paper + nothing'")):
        A.run_ablation(ScriptedPolicy(), ([2.0], [60.0]), trials=1, names=["paper + nothing"])


# ------------------------------------------------------------------------------ trends from a made-up table
def _fake_rates(variant: str, rates_by_phi: dict[float, float], n: int = 20, kind: str = "baseline", factor: str = ""):
    rows = []
    for v in (1.5, 2.0, 3.0):
        for phi, r in rates_by_phi.items():
            k = round(r * n)
            lo, hi = wilson_interval(k, n)
            rows.append(
                dict(
                    variant=variant,
                    kind=kind,
                    factor=factor,
                    preset="paper",
                    landing_class="paper",
                    v_mps=v,
                    phi_deg=phi,
                    n=n,
                    four_leg_rate=k / n,
                    two_leg_rate=0.0,
                    four_leg_successes=k,
                    ci_low=lo,
                    ci_high=hi,
                    mean_tau_trg_true_s=0.24,
                )
            )
    return pd.DataFrame(rows)


def test_trend_table_measures_the_published_trends():
    rates = _fake_rates("paper", {30.0: 0.0, 45.0: 0.5, 60.0: 1.0})
    t = A.trend_table(rates).set_index("variant").loc["paper"]
    assert t.mean_four_leg_rate == pytest.approx(0.5) and t.median_four_leg_rate == pytest.approx(0.5)
    assert t.weakest_phi_deg == 30.0 and t.weakest_is_phi30
    assert t.phi30_mean == 0.0 and t.phi30_margin == pytest.approx(0.5)  # next-weakest column: 0.5
    assert t.all_or_nothing_share == pytest.approx(2 / 3)
    assert t.slow_steep_mean == 1.0  # V <= 2.0 at phi = 60
    assert t.slow_shallow_mean == 0.5  # phi 45 at V <= 2.0
    assert t.fast_mean == pytest.approx(0.5)  # V = 3.0
    # Binomial SE of the mean of 9 cells: only the three 0.5 cells contribute.
    assert t.mean_four_leg_rate_se == pytest.approx(math.sqrt(3 * 0.25 / 20) / 9)
    assert t.trials_per_cell == 20 and t.n_cells == 9
    other = A.trend_table(_fake_rates("x", {30.0: 0.8, 60.0: 0.2})).iloc[0]
    assert other.weakest_phi_deg == 60.0 and not other.weakest_is_phi30 and other.phi30_margin == pytest.approx(-0.6)
    none30 = A.trend_table(_fake_rates("y", {45.0: 0.4, 60.0: 0.2})).iloc[0]
    assert math.isnan(none30.phi30_mean) and not none30.weakest_is_phi30
    with pytest.raises(ValueError, match="lacks column"):
        A.trend_table(rates.drop(columns="landing_class"))


def test_factor_effects_and_movers():
    tables = [_fake_rates("paper", {30.0: 0.5, 60.0: 0.5}), _fake_rates("authors_gazebo", {30.0: 0.5, 60.0: 0.5})]
    for f in A.FACTORS:
        boost = 0.9 if f == "mass" else 0.5
        tables.append(_fake_rates(f"paper + {f}", {30.0: 0.5, 60.0: boost}, kind="alone", factor=f))
        drop = 0.1 if f == "timing" else 0.5
        tables.append(_fake_rates(f"authors_gazebo - {f}", {30.0: drop, 60.0: 0.5}, kind="left out", factor=f))
    trends = A.trend_table(pd.concat(tables, ignore_index=True))
    eff = A.factor_effects(trends).set_index(["factor", "trend"])
    assert eff.loc[("mass", "mean_four_leg_rate"), "alone_delta"] == pytest.approx(0.2)
    assert eff.loc[("timing", "mean_four_leg_rate"), "left_out_delta"] == pytest.approx(-0.2)
    assert eff.loc[("timing", "phi30_margin"), "left_out_delta"] == pytest.approx(0.4)
    assert eff.loc[("contact", "mean_four_leg_rate"), "alone_delta"] == 0.0
    assert eff.loc[("mass", "mean_four_leg_rate"), "moves"] and not eff.loc[("contact", "mean_four_leg_rate"), "moves"]
    assert eff.loc[("timing", "phi30_margin"), "left_out_weakest_is_phi30"]
    movers = A.biggest_movers(A.factor_effects(trends)).set_index("trend")
    assert movers.loc["mean_four_leg_rate", "alone_factor"] == "mass"
    assert movers.loc["mean_four_leg_rate", "left_out_factor"] == "timing"
    values = A.effects_values(trends, A.factor_effects(trends))
    assert values["mover"]["alone_factor"] == "mass" and values["mover"]["alone_delta"] == pytest.approx(0.2)
    assert values["mover"]["left_out_factor"] == "timing" and values["mover"]["left_out_delta"] == pytest.approx(-0.2)
    assert "policy sampled" in values["quiet"] and "mass" not in values["quiet"]  # every change exactly 0
    text = sentence("ablation", **values)
    assert "**mass** moves it most (+0.20" in text and "**timing** does (-0.20" in text
    with pytest.raises(ValueError, match="baseline variant 'paper'"):
        A.factor_effects(trends[trends.variant != "paper"])


def test_sensitivity_effects_add_the_inferred_option_to_each_preset():
    """paper + pitch raises phi = 60 from 0.5 to 0.9 (grid mean +0.20); authors_gazebo + pitch lowers
    phi = 30 from 0.5 to 0.2 (grid mean -0.15; phi = 30 becomes the weakest column by 0.30)."""
    tables = [
        _fake_rates("paper", {30.0: 0.5, 60.0: 0.5}),
        _fake_rates("authors_gazebo", {30.0: 0.5, 60.0: 0.5}),
        _fake_rates("paper + approach pitch", {30.0: 0.5, 60.0: 0.9}, kind="sensitivity", factor="approach pitch"),
        _fake_rates(
            "authors_gazebo + approach pitch", {30.0: 0.2, 60.0: 0.5}, kind="sensitivity", factor="approach pitch"
        ),
    ]
    trends = A.trend_table(pd.concat(tables, ignore_index=True))
    sens = A.sensitivity_effects(trends).set_index(["option", "trend"])
    row = sens.loc[("approach pitch", "mean_four_leg_rate")]
    assert row.on_paper_delta == pytest.approx(0.2) and row.on_authors_delta == pytest.approx(-0.15)
    # SE of a 6-cell mean difference: cells at 0.5 and 0.9 (n = 20) against cells at 0.5.
    se_paper = math.hypot(math.sqrt(3 * 0.25 / 20 + 3 * 0.09 / 20) / 6, math.sqrt(6 * 0.25 / 20) / 6)
    assert row.on_paper_se == pytest.approx(se_paper) and row.moves
    assert sens.loc[("approach pitch", "phi30_margin"), "on_authors_delta"] == pytest.approx(0.3)
    values = A.sensitivity_values(A.sensitivity_effects(trends))
    (pitch,) = values["options"]
    assert pitch["option"] == "approach pitch" and [c["trend"] for c in pitch["changes"]] == [
        "mean_four_leg_rate",
        "slow_shallow_mean",
    ]
    assert pitch["changes"][0]["on_authors_delta"] == pytest.approx(-0.15)
    text = sentence("sensitivities", **values)
    assert f"mean_four_leg_rate by +0.20 (SE {se_paper:.2f}) on `paper` and -0.15 (SE" in text
    # Without the sensitivity variants the deltas are NaN, not an error.
    bare = A.sensitivity_effects(trends[~trends.variant.str.contains("pitch")])
    assert bare.on_paper_delta.isna().all() and not bare.moves.any()
    with pytest.raises(ValueError, match="baseline variant 'authors_gazebo'"):
        A.sensitivity_effects(trends[trends.variant != "authors_gazebo"])


# ------------------------------------------------------------------------------ simulation
def test_run_ablation_pairs_trials_and_uses_each_variants_class():
    names = ["paper", "paper + landing classes", "authors_gazebo - contact"]
    rates = A.run_ablation(ScriptedPolicy(), ([2.5], [45.0, 90.0]), trials=3, seed=1, workers=1, names=names)
    assert list(dict.fromkeys(rates.variant)) == names and len(rates) == 6
    assert (rates["n"] == 3).all() and rates["four_leg_rate"].between(0, 1).all()
    p = rates[rates.variant == "paper"].reset_index(drop=True)
    pl = rates[rates.variant == "paper + landing classes"].reset_index(drop=True)
    # Same trials, other class: the authors' class counts >= 3 pads whatever else touched.
    np.testing.assert_array_equal(p["four_leg_rate_authors"], pl["four_leg_rate_authors"])
    np.testing.assert_array_equal(pl["four_leg_rate"], pl["four_leg_rate_authors"])
    np.testing.assert_array_equal(p["four_leg_rate"], p["four_leg_rate_paper"])
    assert (pl["four_leg_rate"] >= p["four_leg_rate"]).all()
    assert set(rates["policy_mode"]) == {"fixed"}
    assert set(rates.loc[rates.variant == "authors_gazebo - contact", "landing_class"]) == {"authors"}
    assert (rates["ci_low"] <= rates["four_leg_rate"]).all() and (rates["four_leg_rate"] <= rates["ci_high"]).all()
    with pytest.raises(ValueError, match="trials must be a positive integer"):
        A.run_ablation(ScriptedPolicy(), ([2.5], [45.0]), trials=0)
    with pytest.raises(ValueError, match="grid must be"):
        A.run_ablation(ScriptedPolicy(), [2.5], trials=1)


def test_reach_limit_brackets_the_flip_that_still_reaches():
    reach = A.reach_limit([30.0, 90.0], 2.5, my_nmm=7.8, preset="paper", tau_check_s=0.236)
    assert list(reach["status"]) == ["bracketed", "bracketed"]
    # One physics step (1 ms) separates the last miss from the first reach.
    gap = reach["first_miss_tau_s"] - reach["reach_limit_tau_s"]
    assert np.allclose(gap, 0.001, atol=2e-4)
    # Near 0.25 s at phi = 30 (docs/reference.md §12); higher for vertical flight at this speed.
    r30, r90 = reach["reach_limit_tau_s"]
    assert 0.23 < r30 < 0.27 and r90 > r30
    # Check the bracket by flying both sides again.
    env = A._reach_env("paper")
    k = int(reach["reach_limit_step"][0])
    for step, reaches in ((k, True), (k - 1, False), (k + 10, True), (k - 10, False)):
        tau, o = A._fly_at_step(env, 2.5, 30.0, step, 7.8)
        assert (o.pads_attached >= 1) == reaches, step
    assert A._fly_at_step(env, 2.5, 30.0, k, 7.8)[0] == pytest.approx(r30)
    # The late edge: the flip after the last reaching step misses (the body strikes first).
    assert (reach["late_limit_tau_s"] < reach["reach_limit_tau_s"] - 0.02).all()
    assert np.allclose(reach["window_s"], reach["reach_limit_tau_s"] - reach["late_limit_tau_s"])
    # The scripted trigger at 0.236 s fires at the first decision below it: tau 0.23 on a 0.4 s launch.
    assert np.allclose(reach["scripted_tau_true_s"], 0.23, atol=2e-3)
    with pytest.raises(ValueError, match="my_nmm must be in"):
        A.reach_limit([30.0], 2.5, my_nmm=9.0)
    with pytest.raises(ValueError, match="unknown preset"):
        A.reach_limit([30.0], 2.5, preset="gazebo")
    with pytest.raises(ValueError, match="phi_values must be finite"):
        A.reach_limit([0.0], 2.5)


def test_trigger_margins():
    rates = _fake_rates("paper", {30.0: 0.5, 60.0: 0.5}).assign(mean_tau_trg_true_s=0.26)
    reach = pd.DataFrame(
        {
            "preset": "paper",
            "v_mps": [1.5, 2.0, 3.0] * 2,
            "phi_deg": [30.0] * 3 + [60.0] * 3,
            "reach_limit_tau_s": [0.25] * 3 + [0.27] * 3,
            "late_limit_tau_s": [0.2] * 3 + [0.265, 0.27, 0.2],
        }
    )
    m = A.trigger_margins(rates, reach).set_index("phi_deg")
    assert m.loc[30.0, "margin_s"] == pytest.approx(0.01) and m.loc[30.0, "share_beyond"] == 1.0
    assert m.loc[60.0, "margin_s"] == pytest.approx(-0.01) and m.loc[60.0, "share_beyond"] == 0.0
    # At phi = 60 two of the three V cells trigger later than their late edge.
    assert m.loc[60.0, "share_late"] == pytest.approx(2 / 3) and m.loc[30.0, "share_late"] == 0.0
    # What the reach sentence says, at phi = 30: the limit over V and the policy 10 ms beyond it.
    values = A.reach_values(A.trigger_margins(rates, reach), reach.assign(window_s=[0.05, 0.04, 0.05] * 2))
    (paper,) = values["presets"]
    assert paper["limit_mean_s"] == pytest.approx(0.25) and paper["narrowest"]["v_mps"] == 2.0
    (policy,) = values["policies"]
    assert policy["beyond"] and policy["margin_s"] == pytest.approx(0.01) and policy["share_beyond"] == 1.0
    text = sentence("reach", **values)
    assert "earlier than tau 0.250 s at phi = 30 deg" in text and "triggers at tau 0.260 s" in text
