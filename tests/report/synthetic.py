"""Made-up landing sweeps for the tests: trials with chosen outcomes per cell."""

from __future__ import annotations

from collections.abc import Sequence

import pandas as pd


def sweep_trials(
    cells: Sequence[tuple[float, float]],
    four: Sequence[int],
    two: Sequence[int],
    n: int,
    tau_trg_s: float = 0.22,
    my_nmm: float = 7.9,
) -> pd.DataFrame:
    """``n`` triggered trials per (V, phi) cell: the first ``four[i]`` four-leg landings, the next
    ``two[i]`` two-leg ones and the rest body contacts, all at one tau and My."""
    rows = []
    for (v, phi), n4, n2 in zip(cells, four, two, strict=True):
        for k in range(n):
            rows.append(
                {
                    "v_mps": v,
                    "phi_deg": phi,
                    "trial": k,
                    "triggered": True,
                    "four_leg": k < n4,
                    "two_leg": n4 <= k < n4 + n2,
                    "body_contact": k >= n4 + n2,
                    "tau_trg_s": tau_trg_s,
                    "my_nmm": my_nmm,
                    "reward": 0.5,
                }
            )
    return pd.DataFrame(rows)
