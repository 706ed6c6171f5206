"""``reports/<profile>/index.html``, the landing page of a reproduction, rendered from a Jinja2 template.

:func:`write_index` gathers what the page shows (links to the rendered notebooks, the claims
table, led by its spread over training seeds and then the chosen seed's verdicts, with each
claim's source and where a reading of the authors' data pulls against the paper's text; the
fidelity table of the authors' simulator with the trends' spread over training seeds, its trends
under each landing class and its approach against their data; the simulated hardware twin's
latency sweep and where it contradicts the paper's flights; the figures and the landing clip as
thumbnails, the provenance record) and renders ``templates/index.html.j2`` with
autoescaping on, so no value can inject markup. The page is self-contained: plain HTML with inline CSS, no network.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import jinja2
import pandas as pd

from invland_lib.experiments.approach import approach_by_phi
from invland_lib.experiments.engines import engines_values
from invland_lib.provenance import write_text_atomic
from invland_lib.report.claims import (
    CHOSEN_SEED_RULE,
    CLAIMS,
    TWO_LEG_SHARE_HOLDS,
    VERDICTS,
    seed_headline,
    tensions,
)
from invland_lib.report.fidelity import (
    MIN_TRIALS_PER_CELL,
    PRESET,
    TARGET_PROFILE,
    TARGETS,
    approach_values,
    seeds_values,
)
from invland_lib.report.sentences import sentence

TEMPLATE = "index.html.j2"
#: The columns of a fidelity table (invland_lib.report.fidelity.fidelity_table) the page shows.
FIDELITY_COLUMNS = ("trend", "target", "measured", "met", "why")
#: Shown inline as thumbnails; any other file is listed as a link.
IMAGE_SUFFIXES = (".png", ".svg", ".jpg", ".jpeg", ".gif")

#: Each figure of the report, by its file stem without the profile (and preset) suffix: what it
#: shows and the ids of the claims (:data:`invland_lib.report.claims.CLAIMS`) it supports, from
#: which :func:`figure_caption` writes its caption. () marks a study beyond the paper's claims.
FIGURES: dict[str, tuple[str, tuple[str, ...]]] = {
    "fig3_reward_convergence": (
        "Training reward per seed against the paper's mean curve (Fig. 3)",
        ("reward_3000", "convergence", "final_reward"),
    ),
    "fig4a_landing_rates": (
        "The four-leg landing-rate map over (V, phi) (Fig. 4a)",
        ("rate_mean", "rate_median", "velocity_dominant", "low_angles_robust", "slow_steep", "fast", "phi30"),
    ),
    "fig4a_panels": (
        "The map's two-leg rate, trigger tau and My per cell",
        ("tau_trg", "my", "two_leg_failures"),
    ),
    "fig4a_presets": (
        "The paper and authors_gazebo presets' maps and their difference",
        ("velocity_dominant", "low_angles_robust", "slow_shallow"),
    ),
    "fig4b_experiment_comparison": (
        "The paper's real-flight trials on the simulated map (Fig. 4b)",
        ("fig6_trials",),
    ),
    "fig4b_twin": ("The simulated hardware twin's trials on the simulated map", ()),
    "fig6_policy_region": (
        "The trigger head over (theta_x, tau) with the paper's three trajectories (Fig. 6)",
        ("tau_trg", "fig6_trials"),
    ),
    "fig_robustness": (
        "Landing rate under observation noise and mass/inertia mismatch, with and without domain randomization",
        (),
    ),
    "fig_ablation_maps_trained": ("The fidelity ablation's maps, each preset flying its own policy", ()),
    "fig_ablation_maps": ("The fidelity ablation's maps, one policy under each simulator difference", ()),
    "fig_reach_limit": ("The reach window of the flip against where the policies trigger", ("phi30",)),
    "fig_approach_offsets": ("The authors_gazebo approach's velocity at the flip against the authors' data", ()),
    "fig_seed_trends": ("The landing-map trends of every trained seed", ("rate_mean", "rate_median", "slow_steep")),
    "fig_per_condition_rollouts": ("Rollouts per cell of EPHE and PGPE tuned per condition", ("pgpe_rollouts",)),
    "fig_efficiency": ("Total rollouts of the per-condition methods against SAC's", ("pgpe_rollouts",)),
    "fig_per_condition_four_leg": ("The per-condition methods' four-leg maps", ("pgpe_rollouts",)),
    "fig_leg_designs_maps": ("Four-leg maps of the six landing gears", ()),
    "fig_leg_designs_means": ("Grid means over seeds of the six landing gears", ()),
    "fig_engines_scripted_maps": ("Scripted flips' maps in MuJoCo, ODE and MuJoCo calibrated to ODE", ()),
    "fig_engines_scripted_difference": ("Where the engines' scripted maps differ", ()),
    "fig_engines_traces": ("Traces of one flip in each engine", ()),
    "fig_engines_third_pad": ("When the third pad touches in each engine", ()),
    "fig_engines_policy_maps": ("The authors_gazebo policy's maps in each engine", ()),
    "fig_surfaces_maps": ("Four-leg maps on inclined surfaces of the surfaces policy and the ceiling-only one", ()),
    "fig_surfaces_trigger": ("The learned trigger and four-leg rate against the surface angle", ()),
    "fig_leg_search": ("The searched leg designs against the six gear presets, per surface angle", ()),
    "landing": ("A slow-motion clip of one scripted landing", ()),
}
_CLAIM_TITLES = {c.id: c.claim for c in CLAIMS}


def _figure_key(stem: str) -> str | None:
    """The :data:`FIGURES` key of a figure file stem (the longest key it starts with), or None."""
    keys = [k for k in FIGURES if stem == k or stem.startswith(k + "_")]
    return max(keys, key=len) if keys else None


def figure_caption(stem: str) -> str:
    """One sentence for the figure ``stem``: what it shows and the claims it supports, by title and id
    (:data:`FIGURES`); a figure missing from :data:`FIGURES` says so."""
    key = _figure_key(stem)
    if key is None:
        return f"{stem}: no caption yet (add it to invland_lib.report.index.FIGURES)."
    what, ids = FIGURES[key]
    if stem.startswith(f"{key}_authors_gazebo_"):
        what += ", under the authors_gazebo preset"
    if not ids:
        return f"{what}; a study beyond the paper's claims."
    named = [f"“{_CLAIM_TITLES[i]}” ({i})" for i in ids]
    said = named[0] if len(named) == 1 else ", ".join(named[:-1]) + " and " + named[-1]
    return f"{what}, for the claim{'s' if len(ids) > 1 else ''} {said}."


def figure_alt(path: str | os.PathLike[str]) -> str | None:
    """The alt text a PNG carries (written by :func:`invland_lib.report.figures.save_figure`), or None."""
    path = Path(path)
    if path.suffix.lower() != ".png" or not path.is_file():
        return None
    from PIL import Image, UnidentifiedImageError

    from invland_lib.report.figures import PNG_ALT_KEY

    try:
        with Image.open(path) as im:
            return im.text.get(PNG_ALT_KEY) if hasattr(im, "text") else None
    except (UnidentifiedImageError, OSError):
        return None


def _environment() -> jinja2.Environment:
    env = jinja2.Environment(
        loader=jinja2.PackageLoader("invland_lib.report", "templates"),
        autoescape=True,
        undefined=jinja2.StrictUndefined,
        keep_trailing_newline=True,
    )
    env.filters["css_class"] = lambda verdict: str(verdict).replace(" ", "-")
    return env


def _rel(target: Path, base: Path) -> str:
    return Path(os.path.relpath(Path(target).resolve(), Path(base).resolve())).as_posix()


def _figure_entries(figures: Iterable[str | os.PathLike[str]], out: Path) -> list[dict[str, Any]]:
    entries = []
    for f in (Path(x) for x in figures):
        pdf = f.with_suffix(".pdf")
        caption = figure_caption(f.stem)
        entries.append(
            {
                "href": _rel(f, out),
                "stem": f.stem,
                "caption": caption,
                "alt": figure_alt(f) or caption,
                "name": f.name,
                "is_image": f.suffix.lower() in IMAGE_SUFFIXES,
                "pdf_href": _rel(pdf, out) if f.suffix.lower() != ".pdf" and pdf.exists() else None,
            }
        )
    return entries


def _provenance_profile(prov: Mapping[str, Any]) -> str:
    config = prov.get("config")
    return str(prov.get("profile", config.get("profile", "") if isinstance(config, dict) else ""))


def _provenance_rows(prov: Mapping[str, Any]) -> list[tuple[str, Any]]:
    profile = _provenance_profile(prov)
    commit = prov.get("git_commit", "unknown")
    rows: list[tuple[str, Any]] = [
        ("date (UTC)", prov.get("date_utc", "")),
        ("git commit", f"{commit}{' (uncommitted changes)' if prov.get('git_dirty') else ''}"),
        ("profile", profile),
        ("seeds", prov.get("seeds", "")),
    ]
    host = prov.get("host")
    if isinstance(host, dict):
        rows.append(("host", ", ".join(f"{k} {v}" for k, v in host.items())))
    return rows


def _fidelity_context(fidelity_df: pd.DataFrame | None, profile: str = "") -> dict[str, Any] | None:
    """What the fidelity section shows, or None without a table (the section is left out).

    ``profile`` is the run's pipeline profile: the targets ask for :data:`TARGET_PROFILE`'s
    training, so another profile's section says it is indicative only.
    """
    if fidelity_df is None or fidelity_df.empty:
        return None
    missing = [c for c in FIDELITY_COLUMNS if c not in fidelity_df.columns]
    if missing:
        raise ValueError(f"fidelity_df lacks column(s) {missing}")
    records = fidelity_df.to_dict("records")
    first = records[0]

    def over_seeds(r: Mapping[str, Any]) -> str:
        n = int(r.get("n_seeds") or 0)
        if n == 0:
            return ""
        return f"{float(r['seeds_min']):.2f}-{float(r['seeds_max']):.2f} ({int(r['seeds_met'])} of {n} met)"

    return {
        "rows": [
            {
                "trend": r.get("label") or r["trend"],
                "target": r["target"],
                "measured": f"{float(r['measured']):.2f}",
                "met": bool(r["met"]),
                "why": r["why"],
                "over_seeds": over_seeds(r),
            }
            for r in records
        ],
        "has_seeds": any(int(r.get("n_seeds") or 0) > 0 for r in records),
        "n_met": int(fidelity_df["met"].astype(bool).sum()),
        "missed": [r.get("label") or r["trend"] for r in records if not bool(r["met"])],
        "n": len(records),
        "n_cells": first.get("n_cells"),
        "trials_per_cell": first.get("trials_per_cell"),
        "ablation_policy": first.get("ablation_policy") or "",
        "preset": PRESET,
        "min_trials_per_cell": MIN_TRIALS_PER_CELL,
        "profile": profile,
        "target_profile": TARGET_PROFILE,
    }


def _tensions_text(claims_df: pd.DataFrame) -> str:
    """The claims table's :func:`~invland_lib.report.claims.tensions` as the ``tensions`` sentence
    ("" when there are none)."""
    items = tensions(claims_df)
    return sentence("tensions", tensions=items) if items else ""


def _classes_context(classes_df: pd.DataFrame | None) -> dict[str, Any] | None:
    """The trends under each landing class (:func:`~invland_lib.report.fidelity.landing_class_trends`),
    or None without a table."""
    if classes_df is None or classes_df.empty:
        return None
    return {
        "trends": [t.label for t in TARGETS],
        "n_targets": len(TARGETS),
        "rows": [
            {
                "label": r["label"],
                "cells": [f"{float(r[t.trend]):.2f}" for t in TARGETS],
                "met": int(r["targets_met"]),
                "strike": "" if pd.isna(r["prop_strike_share"]) else f"{100 * float(r['prop_strike_share']):.0f}%",
            }
            for r in classes_df.to_dict("records")
        ],
    }


#: The columns of a twin latency table (invland_lib.experiments.twin.latency_table) the page reads.
TWIN_COLUMNS = (
    "latency_ms",
    "default",
    "n_trials",
    "four_leg_rate",
    "sim_four_leg_rate",
    "correlation",
    "two_leg_share_of_failures",
    "body_contact_share_of_failures",
    "low_phi_four_leg_rate",
    "steep_phi_four_leg_rate",
)


def twin_reading(twin_df: pd.DataFrame) -> dict[str, Any]:
    """What the ``twin`` sentence says: where the simulated hardware twin agrees with the paper's real
    flights (paper Sec. III-B) and where it contradicts them, over its latency sweep, from ``twin_df``.

    The three statements of Sec. III-B it is read against: failures were two-leg contacts "without
    body or propeller collisions" (contradicted at a latency where two-leg landings are not more
    than ``TWO_LEG_SHARE_HOLDS`` of the failures, the claims' "mostly two-leg" rule); "low flight
    angles result in reliable four-leg landings" (contradicted where the low angles' four-leg rate
    is not above the steep ones'); high simulated rates go with four-leg landings (contradicted
    where the per-condition correlation with the simulated map is not positive; left out when the
    table has no correlation). Per statement: the latencies it is ``judged_ms`` at (a latency without
    failures says nothing about them), those it is ``contradicted_ms`` at, and ``where`` ("every",
    "some" or "none" of the judged ones).
    """
    missing = [c for c in TWIN_COLUMNS if c not in twin_df.columns]
    if missing:
        raise ValueError(f"twin table lacks column(s) {missing}; pass invland_lib.experiments.twin.latency_table()")
    if twin_df.empty:
        raise ValueError("twin table is empty")
    t = twin_df.sort_values("latency_ms")
    lat = t["latency_ms"].to_numpy(float)

    def statement(paper: str, bad: pd.Series, judged: pd.Series) -> dict[str, Any]:
        ok = judged.to_numpy(bool)
        at = lat[bad.to_numpy(bool) & ok]
        where = "none" if not len(at) else ("every" if len(at) == ok.sum() else "some")
        return {
            "paper": paper,
            "judged_ms": lat[ok].tolist(),
            "unjudged_ms": lat[~ok].tolist(),
            "contradicted_ms": at.tolist(),
            "where": where,
        }

    two = t["two_leg_share_of_failures"].astype(float)
    low, steep = t["low_phi_four_leg_rate"].astype(float), t["steep_phi_four_leg_rate"].astype(float)
    corr = t["correlation"].astype(float)
    statements = [
        statement("failures were two-leg contacts without body or propeller collisions", ~(two > TWO_LEG_SHARE_HOLDS),
                  two.notna()),
        statement("low flight angles gave reliable four-leg landings", ~(low > steep), low.notna() & steep.notna()),
    ]  # fmt: skip
    if corr.notna().any():
        statements.append(statement("high simulated rates went with four-leg landings", ~(corr > 0), corr.notna()))
    default = t[t["default"].astype(bool)]
    return {
        "n_trials": int(t["n_trials"].iloc[0]),
        "rates": t[["latency_ms", "four_leg_rate"]].to_dict("records"),
        "latencies_ms": lat.tolist(),
        "sim_four_leg_rate": float(t["sim_four_leg_rate"].iloc[0]),
        "statements": statements,
        "default": default.iloc[0][["latency_ms", "four_leg_rate", "body_contact_share_of_failures"]].to_dict()
        if len(default)
        else None,
    }


def _twin_context(twin_df: pd.DataFrame | None) -> dict[str, Any] | None:
    """The twin's latency table and its reading (:func:`twin_reading`), or None without a table."""
    if twin_df is None or twin_df.empty:
        return None

    def cell(x: Any, pct: bool = False) -> str:
        if x is None or pd.isna(x):
            return ""
        return f"{100 * float(x):.0f}%" if pct else f"{float(x):.2f}"

    return {
        "text": sentence("twin", **twin_reading(twin_df)),
        "rows": [
            {
                "latency": f"{float(r['latency_ms']):g}" + (" (default)" if bool(r["default"]) else ""),
                "n": int(r["n_trials"]),
                "four_leg": cell(r["four_leg_rate"]),
                "sim": cell(r["sim_four_leg_rate"]),
                "two_leg": cell(r["two_leg_share_of_failures"], True),
                "body": cell(r["body_contact_share_of_failures"], True),
                "low": cell(r["low_phi_four_leg_rate"]),
                "steep": cell(r["steep_phi_four_leg_rate"]),
            }
            for r in twin_df.sort_values("latency_ms").to_dict("records")
        ],
    }


