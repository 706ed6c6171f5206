"""Calibrate MuJoCo's contact settings against the ODE engine (issue 22 item 4, docs/reference.md §11.4).

Flies ODE's scripted landings on the calibration set once (``data/engines_calibration_ode.parquet``,
read back on a rerun), runs the Optuna search (:func:`invland_lib.experiments.calibration.calibrate_contact`:
the objective is per-landing agreement with ODE, never a landing-map trend), writes its trials to
``data/engines_calibration_search.parquet`` and the chosen setting, as ``"ode_calibrated"``, with its
provenance to ``invland_lib/sim/contacts.yaml``. Then flies the held-out cells
(``data/engines_heldout_trials_quick.parquet``) and prints their summary.

About 200 ODE landings and n_trials x 200 MuJoCo landings: some 15 CPU-minutes at 40 trials.

Usage: ``python scripts/calibrate_contacts.py [--trials 40] [--workers 2]`` (needs ``invland[calibrate]``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from invland_lib.experiments import calibration as C

DATA = Path(__file__).resolve().parent.parent / "data"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=40, help="Optuna trials (the first is the bundle's setting)")
    ap.add_argument("--workers", type=int, default=2, help="processes flying the landings")
    args = ap.parse_args(argv)
    reference = C.ode_reference(DATA / "engines_calibration_ode.parquet", workers=args.workers)
    contact, search = C.calibrate_contact(reference, n_trials=args.trials, workers=args.workers, progress=True)
    print("wrote", C.save_calibration(contact, search, DATA / "engines_calibration_search.parquet"))
    heldout = C.heldout_table(DATA / "engines_heldout_trials_quick.parquet", workers=args.workers)
    print(C.heldout_summary(heldout).round(3).to_string())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
