"""Experiments: each study the paper or this bundle runs on top of the evaluation layer, returning
tables: robustness to noise and model mismatch, the preset ablation and the reach limit, sample
efficiency against the per-condition baselines, leg designs and the leg search, physics engines
and the contact calibration, surfaces, the hardware twin, and studies on Ray.

May import: ``invland_lib.eval``, ``invland_lib.hardware``, ``invland_lib.learn``, ``invland_lib.envs``,
``invland_lib.sim`` and the common modules; never ``report``, the pipeline or the CLI.
"""
