"""reports/<profile>/index.html from the Jinja2 template (invland_lib.report.index)."""

from __future__ import annotations

import pandas as pd
import pytest

from invland_lib.report.claims import claims
from invland_lib.report.index import render_index, write_index


@pytest.fixture
def figures(tmp_path):
    figs = tmp_path / "figures"
    figs.mkdir()
    for name in ("fig3_quick.png", "fig3_quick.pdf", "fig4_quick.png", "landing.gif", "notes.csv"):
        (figs / name).write_bytes(b"x")
    return [figs / "fig3_quick.png", figs / "fig4_quick.png", figs / "landing.gif", figs / "notes.csv"]


def test_index_shows_notebooks_claims_figures_and_provenance(tmp_path, figures):
    table = claims({"rate_mean": 0.6, "fast_mean": 0.1, "weakest_phi": 45.0, "phi30_weakest_share": 0.5})
    prov = {
        "git_commit": "abc123",
        "git_dirty": True,
        "date_utc": "2026-01-01T00:00:00Z",
        "seeds": [0, 1],
        "config": {"profile": "quick"},
        "host": {"cpus": 2},
        "versions": {"numpy": "2.4.6"},
    }
    path = write_index(tmp_path / "reports", [("Fig. 3", "01.html", "reward")], table, prov, figures)
    page = path.read_text()
    assert path.name == "index.html" and page.startswith("<!DOCTYPE html>")
    assert '<li><a href="01.html">Fig. 3</a> — reward</li>' in page
    # one count per verdict, in VERDICTS order
    assert '<span class="verdict v-holds">holds</span> 1,' in page
    assert '<span class="verdict v-partly">partly</span> 1,' in page
    assert '<span class="verdict v-does-not-hold">does not hold</span> 1,' in page
    assert '<span class="verdict v-not-tested">not tested</span> 13' in page
    assert page.count("<tr><td>") == len(table)
    # figures relative to the page; a PDF link only where the PDF exists; the clip as an image
    assert '<img src="../figures/fig3_quick.png"' in page and 'href="../figures/fig3_quick.pdf">PDF' in page
    assert '<img src="../figures/fig4_quick.png"' in page and "fig4_quick.pdf" not in page
    assert '<img src="../figures/landing.gif"' in page
    assert '<a href="../figures/notes.csv">notes.csv</a>' in page and '<img src="../figures/notes.csv"' not in page
    assert "<code>abc123 (uncommitted changes)</code>" in page and "<code>quick</code>" in page
    assert "<code>[0, 1]</code>" in page and "<code>cpus 2</code>" in page and "numpy <code>2.4.6</code>" in page


def test_values_are_escaped(tmp_path):
    table = pd.DataFrame(
        [{"claim": "<script>alert(1)</script>", "paper": "a & b", "measured": "x", "verdict": "holds", "rule": ""}]
    )
    page = render_index(tmp_path, [("<b>nb</b>", "a.html", "d")], table, {"git_commit": "<i>"}, title="T <x>")
    assert "<script>" not in page and "&lt;script&gt;alert(1)&lt;/script&gt;" in page
    assert "a &amp; b" in page and "&lt;b&gt;nb&lt;/b&gt;" in page and "<title>T &lt;x&gt;</title>" in page
    assert "<code>&lt;i&gt;</code>" in page


def test_no_claims_and_no_figures(tmp_path):
    page = render_index(tmp_path, [], None, None)
    assert "No claims table." in page and "<h2>Figures</h2>" not in page
    assert render_index(tmp_path, [], pd.DataFrame(columns=["claim", "verdict"]), {}).count("No claims table.") == 1
    with pytest.raises(ValueError, match=r"claims_df lacks column\(s\) \['measured', 'paper'\]"):
        render_index(tmp_path, [], pd.DataFrame([{"claim": "c", "verdict": "holds"}]), {})


def _fidelity(**measured) -> pd.DataFrame:
    from invland_lib.report.fidelity import fidelity_table

    summary = {
        "mean_four_leg_rate": 0.75,
        "median_four_leg_rate": 0.9,
        "slow_steep_mean": 0.2,
        "all_or_nothing_share": 0.4,
        "n_cells": 357,
        "trials_per_cell": 30,
        **measured,
    }
    effects = pd.DataFrame(
        [("<b>mass</b>", "mean_four_leg_rate", -0.2, 0.01)],
        columns=["factor", "trend", "left_out_delta", "left_out_se"],
    )
    return fidelity_table(summary, effects.assign(policy="authors-trained"))


