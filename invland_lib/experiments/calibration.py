"""MuJoCo's contact settings calibrated against ODE (issue 22 item 4, docs/reference.md §11.4).

The objective is agreement with ODE only: the share of scripted landings of a calibration set
(:data:`CALIBRATION_V` x :data:`CALIBRATION_PHI`, :data:`CALIBRATION_TRIALS` each, domain
randomization on, the ``authors_gazebo`` preset) that MuJoCo classes as ODE does, with the same
trial seeds (:func:`~invland_lib.experiments.engines.landing_agreement`; a diverged landing agrees
with nothing). No landing-map trend enters it, and the robot's values are left as they are: only
:class:`~invland_lib.sim.params.MujocoContact` is searched (:func:`suggest_contact`), by Optuna's
TPE sampler from a fixed seed, with the bundle's own setting as the first trial.

ODE's outcomes on the calibration set are flown once and stored (:func:`ode_reference`). The
chosen setting goes to the committed table of named settings (``invland_lib/sim/contacts.yaml``,
as ``"ode_calibrated"``) with its provenance, and :func:`heldout_runs` measures it on held-out
cells (other cells, another seed, 20 trials) beside ODE against itself under a 1e-9 s change of
the launch distance (about a nanometre: the ceiling the chaos of the post-impact phase leaves).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import pandas as pd

from invland_lib.envs.presets import sweep_preset
from invland_lib.experiments.engines import PRESET, agreement_summary, fly_runs, runs_table, scripted_policy
from invland_lib.sim.contacts import CONTACTS_FILE, contact_record, mujoco_contact, named_contacts, write_named_contact
from invland_lib.sim.params import MUJOCO_CONES, MUJOCO_SOLVERS, MujocoContact

CALIBRATION_V = (1.6, 1.9, 2.3, 2.8, 3.3)
CALIBRATION_PHI = (35.0, 55.0, 70.0, 85.0)
CALIBRATION_TRIALS = 10
CALIBRATION_SEED = 11
# Held out: other cells (nine of them slow and steep), another seed, 20 trials per cell.
HELDOUT_V = (1.5, 1.8, 2.0, 2.5, 3.1)
HELDOUT_PHI = (40.0, 60.0, 75.0, 90.0)
HELDOUT_TRIALS = 20
HELDOUT_SEED = 12
CALIBRATED_NAME = "ode_calibrated"
#: ODE's own ceiling: the same landings launched 1e-9 s further off (tau0), i.e. 1-4 nm; and, as a
#: physical scale beside it, 1e-4 s (0.1-0.35 mm, well inside any real launch's spread).
PERTURBATION_TAU0_S = 1e-9
PHYSICAL_PERTURBATION_TAU0_S = 1e-4
SEARCH_SEED = 0


def perturbed_ode_run(preset: str = PRESET, dtau0_s: float = PERTURBATION_TAU0_S) -> dict[str, Any]:
    """The ODE run of the ceiling: the preset's sweep launch distance plus ``dtau0_s`` (1e-9 s)."""
    tau0 = sweep_preset(preset)["env"].get("tau0_s", 0.4)
    return {"engine": "ode", "tau0_s": tau0 + dtau0_s}


def suggest_contact(trial) -> MujocoContact:
    """One candidate :class:`MujocoContact` from an Optuna ``trial``: the solver, the cone,
    impratio, noslip iterations, a solref (time constant, damping ratio) for each contact pair
    (pads, boxes, leg rods) and for the pad's pin, and one solimp for every contact. Time
    constants start at 2 physics steps (MuJoCo's own floor for a stable constraint)."""

    def ref(part: str) -> tuple[float, float]:
        return (
            trial.suggest_float(f"timeconst_{part}", 0.002, 0.03, log=True),
            trial.suggest_float(f"dampratio_{part}", 0.2, 2.0, log=True),
        )

    dmin = trial.suggest_float("solimp_dmin", 0.5, 0.99)
    dmax = dmin + (0.9999 - dmin) * trial.suggest_float("solimp_dmax_frac", 0.0, 1.0)
    imp = (dmin, dmax, trial.suggest_float("solimp_width_m", 1e-4, 1e-2, log=True), 0.5, 2.0)
    return MujocoContact(
        solver=trial.suggest_categorical("solver", list(MUJOCO_SOLVERS)),
        iterations=trial.suggest_categorical("iterations", [10, 50]),
        cone=trial.suggest_categorical("cone", list(MUJOCO_CONES)),
        impratio=trial.suggest_float("impratio", 1.0, 100.0, log=True),
        noslip_iterations=trial.suggest_categorical("noslip_iterations", [0, 10]),
        solref_pad=ref("pad"),
        solref_box=ref("box"),
        solref_leg=ref("leg"),
        solref_velcro=ref("velcro"),
        solimp_pad=imp,
        solimp_box=imp,
        solimp_leg=imp,
    )


