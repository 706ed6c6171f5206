"""``make demo``: a landing-rate map and a learned landing from the shipped policy, with no training.

It sweeps the quick profile's grid (every other V and phi of the paper's 21 x 17, 11 x 9 cells, 20
trials each, domain randomization on) with a shipped policy (:mod:`invland_lib.learn.pretrained`),
draws the polar map of its four-leg rate (the paper's Fig. 4a) and renders one learned landing as a
GIF: about a minute on 2 cores.

Run it with ``make demo`` or ``invland demo`` (the CLI's options). Outputs, in ``out_dir``
(``figures/demo/`` by default): ``landing_rates.png`` (+ ``.pdf``), ``landing.gif``, and the
sweep's tables ``landing_rates.parquet`` and ``landing_trials.parquet``, each with its provenance.
"""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Any

from invland_lib.eval.sweep import (
    PAPER_PHI_GRID,
    PAPER_V_GRID,
    fly_policy,
    render_flight,
    summarize_rates,
    sweep_tables,
)
from invland_lib.learn.policies import make_policy
from invland_lib.pipeline.profiles import load_profile
from invland_lib.provenance import provenance
from invland_lib.report import figures as plots

#: The landing the clip shows: a fast approach (V >= 2.6 m/s), where the paper's map lands (Fig. 4a).
CLIP_CONDITION = (3.0, 60.0)


def run_demo(
    out_dir: str | os.PathLike[str] = "figures/demo",
    policy: str = "pretrained",
    preset: str = "paper",
    workers: int | None = None,
    clip: bool = True,
    progress: bool = True,
) -> dict[str, Any]:
    """Sweep the quick grid with ``policy`` under ``preset``, draw the map and (with ``clip``) a GIF.

    Returns the paths written, the map's summary (:func:`summarize_rates`) and the wall times.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    sweep = load_profile("quick")["sweep"]
    v_values, phi_values = PAPER_V_GRID[::2], PAPER_PHI_GRID[::2]
    t0 = time.perf_counter()
    _, rates, _ = sweep_tables(
        policy,
        v_values,
        phi_values,
        int(sweep["trials"]),
        int(sweep["seed"]),
        out / "landing_rates.parquet",
        out / "landing_trials.parquet",
        workers=workers,
        reuse=False,
        progress=progress,
        preset=preset,
        demo=True,
    )
    sweep_s = time.perf_counter() - t0
    summary = summarize_rates(rates)
    title = f"Four-leg landing rate of {policy} ({preset}), {int(sweep['trials'])} trials per cell"
    fig = plots.landing_rate_polar(rates, "four_leg_rate", title=title)
    prov = provenance({"policy": policy, "preset": preset, "grid": "quick"}, [int(sweep["seed"])], kind="demo")
    written = plots.save_figure(fig, "landing_rates", out, prov)
    result: dict[str, Any] = {"map": written, "summary": summary, "sweep_s": sweep_s}
    if clip:
        t1 = time.perf_counter()
        v, phi = CLIP_CONDITION
        env, info = fly_policy(make_policy(policy), v, phi, seed=0, preset=preset)
        result["clip"] = render_flight(env, info, 0, out / "landing.gif", width=320, height=240, fps=20)
        result["clip_outcome"] = info["outcome"]
        env.close()
        result["clip_s"] = time.perf_counter() - t1
    return result
