# Training over surfaces (docs/reference.md §3.1): the quick config's SAC settings and run length,
# with each episode's surface inclination drawn uniformly from 90 deg (a wall) to 180 deg (the
# paper's ceiling), after V and phi, from the env's seeded stream. The shipped policy
# pretrained:surfaces is this config's chosen seed.
name: surfaces_quick
description: the paper's SAC settings over surfaces drawn from 90-180 deg, 2 seeds of 3000 episodes
algo: fast_sac
episodes: 3000
seeds: [0, 1]
checkpoint_every: 500
sac:
  gamma: 0.999
  learning_rate: 0.002
  net_arch: [12, 12]
env:
  domain_randomization: true
  surface_angle_range_deg: [90.0, 180.0]
