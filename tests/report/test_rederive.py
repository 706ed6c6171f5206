"""Every claim's verdict re-derived from the tables committed in data/ alone (issue 23).

A claims table records the measured values it judged (its provenance ``config.measured``). Where
the small table a value comes from is committed (:data:`invland_lib.report.summary.CLAIM_TABLES`,
``seed_cells``, ``seed_trends``), the value is measured again from it and must equal the recorded
one; the verdicts, the rule texts, the sources and the spread over seeds must be what the current
rules give. Tables made before a small table was committed fall back on the recorded value, and
say so in their provenance.
"""

from __future__ import annotations

import math
import shutil
import subprocess
from pathlib import Path

import pandas as pd
import pytest

from invland_lib.provenance import read_parquet_provenance
from invland_lib.report import claims as C
from invland_lib.report import summary as tables
from invland_lib.report.fidelity import fidelity_table, run_summary

REPO = Path(__file__).resolve().parents[2]
DATA = REPO / "data"
PROFILES = ("quick", "paper")
PRESETS = ("paper", "authors_gazebo")
#: The claims whose spread over seeds the committed seed_trends table decides on its own (its
#: per-seed grid mean, median and slow-and-steep mean), and the column each reads.
FROM_SEED_TRENDS = {
    "rate_mean": "mean_four_leg_rate",
    "rate_median": "median_four_leg_rate",
    "slow_steep": "slow_steep_mean",
}


def suffix(preset: str, profile: str) -> str:
    """The file suffix of a preset's tables: the paper preset's have plain names."""
    return profile if preset == "paper" else f"{preset}_{profile}"


CASES = [
    (preset, profile)
    for profile in PROFILES
    for preset in PRESETS
    if (DATA / f"claims_{suffix(preset, profile)}.parquet").is_file()
]


def committed(preset: str, profile: str) -> pd.DataFrame:
    return pd.read_parquet(DATA / f"claims_{suffix(preset, profile)}.parquet")


def recorded(preset: str, profile: str) -> dict:
    return read_parquet_provenance(DATA / f"claims_{suffix(preset, profile)}.parquet")["config"]


def same(a, b) -> bool:
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    if tables.is_finite_number(a) and tables.is_finite_number(b) and not isinstance(a, str):
        return math.isclose(float(a), float(b), rel_tol=1e-9, abs_tol=1e-12)
    return a == b


def test_there_are_committed_claims_tables_to_rederive():
    assert len(CASES) == 4, "data/ must hold claims_<profile> and claims_authors_gazebo_<profile> of both profiles"


@pytest.mark.parametrize("preset, profile", CASES)
def test_committed_claims_follow_the_current_rules(preset, profile):
    table = committed(preset, profile)
    now = C.claims({})
    assert list(table["id"]) == list(C.CLAIM_IDS)
    for column in ("claim", "paper", "source", "source_kind", "rule"):
        assert table[column].tolist() == now[column].tolist(), column


@pytest.mark.parametrize("preset, profile", CASES)
def test_values_from_the_committed_tables_equal_the_recorded_ones(preset, profile):
    """Each value a committed small table gives is the one the claims table judged. The per-cell
    rates alone give the trial figures too (tau and My at the trigger, the two-leg share)."""
    measured = recorded(preset, profile)["measured"]
    again = tables.measure_from_data(DATA, suffix(preset, profile))
    shared = sorted(set(again) & set(measured) - {"n_trials", "n_cells", "actions_source"})
    for key in shared:
        assert same(again[key], measured[key]), (
            f"{key}: committed tables give {again[key]!r}, recorded {measured[key]!r}"
        )
    if (DATA / f"landing_rates_{suffix(preset, profile)}.parquet").is_file():
        sweep = {"rate_mean", "rate_median", "slow_steep_mean", "fast_mean", "tau_trg_mean", "my_mean"}
        assert sweep | {"two_leg_share_of_failures", "fast_minus_slow", "low_minus_steep_at_low_v"} <= set(shared)


