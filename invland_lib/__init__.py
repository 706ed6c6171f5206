"""invland: inverted landing of a Crazyflie 2.1 by deep RL, reproduced in MuJoCo.

Data flows one way: config -> model -> sim -> sensing -> env -> training -> policy ->
evaluation -> tables -> figures. Each module imports only from upstream of itself.

Importing the package registers the Gymnasium environment ``invland/InvertedLanding-v0``.
"""

__version__ = "0.1.0"
