# A small per-condition study (3 x 3 cells, one run each) to try the pipeline in about a minute
# on 2 cores; studies/per_condition.yaml is the full grid.
name: per_condition_small
description: EPHE and PGPE on a 3 x 3 grid (V 1.5, 2.5, 3.5 m/s; phi 30, 60, 90 deg), one run per cell
grid:
  preset: [paper]
  gear: [NL]
  seed: [0]
  method: [ephe, pgpe]
per_condition:
  v: [1.5, 2.5, 3.5]
  phi: [30.0, 60.0, 90.0]
  eval_landings: 20
  max_episodes: 15
