"""The landing-gear study in numbers: per-gear maps, grid means over seeds, and where each gear lands best.

The study (``invland study studies/legs.yaml``, :mod:`invland_lib.experiments.study`) trains SAC with
each gear design of docs/reference.md §1 and sweeps every policy over a (V, phi) grid; it gathers
the sweeps' per-cell rates into ``sweep_rates.parquet`` next to its ``results.parquet``.

* :func:`load_study_rates`: that table for a study's ``results.parquet`` (gathered from the sweep
  directories when the study predates the gathered file);
* :func:`gear_grid_means`: per gear, the grid-mean four-leg rate of each seed, their mean, the
  seed range (min-max) and standard error;
* :func:`gear_region_means`: the same for the Fig. 4a regions (docs/reference.md §8.3);
* :func:`gear_cell_means`: per gear and cell, the rate averaged over seeds, with a Wilson interval
  over the pooled trials (binomial noise only: the seeds' spread is in :func:`gear_grid_means`);
* :func:`best_design_values`: which gear lands best over the grid and in each region (the ``legs`` sentence).
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from invland_lib.eval.stats import wilson_interval
from invland_lib.experiments.study import SWEEP_RATES, gather_sweep_rates
from invland_lib.facts import REGIONS
from invland_lib.sim.params import GEAR_PRESETS

#: The gears in the order the figures show them (docs/reference.md §1; NL is the paper's).
GEAR_ORDER: tuple[str, ...] = ("NL", "NS", "WL", "WS", "XNL", "XNS")
_NEEDED = ("gear", "seed", "v_mps", "phi_deg", "four_leg_rate", "n")


def load_study_rates(results_path: str | os.PathLike[str]) -> pd.DataFrame:
    """Per-cell rates of every finished sweep of the study whose ``results.parquet`` is given.

    Reads ``sweep_rates.parquet`` beside it; without that file, gathers the rates from the sweep
    directories the results name. A ValueError when neither gives any sweep or a column is missing.
    """
    path = Path(results_path)
    if not path.is_file():
        raise FileNotFoundError(f"study results not found: {path}")
    gathered = path.with_name(SWEEP_RATES)
    if gathered.is_file():
        rates = pd.read_parquet(gathered)
    else:
        rates = gather_sweep_rates(pd.read_parquet(path))
        if rates is None:
            raise ValueError(f"the study {path} has no finished sweep (its grid has no 'sac' method with a sweep)")
    missing = sorted(set(_NEEDED) - set(rates.columns))
    if missing:
        raise ValueError(f"the sweep rates of {path} lack column(s) {missing}")
    unknown = sorted(set(rates["gear"]) - set(GEAR_PRESETS))
    if unknown:
        raise ValueError(f"the sweep rates of {path} name unknown gear(s) {unknown}")
    return rates


def ordered_gears(rates: pd.DataFrame) -> list[str]:
    """The gears present, in :data:`GEAR_ORDER`."""
    present = set(rates["gear"])
    return [g for g in GEAR_ORDER if g in present] + sorted(present - set(GEAR_ORDER))


def _spread(per_seed: pd.DataFrame, value: str, by: list[str]) -> pd.DataFrame:
    g = per_seed.groupby(by, sort=False)[value]
    out = g.agg(mean="mean", seed_min="min", seed_max="max", seeds="size", sd="std").reset_index()
    out["sem"] = out["sd"] / np.sqrt(out["seeds"])
    return out.drop(columns="sd")


def gear_grid_means(rates: pd.DataFrame) -> pd.DataFrame:
    """One row per gear: the grid-mean four-leg rate over seeds (``mean``), the seeds' range
    (``seed_min``, ``seed_max``), ``seeds`` and the standard error ``sem`` (NaN for one seed), the
    cells per seed, and one ``seed_<s>`` column per seed."""
    per_seed = rates.groupby(["gear", "seed"], sort=False)["four_leg_rate"].agg(["mean", "size"]).reset_index()
    if per_seed["size"].nunique() != 1:
        raise ValueError("the sweeps cover different numbers of cells; their grid means would not compare")
    out = _spread(per_seed.rename(columns={"mean": "grid_mean"}), "grid_mean", ["gear"])
    out["cells"] = int(per_seed["size"].iloc[0])
    wide = per_seed.pivot(index="gear", columns="seed", values="mean")
    wide.columns = [f"seed_{s}" for s in wide.columns]
    out = out.merge(wide.reset_index(), on="gear")
    return out.set_index("gear").loc[ordered_gears(rates)].reset_index()


def gear_region_means(rates: pd.DataFrame) -> pd.DataFrame:
    """One row per (region, gear), regions of docs/reference.md §8.3 (``REGIONS``) plus ``grid``:
    the region's mean four-leg rate over seeds, with the seeds' range and standard error.
    A region with no cell of the grid is left out."""
    parts = []
    for name, region in (("grid", None), *REGIONS.items()):
        sel = rates if region is None else rates[region.mask(rates["v_mps"], rates["phi_deg"])]
        if sel.empty:
            continue
        per_seed = sel.groupby(["gear", "seed"], sort=False)["four_leg_rate"].mean().rename("rate").reset_index()
        part = _spread(per_seed, "rate", ["gear"])
        part.insert(0, "region", name)
        part.insert(1, "label", "whole grid" if region is None else region.label)
        part["cells"] = int(sel.groupby(["gear", "seed"]).size().iloc[0])
        parts.append(part)
    return pd.concat(parts, ignore_index=True)


def gear_cell_means(rates: pd.DataFrame) -> pd.DataFrame:
    """Per gear and (V, phi) cell: ``four_leg_rate`` averaged over seeds, and a 95% Wilson interval
    (``ci_low``, ``ci_high``) over all the cell's trials pooled across seeds (``trials``)."""
    r = rates.assign(k=np.rint(rates["four_leg_rate"] * rates["n"]).astype(int))
    g = r.groupby(["gear", "v_mps", "phi_deg"], sort=True)
    out = g.agg(four_leg_rate=("four_leg_rate", "mean"), k=("k", "sum"), trials=("n", "sum")).reset_index()
    ci = [wilson_interval(int(k), int(n)) for k, n in zip(out["k"], out["trials"])]
    out["ci_low"], out["ci_high"] = [c[0] for c in ci], [c[1] for c in ci]
    return out.drop(columns="k")


def best_design_values(region_means: pd.DataFrame) -> dict[str, Any]:
    """What the ``legs`` sentence says, from :func:`gear_region_means`: per region (the whole grid
    first), the gear with the highest mean over seeds and its seed range, the runner-up and
    ``overlap`` (the two seed ranges overlap: the order is within seed noise)."""
    regions = []
    for name, part in region_means.groupby("region", sort=False):
        part = part.sort_values("mean", ascending=False)
        best = part.iloc[0]
        second = part.iloc[1] if len(part) > 1 else None
        regions.append(
            {
                "region": name,
                **best[["label", "gear", "mean", "seed_min", "seed_max"]].to_dict(),
                "second": None if second is None else second[["gear", "mean"]].to_dict(),
                "overlap": None if second is None else bool(second["seed_max"] >= best["seed_min"]),
            }
        )
    regions.sort(key=lambda r: r["region"] != "grid")
    return {"regions": regions, "seeds": int(region_means["seeds"].min())}


def wilson_halfwidth_max(cells: pd.DataFrame) -> float:
    """The widest half-width of the cells' Wilson intervals (how noisy a single cell is)."""
    if cells.empty:
        return math.nan
    return float(((cells["ci_high"] - cells["ci_low"]) / 2).max())
