# Small enough for `make reproduce` in minutes on 2 cores; same SAC settings as the paper.
name: quick
description: the paper's SAC settings, 2 seeds of 3000 episodes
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
  # the reward follows the preset: paper (Eq. (6)) by default, authors_code under authors_gazebo
