# The landing-gear study: SAC trained and swept with each of the six gear designs of
# docs/reference.md §1 (NL is the paper's), three seeds each, under the paper preset.
# Run: invland study studies/legs.yaml   (invland study studies/legs.yaml --dry-run lists the tasks)
name: legs
description: SAC with each landing gear (NL, NS, WL, WS, XNL, XNS), 3 seeds, paper preset, swept over the Fig. 4a grid
grid:
  preset: [paper]
  gear: [NL, NS, WL, WS, XNL, XNS]
  seed: [0, 1, 2]
  method: [sac]
sac:
  config: paper        # invland_lib/learn/configs/paper.yaml: the authors' SAC settings (docs/reference.md §7)
  episodes: 3000       # runs converged within about 3000 episodes (docs/reference.md §8.1)
sweep:                 # the Fig. 4a grid and the paper's 30 trials per cell (docs/reference.md §8.3)
  v: {min: 1.5, max: 3.5, n: 21}
  phi: {min: 30.0, max: 90.0, n: 17}
  trials: 30
  seed: 0
