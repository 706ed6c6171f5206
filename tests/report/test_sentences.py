"""The one template of generated sentences: its blocks, its errors, and the legs block's values."""

from __future__ import annotations

import pandas as pd
import pytest

from invland_lib.experiments import legs
from invland_lib.report.sentences import join_and, sentence, topics


def test_the_template_has_one_block_per_topic_and_names_a_missing_one():
    assert {"twin", "approach", "seeds", "engines", "tensions", "robustness", "legs"} <= set(topics())
    with pytest.raises(ValueError, match="no sentence topic 'nope'"):
        sentence("nope")
    with pytest.raises(ValueError, match="sentence 'legs': 'regions' is undefined"):
        sentence("legs", seeds=2)
    assert join_and(["a"]) == "a" and join_and(["a", "b", "c"]) == "a, b and c" and join_and([]) == ""


def _region_means() -> pd.DataFrame:
    rows = [
        ("grid", "whole grid", "NL", 0.71, 0.66, 0.75),
        ("grid", "whole grid", "WS", 0.64, 0.50, 0.70),
        ("fast", "V >= 2.6 m/s", "WS", 0.90, 0.88, 0.93),
        ("fast", "V >= 2.6 m/s", "NL", 0.80, 0.78, 0.82),
    ]
    table = pd.DataFrame(rows, columns=["region", "label", "gear", "mean", "seed_min", "seed_max"])
    return table.assign(seeds=3)


def test_the_legs_values_name_the_best_gear_per_region_and_whether_seeds_separate_it():
    values = legs.best_design_values(_region_means())
    grid, fast = values["regions"]
    assert (grid["region"], grid["gear"], grid["second"]["gear"], grid["overlap"]) == ("grid", "NL", "WS", True)
    assert (fast["gear"], fast["overlap"]) == ("WS", False)  # NL's 0.82 is below WS's 0.88
    assert values["seeds"] == 3
    text = sentence("legs", **values)
    assert text.startswith("Highest four-leg rate (mean over 3 seeds): whole grid: NL (0.71, seeds 0.66-0.75)")
    assert "V >= 2.6 m/s: WS (0.90, seeds 0.88-0.93), then NL (0.80), apart from the seeds' spread." in text
