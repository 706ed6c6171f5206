"""The cross-engine comparison's library (invland_lib.experiments.engines, .calibration; docs/reference.md
§11.4-§11.5), pinned with numbers on small synthetic tables and a few real landings."""

import math

import numpy as np
import pandas as pd
import pytest

from invland_lib.eval.sweep import third_pad_after_impact_s
from invland_lib.experiments import engines as E
from invland_lib.learn.policies import DrawnScriptedPolicy
from invland_lib.sim.contacts import mujoco_contact, named_contacts, write_named_contact
from invland_lib.sim.model import build_model
from invland_lib.sim.params import MotorParams, MujocoContact, RobotParams, WorldParams


# ------------------------------------------------------------------------------ scripted flips
def test_drawn_flips_are_uniform_in_their_ranges_and_a_function_of_the_seed():
    p = DrawnScriptedPolicy((0.20, 0.26), (6.0, 8.0))
    draws = np.array([p.draw(np.random.default_rng(s)) for s in range(2000)])
    assert draws[:, 0].min() >= 0.20 and draws[:, 0].max() <= 0.26
    assert draws[:, 1].min() >= 6.0 and draws[:, 1].max() <= 8.0
    assert abs(draws[:, 0].mean() - 0.23) < 0.002  # uniform: mean 0.23, sd 0.017 / sqrt(2000)
    assert abs(draws[:, 1].mean() - 7.0) < 0.05
    rng = np.random.default_rng(5)
    first = p.draw(rng)
    obs = np.array([0.5, 0.0, 1.0], dtype=np.float32)
    for _ in range(5):  # acting neither draws again nor advances the episode's generator
        p.act(obs, rng)
    assert p.draw(rng) == first == DrawnScriptedPolicy().draw(np.random.default_rng(5))
    assert rng.random() == np.random.default_rng(5).random()


def test_drawn_flip_triggers_below_its_tau_with_its_my():
    p = DrawnScriptedPolicy((0.22, 0.22), (7.0, 7.0))
    rng = np.random.default_rng(0)
    assert p.act(np.array([0.23, 0, 1], np.float32), rng)[0] == -1.0
    a = p.act(np.array([0.2199, 0, 1], np.float32), rng)
    assert a[0] == 1.0 and (a[1] + 1) / 2 * MotorParams.my_max_nmm == pytest.approx(7.0, abs=1e-6)
    with pytest.raises(ValueError, match="tau_range_s"):
        DrawnScriptedPolicy((0.3, 0.2))
    with pytest.raises(ValueError, match="generator"):
        p.act(np.zeros(3, np.float32), None)


def test_third_pad_time_from_an_outcome():
    o = {"pad_attach_times_s": [0.40, math.nan, 0.55, 0.61], "t_first_impact_s": 0.39}
    assert third_pad_after_impact_s(o) == pytest.approx(0.22)
    assert math.isnan(third_pad_after_impact_s({"pad_attach_times_s": [0.4, math.nan, math.nan, 0.5]}))


