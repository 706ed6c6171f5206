"""The engine interface changed nothing in MuJoCo: outcomes and env rollouts equal, bit for bit,
to those recorded before it (tests/data/mujoco_reference.json).

Regenerate the record only for a deliberate change of the MuJoCo physics:
``python tests/sim/test_engine_parity.py --write``.
"""

import json
import math
import sys
from pathlib import Path

import numpy as np

from invland_lib.envs.landing_env import InvertedLandingEnv
from invland_lib.envs.presets import inferred_option, preset_kwargs
from invland_lib.eval.sweep import run_episode
from invland_lib.learn.policies import RandomPolicy, ScriptedPolicy
from invland_lib.sim.simulator import fly_scripted

REFERENCE = Path(__file__).resolve().parents[1] / "data" / "mujoco_reference.json"
PRESETS = ("paper", "authors_gazebo")
# The record was made when authors_gazebo still flew the velocity hold with the inferred approach
# pitch and MuJoCo's default contacts; the preset has since moved the pitch (and that approach) to
# an option of its own (presets.INFERRED_OPTIONS) and taken the authors' controller and the
# ODE-calibrated contacts, so the record flies the option and the default contacts.
RECORDED_OPTIONS = {"paper": {}, "authors_gazebo": {**inferred_option("approach pitch"), "contact": "default"}}


def _landings() -> list[tuple[float, float, float, float, int]]:
    """15 seeded scripted landings per preset: (V m/s, phi deg, trigger tau s, My N mm, seed)."""
    rng = np.random.default_rng(2024)
    return [
        (
            float(rng.uniform(1.5, 3.5)),
            float(rng.uniform(30.0, 90.0)),
            float(rng.uniform(0.17, 0.28)),
            float(rng.uniform(5.0, 8.0)),
            int(rng.integers(2**31 - 1)),
        )
        for _ in range(15)
    ]


def _plain(x):
    """JSON-ready: numpy scalars and arrays as Python numbers and lists (floats round-trip exactly)."""
    if isinstance(x, dict):
        return {k: _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple, np.ndarray)):
        return [_plain(v) for v in x]
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        return float(x)
    return x


def record() -> dict:
    out: dict = {}
    for preset in PRESETS:
        env = InvertedLandingEnv(**preset_kwargs(preset, **RECORDED_OPTIONS[preset], domain_randomization=True))
        out[f"{preset}/scripted"] = [
            fly_scripted(env.sim, v, phi, tau, my, seed=seed).as_dict() for v, phi, tau, my, seed in _landings()
        ]
        rollouts = []
        for k, policy in enumerate([ScriptedPolicy(tau_trigger_s=0.22, my_nmm=7.8)] * 4 + [RandomPolicy()] * 4):
            info, traj = run_episode(env, policy, seed=100 + k, record=True)
            rollouts.append({"info": info, "trajectory": traj.to_dict(orient="list")})
        out[f"{preset}/env"] = rollouts
    return _plain(out)


def _same(a, b, where="") -> list[str]:
    if isinstance(a, dict):
        if not isinstance(b, dict) or a.keys() != b.keys():
            return [f"{where}: keys differ"]
        return [d for k in a for d in _same(a[k], b[k], f"{where}/{k}")]
    if isinstance(a, list):
        if not isinstance(b, list) or len(a) != len(b):
            return [f"{where}: lengths differ"]
        return [d for i, (x, y) in enumerate(zip(a, b)) for d in _same(x, y, f"{where}[{i}]")]
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return []
    return [] if a == b else [f"{where}: {a!r} != {b!r}"]


def test_mujoco_outcomes_equal_the_record():
    """30 scripted landings and 16 env rollouts (both presets, domain randomization on): every
    outcome field, info entry and observation equal to the record, bit for bit."""
    stored = json.loads(REFERENCE.read_text())
    now = json.loads(json.dumps(record()))  # the same JSON round trip as the record
    # Keys added since the record (new outcome fields) are not part of the comparison.
    for key, runs in now.items():
        for run, old in zip(runs, stored[key]):
            for rec, ref in ((run, old), (run.get("info", {}), old.get("info", {}))):
                for extra in set(rec) - set(ref):
                    rec.pop(extra)
                if "outcome" in rec:
                    for extra in set(rec["outcome"]) - set(ref["outcome"]):
                        rec["outcome"].pop(extra)
    differ = _same(stored, now)
    assert differ == [], f"{len(differ)} values differ; first: {differ[:5]}"
    # The record spans outcomes, so equality means something.
    pads = {o["pads_attached"] for o in stored["paper/scripted"] + stored["authors_gazebo/scripted"]}
    assert {0, 4} <= pads or len(pads) >= 3, pads


if __name__ == "__main__":
    if "--write" in sys.argv:
        REFERENCE.parent.mkdir(exist_ok=True)
        REFERENCE.write_text(json.dumps(record(), indent=None, separators=(",", ":")))
        print(f"wrote {REFERENCE}")
