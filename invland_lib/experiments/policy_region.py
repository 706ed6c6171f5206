"""The policy region of Fig. 6 (docs/reference.md §8.5): the trigger head of a policy evaluated on a
(D_ceil, theta_x, tau) grid of observations, and the trigger boundary read off it."""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np
import pandas as pd

from invland_lib.envs.landing_env import TRIGGER_THRESHOLD


def trigger_fields(policy, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Per observation row (tau, theta_x, D_ceil): the trigger probability, the mean a_Trg and the threshold.

    For a policy without Gaussian heads (e.g. the scripted one) the probability is 1 where its action
    crosses the threshold and 0 elsewhere, and the "mean" is that action.
    """
    threshold = float(getattr(policy, "trigger_threshold", TRIGGER_THRESHOLD))
    if hasattr(policy, "trigger_probability") and hasattr(policy, "mean_action"):
        return (
            np.asarray(policy.trigger_probability(obs), dtype=float),
            np.asarray(policy.mean_action(obs), dtype=float)[..., 0],
            threshold,
        )
    # A policy without Gaussian heads (e.g. the scripted one): probability = its action crosses.
    acts = np.array([policy.act(o.astype(np.float32), np.random.default_rng(0)) for o in obs], dtype=float)
    return (acts[:, 0] >= threshold).astype(float), acts[:, 0], threshold


def policy_region_grid(
    policy,
    d_ceil_values: Iterable[float],
    tau_range: tuple[float, float] = (0.0, 0.5),
    theta_x_range: tuple[float, float] = (0.0, 15.0),
    n_tau: int = 51,
    n_theta: int = 61,
) -> pd.DataFrame:
    """The trigger head on a (D_ceil, theta_x, tau) grid: one row per point.

    Columns ``d_ceil_m, theta_x_per_s, tau_s, p_trigger`` (probability that one step's sampled
    a_Trg crosses the threshold), ``mean_trg`` (the mean action tanh(mu_Trg)) and ``threshold``.
    """
    d = np.asarray([float(x) for x in d_ceil_values])
    th = np.linspace(float(theta_x_range[0]), float(theta_x_range[1]), n_theta)
    ta = np.linspace(float(tau_range[0]), float(tau_range[1]), n_tau)
    D, TH, TA = np.meshgrid(d, th, ta, indexing="ij")
    obs = np.stack([TA.ravel(), TH.ravel(), D.ravel()], axis=1)
    prob, mean_trg, threshold = trigger_fields(policy, obs)
    return pd.DataFrame(
        {
            "d_ceil_m": D.ravel(),
            "theta_x_per_s": TH.ravel(),
            "tau_s": TA.ravel(),
            "p_trigger": prob,
            "mean_trg": mean_trg,
            "threshold": threshold,
        }
    )


def trigger_boundary_tau(region: pd.DataFrame) -> pd.DataFrame:
    """Per (D_ceil, theta_x) column of a policy-region grid: the largest tau at which the mean
    trigger action reaches the threshold (where an approach, tau falling, first triggers).

    ``region`` has columns ``d_ceil_m, theta_x_per_s, tau_s, mean_trg, threshold``. Columns with
    no trigger get NaN.
    """
    rows = []
    for (d, th), grp in region.groupby(["d_ceil_m", "theta_x_per_s"], sort=True):
        hit = grp[grp["mean_trg"] >= grp["threshold"]]
        rows.append(
            {"d_ceil_m": d, "theta_x_per_s": th, "boundary_tau_s": float(hit["tau_s"].max()) if len(hit) else math.nan}
        )
    return pd.DataFrame(rows)