def default_trial_params() -> dict[str, Any]:
    """The bundle's own :class:`MujocoContact` as :func:`suggest_contact` parameters (the first trial)."""
    d = MujocoContact()
    params: dict[str, Any] = {
        "solver": d.solver,
        "iterations": d.iterations,
        "cone": d.cone,
        "impratio": d.impratio,
        "noslip_iterations": d.noslip_iterations,
        "solimp_dmin": d.solimp_pad[0],
        "solimp_dmax_frac": (d.solimp_pad[1] - d.solimp_pad[0]) / (0.9999 - d.solimp_pad[0]),
        "solimp_width_m": d.solimp_pad[2],
    }
    for part in ("pad", "box", "leg", "velcro"):
        params[f"timeconst_{part}"], params[f"dampratio_{part}"] = getattr(d, f"solref_{part}")
    return params


def ode_reference(
    path: str | Path, workers: int | None = None, progress: bool = False, preset: str = PRESET
) -> pd.DataFrame:
    """ODE's scripted landings on the calibration set, flown once and stored at ``path``."""
    return runs_table(
        "scripted_drawn",
        {"ode": {"engine": "ode"}},
        path,
        CALIBRATION_V,
        CALIBRATION_PHI,
        CALIBRATION_TRIALS,
        CALIBRATION_SEED,
        preset,
        workers,
        progress,
    )


def contact_agreement(
    contact: MujocoContact,
    reference: pd.DataFrame,
    workers: int | None = None,
    preset: str = PRESET,
    seed: int = CALIBRATION_SEED,
) -> tuple[float, float]:
    """(per-landing agreement with ``reference``'s ODE run, landings that diverged) of MuJoCo with
    ``contact`` on the reference's cells and trials, flown with sweep ``seed`` (the reference's)."""
    v = sorted(reference["v_mps"].unique())
    phi = sorted(reference["phi_deg"].unique())
    trials = int(reference["trial"].max()) + 1
    run = {"engine": "mujoco", "contact": contact_record(contact)}
    flown = fly_runs(scripted_policy(), {"candidate": run}, v, phi, trials, seed, preset, workers)
    both = pd.concat([reference[reference["run"] == "ode"], flown], ignore_index=True)
    s = agreement_summary(both, "ode", "candidate")
    return s["per_landing_agreement"], s["n_diverged"]


def calibrate_contact(
    reference: pd.DataFrame,
    n_trials: int = 40,
    workers: int | None = None,
    seed: int = SEARCH_SEED,
    preset: str = PRESET,
    progress: bool = False,
    sweep_seed: int = CALIBRATION_SEED,
) -> tuple[MujocoContact, pd.DataFrame]:
    """Optuna's search (TPE, seeded; the bundle's setting first) for the :class:`MujocoContact`
    whose landings agree best with ``reference`` (:func:`ode_reference`). Returns the best setting
    and one row per search trial (its parameters, agreement and diverged landings)."""
    from invland_lib.extras import require

    optuna = require("optuna", "the contact calibration")
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    if not isinstance(n_trials, int) or n_trials < 1:
        raise ValueError(f"n_trials must be a positive int, got {n_trials!r}")
    study = optuna.create_study(direction="maximize", sampler=optuna.samplers.TPESampler(seed=seed))
    study.enqueue_trial(default_trial_params())
    rows = []

    def objective(trial) -> float:
        contact = suggest_contact(trial)
        agreement, diverged = contact_agreement(contact, reference, workers, preset, sweep_seed)
        rows.append({"trial": trial.number, **trial.params, "agreement": agreement, "n_diverged": diverged})
        if progress:
            print(f"trial {trial.number}: agreement {agreement:.3f}, diverged {diverged:g}", flush=True)
        return agreement

    study.optimize(objective, n_trials=n_trials)
    best = study.best_trial
    return suggest_contact(optuna.trial.FixedTrial(best.params)), pd.DataFrame(rows)


