"""invland: inverted landing of a Crazyflie 2.1 by deep RL, reproduced in MuJoCo.

The subpackages follow the data flow, and each imports only from the ones before it (a layer
contract in ``pyproject.toml``, checked by ``make lint``)::

    sim          parameters -> MJCF model -> motors -> simulator -> sensing (-> rendering)
    envs         the Gymnasium environment and its reward
    learn        FastSAC, training runs, the numpy actor and the policies
    eval         rollouts, sweeps into trial and rate tables, statistics
    hardware     trial logs of the real robot, export to C and ONNX (beside eval)
    experiments  robustness, ablation, efficiency, legs, engines, surfaces, the twin, studies
    report       the summary table, the claims, the fidelity table, figures, the HTML report
    pipeline     the workflow's steps, the profiles, the notebooks' parameters, the demo
    cli          the ``invland`` command

``facts`` (the paper's published numbers), ``provenance`` (what every artifact records, and
atomic writes) and ``schema`` (the base of the typed configs, pydantic models that each layer
defines for its own settings) sit under all of them. Sources of every number: ``docs/reference.md``.

Importing the package registers the Gymnasium environment ``invland/InvertedLanding-v0`` and
re-exports the names most users need.
"""

__version__ = "0.1.0"

import gymnasium as _gym

ENV_ID = "invland/InvertedLanding-v0"
if ENV_ID not in _gym.registry:
    _gym.register(id=ENV_ID, entry_point="invland_lib.envs.landing_env:InvertedLandingEnv")

from invland_lib.envs.landing_env import InvertedLandingEnv  # noqa: E402
from invland_lib.eval.sweep import landing_rates, run_episode, sweep  # noqa: E402
from invland_lib.learn.policies import SACPolicy, ScriptedPolicy, make_policy  # noqa: E402
from invland_lib.sim.params import MotorParams, RobotParams, WorldParams  # noqa: E402
from invland_lib.sim.simulator import LandingSim, fly_scripted  # noqa: E402

__all__ = [
    "ENV_ID",
    "InvertedLandingEnv",
    "LandingSim",
    "MotorParams",
    "RobotParams",
    "SACPolicy",
    "ScriptedPolicy",
    "WorldParams",
    "fly_scripted",
    "landing_rates",
    "make_policy",
    "run_episode",
    "sweep",
]
