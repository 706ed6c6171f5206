# A reduced landing-gear study whose results are committed (data/studies/legs_small/) and rendered
# by notebooks/11_leg_designs.ipynb: the six gears of docs/reference.md §1, three seeds, 3000
# episodes of the quick train config (the paper's SAC settings, as studies/legs.yaml), each policy
# swept over a coarse 11 x 9 grid with 10 trials per cell (studies/legs.yaml: 21 x 17 x 30, §8.3).
# Run: invland study studies/legs_small.yaml
name: legs_small
description: SAC with each landing gear, 3 seeds x 3000 episodes (quick config), swept over an 11 x 9 grid x 10 trials
grid:
  preset: [paper]
  gear: [NL, NS, WL, WS, XNL, XNS]
  seed: [0, 1, 2]
  method: [sac]
sac:
  config: quick
  episodes: 3000
  checkpoint_every: 500
sweep:
  v: {min: 1.5, max: 3.5, n: 11}
  phi: {min: 30.0, max: 90.0, n: 9}
  trials: 10
  seed: 0