def _approach_context(approach_df: pd.DataFrame | None) -> dict[str, Any] | None:
    """The approach paragraph and its per-phi table, or None without an approach table."""
    if approach_df is None or approach_df.empty:
        return None

    def cell(x: float) -> str:
        return "" if pd.isna(x) else f"{float(x):+.2f}"

    return {
        "text": sentence("approach", **approach_values(approach_df)),
        "rows": [
            {
                "phi": f"{float(r['phi_deg']):g}",
                "vz": cell(r["vz_offset_mps"]),
                "authors_vz": cell(r["authors_vz_offset_mps"]),
                "vx": cell(r["vx_offset_mps"]),
                "authors_vx": cell(r["authors_vx_offset_mps"]),
            }
            for r in approach_by_phi(approach_df).to_dict("records")
        ],
    }


def _engines_context(engines_df: pd.DataFrame | None) -> dict[str, Any] | None:
    """Notebook 12's summary (engines_summary_<profile>): its sentences and per-run rows, or None."""
    if engines_df is None or engines_df.empty:
        return None

    def cell(x: Any, fmt: str) -> str:
        return "" if pd.isna(x) else format(float(x), fmt)

    maps = engines_df[engines_df["mean"].notna()]
    return {
        "text": sentence("engines", **engines_values(engines_df)),
        "rows": [
            {
                "flights": r["flights"],
                "run": r["run"],
                "mean": cell(r["mean"], ".2f"),
                "slow_steep": cell(r["slow_steep_mean"], ".2f"),
                "spearman_v": cell(r["spearman_v"], "+.2f"),
                "spearman_phi": cell(r["spearman_phi"], "+.2f"),
                "diverged": cell(r.get("n_diverged"), ".0f"),
            }
            for r in maps.to_dict("records")
        ],
    }


