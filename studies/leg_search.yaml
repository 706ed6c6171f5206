# Legs by search (issue 26 item 4): an Optuna search over continuous landing gears within the
# bounds of docs/reference.md §1.1 (leg angle, leg length, hip stiffness), each trial a short
# policy trained over 90-180 deg surfaces (train config surfaces_quick) and swept over a coarse
# 6 x 5 grid x 10 trials at 90, 135 and 180 deg; the objective is the grid-mean four-leg rate at
# 135 deg. The six presets of docs/reference.md §1 are its first trials, with the same training,
# so the searched designs compare with them at equal budget. This is the quick budget: 8 trials
# (the presets and two proposals), two at a time.
# Run: invland study studies/leg_search.yaml   (--address HOST:PORT for a Ray cluster)
# The results tables are also written to data/studies/leg_search/ (rendered by notebooks/13_surfaces.ipynb).
name: leg_search
description: Optuna (TPE) over leg angle, leg length and hip stiffness; 1500 episodes over 90-180 deg surfaces per trial, objective the four-leg rate at 135 deg
out: runs/studies/leg_search
results: data/studies/leg_search
search:
  trials: 8
  batch: 2
  sampler_seed: 0
  presets: [NL, NS, WL, WS, XNL, XNS]
  target_surface_deg: 135
train:
  config: surfaces_quick
  episodes: 1500
  seed: 0
sweep:
  v: {min: 1.5, max: 3.5, n: 6}
  phi: {min: 30.0, max: 90.0, n: 5}
  trials: 10
  seed: 0
  surfaces: [90, 135, 180]