def test_index_shows_the_approach_beside_the_authors_data(tmp_path):
    import pandas as pd

    from invland_lib.report.fidelity import approach_values

    approach = pd.DataFrame(
        {"phi_deg": [30.0, 30.0, 60.0, 90.0], "vz_offset_mps": [-0.21, -0.19, -0.2, -0.19], "vx_offset_mps": 0.0}
    )
    page = render_index(tmp_path, [], None, None, fidelity_df=_fidelity(), approach_df=approach)
    assert page.count('<tr class="approach-row">') == 3  # one per phi
    assert '<tr class="approach-row"><td>30</td><td>-0.20</td><td>-0.24</td><td>+0.00</td><td>+0.06</td></tr>' in page
    assert '<tr class="approach-row"><td>60</td><td>-0.20</td><td></td><td>+0.00</td><td></td></tr>' in page
    values = approach_values(approach)
    assert values["vz_mean"] == pytest.approx(-0.1975) and values["reproduced"] is False  # sag growth 0.01 vs 0.10
    assert "vz at the flip is -0.20 m/s off V sin(phi) on average (authors&#39; data -0.16)" in page
    assert "approach-row" not in render_index(tmp_path, [], None, None, fidelity_df=_fidelity())


def test_index_shows_the_fidelity_table(tmp_path):
    table = _fidelity()
    page = render_index(tmp_path, [], None, None, fidelity_df=table)
    assert "<h2>Fidelity: the authors' simulator</h2>" in page
    assert page.count('<tr class="fidelity-row">') == len(table) == 4
    assert "1 of the 4 target trends of the paper's landing map hold under\n<code>authors_gazebo</code>" in page
    assert (
        "(357 cells, 30 trials per cell); not holding: grid mean; grid median; share of cells at exactly 0 or 1."
        in page
    )
    assert "The preset holds only the settings read from the authors' simulator" in page
    assert "approach pitch, which this bundle inferred from their data (§10.4), is in no preset" in page
    assert "No parameter was tuned" not in page
    assert "(authors-trained policy)" in page and "indicative only" not in page
    assert '<tr class="fidelity-row"><td>slow and steep (V &lt;= 2.0 m/s, phi &gt;= 60 deg)</td>' in page
    assert '<td>0.75</td>\n<td><span class="verdict v-does-not-hold">no</span></td>' in page
    assert '<span class="verdict v-holds">yes</span>' in page
    # The why column is escaped like every other value.
    assert "“&lt;b&gt;mass&lt;/b&gt;” lowers it by 0.20 ± 0.01" in page and "<b>mass" not in page
    # The section sits between the claims and the provenance; without a table it is left out.
    assert page.index("<h2>Claims</h2>") < page.index("<h2>Fidelity") < page.index("<h2>Provenance</h2>")
    assert "Fidelity" not in render_index(tmp_path, [], None, None)
    assert "Fidelity" not in render_index(tmp_path, [], None, None, fidelity_df=table.iloc[:0])
    short = render_index(tmp_path, [], None, None, fidelity_df=_fidelity(n_cells=35, trials_per_cell=10))
    assert "at least 20 trials per cell, so this run is indicative only" in short
    # Enough trials, but not the paper profile's training: indicative too, and says why.
    quick = " ".join(render_index(tmp_path, [], None, {"profile": "quick"}, fidelity_df=table).split())
    assert "this is the <code>quick</code> profile's, so this run is indicative only" in quick
    assert "indicative only" not in render_index(tmp_path, [], None, {"profile": "paper"}, fidelity_df=table)
    with pytest.raises(ValueError, match=r"fidelity_df lacks column\(s\) \['why'\]"):
        render_index(tmp_path, [], None, None, fidelity_df=table.drop(columns="why"))
    path = write_index(tmp_path / "reports", [], None, None, fidelity_df=table)
    assert path.read_text().count('<tr class="fidelity-row">') == 4


