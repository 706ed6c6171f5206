# Pipeline profiles of `make reproduce` (PROFILE=NAME, the workflow in workflow/): which train config
# to train (a name from invland_lib/learn/configs/), how big a sweep, how many baseline episodes.
# A profile also names the outputs (data/*_<profile>.parquet, figures/*_<profile>.png).
# quick: finishes in minutes on 2 cores and still shows the paper's shapes. Its maps take every
# other V and phi of the paper's 21 x 17 grid (11 x 9 cells) with the authors' 20 trials per cell
# (docs/reference.md §9.2): a cell's rate is as fine as theirs, where 10 trials on the full grid
# left cells at exactly 0 or 1 by chance alone, and the sweeps cost half as much.
# paper: 5 seeds x the paper's episode counts, the full grid with 30 trials per cell.
# no_dr: the robustness study's arm without domain randomization (train config no_dr), trained with
# the same seeds as the train config (its DR arm) and beside them in one batch.
# ablation: notebook 09's grid (n_v x n_phi over the paper's V and phi ranges) and trials per cell,
# the same in every variant. quick: a coarse 5 x 5 grid (V = 1.5, 2.0, ..., 3.5 m/s; phi = 30, 45,
# ..., 90 deg keeps the phi = 30 column, the slow-shallow band at 45 and the steep columns) with
# 20 trials, to keep the simulated variants (ablation.variants(), for each of two policies) to
# a few minutes on 2 cores; paper: an 11 x 9 grid, 20 trials.
# twin: notebook 04's latency sweep of the simulated hardware twin (invland_lib.experiments.twin): the
# latencies (whole 10 ms mocap periods) and the trials per feasible condition at each.
quick:
  train_config: quick          # 2 seeds x 3000 episodes
  no_dr: {seeds: [0, 1], episodes: 3000}  # the robustness study's other arm: the DR arm's seeds
  sweep: {n_v: 11, n_phi: 9, trials: 20, seed: 0}
  baseline_episodes: 400
  # 100 approaches per level and policy: a four-leg rate to within +-0.1 at worst (95 % Wilson, at 0.5)
  robustness: {n_episodes: 100}
  # EPHE and PGPE at each cell of a coarse 6 x 5 grid, one run per cell (about a minute on 2 cores)
  per_condition: {n_v: 6, n_phi: 5, runs: [0], eval_landings: 20, max_episodes: 15, results: ""}
  # the committed results of studies/legs_small.yaml (rendered, not retrained)
  legs: {results: data/studies/legs_small/results.parquet}
  ablation: {n_v: 5, n_phi: 5, trials: 20, seed: 0}
  # notebook 04: the hardware twin's latency sweep (0-30 ms, its 10 ms mocap grid) at every feasible
  # cell of its coarse grid (38 cells): 4 x 3 x 38 = 456 simulated trials, about half a minute on one core
  twin: {latencies_ms: [0, 10, 20, 30], trials_per_condition: 3}
  # notebook 12: scripted flips and the authors_gazebo policy in MuJoCo, ODE and calibrated MuJoCo on the
  # quick grid (11 x 9, 20 trials; ODE costs ~5x MuJoCo), and the calibration's held-out cells
  engines: {n_v: 11, n_phi: 9, trials: 20, heldout_v: [1.5, 1.8, 2.0, 2.5, 3.1], heldout_phi: [40.0, 60.0, 75.0, 90.0], heldout_trials: 20}
  # notebook 13: the surfaces policy and the ceiling-only one on a coarse 6 x 5 grid x 10 trials at
  # seven surface angles from the wall to the ceiling (2 x 7 x 300 = 4200 landings, a minute or two
  # on 2 cores), and the committed leg search (studies/leg_search.yaml, rendered, not rerun)
  surfaces: {n_v: 6, n_phi: 5, trials: 10, seed: 0, angles: [90, 105, 120, 135, 150, 165, 180], leg_search: data/studies/leg_search/results.parquet}
paper:
  train_config: paper          # 5 seeds x 7000 episodes
  no_dr: {seeds: [0, 1, 2, 3, 4], episodes: 7000}
  sweep: {n_v: 21, n_phi: 17, trials: 30, seed: 0}
  baseline_episodes: 2000
  robustness: {n_episodes: 600}
  # 11 x 9 cells with the authors' three runs each; the full 21 x 17 grid (studies/per_condition.yaml,
  # run with `invland study`) can be given in results instead
  per_condition: {n_v: 11, n_phi: 9, runs: [0, 1, 2], eval_landings: 20, max_episodes: 15, results: ""}
  # the committed reduced study until studies/legs.yaml has been run (then its results.parquet)
  legs: {results: data/studies/legs_small/results.parquet}
  ablation: {n_v: 11, n_phi: 9, trials: 20, seed: 0}  # the full grid would take about half an hour
  twin: {latencies_ms: [0, 10, 20, 30], trials_per_condition: 5}
  # notebook 12: scripted flips and the authors_gazebo policy in MuJoCo, ODE and calibrated MuJoCo on the
  # quick grid in both profiles (11 x 9, 20 trials; ODE costs ~5x MuJoCo), and the calibration's held-out cells
  engines: {n_v: 11, n_phi: 9, trials: 20, heldout_v: [1.5, 1.8, 2.0, 2.5, 3.1], heldout_phi: [40.0, 60.0, 75.0, 90.0], heldout_trials: 20}
  surfaces: {n_v: 11, n_phi: 9, trials: 20, seed: 0, angles: [90, 105, 120, 135, 150, 165, 180], leg_search: data/studies/leg_search/results.parquet}
