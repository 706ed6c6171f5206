# Named MuJoCo contact settings (invland_lib/sim/contacts.py, docs/reference.md §11.4).
ode_calibrated:
  provenance:
    agreement: 0.93
    calibration_phi:
    - 35.0
    - 55.0
    - 70.0
    - 85.0
    calibration_v:
    - 1.6
    - 1.9
    - 2.3
    - 2.8
    - 3.3
    code_digest: 12baedea00d35059
    date_utc: '2026-12-18T11:42:42Z'
    default_agreement: 0.88
    n_search_trials: 40
    objective: per-landing agreement with the ODE engine (diverged = disagreement)
    policy:
      my_range_nmm:
      - 6.0
      - 8.0
      policy: scripted_drawn
      tau_range_s:
      - 0.2
      - 0.26
    preset: authors_gazebo
    search: optuna TPE
    search_seed: 0
    search_table: engines_calibration_search.parquet
    sweep_seed: 11
    trials_per_cell: 10
  settings:
    cone: pyramidal
    impratio: 1.3557016610650496
    iterations: 10
    noslip_iterations: 0
    solimp_box:
    - 0.9009345656171746
    - 0.9529036749755831
    - 0.0009300719957940943
    - 0.5
    - 2.0
    solimp_leg:
    - 0.9009345656171746
    - 0.9529036749755831
    - 0.0009300719957940943
    - 0.5
    - 2.0
    solimp_pad:
    - 0.9009345656171746
    - 0.9529036749755831
    - 0.0009300719957940943
    - 0.5
    - 2.0
    solref_box:
    - 0.01528412473830458
    - 1.1563979091515597
    solref_leg:
    - 0.0097291241229541
    - 0.9726901609858224
    solref_pad:
    - 0.004932294112075531
    - 1.7697748468709058
    solref_velcro:
    - 0.009795701075887203
    - 0.3655414574971874
    solver: Newton
