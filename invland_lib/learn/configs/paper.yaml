# The paper's configuration (docs/reference.md §7: SB3 SAC with the authors' settings,
# domain randomization on, the paper's reward, V ~ U[1.5, 3.5] m/s, phi ~ U[30, 90] deg.
name: paper
description: authors' SAC settings; 5 seeds of 7000 episodes (their runs were 6,900-8,700)
algo: fast_sac
episodes: 7000
seeds: [0, 1, 2, 3, 4]
checkpoint_every: 500
sac:
  gamma: 0.999
  learning_rate: 0.002
  net_arch: [12, 12]
  learning_starts: 100
  batch_size: 256
  buffer_size: 1000000
env:
  domain_randomization: true
  # the reward follows the preset: paper (Eq. (6)) by default, authors_code under authors_gazebo
