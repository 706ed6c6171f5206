"""Layer 4, analysis: evaluation and sweeps, robustness, tables, claims, plots and the HTML report.

May import: ``invland_lib.learn``, ``invland_lib.envs``, ``invland_lib.sim`` and the common modules;
never ``hardware`` or the CLI.

Offers: :func:`run_episode`, :func:`sweep`, :func:`landing_rates`, :func:`summarize_rates`
(``evaluation``), the robustness studies (``robustness``), the figures (``plots``), and the
tables (``tables``), the claims judged against the paper (``claims``) and the HTML page (``report``).
"""

from invland_lib.analysis.evaluation import landing_rates, run_episode, summarize_rates, sweep

__all__ = ["landing_rates", "run_episode", "summarize_rates", "sweep"]
