"""The paper's published numbers, in one place, each with its entry in ``docs/reference.md``.

Common layer: imports nothing from the rest of the package, and every layer may import it.

* :data:`PAPER_FIG3`: the mean training reward of the authors' five runs by episode (§8.1).
* :data:`PUBLISHED`: the bands and values the paper reports, which the claims table judges against
  (§8.1-§8.6).
* :data:`DEPLOYED_TRIGGER`: where the authors' deployed network triggers at phi = 30 deg (§12).
* :data:`REGIONS`: the (V, phi) regions the paper's Fig. 4a trends speak of (§8.3), used by both
  the sweep summary and the claims.
* :data:`PAPER_TRIALS_CSV`: the three named real-flight trials (§8.4), as a trial-log CSV.
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

#: docs/reference.md §8.1: mean reward of 5 runs by episode (paper Fig. 3).
PAPER_FIG3: dict[int, float] = {
    500: 0.19,
    1000: 0.19,
    1500: 0.40,
    2000: 0.62,
    2500: 0.75,
    3000: 0.81,
    4000: 0.85,
    6000: 0.87,
}
#: The trailing-mean reward level this bundle calls "converged" (the paper's curve passes it near 3000).
CONVERGENCE_LEVEL = 0.8

#: Published values and bands (docs/reference.md §8). Units in the names.
PUBLISHED: dict[str, float | tuple[float, float]] = {
    "reward_at_3000": 0.81,  # §8.1, Fig. 3
    "final_reward_band": (0.84, 0.88),  # §8.1, per-run final means
    "convergence_episodes": 3000,  # §8.1, "typically within 3000 episodes"
    "tau_trg_band_s": (0.21, 0.26),  # §8.2
    "tau_trg_mean_s": 0.24,  # §8.2
    "my_band_nmm": (7.1, 8.0),  # §8.2
    "my_mean_nmm": 7.9,  # §8.2
    "my_cap_nmm": 8.0,  # §2, §5: the flip moment's range is [0, 8] N mm (paper Sec. II-B)
    "rate_mean": 0.65,  # §8.3, Fig. 4a grid mean
    "rate_median": 0.75,  # §8.3, Fig. 4a grid median
    "slow_steep_band": (0.0, 0.35),  # §8.3
    "slow_shallow_band": (0.75, 0.95),  # §8.3
    "fast_band": (0.7, 1.0),  # §8.3
    "weakest_phi_deg": 30.0,  # §8.3
    "trigger_region_tau_band_s": (0.15, 0.30),  # §8.5, Fig. 6
    "rollout_ratio": 0.14,  # §8.6
    "all_or_nothing_share": 0.13,  # §10.3: cells of the authors' Fig. 4a data at exactly 0 or 1
    "tau_spread_ms": 3.5,  # §10.3: median over cells of the within-cell spread of tau at the flip
}

#: docs/reference.md §10.1: the authors' approach at the flip against the commanded velocity, read
#: from their per-cell data (m/s; vz below V sin(phi) is negative, vx above V cos(phi) positive).
AUTHORS_APPROACH_OFFSETS_MPS: dict[str, float | dict[float, float]] = {
    "vz_mean": -0.16,
    "vx_mean": 0.04,
    "vz_by_phi": {30.0: -0.24, 45.0: -0.19, 90.0: -0.14},
    "vx_by_phi": {30.0: 0.06},
}

#: docs/reference.md §12: the deployed network's trigger at phi = 30 deg (read from the authors' data).
DEPLOYED_TRIGGER: dict[str, float] = {"tau_s": 0.236, "phi_deg": 30.0}


@dataclass(frozen=True)
class Region:
    """A rectangle of the (V, phi) grid, bounds inclusive; ``None`` leaves a side open."""

    label: str
    v_min_mps: float | None = None
    v_max_mps: float | None = None
    phi_min_deg: float | None = None
    phi_max_deg: float | None = None

    def mask(self, v_mps, phi_deg) -> np.ndarray:
        v, phi = np.asarray(v_mps, float), np.asarray(phi_deg, float)
        m = np.ones(np.broadcast(v, phi).shape, bool)
        for value, lo, hi in ((v, self.v_min_mps, self.v_max_mps), (phi, self.phi_min_deg, self.phi_max_deg)):
            if lo is not None:
                m &= value >= lo
            if hi is not None:
                m &= value <= hi
        return m


#: docs/reference.md §8.3: the regions of the Fig. 4a trends.
REGIONS: dict[str, Region] = {
    "slow_steep": Region("V <= 2.0 m/s, phi >= 60 deg", v_max_mps=2.0, phi_min_deg=60.0),
    "slow_shallow": Region("V <= 2.0 m/s, 37 <= phi <= 53 deg", v_max_mps=2.0, phi_min_deg=37.0, phi_max_deg=53.0),
    "fast": Region("V >= 2.6 m/s", v_min_mps=2.6),
}

#: docs/reference.md §8.4: the three named real-flight trials, as a trial-log CSV.
PAPER_TRIALS_CSV: str = "paper_trials.csv"


def paper_trials_path() -> Path:
    """Path of the named trials' CSV inside the installed package."""
    return Path(str(resources.files("invland_lib.facts") / PAPER_TRIALS_CSV))