def render_index(
    reports_dir: str | os.PathLike[str],
    notebooks: Iterable[tuple[str, str, str]],
    claims_df: pd.DataFrame | None,
    provenance: Mapping[str, Any] | None,
    figures: Iterable[str | os.PathLike[str]] | None = None,
    title: str = "invland: inverted landing by deep RL, reproduced",
    fidelity_df: pd.DataFrame | None = None,
    approach_df: pd.DataFrame | None = None,
    seeds_df: pd.DataFrame | None = None,
    classes_df: pd.DataFrame | None = None,
    twin_df: pd.DataFrame | None = None,
    engines_df: pd.DataFrame | None = None,
) -> str:
    """The HTML of ``index.html`` (see :func:`write_index` for the arguments), without writing it."""
    out = Path(reports_dir)
    prov = dict(provenance or {})
    has_claims = claims_df is not None and not claims_df.empty
    if has_claims:
        missing = {"claim", "paper", "measured", "verdict"} - set(claims_df.columns)
        if missing:
            raise ValueError(f"claims_df lacks column(s) {sorted(missing)}")
    claim_rows = (
        [
            {
                "claim": r["claim"],
                "paper": r["paper"],
                "source": r.get("source", ""),
                "measured": r["measured"],
                "verdict": str(r["verdict"]),
                "rule": r.get("rule", ""),
                "over_seeds": r["over_seeds"] if isinstance(r.get("over_seeds"), str) else "",
            }
            for r in claims_df.to_dict("records")
        ]
        if has_claims
        else []
    )
    counts = claims_df["verdict"].value_counts() if has_claims else pd.Series(dtype=int)
    context = {
        "title": title,
        "notebooks": [{"title": t, "href": f, "description": d} for t, f, d in notebooks],
        "claims": claim_rows,
        "claims_over_seeds": any(r["over_seeds"] for r in claim_rows),
        "seed_headline": seed_headline(claims_df) if has_claims else seed_headline(pd.DataFrame()),
        "chosen_rule": CHOSEN_SEED_RULE,
        "tensions_text": _tensions_text(claims_df) if has_claims and "source" in claims_df.columns else "",
        "verdict_counts": [(v, int(counts.get(v, 0))) for v in VERDICTS],
        "fidelity": _fidelity_context(fidelity_df, _provenance_profile(prov)),
        "approach": _approach_context(approach_df),
        "seeds_text": "" if seeds_df is None or seeds_df.empty else sentence("seeds", **seeds_values(seeds_df)),
        "classes": _classes_context(classes_df),
        "twin": _twin_context(twin_df),
        "engines": _engines_context(engines_df),
        "figures": _figure_entries(figures or [], out),
        "provenance_rows": _provenance_rows(prov),
        "versions": list((prov.get("versions") or {}).items()),
    }
    return _environment().get_template(TEMPLATE).render(**context)