@pytest.mark.parametrize("preset, profile", CASES)
def test_every_verdict_is_what_the_rules_give_on_the_committed_values(preset, profile):
    measured = {**recorded(preset, profile)["measured"], **tables.measure_from_data(DATA, suffix(preset, profile))}
    table = committed(preset, profile).set_index("id")
    again = C.claims(measured).set_index("id")
    assert table["verdict"].to_dict() == again["verdict"].to_dict()
    assert table["measured"].to_dict() == again["measured"].to_dict()


@pytest.mark.parametrize("preset, profile", CASES)
def test_the_spread_over_seeds_is_rederived(preset, profile):
    """From seed_cells_<profile> when committed (every sweep claim); else the seed_trends figures
    decide rate_mean, rate_median and slow_steep, and any other count must be declared carried over."""
    table = committed(preset, profile).set_index("id")
    cells_path = DATA / f"{tables.SEED_CELLS}_{profile}.parquet"
    if cells_path.is_file():
        verdicts = C.seed_verdicts_of_cells(pd.read_parquet(cells_path), preset)
        again = C.with_over_seeds(C.claims({}), verdicts).set_index("id")
        for column in ("over_seeds", "seeds_n", "seeds_holds"):
            assert table[column].to_dict() == again[column].to_dict(), column
        return
    trends = pd.read_parquet(DATA / f"seed_trends_{profile}.parquet")
    runs = trends[trends["preset"] == preset]
    assert len(runs) >= 1
    for claim_id, column in FROM_SEED_TRENDS.items():
        key = C.CLAIMS[C.CLAIM_IDS.index(claim_id)].keys[0]
        verdicts = [C.claims({key: float(x)}).set_index("id").loc[claim_id, "verdict"] for x in runs[column]]
        assert table.loc[claim_id, "seeds_n"] == len(runs)
        assert table.loc[claim_id, "seeds_holds"] == verdicts.count("holds"), claim_id
        lo, hi = f"{runs[column].min():.3g}", f"{runs[column].max():.3g}"
        assert table.loc[claim_id, "over_seeds"].startswith(lo if lo == hi else f"{lo} to {hi} over {len(runs)} seeds")
    carried = set(recorded(preset, profile).get("rejudged", {}).get("over_seeds_carried_over", []))
    judged = set(table.index[table["seeds_n"] > 0])
    assert judged - set(FROM_SEED_TRENDS) <= carried, "an over-seeds count with no committed table behind it"


@pytest.mark.parametrize("profile", PROFILES)
def test_the_fidelity_table_is_rederived(profile):
    path = DATA / f"fidelity_{profile}.parquet"
    seeds = pd.read_parquet(DATA / f"seed_trends_{profile}.parquet")
    rates = pd.read_parquet(DATA / f"landing_rates_authors_gazebo_{profile}.parquet")
    effects = pd.read_parquet(DATA / f"ablation_effects_{profile}.parquet")
    again = fidelity_table(run_summary(rates), effects, seeds)
    pd.testing.assert_frame_equal(pd.read_parquet(path), again)


def _claim_inputs() -> list[str]:
    names = []
    for profile in PROFILES:
        names += [
            f"seed_cells_{profile}",
            f"seed_trends_{profile}",
            f"fidelity_{profile}",
            f"ablation_effects_{profile}",
        ]
        names += [f"landing_classes_{profile}"]
        for preset in PRESETS:
            names += [f"claims_{suffix(preset, profile)}"]
            names += [f"{stem}_{suffix(preset, profile)}" for stem in tables.CLAIM_TABLES]
    return [f"data/{n}.parquet" for n in names]


@pytest.mark.skipif(shutil.which("git") is None or not (REPO / ".git").exists(), reason="needs the git checkout")
def test_gitignore_keeps_the_tables_the_claims_read():
    ignored = subprocess.run(
        ["git", "check-ignore", *_claim_inputs()], cwd=REPO, capture_output=True, text=True, check=False
    ).stdout.split()
    assert ignored == [], f"{ignored} are ignored: add them to .gitignore's list of committed tables"
