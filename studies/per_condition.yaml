# The per-condition baselines behind the paper's efficiency claim (docs/reference.md §8.6, §13):
# EPHE as the authors ran it, and PGPE (evotorch) on the same problem, one run per cell and seed.
# Seeds 0, 1, 2 are the authors' three runs per cell (start thresholds 0.18, 0.22, 0.24 s).
# Run: invland study studies/per_condition.yaml   (--dry-run lists the tasks)
name: per_condition
description: EPHE and PGPE at every cell of the Fig. 4a grid, three runs per cell
grid:
  preset: [paper]
  optional_preset: [authors_gazebo]   # included where the preset is defined
  gear: [NL]
  seed: [0, 1, 2]
  method: [ephe, pgpe]
per_condition:
  v: {min: 1.5, max: 3.5, n: 21}      # docs/reference.md §8.3
  phi: {min: 30.0, max: 90.0, n: 17}
  eval_landings: 20                   # landings with the final policy, for its four-leg rate
  max_episodes: 15                    # docs/reference.md §13