def save_calibration(
    contact: MujocoContact,
    search: pd.DataFrame,
    search_path: str | Path,
    contacts_path: str | Path = CONTACTS_FILE,
    name: str = CALIBRATED_NAME,
) -> Path:
    """Write the search's trials to ``search_path`` and ``contact`` to the named settings' table
    with its provenance (the calibration set, the search, its best and the default's agreement)."""
    from invland_lib.provenance import code_digest, provenance, utc_now, write_parquet_atomic

    config = {
        "calibration_v": list(CALIBRATION_V),
        "calibration_phi": list(CALIBRATION_PHI),
        "trials_per_cell": CALIBRATION_TRIALS,
        "sweep_seed": CALIBRATION_SEED,
        "preset": PRESET,
        "policy": scripted_policy().describe(),
        "search": "optuna TPE",
        "search_seed": SEARCH_SEED,
        "n_search_trials": len(search),
    }
    write_parquet_atomic(search, search_path, provenance(config, [SEARCH_SEED], kind="contact_calibration"))
    best = search.loc[search["agreement"].idxmax()]
    record = {
        **config,
        "objective": "per-landing agreement with the ODE engine (diverged = disagreement)",
        "agreement": float(best["agreement"]),
        "default_agreement": float(search.iloc[0]["agreement"]),
        "date_utc": utc_now(),
        "code_digest": code_digest("experiments"),
        "search_table": Path(search_path).name,
    }
    return write_named_contact(name, contact, record, contacts_path)


def heldout_runs(preset: str = PRESET, contact: str | Mapping[str, Any] | None = CALIBRATED_NAME) -> dict[str, dict]:
    """The held-out comparison's runs: ODE, ODE perturbed (:func:`perturbed_ode_run`: 1e-9 s, and
    1e-4 s as a physical scale), MuJoCo with
    the bundle's contacts and, when ``contact`` is given (a name: when the table has it), MuJoCo
    with it (its values, not its name, so a stored table stays tied to the values it flew)."""
    runs = {
        "ode": {"engine": "ode"},
        "ode_perturbed": perturbed_ode_run(preset),
        "ode_perturbed_0.1ms": perturbed_ode_run(preset, PHYSICAL_PERTURBATION_TAU0_S),
        "mujoco": {"engine": "mujoco", "contact": "default"},
    }
    if contact is not None and (not isinstance(contact, str) or contact in named_contacts()):
        runs["mujoco_calibrated"] = {"engine": "mujoco", "contact": contact_record(mujoco_contact(contact))}
    return runs


def heldout_table(
    path: str | Path,
    workers: int | None = None,
    progress: bool = False,
    preset: str = PRESET,
    contact: str | Mapping[str, Any] | None = CALIBRATED_NAME,
    v_values: Iterable[float] = HELDOUT_V,
    phi_values: Iterable[float] = HELDOUT_PHI,
    trials: int = HELDOUT_TRIALS,
) -> pd.DataFrame:
    """The held-out trials (:func:`heldout_runs`; by default :data:`HELDOUT_V` x
    :data:`HELDOUT_PHI`, :data:`HELDOUT_TRIALS` per cell, sweep seed :data:`HELDOUT_SEED`),
    flown or read back from ``path``."""
    return runs_table(
        "scripted_drawn",
        heldout_runs(preset, contact),
        path,
        v_values,
        phi_values,
        trials,
        HELDOUT_SEED,
        preset,
        workers,
        progress,
    )


def heldout_summary(trials: pd.DataFrame, reference: str = "ode") -> pd.DataFrame:
    """Every other run of ``trials`` against ``reference``: :func:`agreement_summary` per run, and
    whether it meets issue 22's bar (0.8 of cells within 0.15, the corner within 0.1)."""
    rows = []
    for name in trials["run"].unique():
        if name == reference:
            continue
        s = agreement_summary(trials, reference, name)
        meets = s["cells_within"] >= 0.8 and (
            math.isnan(s["slow_steep_difference"]) or abs(s["slow_steep_difference"]) <= 0.1
        )
        rows.append({"reference": reference, "run": name, **s, "meets_bar": bool(meets)})
    return pd.DataFrame(rows)


__all__ = [
    "CALIBRATED_NAME",
    "calibrate_contact",
    "contact_agreement",
    "default_trial_params",
    "heldout_summary",
    "heldout_table",
    "ode_reference",
    "save_calibration",
    "suggest_contact",
]