def write_index(
    reports_dir: str | os.PathLike[str],
    notebooks: Iterable[tuple[str, str, str]],
    claims_df: pd.DataFrame | None,
    provenance: Mapping[str, Any] | None,
    figures: Iterable[str | os.PathLike[str]] | None = None,
    title: str = "invland: inverted landing by deep RL, reproduced",
    fidelity_df: pd.DataFrame | None = None,
    approach_df: pd.DataFrame | None = None,
    seeds_df: pd.DataFrame | None = None,
    whatif_df: pd.DataFrame | None = None,
    classes_df: pd.DataFrame | None = None,
    twin_df: pd.DataFrame | None = None,
    engines_df: pd.DataFrame | None = None,
) -> Path:
    """Write ``reports_dir/index.html`` atomically: notebooks, claims, fidelity, figures, provenance.

    ``notebooks`` holds ``(title, html_filename, description)`` with file names relative to
    ``reports_dir``, linked whether or not they exist yet (the page is often written before the
    last notebook is rendered). ``claims_df`` is the table of
    :func:`invland_lib.report.claims.claims` (None or empty: "No claims table."). ``figures``
    are file paths, linked relative to ``reports_dir``: images (PNG, SVG, JPG, GIF, such as the
    landing clip) as thumbnails with a link to a PDF of the same stem when one exists, anything
    else as a plain link. ``provenance`` is a :func:`invland_lib.provenance.provenance` record.
    ``fidelity_df`` is the table of :func:`invland_lib.report.fidelity.fidelity_table` (columns
    :data:`FIDELITY_COLUMNS`, optionally ``label``, ``n_cells``, ``trials_per_cell`` and
    ``ablation_policy``); None or empty leaves the "Fidelity" section out. ``approach_df`` is the
    table of :func:`invland_lib.experiments.approach.approach_offsets`, shown in that section beside
    the authors' data; None or empty leaves it out. ``seeds_df``, the table of
    :func:`invland_lib.report.fidelity.seed_trends`, adds its generated reading to that section
    (the fidelity table's ``n_seeds``, ``seeds_met``, ``seeds_min`` and ``seeds_max`` fill its
    "over seeds" column). ``classes_df``, the table of
    :func:`invland_lib.report.fidelity.landing_class_trends`, adds the trends under each landing
    class. ``twin_df``, the table of :func:`invland_lib.experiments.twin.latency_table` (the simulated
    hardware twin's latency sweep), adds a section that says where the twin contradicts the paper's
    real flights (:func:`twin_reading`); None or empty leaves it out. ``engines_df``, notebook 12's
    summary of the physics engines (:func:`invland_lib.experiments.engines.engines_values`), adds a
    section on MuJoCo against ODE; None or empty leaves it out. ``whatif_df`` is ignored: the
    random-loss recount it held was removed (issue 23); the argument stays only until the pipeline
    stops passing it.
    """
    out = Path(reports_dir)
    out.mkdir(parents=True, exist_ok=True)
    path = out / "index.html"
    html = render_index(
        out,
        notebooks,
        claims_df,
        provenance,
        figures,
        title,
        fidelity_df,
        approach_df,
        seeds_df,
        classes_df,
        twin_df,
        engines_df,
    )
    write_text_atomic(path, html)
    return path