# ------------------------------------------------------------------------------ synthetic tables
def _trials(run: str, classes: list[str], v=(1.8, 3.0), phi=(75.0,)) -> pd.DataFrame:
    """A trial table of ``run``: cells in (V, phi) order, len(classes) // cells trials each."""
    cells = [(a, b) for a in v for b in phi]
    per = len(classes) // len(cells)
    rows = []
    for k, c in enumerate(classes):
        vv, pp = cells[k // per]
        rows.append(
            {
                "run": run,
                "v_mps": vv,
                "phi_deg": pp,
                "trial": k % per,
                "seed": k,
                "four_leg": c == "4",
                "two_leg": c == "2",
                "diverged": c == "d",
                "third_pad_after_impact_s": 0.3 if c == "4" else math.nan,
            }
        )
    return pd.DataFrame(rows)


def test_agreement_counts_classes_alike_and_a_divergence_as_a_disagreement():
    a = _trials("a", ["4", "4", "2", "0", "4", "4", "4", "d"])
    b = _trials("b", ["4", "2", "2", "0", "4", "4", "0", "d"])
    per_cell = E.landing_agreement(pd.concat([a, b]), "a", "b")
    assert per_cell["agreement"].tolist() == [0.75, 0.5]
    assert per_cell["n_diverged"].tolist() == [0, 1]
    s = E.agreement_summary(pd.concat([a, b]), "a", "b")
    assert s["per_landing_agreement"] == 0.625
    # four-leg rates: a 0.5 / 0.75, b 0.25 / 0.5: both cells differ by 0.25
    assert s["cells_within"] == 0.0 and s["mean_abs_difference"] == pytest.approx(0.25)
    assert s["slow_steep_difference"] == pytest.approx(-0.25)  # (1.8, 75) is slow and steep
    assert E.agreement_summary(pd.concat([a, b]), "a", "b", tolerance=0.25)["cells_within"] == 1.0
    with pytest.raises(ValueError, match="same trials"):
        E.landing_agreement(pd.concat([a, b.iloc[:4]]), "a", "b")


def test_rate_maps_and_their_difference():
    t = pd.concat([_trials("a", ["4", "2", "0", "0", "4", "4", "4", "2"]), _trials("b", ["4"] * 8)])
    rates = E.run_rate_maps(t)
    a = rates[rates["run"] == "a"]
    assert a["four_leg_rate"].tolist() == [0.25, 0.75]
    assert a["neither_rate"].tolist() == [0.5, 0.0]
    assert a["median_third_pad_s"].tolist() == [0.3, 0.3]
    d = E.map_difference(rates, "a", "b")
    assert d["d_four_leg_rate"].tolist() == [0.75, 0.25]
    assert d["d_neither_rate"].tolist() == [-0.5, 0.0]
    times = E.third_pad_times(t)
    assert times.set_index(["run", "region"]).loc[("b", "all"), "n_three_pads"] == 8
    assert times.set_index(["run", "region"]).loc[("a", "slow_steep"), "n_three_pads"] == 1


def test_map_trends_rank_correlations():
    v, phi = np.meshgrid([1.5, 2.0, 2.5, 3.0], [30.0, 60.0, 90.0], indexing="ij")
    rates = pd.DataFrame({"run": "x", "v_mps": v.ravel(), "phi_deg": phi.ravel(), "n_diverged": 0})
    rates["four_leg_rate"] = rates["v_mps"] / 3.5  # rises with V only
    t = E.map_trends(rates).iloc[0]
    assert t["spearman_v"] == pytest.approx(1.0) and t["spearman_phi"] == pytest.approx(0.0, abs=1e-12)
    assert t["slow_steep_mean"] == pytest.approx((1.5 + 2.0) / 3.5 / 2)
    assert t["mean"] == pytest.approx(2.25 / 3.5)


# ------------------------------------------------------------------------------ contact settings
def test_contact_settings_reach_the_model_and_the_defaults_change_nothing():
    default = build_model(RobotParams(), MotorParams(), WorldParams())
    assert default.opt.impratio == 1.0 and default.opt.cone == 0 and default.geom("ceiling").solmix[0] == 1.0
    mc = MujocoContact(
        solver="PGS",
        cone="elliptic",
        impratio=10.0,
        noslip_iterations=5,
        solref_pad=(0.002, 0.5),
        solref_velcro=(0.01, 1),
    )
    m = build_model(RobotParams(), MotorParams(), WorldParams(mujoco_contact=mc))
    assert (m.opt.solver, m.opt.cone, m.opt.impratio, m.opt.noslip_iterations) == (0, 1, 10.0, 5)
    assert m.geom("pad_rl").solref.tolist() == [0.002, 0.5]
    assert m.geom("body_box").solref.tolist() == [0.004, 1.0]
    assert m.geom("ceiling").solmix[0] == 0.0  # the robot part's values, unmixed
    assert m.eq("velcro_fl").solref.tolist() == [0.01, 1.0]
    for bad, match in (
        ({"impratio": 0.5}, "impratio"),
        ({"cone": "round"}, "cone"),
        ({"solref_pad": (0.0, 1)}, "solref_pad"),
    ):
        with pytest.raises(ValueError, match=match):
            MujocoContact(**bad)
    with pytest.raises(ValueError, match="unknown MujocoContact field"):
        mujoco_contact({"stiffness": 1})
    with pytest.raises(ValueError, match="unknown contact setting"):
        mujoco_contact("no_such_setting")


def test_named_contacts_round_trip(tmp_path):
    path = tmp_path / "contacts.yaml"
    mc = MujocoContact(impratio=3.5, solimp_pad=(0.8, 0.95, 0.002, 0.5, 2.0))
    write_named_contact("probe", mc, {"source": "test"}, path)
    table = named_contacts(path)
    assert set(table) == {"default", "probe"} and table["probe"]["provenance"] == {"source": "test"}
    assert mujoco_contact(table["probe"]["settings"]) == mc
    with pytest.raises(ValueError, match="other than"):
        write_named_contact("default", mc, {}, path)


# ------------------------------------------------------------------------------ real landings
ode_engine = pytest.importorskip("invland_lib.sim.engines.ode_engine", reason="the ODE engine needs libode")


def test_both_engines_fly_the_same_flips_and_hip_angles_agree_before_impact():
    t = E.fly_runs(E.scripted_policy(), E.ENGINE_RUNS, [3.0], [60.0], trials=2, seed=0, workers=1)
    m, o = t[t["run"] == "mujoco"], t[t["run"] == "ode"]
    # Same seeds, same drawn flips, same masses: the approach is the same to within the engines'
    # free-flight agreement (tests/sim/test_ode.py: 1 mm), so the trigger comes at the same decision.
    assert m["seed"].tolist() == o["seed"].tolist()
    assert m["my_nmm"].tolist() == o["my_nmm"].tolist()
    assert m["total_mass_kg"].tolist() == o["total_mass_kg"].tolist()
    assert np.allclose(m["tau_trg_s"], o["tau_trg_s"], atol=1e-3)
    traces, events = E.post_impact_traces([(3.0, 60.0)])
    before = traces[traces["t_s"].between(-0.02, -0.001)]
    sm, so = (before[before["run"] == r].reset_index() for r in ("mujoco", "ode"))
    # The flip swings the legs on their springs before any contact (a few tenths of a degree);
    # both engines see it, with the same sign and size (ODE's thrust leads by a step, §11.2).
    assert sm["splay_fl_deg"].abs().max() > 0.25 and sm["swing_rl_deg"].abs().max() > 0.2
    for leg in ("fl", "rl", "rr", "fr"):
        for axis in ("splay", "swing"):
            col = f"{axis}_{leg}_deg"
            assert np.allclose(sm[col], so[col], atol=0.02), col
    assert np.allclose(sm["pitch_deg"], so["pitch_deg"], atol=2.0)  # ODE's thrust leads by a step (§11.2)
    assert set(events["run"]) == {"mujoco", "ode"} and (events["pads_attached"] == 4).all()


def test_runs_table_reads_back_and_flies_only_missing_runs(tmp_path):
    path = tmp_path / "runs.parquet"
    one = E.runs_table("scripted_drawn", {"mujoco": {"engine": "mujoco"}}, path, [2.5], [50.0], trials=2, workers=1)
    again = E.runs_table(
        "scripted_drawn",
        {"mujoco": {"engine": "mujoco"}, "stiff": {"engine": "mujoco", "contact": {"impratio": 5.0}}},
        path,
        [2.5],
        [50.0],
        trials=2,
        workers=1,
    )
    pd.testing.assert_frame_equal(again[again["run"] == "mujoco"].reset_index(drop=True), one)
    assert sorted(again["run"].unique()) == ["mujoco", "stiff"] and len(again) == 4


# ------------------------------------------------------------------------------ calibration
def test_search_space_holds_the_default_and_the_ceiling_run_is_a_nanometre_off():
    optuna = pytest.importorskip("optuna")
    from invland_lib.experiments import calibration as C

    assert C.suggest_contact(optuna.trial.FixedTrial(C.default_trial_params())) == MujocoContact()
    runs = C.heldout_runs(contact={"impratio": 2.0})
    assert runs["ode_perturbed"] == {"engine": "ode", "tau0_s": 0.5 + 1e-9}  # authors_gazebo sweeps: tau0 0.5 s
    assert runs["mujoco_calibrated"]["contact"]["impratio"] == 2.0
    assert "mujoco_calibrated" not in C.heldout_runs(contact="no_such_setting")


def test_heldout_summary_and_the_bar():
    from invland_lib.experiments import calibration as C

    ref = _trials("ode", ["4", "4", "2", "0", "4", "4", "4", "2"])
    close = _trials("near", ["4", "4", "2", "2", "4", "4", "4", "2"])  # same four-leg rates, one class differs
    far = _trials("far", ["0", "0", "0", "0", "4", "4", "4", "2"])
    s = C.heldout_summary(pd.concat([ref, close, far])).set_index("run")
    assert s.loc["near", "per_landing_agreement"] == 0.875 and s.loc["near", "cells_within"] == 1.0
    assert bool(s.loc["near", "meets_bar"]) and not bool(s.loc["far", "meets_bar"])
    assert s.loc["far", "slow_steep_difference"] == pytest.approx(-0.5)


def test_a_tiny_search_runs_and_counts_agreement(tmp_path):
    pytest.importorskip("optuna")
    from invland_lib.experiments import calibration as C

    reference = E.runs_table(
        "scripted_drawn",
        {"ode": {"engine": "ode"}},
        tmp_path / "ref.parquet",
        [3.0],
        [60.0],
        2,
        seed=C.CALIBRATION_SEED,
        workers=1,
    )
    best, search = C.calibrate_contact(reference, n_trials=2, workers=1)
    assert len(search) == 2 and search["agreement"].between(0, 1).all()
    assert search.iloc[0]["solver"] == "Newton" and search.iloc[0]["impratio"] == 1.0  # the default goes first
    agreement, _ = C.contact_agreement(MujocoContact(), reference, workers=1)
    assert agreement == search.iloc[0]["agreement"]
    path = C.save_calibration(best, search, tmp_path / "search.parquet", tmp_path / "contacts.yaml", name="probe")
    table = named_contacts(path)
    assert mujoco_contact(table["probe"]["settings"]) == best
    assert table["probe"]["provenance"]["agreement"] == search["agreement"].max()


def test_the_committed_calibration_loads_and_beat_the_default_on_its_set():
    table = named_contacts()
    cal = table["ode_calibrated"]
    mc = mujoco_contact("ode_calibrated")
    assert mc != MujocoContact() and mc.solref_pad[0] >= 0.002  # a stable time constant at 1 ms
    prov = cal["provenance"]
    assert prov["agreement"] >= prov["default_agreement"] and prov["preset"] == "authors_gazebo"
    assert prov["n_search_trials"] >= 10 and "ODE" in prov["objective"]


def test_trigger_by_phi_takes_medians_over_the_trials_that_triggered():
    t = pd.DataFrame(
        {
            "run": ["a"] * 4 + ["b"] * 2,
            "phi_deg": [30.0, 30.0, 30.0, 90.0, 30.0, 30.0],
            "triggered": [True, True, False, True, False, False],
            "tau_trg_s": [0.20, 0.24, float("nan"), 0.22, float("nan"), float("nan")],
            "my_nmm": [7.0, 8.0, float("nan"), 6.5, float("nan"), float("nan")],
        }
    )
    out = E.trigger_by_phi(t).set_index(["run", "phi_deg"])
    assert out.loc[("a", 30.0), "triggered_share"] == pytest.approx(2 / 3)
    assert out.loc[("a", 30.0), "tau_trg_median_s"] == pytest.approx(0.22)
    assert out.loc[("a", 30.0), "my_median_nmm"] == pytest.approx(7.5)
    assert out.loc[("a", 90.0), "tau_trg_median_s"] == 0.22
    assert out.loc[("b", 30.0), "triggered_share"] == 0.0 and np.isnan(out.loc[("b", 30.0), "tau_trg_median_s"])
    with pytest.raises(ValueError, match="lacks column 'my_nmm'"):
        E.trigger_by_phi(t.drop(columns="my_nmm"))


def _engines_summary() -> pd.DataFrame:
    nan = float("nan")
    return pd.DataFrame(
        {
            "run": ["mujoco", "ode", "mujoco", "ode", "mujoco"],
            "flights": ["scripted", "scripted", "policy", "policy", "heldout_scripted"],
            "mean": [0.48, 0.54, 0.76, 0.78, nan],
            "slow_steep_mean": [0.23, 0.27, 0.79, 0.82, nan],
            "spearman_v": [0.74, 0.78, 0.31, 0.22, nan],
            "spearman_phi": [-0.24, -0.09, -0.11, -0.14, nan],
            "n_diverged": [0.0, 0.0, 0.0, 0.0, 0.0],
            "per_landing_agreement": [nan, nan, nan, nan, 0.9],
            "cells_within": [nan, nan, nan, nan, 0.85],
            "slow_steep_difference": [nan, nan, nan, nan, -0.04],
        }
    )


def test_the_engines_values_say_under_which_runs_the_papers_finding_appears():
    from invland_lib.report.sentences import sentence

    values = E.engines_values(_engines_summary())
    by = {f["flights"]: f for f in values["flights"]}
    assert by["scripted"]["direction"] == ["mujoco", "ode"] and by["scripted"]["in_band"] == ["mujoco", "ode"]
    # the policy's slow-steep corner lands more often than its grid, and far above the paper's band
    assert by["policy"]["direction"] == [] and by["policy"]["in_band"] == []
    assert values["band"] == (0.0, 0.35)
    held = {h["run"]: h for h in values["held_out"]}
    assert held["mujoco"]["per_landing_agreement"] == 0.9 and held["mujoco"]["cells_within"] == 0.85
    text = sentence("engines", **values)
    assert "Four-leg rate, scripted: mujoco 0.48 (slow and steep 0.23, Spearman with V +0.74, with phi -0.24)" in text
    assert "mujoco 0.90 of landings and 0.85 of cells within 0.15" in text
    with pytest.raises(ValueError, match="lacks column 'flights'"):
        E.engines_values(_engines_summary().drop(columns="flights"))


def test_the_report_has_an_engines_section_from_the_summary(tmp_path):
    from invland_lib.report.index import render_index

    page = render_index(tmp_path, [], None, None, engines_df=_engines_summary())
    assert "<h2>Physics engines: MuJoCo against ODE</h2>" in page
    assert page.count('<tr class="engines-row">') == 4  # the map rows; the held-out one is in the text
    assert "<td>policy</td><td>ode</td><td>0.78</td><td>0.82</td><td>+0.22</td><td>-0.14</td><td>0</td>" in page
    assert "Physics engines" not in render_index(tmp_path, [], None, None)
