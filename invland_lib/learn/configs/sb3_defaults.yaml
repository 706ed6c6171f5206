# Plain SB3 SAC (no speed-ups), the authors' settings: the reference for the speed benchmark.
name: sb3_defaults
description: plain stable_baselines3.SAC with the authors' settings
algo: sac
episodes: 3000
seeds: [0]
sac:
  gamma: 0.999
  learning_rate: 0.002
  net_arch: [12, 12]
env:
  domain_randomization: true
