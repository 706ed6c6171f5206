"""Layer 3, learning: FastSAC, training runs, and the policies they produce.

May import: ``invland_lib.envs``, ``invland_lib.sim`` and the common modules.

Offers: :class:`FastSAC` (``fast_sac``; imported on demand, it needs torch), :func:`train`,
:func:`load_config` and :class:`TrainConfig` (``training``), the numpy actor (``actor``: the one
inference implementation that policies, export, plots and the equivalence tests share), and the
policies behind one interface: :class:`SACPolicy`, :class:`ScriptedPolicy`, :class:`RandomPolicy`,
:func:`make_policy` (``policies``).
"""

from invland_lib.learn.policies import Policy, RandomPolicy, SACPolicy, ScriptedPolicy, make_policy

__all__ = ["Policy", "RandomPolicy", "SACPolicy", "ScriptedPolicy", "make_policy"]
