"""Evaluation: fly a policy (``rollout``), sweep it over the (V, phi) grid into trial and rate
tables (``sweep``), on a pool of worker processes (``parallel``), and the statistics the rate
tables are judged with (``stats``: Wilson intervals, cluster bootstraps, rank correlations,
trailing means).

May import: ``invland_lib.learn``, ``invland_lib.envs``, ``invland_lib.sim`` and the common modules.
"""

from invland_lib.eval.sweep import landing_rates, run_episode, summarize_rates, sweep

__all__ = ["landing_rates", "run_episode", "summarize_rates", "sweep"]
