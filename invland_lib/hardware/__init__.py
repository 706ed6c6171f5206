"""Layer 5, the real robot: trial logs, the hardware twin, and export to the Crazyflie.

May import: every layer below it (``analysis``, ``learn``, ``envs``, ``sim``) and the common modules;
never the CLI.

Offers: the trial-log schema and loader (``trials``), :class:`HardwareTwinEnv`,
:class:`TwinConfig` and :func:`twin_trials` (``twin``), and :func:`export_policy` (``export``: a C
header and ONNX).
"""
