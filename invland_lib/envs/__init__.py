"""Layer 2, the task: the Gymnasium environment and the reward.

May import: ``invland_lib.sim`` and the common modules (``facts``, ``provenance``).

Offers: :class:`InvertedLandingEnv` (registered as ``invland/InvertedLanding-v0``), its options as
one pydantic model (:class:`~invland_lib.envs.options.EnvOptions`),
:data:`TRIGGER_THRESHOLD`, :func:`my_from_action`, :func:`~invland_lib.envs.factory.env_class` (a
subclass by its entry point, for training and sweeps), and the reward's pure functions
(:func:`episode_reward`, :class:`RewardTerms`, ``REWARD_VARIANTS``).
"""

from invland_lib.envs.landing_env import (
    PHI_RANGE_DEG,
    TRIGGER_THRESHOLD,
    V_RANGE_MPS,
    InvertedLandingEnv,
    my_from_action,
)
from invland_lib.envs.options import EnvOptions
from invland_lib.envs.reward import REWARD_VARIANTS, RewardTerms, episode_reward

__all__ = [
    "EnvOptions",
    "PHI_RANGE_DEG",
    "REWARD_VARIANTS",
    "TRIGGER_THRESHOLD",
    "V_RANGE_MPS",
    "InvertedLandingEnv",
    "RewardTerms",
    "episode_reward",
    "my_from_action",
]
