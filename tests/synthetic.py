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


def whatif_rows(
    values: dict[str, dict[str, list[float]]],
    losses: Sequence[float] = (0.0, 0.05, 0.1, 0.15),
    strike_share: float = 0.4,
    slow_steep_strike_share: float = 0.5,
) -> pd.DataFrame:
    """A made-up :func:`invland_lib.analysis.whatif.whatif_table`: the given value per counting, trend
    and loss, with ``met`` as the targets judge it."""
    from invland_lib.analysis.fidelity import TARGETS
    from invland_lib.analysis.whatif import COLUMNS

    by = {t.trend: t for t in TARGETS}
    rows = [
        {
            "counting": counting,
            "loss": loss,
            "trend": trend,
            "value": x,
            "value_sd": 0.0,
            "met": by[trend].met(x),
            "draws": 1,
            "strike_share": strike_share,
            "slow_steep_strike_share": slow_steep_strike_share,
        }
        for counting, trends in values.items()
        for trend, xs in trends.items()
        for loss, x in zip(losses, xs, strict=True)
    ]
    return pd.DataFrame(rows, columns=COLUMNS)
