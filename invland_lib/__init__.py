"""invland: inverted landing of a Crazyflie 2.1 by deep RL, reproduced in MuJoCo.

Data flows one way: config -> model -> sim -> sensing -> env -> training -> policy ->
evaluation -> tables -> figures. Each module imports only from upstream of itself.

Importing the package registers the Gymnasium environment ``invland/InvertedLanding-v0``.
"""

__version__ = "0.1.0"

import gymnasium as _gym

ENV_ID = "invland/InvertedLanding-v0"
if ENV_ID not in _gym.registry:
    _gym.register(id=ENV_ID, entry_point="invland_lib.env:InvertedLandingEnv")
