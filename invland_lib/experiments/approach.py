"""The approach before the flip against the authors' data (docs/reference.md §10.1): how far vz and
vx at the flip fall from the commanded V sin(phi) and V cos(phi), flown with a scripted flip at the
deployed trigger tau."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import pandas as pd

from invland_lib.envs.landing_env import InvertedLandingEnv
from invland_lib.envs.presets import sweep_preset
from invland_lib.eval.parallel import parallel_map
from invland_lib.experiments.ablation import TARGET as PRESET  # the authors' simulator
from invland_lib.facts import AUTHORS_APPROACH_OFFSETS_MPS, DEPLOYED_TRIGGER
from invland_lib.sim.simulator import fly_scripted

#: The grid of :func:`approach_offsets` (V m/s, phi deg): the paper's range, and every phi that
#: docs/reference.md §10.1 gives an offset for.
APPROACH_V_MPS = (1.5, 2.0, 2.5, 3.0, 3.5)


APPROACH_PHI_DEG = (30.0, 45.0, 60.0, 75.0, 90.0)


#: The flip of :func:`approach_offsets`: the deployed network's trigger tau (docs/reference.md §12)
#: and a near-cap moment (§8.2). Only the state at the flip is read.
APPROACH_TRIGGER_TAU_S = DEPLOYED_TRIGGER["tau_s"]


APPROACH_MY_NMM = 7.8


#: The bundle's tolerance (not a published number) on the sag's growth from phi = 90 to 30 deg: a
#: few hundredths of a m/s, the resolution of the §10.1 values.
APPROACH_TREND_TOL_MPS = 0.03


APPROACH_COLUMNS = ["v_mps", "phi_deg", "seed", "vz_offset_mps", "vx_offset_mps", "t_trigger_s"]


BY_PHI_COLUMNS = ["phi_deg", "vz_offset_mps", "vx_offset_mps", "authors_vz_offset_mps", "authors_vx_offset_mps"]


def _approach_job(job: tuple) -> dict[str, Any]:
    preset, options, v, phi, seed = job
    # The preset's sweep: its launch (tau0 0.5 s for authors_gazebo), approach, clock and robot,
    # without domain randomization, so that only the clock's phase differs between seeds.
    env = InvertedLandingEnv(
        preset=preset, domain_randomization=False, **{**sweep_preset(preset)["env"], **dict(options)}
    )
    o = fly_scripted(env.sim, v, phi, tau_trigger_s=APPROACH_TRIGGER_TAU_S, my_nmm=APPROACH_MY_NMM, seed=seed)
    rad = math.radians(phi)
    triggered = bool(o.triggered)
    return {
        "v_mps": float(v),
        "phi_deg": float(phi),
        "seed": int(seed),
        "vz_offset_mps": o.vz_trg_mps - v * math.sin(rad) if triggered else math.nan,
        "vx_offset_mps": o.vx_trg_mps - v * math.cos(rad) if triggered else math.nan,
        "t_trigger_s": o.t_trigger_s if triggered else math.nan,
    }


def approach_offsets(
    v_values=APPROACH_V_MPS,
    phi_values=APPROACH_PHI_DEG,
    seeds: int = 5,
    preset: str = PRESET,
    workers: int = 1,
    options: Mapping[str, Any] | None = None,
) -> pd.DataFrame:
    """vz and vx at the flip minus the commanded V sin(phi) and V cos(phi), per (V, phi, seed).

    Each run is the sweep launch of ``preset`` flown to a scripted flip at the deployed trigger
    tau; the seeds draw the decision clock's phase. ``options``: environment keywords on top, e.g.
    an inferred option (:func:`~invland_lib.envs.presets.inferred_option`, docs/reference.md §10.4).
    Columns: :data:`APPROACH_COLUMNS` (m/s, s).
    """
    if isinstance(seeds, bool) or not isinstance(seeds, int) or seeds < 1:
        raise ValueError(f"seeds must be an integer >= 1, got {seeds!r}")
    opts = tuple(sorted(dict(options or {}).items()))
    jobs = [(preset, opts, float(v), float(phi), s) for v in v_values for phi in phi_values for s in range(seeds)]
    if not jobs:
        raise ValueError("approach_offsets needs at least one V and one phi")
    return pd.DataFrame(parallel_map(_approach_job, jobs, workers), columns=APPROACH_COLUMNS)


def approach_by_phi(offsets: pd.DataFrame) -> pd.DataFrame:
    """Per phi, the mean offsets over V and seeds beside the authors' (docs/reference.md §10.1;
    NaN where their data give none). Columns: :data:`BY_PHI_COLUMNS`."""
    missing = [c for c in ("phi_deg", "vz_offset_mps", "vx_offset_mps") if c not in offsets.columns]
    if missing:
        raise ValueError(f"approach offsets table lacks column(s) {missing}; pass approach_offsets()")
    by = offsets.groupby("phi_deg", sort=True)[["vz_offset_mps", "vx_offset_mps"]].mean().reset_index()
    ref = AUTHORS_APPROACH_OFFSETS_MPS
    by["authors_vz_offset_mps"] = [ref["vz_by_phi"].get(float(p), math.nan) for p in by["phi_deg"]]
    by["authors_vx_offset_mps"] = [ref["vx_by_phi"].get(float(p), math.nan) for p in by["phi_deg"]]
    return by[BY_PHI_COLUMNS]