def test_index_shows_the_landing_classes_and_no_recount(tmp_path):
    from invland_lib.report.fidelity import landing_class_trends

    n = 20
    trials = pd.DataFrame(
        {
            "v_mps": [1.5] * n + [3.0] * n,
            "phi_deg": 60.0,
            "four_leg_paper": [False] * n + [True] * n,
            "two_leg_paper": [True] * n + [False] * n,
            "four_leg_authors": True,
            "two_leg_authors": False,
            "prop_contact": [True] * 10 + [False] * 30,  # 10 of the slow cell's 20 landings struck a prop
        }
    )
    classes = landing_class_trends(trials)
    page = render_index(tmp_path, [], None, None, fidelity_df=_fidelity(), classes_df=classes)
    assert "<h3>The landing classes</h3>" in page and page.count('<tr class="class-row">') == 3
    # authors' class: every trial four-leg (mean 1.00); 10 of its 40 landings struck a prop (25%)
    assert "<td>1.00</td>" in page and "<td>25%</td>" in page
    assert "What the factors leave" not in page and "lost at random" not in page
    assert "landing classes" not in render_index(tmp_path, [], None, None, fidelity_df=_fidelity())


def test_index_shows_the_trends_over_training_seeds(tmp_path):
    from markupsafe import escape

    from invland_lib.report.fidelity import fidelity_table, seed_trends, seeds_values
    from invland_lib.report.sentences import sentence

    def rates(r):
        cells = [(1.5, 30.0), (1.5, 60.0), (3.0, 30.0), (3.0, 60.0)]
        return pd.DataFrame(
            {"v_mps": [c[0] for c in cells], "phi_deg": [c[1] for c in cells], "n": 20, "four_leg_rate": r}
        ).assign(two_leg_rate=0.0, mean_tau_trg_s=0.23, std_tau_trg_landed_s=0.003)

    seeds = seed_trends(
        [("authors_gazebo", 0, True, rates([0.6, 0.3, 0.8, 0.9])), ("authors_gazebo", 1, False, rates([1.0] * 4))]
    )
    effects = pd.DataFrame(columns=["factor", "trend", "left_out_delta", "left_out_se"])
    table = fidelity_table(seeds.iloc[0].to_dict(), effects, seeds)
    page = render_index(tmp_path, [], None, None, fidelity_df=table, seeds_df=seeds)
    assert "<th>over training seeds</th>" in page
    assert '<td class="seeds-cell">0.65-1.00 (1 of 2 met)</td>' in page  # grid mean
    # all or nothing: 0 and 1, both outside the two-sided band around the authors' 0.13
    assert '<td class="seeds-cell">0.00-1.00 (0 of 2 met)</td>' in page
    assert "<h3>The trends over training seeds</h3>" in page
    assert str(escape(sentence("seeds", **seeds_values(seeds)))) in page
    plain = render_index(tmp_path, [], None, None, fidelity_df=_fidelity())
    assert "over training seeds" not in plain and "seeds-cell" not in plain


def test_index_shows_the_claims_over_training_seeds(tmp_path):
    table = claims({"rate_mean": 0.65, "rate_median": 0.9}).assign(over_seeds="", seeds_n=0, seeds_holds=0)
    at = table["id"] == "rate_mean"
    table.loc[at, ["over_seeds", "seeds_n", "seeds_holds"]] = ["0.6 to 0.7 over 5 seeds: holds 1, partly 4", 5, 1]
    page = render_index(tmp_path, [], table, {})
    assert "<th>over training seeds</th>" in page
    assert '<td class="claim-seeds">0.6 to 0.7 over 5 seeds: holds 1, partly 4</td>' in page
    assert page.count('<td class="claim-seeds"></td>') == len(table) - 1
    # the spread over seeds leads, before the chosen seed's counts
    assert page.index('class="seed-headline"') < page.index("The policy the table judges")
    assert "1 claims judged for every seed, 0 hold for every seed,\n1 for some and 0 for none" in page
    assert "the seed with the highest final training reward" in page
    assert '<td class="claim-source">paper text, Sec. IV (docs/reference.md §8.3)</td>' in page
    # phi30 and slow_shallow (authors' data) pull against low_angles_robust (paper text)
    assert page.count("pulls against `low_angles_robust`") == 2
    assert "judges the claims a landing sweep decides for every seed" in page
    plain = render_index(tmp_path, [], claims({"rate_mean": 0.65}), {})
    assert "over training seeds" not in plain and "claim-seeds" not in plain


def _twin_table() -> pd.DataFrame:
    """A twin latency table (invland_lib.experiments.twin.latency_table's columns): 0, 10 (default), 20 ms."""
    return pd.DataFrame(
        {
            "latency_ms": [0.0, 10.0, 20.0],
            "default": [False, True, False],
            "n_trials": 114,
            "n_conditions": 38,
            "four_leg_rate": [0.58, 0.32, 0.11],
            "sim_four_leg_rate": 0.64,
            "correlation": [0.31, 0.15, -0.05],
            "n_failures": [48, 78, 102],
            "two_leg_share_of_failures": [0.46, 0.13, 0.0],
            "body_contact_share_of_failures": [0.54, 0.87, 1.0],
            "low_phi_four_leg_rate": [0.89, 0.54, 0.19],
            "steep_phi_four_leg_rate": [0.22, 0.03, 0.0],
        }
    )


