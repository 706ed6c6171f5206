"""The paper's figures, from the bundle's tables. Every function returns a matplotlib Figure.

Nothing here reads or writes files except :func:`save_figure`, which writes ``<stem>.png``
(150 dpi) and ``<stem>.pdf`` atomically, with a one-line provenance string in each file's
metadata (PNG text chunk ``Description``, PDF ``Subject``).

==========================  =====================================================================
function                    figure
==========================  =====================================================================
:func:`reward_convergence`  Fig. 3: trailing-mean training reward per seed, their mean, the paper's
                            published mean curve, the 0.8 level and optional baselines
:func:`landing_rate_polar`  Fig. 4a: a (V, phi) map on polar axes, angle = flight angle phi,
                            radius = speed V, colour = a per-cell value (four-leg rate by default)
:func:`landing_rate_panels` four polar maps: four-leg rate, two-leg rate, mean tau and My at trigger
:func:`experiment_comparison`  Fig. 4b: the simulated four-leg map with the real trials as markers
:func:`policy_region`       Fig. 6: the saved policy-region table (the trigger head over
                            (theta_x, tau) at fixed D_ceil), with trajectories through observation space
==========================  =====================================================================
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import seaborn as sns
from matplotlib.figure import Figure

from invland_lib.experiments.ablation import BASE, TARGET
from invland_lib.facts import CONVERGENCE_LEVEL, DEPLOYED_TRIGGER, PAPER_FIG3
from invland_lib.provenance import atomic_path

# Default colour scales per landing-rate column: (vmin, vmax, colour-bar label, colormap).
VALUE_STYLES: dict[str, tuple[float | None, float | None, str, str]] = {
    "four_leg_rate": (0.0, 1.0, "four-leg landing rate", "viridis"),
    "two_leg_rate": (0.0, 1.0, "two-leg landing rate", "viridis"),
    "body_contact_rate": (0.0, 1.0, "body-contact rate", "viridis"),
    "trigger_rate": (0.0, 1.0, "trigger rate", "viridis"),
    "mean_tau_trg_s": (None, None, "mean tau at trigger (s)", "cividis"),
    "mean_my_nmm": (None, 8.0, "mean My at trigger (N mm)", "cividis"),  # up to the 8 N mm cap
    "mean_reward": (0.0, 1.0, "mean reward", "viridis"),
}


# ------------------------------------------------------------------------------ saving
def provenance_text(prov: Mapping[str, Any] | str | None) -> str:
    """A one-line summary of a provenance record (package version, commit, date, profile, seeds)."""
    if prov is None:
        return ""
    if isinstance(prov, str):
        return prov
    parts = []
    version = (prov.get("versions") or {}).get("invland")
    if version:
        parts.append(f"invland {version}")
    commit = prov.get("git_commit")
    if commit:
        parts.append(f"git {str(commit)[:10]}{' (dirty)' if prov.get('git_dirty') else ''}")
    if prov.get("date_utc"):
        parts.append(str(prov["date_utc"]))
    for key in ("profile", "notebook", "kind"):
        if prov.get(key) is not None:
            parts.append(f"{key} {prov[key]}")
    if prov.get("seeds") is not None:
        parts.append(f"seeds {prov['seeds']}")
    return " | ".join(parts)


#: The PNG text key :func:`save_figure` stores a figure's alt text under (read by the report's index).
PNG_ALT_KEY = "Alt"


def figure_alt_text(fig: Figure, stem: str) -> str:
    """A sentence describing ``fig`` for a screen reader: its titles and axis labels, and the file it is."""
    parts = []
    if fig._suptitle is not None and fig._suptitle.get_text():
        parts.append(fig._suptitle.get_text())
    for ax in fig.get_axes():
        bits = [t for t in (ax.get_title(), ax.get_xlabel(), ax.get_ylabel()) if t]
        if bits and ax.get_label() != "<colorbar>":
            parts.append(": ".join(bits[:1]) + (f" ({', '.join(bits[1:])})" if len(bits) > 1 else ""))
    described = "; ".join(dict.fromkeys(parts)) or "a figure"
    return f"Figure {stem}: {described}."


def save_figure(
    fig: Figure,
    stem: str,
    out_dir: str | os.PathLike[str],
    provenance: Mapping[str, Any] | str | None = None,
    dpi: int = 150,
    alt: str | None = None,
) -> list[Path]:
    """Write ``out_dir/<stem>.png`` and ``out_dir/<stem>.pdf`` atomically; returns both paths.

    ``provenance`` (a record from :func:`invland_lib.provenance.provenance`, or a string) is
    embedded as one line of text in the PNG (``Description``) and the PDF (``Subject``); ``alt``
    (by default :func:`figure_alt_text`), the alternative text, in the PNG (``Alt``), which the
    report's index shows. Inside a notebook the figure is also shown, once, with that alt text,
    which the HTML reports carry.
    """
    if not stem or Path(stem).name != stem or stem.startswith("."):
        raise ValueError(f"stem must be a plain file name without directories, got {stem!r}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    text = provenance_text(provenance)
    alt = alt or figure_alt_text(fig, stem)
    paths = []
    for ext, key in (("png", "Description"), ("pdf", "Subject")):
        path = out / f"{stem}.{ext}"
        metadata = {"Title": stem}
        if text:
            metadata[key] = text
        if ext == "png":  # the report's index shows it as the thumbnail's alt text (analysis.report.figure_alt)
            metadata[PNG_ALT_KEY] = alt
        with atomic_path(path, suffix=f".{ext}") as tmp:
            fig.savefig(tmp, format=ext, dpi=dpi, metadata=metadata, bbox_inches="tight")
        paths.append(path)
    _show_in_notebook(fig, alt)
    return paths


def _show_in_notebook(fig: Figure, alt: str) -> None:
    """In a Jupyter kernel: display ``fig`` with alternative text and close it, so that the inline
    backend does not show it a second time without any. Elsewhere: nothing."""
    try:
        from IPython import get_ipython
    except ImportError:
        return
    shell = get_ipython()
    if shell is None or "IPKernelApp" not in getattr(shell, "config", {}):
        return
    import base64
    import html
    import io

    from IPython.display import display

    buf = io.BytesIO()
    fig.savefig(buf, format="png", bbox_inches="tight")
    png = base64.b64encode(buf.getvalue()).decode("ascii")
    # nbconvert's lab template drops image/png alt metadata; an HTML <img> carries it into the report.
    bundle = {"image/png": png, "text/html": f'<img src="data:image/png;base64,{png}" alt="{html.escape(alt)}"/>'}
    display(bundle, raw=True, metadata={"image/png": {"alt": alt}})
    plt.close(fig)


# ------------------------------------------------------------------------------ Fig. 3
def reward_convergence(
    logs: pd.DataFrame,
    window: int = 500,
    published: Mapping[int, float] | None = PAPER_FIG3,
    baselines: Mapping[str, float] | None = None,
    title: str | None = None,
) -> Figure:
    """Fig. 3: trailing-mean reward vs episode per seed (faint), their mean (bold), the paper's curve.

    ``window`` is shortened for short runs (:func:`invland_lib.report.summary.choose_window`);
    curves start once a fifth of a window exists. ``baselines`` maps a name to a mean reward, drawn as a
    horizontal line.
    """
    # here, not at the top: tables imports the simulator stack, which drawing does not need
    from invland_lib.eval.stats import choose_window, trailing_mean_rewards

    win = choose_window(logs, window)
    wide = trailing_mean_rewards(logs, win, min_periods=max(1, win // 5))
    n_seeds = wide.shape[1]
    with sns.axes_style("whitegrid"):
        fig, ax = plt.subplots(figsize=(7.0, 4.2), layout="constrained")
        palette = sns.color_palette("tab10", max(n_seeds, 1))
        for colour, seed in zip(palette, wide.columns):
            ax.plot(wide.index, wide[seed], color=colour, alpha=0.55, lw=1.2, label=f"seed {seed}")
        if n_seeds:
            ax.plot(
                wide.index,
                wide.mean(axis=1, skipna=True),
                color="black",
                lw=2.4,
                label=f"mean of {n_seeds} seed{'s' if n_seeds != 1 else ''}",
            )
        if published:
            eps = sorted(published)
            ax.plot(
                eps,
                [published[e] for e in eps],
                ls="--",
                marker="o",
                color="tab:red",
                lw=1.5,
                ms=5,
                label="paper (mean of 5 runs)",
            )
        ax.axhline(CONVERGENCE_LEVEL, color="0.4", ls=":", lw=1.2, label=f"{CONVERGENCE_LEVEL:g} level")
        for (name, value), colour in zip((baselines or {}).items(), sns.color_palette("Dark2", 8)):
            if value is not None and math.isfinite(float(value)):
                ax.axhline(float(value), color=colour, ls="-.", lw=1.2, label=f"{name} ({float(value):.2f})")
        x_max = max([wide.index.max() if len(wide.index) else 0] + (list(published) if published else []))
        ax.set_xlim(0, x_max * 1.02 if x_max else 1)
        ax.set_ylim(0.0, 1.02)
        ax.set_xlabel("episode")
        ax.set_ylabel(f"reward, trailing mean of {win} episodes")
        ax.set_title(title or "Reward convergence (paper Fig. 3)")
        ax.legend(loc="lower right", fontsize=8, ncols=2 if n_seeds > 3 else 1, framealpha=0.9)
    return fig


# ------------------------------------------------------------------------------ Fig. 4
def _edges(values: np.ndarray, lo: float | None, hi: float | None, half_default: float) -> np.ndarray:
    """Cell edges half-way between sorted grid values; the outer cells are as wide as their neighbours."""
    v = np.unique(np.asarray(values, dtype=float))
    if v.size == 1:
        edges = np.array([v[0] - half_default, v[0] + half_default])
    else:
        mids = (v[1:] + v[:-1]) / 2.0
        edges = np.concatenate([[v[0] - (mids[0] - v[0])], mids, [v[-1] + (v[-1] - mids[-1])]])
    return np.clip(edges, lo if lo is not None else -np.inf, hi if hi is not None else np.inf)


def _rate_grid(rates: pd.DataFrame, value: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    for col in ("v_mps", "phi_deg", value):
        if col not in rates.columns:
            raise ValueError(f"rates table lacks column {col!r} (columns: {list(rates.columns)})")
    if rates.empty:
        raise ValueError("rates table is empty")
    v = np.unique(rates["v_mps"].to_numpy(dtype=float))
    phi = np.unique(rates["phi_deg"].to_numpy(dtype=float))
    grid = rates.pivot_table(index="v_mps", columns="phi_deg", values=value, aggfunc="mean")
    grid = grid.reindex(index=v, columns=phi)
    return v, phi, grid.to_numpy(dtype=float)


def landing_rate_polar(
    rates: pd.DataFrame,
    value: str = "four_leg_rate",
    ax=None,
    title: str | None = None,
    vmin: float | None = None,
    vmax: float | None = None,
    cmap: str | None = None,
    label: str | None = None,
    colorbar: bool = True,
) -> Figure:
    """Fig. 4a: ``value`` per (V, phi) cell on polar axes (angle = phi, radius = V).

    Each (V, phi) cell is one wedge of a single QuadMesh (one value per cell, :func:`_polar_cells`),
    spanning half-way to its neighbours; phi is clipped to [0, 90] deg. The radial axis starts at
    0 m/s, so every cell sits where the tip of its velocity vector (V cos phi, V sin phi) is. A
    wedge's inner and outer sides are drawn as straight chords, at most V (1 - cos(w / 2)) inside
    the true arcs for a cell w wide: negligible on the paper's 3.75 deg cells, visible on coarse
    grids. Cells missing from ``rates`` are left blank. ``ax`` must be a polar axes when given.
    """
    v, phi, grid = _rate_grid(rates, value)
    d_vmin, d_vmax, d_label, d_cmap = VALUE_STYLES.get(value, (None, None, value, "viridis"))
    vmin = d_vmin if vmin is None else vmin
    vmax = d_vmax if vmax is None else vmax
    finite = grid[np.isfinite(grid)]
    if vmin is None:
        vmin = float(finite.min()) if finite.size else 0.0
    if vmax is None:
        vmax = float(finite.max()) if finite.size else 1.0
    if vmax <= vmin:
        vmin, vmax = vmin - 0.05, vmax + 0.05
    if ax is None:
        fig, ax = plt.subplots(figsize=(5.6, 5.6), subplot_kw={"projection": "polar"}, layout="constrained")
    else:
        if getattr(ax, "name", "") != "polar":
            raise ValueError("landing_rate_polar needs a polar axes (subplot_kw={'projection': 'polar'})")
        fig = ax.figure
    r_edges = _edges(v, 0.0, None, 0.1)
    t_edges = _edges(phi, 0.0, 90.0, 2.0)
    mesh = _polar_cells(ax, t_edges, r_edges, grid, plt.get_cmap(cmap or d_cmap), vmin, vmax)
    ax.set_thetamin(float(t_edges[0]))
    ax.set_thetamax(float(t_edges[-1]))
    ax.set_rorigin(0.0)
    ax.set_rlim(float(r_edges[0]), float(r_edges[-1]))
    _polar_ticks(ax)
    ax.grid(True, color="white", alpha=0.5, lw=0.6)
    ax.text(
        np.radians(float(t_edges[0]) - 12.0),
        float(np.mean(r_edges[[0, -1]])),
        "V (m/s)",
        ha="center",
        va="center",
        rotation=float(t_edges[0]),
        fontsize=9,
    )
    ax.text(
        np.radians(float(np.mean(t_edges[[0, -1]]))),
        float(r_edges[-1]) * 1.16,
        "flight angle φ",
        ha="center",
        va="center",
        fontsize=9,
        rotation=float(np.mean(t_edges[[0, -1]])) - 90.0,
    )
    if title is not None:
        ax.set_title(title, fontsize=10)
    if colorbar:
        fig.colorbar(mesh, ax=ax, shrink=0.65, pad=0.08, label=label or d_label)
    return fig


def _polar_cells(ax, t_edges_deg: np.ndarray, r_edges: np.ndarray, grid: np.ndarray, cmap, vmin: float, vmax: float):
    """One QuadMesh on polar axes: cell (i, j) is the wedge r_edges[i..i+1] x t_edges_deg[j..j+1].

    ``grid`` has one row per V and one column per phi; NaN cells are masked and stay blank (the
    colormap's "bad" colour is transparent).
    """
    cmap = cmap.with_extremes(bad=(0.0, 0.0, 0.0, 0.0))
    return ax.pcolormesh(
        np.radians(t_edges_deg),
        r_edges,
        np.ma.masked_invalid(grid),
        cmap=cmap,
        vmin=vmin,
        vmax=vmax,
        shading="flat",
        edgecolors="face",
        linewidth=0.2,
    )


def _polar_ticks(ax) -> None:
    """Angle ticks every 15 deg and speed ticks every 0.5 m/s within the axes' current limits."""
    t_lo, t_hi = np.degrees(ax.get_xlim())
    r_lo, r_hi = ax.get_ylim()
    ticks = [t for t in (0, 15, 30, 45, 60, 75, 90) if t_lo - 1e-6 <= t <= t_hi + 1e-6]
    ax.set_xticks(np.radians(ticks))
    ax.set_xticklabels([f"{t}°" for t in ticks])
    r_ticks = [r for r in np.arange(0.0, 10.01, 0.5) if r_lo - 1e-9 <= r <= r_hi + 1e-9]
    if len(r_ticks) > 6:
        r_ticks = r_ticks[::2]
    ax.set_yticks(r_ticks)
    ax.set_yticklabels([f"{r:g}" for r in r_ticks], fontsize=8)
    ax.set_rlabel_position(float(t_lo) - 4.0)


def landing_rate_panels(rates: pd.DataFrame, title: str | None = None) -> Figure:
    """Four polar maps: four-leg rate, two-leg rate, mean tau at trigger, mean My at trigger."""
    panels = [
        ("four_leg_rate", "four-leg landing rate"),
        ("two_leg_rate", "two-leg landing rate"),
        ("mean_tau_trg_s", "mean τ at trigger (s)"),
        ("mean_my_nmm", "mean My at trigger (N mm)"),
    ]
    fig, axes = plt.subplots(2, 2, figsize=(10.0, 10.0), subplot_kw={"projection": "polar"}, layout="constrained")
    for ax, (value, name) in zip(axes.ravel(), panels):
        landing_rate_polar(rates, value=value, ax=ax, title=name, label=name)
    if title:
        fig.suptitle(title)
    return fig


OUTCOME_STYLES = {
    "four_leg": {
        "marker": "o",
        "s": 80,
        "facecolors": "black",
        "edgecolors": "white",
        "linewidths": 1.8,
        "label": "experiment: four-leg landing",
    },
    "two_leg": {
        "marker": "o",
        "s": 70,
        "facecolors": "0.8",
        "edgecolors": "black",
        "linewidths": 1.4,
        "label": "experiment: two-leg landing",
    },
    "failure": {"marker": "x", "s": 80, "c": "red", "linewidths": 2.2, "label": "experiment: failure"},
}


def experiment_comparison(
    rates: pd.DataFrame, trials_df: pd.DataFrame, title: str | None = None, annotate: bool = True
) -> Figure:
    """Fig. 4b: the simulated four-leg map with one marker per real trial at (phi, V).

    ``trials_df`` needs ``V_mps``, ``phi_deg`` and ``outcome`` (four_leg / two_leg / failure), as
    :func:`invland_lib.hardware.trials.load_trials` returns. Black dot = four-leg, grey open = two-leg,
    red x = failure.
    """
    for col in ("V_mps", "phi_deg", "outcome"):
        if col not in trials_df.columns:
            raise ValueError(f"trials table lacks column {col!r}")
    unknown = sorted(set(trials_df["outcome"]) - set(OUTCOME_STYLES))
    if unknown:
        raise ValueError(f"unknown outcome(s) {unknown}; expected {sorted(OUTCOME_STYLES)}")
    fig = landing_rate_polar(rates, "four_leg_rate", title=title or "Simulation vs experiment (paper Fig. 4b)")
    ax = fig.axes[0]
    r_lo, r_hi = ax.get_ylim()
    t_lo, t_hi = np.degrees(ax.get_xlim())
    v_tr = trials_df["V_mps"].to_numpy(float)
    p_tr = trials_df["phi_deg"].to_numpy(float)
    outside = trials_df[(v_tr < r_lo) | (v_tr > r_hi) | (p_tr < t_lo) | (p_tr > t_hi)]
    if len(trials_df):
        # Widen the axes so that trials outside the simulated grid still show (on a blank background).
        ax.set_thetamin(float(max(0.0, min(t_lo, 5.0 * math.floor((p_tr.min() - 4.0) / 5.0)))))
        ax.set_thetamax(float(min(90.0, max(t_hi, 5.0 * math.ceil((p_tr.max() + 4.0) / 5.0)))))
        ax.set_rlim(float(max(0.0, min(r_lo, v_tr.min() - 0.15))), float(max(r_hi, v_tr.max() + 0.15)))
        _polar_ticks(ax)
    for outcome, style in OUTCOME_STYLES.items():
        sel = trials_df[trials_df["outcome"] == outcome]
        if sel.empty:
            continue
        ax.scatter(
            np.radians(sel["phi_deg"].to_numpy(float)), sel["V_mps"].to_numpy(float), zorder=5, clip_on=False, **style
        )
        if annotate:
            for _, row in sel.iterrows():
                # A label goes below its marker when a faster trial sits just above it at a similar angle.
                crowded = (
                    (np.abs(p_tr - row["phi_deg"]) <= 5.0) & (v_tr > row["V_mps"]) & (v_tr - row["V_mps"] <= 0.4)
                ).any()
                ax.annotate(
                    f"{row['V_mps']:g} m/s, {row['phi_deg']:g}°",
                    (math.radians(row["phi_deg"]), row["V_mps"]),
                    xytext=(6, -6) if crowded else (6, 6),
                    textcoords="offset points",
                    va="top" if crowded else "bottom",
                    fontsize=7,
                    color="black",
                    zorder=6,
                    bbox={"boxstyle": "round,pad=0.15", "fc": "white", "alpha": 0.7, "lw": 0},
                )
    if ax.get_legend_handles_labels()[0]:
        # The lower left of a sector plot is empty: the legend goes there.
        ax.legend(loc="lower left", bbox_to_anchor=(-0.02, -0.02), fontsize=8, frameon=True, framealpha=0.9)
    if not outside.empty:
        fig.text(0.01, 0.01, f"{len(outside)} trial(s) outside the simulated grid", fontsize=7)
    return fig


# ------------------------------------------------------------------------------ Fig. 6
REGION_COLUMNS = ("d_ceil_m", "theta_x_per_s", "tau_s", "p_trigger", "mean_trg", "threshold")


def _region_panels(region: pd.DataFrame) -> list[tuple[float, np.ndarray, np.ndarray, np.ndarray, np.ndarray, float]]:
    """Per D_ceil of a policy-region table: (D_ceil, theta_x values, tau values, P(trigger), mean a_Trg,
    threshold), the two fields as (tau, theta_x) arrays (NaN where the table has no row)."""
    missing = [c for c in REGION_COLUMNS if c not in region.columns]
    if missing:
        raise ValueError(f"policy-region table lacks column(s) {missing} (policy_region_grid makes it)")
    if region.empty:
        raise ValueError("policy-region table is empty")
    panels = []
    for d, grp in region.groupby("d_ceil_m", sort=True):
        thetas = np.unique(grp["theta_x_per_s"].to_numpy(float))
        taus = np.unique(grp["tau_s"].to_numpy(float))
        if thetas.size < 2 or taus.size < 2:
            raise ValueError(f"policy-region table needs >= 2 theta_x and tau values per D_ceil (D_ceil = {d:g} m)")
        fields = [
            grp.pivot_table(index="tau_s", columns="theta_x_per_s", values=col, aggfunc="mean")
            .reindex(index=taus, columns=thetas)
            .to_numpy(float)
            for col in ("p_trigger", "mean_trg")
        ]
        thresholds = np.unique(grp["threshold"].to_numpy(float))
        if thresholds.size != 1:
            raise ValueError(f"policy-region table has several thresholds at D_ceil = {d:g} m: {thresholds}")
        panels.append((float(d), thetas, taus, fields[0], fields[1], float(thresholds[0])))
    return panels


def policy_region(
    region: pd.DataFrame,
    trajectories: Mapping[str, pd.DataFrame] | None = None,
    title: str | None = None,
) -> Figure:
    """Fig. 6: one panel per D_ceil over (theta_x, tau), coloured by the trigger head.

    ``region`` is the policy-region table of :func:`invland_lib.experiments.policy_region.policy_region_grid`
    (columns ``d_ceil_m, theta_x_per_s, tau_s, p_trigger, mean_trg, threshold``), the one the
    notebook saves, so the figure shows exactly the saved numbers: each grid point is one cell.
    Colour = probability that one step's sampled a_Trg crosses the threshold. The black line is
    where the mean action tanh(mu_Trg) equals the threshold: the deterministic policy triggers
    inside it. ``trajectories`` (label -> DataFrame with ``theta_x_per_s``, ``tau_s`` and optional
    ``triggered_here``, as :func:`invland_lib.eval.sweep.run_episode` records) are drawn,
    projected, on every panel, with a star at the trigger (docs/reference.md §8.5).
    """
    panels = _region_panels(region)
    x0, x1 = float(region["theta_x_per_s"].min()), float(region["theta_x_per_s"].max())
    t0, t1 = float(region["tau_s"].min()), float(region["tau_s"].max())
    n = len(panels)
    fig, axes = plt.subplots(1, n, figsize=(4.2 * n + 1.2, 4.4), squeeze=False, sharey=True, layout="constrained")
    colours = sns.color_palette("Set1", max(3, len(trajectories or {})))
    # Trajectories of the same phi coincide in (theta_x, tau) (both depend on phi only on a
    # straight approach); line styles keep them apart.
    styles = [("-", "."), ("--", "^"), (":", "s"), ("-.", "v")]
    mesh = None
    for ax, (d, thetas, taus, prob, mean_trg, threshold) in zip(axes[0], panels):
        mesh = ax.pcolormesh(
            _edges(thetas, None, None, 0.5),
            _edges(taus, None, None, 0.01),
            np.ma.masked_invalid(prob),
            cmap="Blues",
            vmin=0.0,
            vmax=1.0,
            shading="flat",
            rasterized=True,
        )
        if np.isfinite(mean_trg).any() and np.nanmin(mean_trg) < threshold < np.nanmax(mean_trg):
            ax.contour(thetas, taus, mean_trg, levels=[threshold], colors="black", linewidths=1.6)
        for i, (colour, (label, traj)) in enumerate(zip(colours, (trajectories or {}).items())):
            if traj is None or traj.empty:
                continue
            ls, marker = styles[i % len(styles)]
            ax.plot(
                traj["theta_x_per_s"],
                traj["tau_s"],
                color=colour,
                lw=1.8,
                ls=ls,
                marker=marker,
                ms=3,
                markevery=3,
                label=label,
            )
            if "triggered_here" in traj.columns and traj["triggered_here"].any():
                trg = traj[traj["triggered_here"].astype(bool)]
                ax.plot(
                    trg["theta_x_per_s"],
                    trg["tau_s"],
                    marker="*",
                    ms=13,
                    color=colour,
                    markeredgecolor="black",
                    ls="none",
                )
        ax.set_xlim(x0, x1)
        ax.set_ylim(t0, t1)
        ax.set_xlabel("θx = Vx / D_ceil (1/s)")
        ax.set_title(f"D_ceil = {d:g} m", fontsize=10)
    axes[0][0].set_ylabel("τ = D_ceil / Vz (s)")
    handles, labels = axes[0][0].get_legend_handles_labels()
    handles.append(plt.Line2D([], [], color="black", lw=1.6))
    labels.append("mean tanh(μ_Trg) = threshold")
    handles.append(plt.Line2D([], [], marker="*", color="0.5", markeredgecolor="black", ms=11, ls="none"))
    labels.append("trigger")
    fig.legend(handles, labels, loc="outside lower center", ncols=min(5, len(handles)), fontsize=8, frameon=False)
    fig.colorbar(mesh, ax=axes[0].tolist(), shrink=0.85, label="P(trigger) per 10 ms step")
    fig.suptitle(
        title or "Policy region: trigger head over (θx, τ) (paper Fig. 6); trajectories projected", fontsize=11
    )
    return fig


def ablation_maps(rates: pd.DataFrame, title: str | None = None, ncols: int = 5):
    """A grid of small polar four-leg maps, one per variant: the paper group (baseline, then each
    factor alone) above the authors' group (baseline, then each factor left out); each group
    wraps after ``ncols`` maps."""
    import matplotlib.pyplot as plt

    from invland_lib.report.figures import landing_rate_polar

    names = list(dict.fromkeys(rates["variant"]))
    paper_row = [n for n in names if n == BASE or n.startswith(f"{BASE} + ")]
    authors_row = [n for n in names if n == TARGET or n.startswith(f"{TARGET} - ")]
    rest = [n for n in names if n not in paper_row and n not in authors_row]
    rows = [r for r in (paper_row, authors_row, rest) if r]
    ncols = min(ncols, max(len(r) for r in rows))
    # Rows longer than ncols wrap.
    layout = [r[i : i + ncols] for r in rows for i in range(0, len(r), ncols)]
    fig, axes = plt.subplots(
        len(layout),
        ncols,
        figsize=(2.5 * ncols + 1.0, 2.9 * len(layout)),
        subplot_kw={"projection": "polar"},
        squeeze=False,
        layout="constrained",
    )
    mesh_ax = None
    for r, row in enumerate(layout):
        for c in range(ncols):
            ax = axes[r, c]
            if c >= len(row):
                ax.set_visible(False)
                continue
            name = row[c]
            grp = rates[rates["variant"] == name]
            mean = grp["four_leg_rate"].mean()
            landing_rate_polar(grp, ax=ax, colorbar=False)
            weight = "bold" if name in (BASE, TARGET) else "normal"
            ax.set_title(f"{name.replace(' - ', ' − ')}\nmean {mean:.2f}", fontsize=9, fontweight=weight)
            for t in ax.texts:  # the axis labels of a big map crowd a small one
                t.set_visible(False)
            ax.tick_params(labelsize=6)
            mesh_ax = ax
    if mesh_ax is not None:
        fig.colorbar(mesh_ax.collections[0], ax=axes, shrink=0.6, label="four-leg landing rate (variant's class)")
    if title:
        fig.suptitle(title)
    return fig


def reach_limit_figure(reach: pd.DataFrame, margins: pd.DataFrame, title: str | None = None):
    """One panel per preset's physics: the reach window against phi at each V (solid: its early
    edge, the reach limit; dotted: its late edge), each
    policy's mean true trigger tau per phi in that preset (mean over V), and the deployed network's
    trigger at phi = 30 (docs/reference.md §12)."""
    import matplotlib.pyplot as plt

    presets = list(dict.fromkeys(reach["preset"]))
    fig, axes = plt.subplots(
        1, len(presets), figsize=(6.0 * len(presets), 4.8), sharey=True, squeeze=False, layout="constrained"
    )
    v_all = np.unique(reach["v_mps"].to_numpy(float))
    cmap = plt.get_cmap("viridis")
    colour = {v: cmap(0.9 * i / max(1, len(v_all) - 1)) for i, v in enumerate(v_all)}
    keys = ["policy"] if "policy" in margins.columns else []
    markers = ["s", "o", "^", "D"]
    for ax, preset in zip(axes[0], presets):
        for v, grp in reach[reach["preset"] == preset].groupby("v_mps"):
            grp = grp.sort_values("phi_deg")
            ax.plot(grp["phi_deg"], grp["reach_limit_tau_s"], "-", color=colour[v], lw=1.5, label=f"V {v:g} m/s")
            ax.plot(grp["phi_deg"], grp["late_limit_tau_s"], ":", color=colour[v], lw=1.5)
        sub = margins[margins["physics"] == preset] if not margins.empty else margins
        for i, (key, grp) in enumerate(sub.groupby(keys, sort=False) if keys else [("policy", sub)]):
            if grp.empty:
                continue
            name = key[0] if isinstance(key, tuple) else key
            grp = grp.sort_values("phi_deg")
            ax.plot(
                grp["phi_deg"],
                grp["mean_tau_trg_true_s"],
                ls="--",
                color="0.15",
                marker=markers[i % len(markers)],
                mfc="white" if i % 2 else "0.15",
                label=f"{name} policy: mean trigger",
            )
        ax.plot(
            [DEPLOYED_TRIGGER["phi_deg"]],
            [DEPLOYED_TRIGGER["tau_s"]],
            "r*",
            ms=13,
            label="deployed network's trigger (reference §12)",
        )
        ax.set_title(f"{preset} physics", fontsize=10)
        ax.set_xlabel("flight angle φ (deg)")
        ax.grid(True, alpha=0.3)
    axes[0, 0].set_ylabel("true τ at trigger (s)")
    # One legend below the panels (the lines are the same in each; in the axes they hide data).
    from matplotlib.lines import Line2D

    handles, labels = axes[0, 0].get_legend_handles_labels()
    handles += [Line2D([], [], color="0.4", ls="-"), Line2D([], [], color="0.4", ls=":")]
    labels += ["earliest flip that reaches (reach limit)", "latest flip that reaches"]
    fig.legend(handles, labels, loc="outside lower center", ncol=4, fontsize=8)
    if title:
        fig.suptitle(title, fontsize=11)
    return fig
