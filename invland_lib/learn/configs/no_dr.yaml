# As the paper, but without domain randomization: for the robustness study.
name: no_dr
description: the paper's settings with domain randomization off
algo: fast_sac
episodes: 3000
seeds: [0, 1]
sac:
  gamma: 0.999
  learning_rate: 0.002
  net_arch: [12, 12]
env:
  domain_randomization: false
