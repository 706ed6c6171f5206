"""reports/index.html from the Jinja2 template (invland_lib.analysis.report)."""

from __future__ import annotations

import pandas as pd
import pytest

from invland_lib.analysis.claims import claims
from invland_lib.analysis.report import render_index, write_index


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
    assert '<span class="verdict v-not-tested">not tested</span> 12' in page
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
