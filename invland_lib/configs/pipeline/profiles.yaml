# `make reproduce` profiles: which training config, how big a sweep, which notebooks.
# quick: finishes in minutes on 2 cores and still shows the paper's shapes.
# paper: 5 seeds x the paper's episode counts, the full grid with 30 trials per cell.
quick:
  train_config: quick
  sweep: {n_v: 21, n_phi: 17, trials: 10, seed: 0}
  baseline_episodes: 400
paper:
  train_config: paper
  sweep: {n_v: 21, n_phi: 17, trials: 30, seed: 0}
  baseline_episodes: 2000