def test_index_shows_the_simulated_twin_and_where_it_contradicts_the_paper(tmp_path):
    from invland_lib.report.index import twin_reading

    page = render_index(tmp_path, [], None, None, twin_df=_twin_table())
    assert "<h2>Hardware twin (simulated; no real flights)</h2>" in page
    assert page.count('<tr class="twin-row">') == 3
    assert "<td>10 (default)</td><td>114</td><td>0.32</td><td>0.64</td><td>13%</td><td>87%</td>" in page
    reading = twin_reading(_twin_table())
    assert [s["where"] for s in reading["statements"]] == ["every", "none", "some"]
    assert reading["statements"][2]["contradicted_ms"] == [20.0]  # the correlation
    assert reading["default"]["latency_ms"] == 10.0 and reading["default"]["four_leg_rate"] == 0.32
    assert "At the default 10 ms: four-leg rate 0.32, 87% of the failures with body contact." in page
    assert "Hardware twin" not in render_index(tmp_path, [], None, None)
    path = write_index(tmp_path, [], None, None, twin_df=_twin_table())
    assert "twin-row" in path.read_text()


def _saved_figure_keys() -> set[str]:
    """The figure stems the notebooks save (``save_figure(fig, f"<stem>_{...}", ...)``), without the suffix."""
    import json
    import re
    from pathlib import Path

    keys = set()
    for nb in sorted(Path(__file__).resolve().parents[2].joinpath("notebooks").glob("*.ipynb")):
        source = "".join("".join(c["source"]) for c in json.loads(nb.read_text())["cells"])
        keys |= set(re.findall(r'f"(fig[\w]*?)_\{', source))
    return keys


def test_every_figure_of_the_notebooks_has_a_caption_naming_real_claims():
    from invland_lib.report.claims import CLAIM_IDS
    from invland_lib.report.index import FIGURES

    saved = _saved_figure_keys()
    assert len(saved) >= 20  # the parse found the notebooks' figures
    assert saved <= set(FIGURES), sorted(saved - set(FIGURES))
    for what, ids in FIGURES.values():
        assert set(ids) <= set(CLAIM_IDS) and what[0].isupper() and not what.endswith(".")


def test_a_figure_caption_is_one_sentence_naming_its_claims():
    from invland_lib.report.index import figure_caption

    cap = figure_caption("fig4b_experiment_comparison_quick")
    assert cap == (
        "The paper's real-flight trials on the simulated map (Fig. 4b), for the claim “The three real trials named "
        "in Fig. 6 land as the simulated map at their cells predicts” (fig6_trials)."
    )
    # the longest matching stem wins; the preset is named; a study beyond the claims says so
    assert figure_caption("fig_ablation_maps_trained_paper").startswith("The fidelity ablation's maps, each preset")
    preset = figure_caption("fig4a_landing_rates_authors_gazebo_quick")
    assert "under the authors_gazebo preset, for the claims" in preset
    assert figure_caption("fig_robustness_quick").endswith("; a study beyond the paper's claims.")
    three = figure_caption("fig3_reward_convergence_paper")
    assert three.count("(reward_3000)") == 1 and " and “Final per-run mean reward" in three
    assert three.endswith(").") and ". " not in three.replace("Fig. ", "Fig ")  # one sentence
    assert "no caption yet" in figure_caption("fig_unknown_quick")


def test_the_index_shows_each_figure_caption_and_its_png_alt_text(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from invland_lib.report.figures import save_figure

    fig, ax = plt.subplots()
    ax.set(title="Four-leg rate", xlabel="V (m/s)")
    png, _ = save_figure(fig, "fig_efficiency_quick", tmp_path / "figures")
    plt.close(fig)
    page = render_index(tmp_path / "reports" / "quick", [], None, None, [png])
    assert 'alt="Figure fig_efficiency_quick: Four-leg rate (V (m/s))."' in page
    assert "<figcaption>Total rollouts of the per-condition methods against SAC&#39;s, for the claim “Deep RL" in page
    assert '<img src="../../figures/fig_efficiency_quick.png"' in page
