# The notebooks, executed with papermill into reports/<profile>/ and rendered to HTML (pipeline.notebook).
# Each one's inputs are the tables and policies it reads; its outputs, the tables it writes.
NOTEBOOK_INPUTS = {
    "01_reward_convergence": [f"{RUNS}/paper.trained.json", data(f"baselines_{P}.json")],
    "03_landing_rates": [
        f"{RUNS}/paper.chosen.json",
        tables("landing_rates.parquet"),
        tables("landing_trials.parquet"),
        tables("landing_rates.parquet", "authors_gazebo"),
    ],
    "04_experiment_comparison": [f"{RUNS}/paper.chosen.json", tables("landing_rates.parquet")],
    "06_policy_region": [f"{RUNS}/paper.chosen.json"],
    "08_robustness": [f"{RUNS}/paper.trained.json"],
    "10_per_condition_baseline": [f"{RUNS}/paper.trained.json", tables("landing_rates.parquet")]
    + ([PROFILE["per_condition"]["results"]] if PROFILE["per_condition"]["results"] else []),
    "11_leg_designs": [PROFILE["legs"]["results"], str(Path(PROFILE["legs"]["results"]).with_name("sweep_rates.parquet"))],
    "09_fidelity": [
        f"{RUNS}/paper.chosen.json",
        f"{RUNS}/authors_gazebo.chosen.json",
        tables("landing_trials.parquet", "authors_gazebo"),
        tables("seed_trends.parquet"),
    ],
    # the shipped authors_gazebo policy (pipeline.notebook_params): under the paper profile, after
    # rule ship has shipped that profile's choice; elsewhere the committed zip (as rule surfaces)
    "12_engines": [
        "invland_lib/learn/pretrained/authors_gazebo/provenance.json"
        if P == pipeline.SHIPPING_PROFILE
        else "invland_lib/learn/pretrained/authors_gazebo/policy.zip"
    ],
    "13_surfaces": [
        tables("surfaces.parquet"),
        PROFILE["surfaces"]["leg_search"],
        str(Path(PROFILE["surfaces"]["leg_search"]).with_name("sweep_rates.parquet")),
    ],
    # the tables invland_lib.report.summary.measure_from_data reads, of each preset
    "07_summary": [tables(f"{n}.parquet") for n in pipeline.CLAIM_INPUTS]
    + [tables(f"{n}.parquet", "authors_gazebo") for n in ("reward_convergence", "landing_rates", "landing_trials")]
    + [tables("seed_trends.parquet")],
}
# The parts of the profile each notebook's parameters come from.
NOTEBOOK_CONFIG = {
    "03_landing_rates": "sweep",
    "08_robustness": "robustness",
    "10_per_condition_baseline": "per_condition",
    "11_leg_designs": "legs",
    "09_fidelity": "ablation",
    "12_engines": "engines",
    "13_surfaces": "surfaces",
}

for _nb, _title, _desc in pipeline.NOTEBOOKS:

    rule:
        name:
            f"notebook_{_nb}"
        input:
            f"notebooks/{_nb}.ipynb",
            NOTEBOOK_INPUTS[_nb],
        output:
            f"{REPORTS}/{_nb}.ipynb",
            f"{REPORTS}/{_nb}.html",
            [tables(o) for o in pipeline.NOTEBOOK_OUTPUTS[_nb]],
        params:
            nb=_nb,
            config=cfg(PROFILE.get(NOTEBOOK_CONFIG.get(_nb))),
            code=code("notebook", f"notebooks/{_nb}.ipynb"),
        threads: workflow.cores
        benchmark:
            f"{BENCH}/notebook_{_nb}.tsv"
        shell:
            "{STEP} notebook --name {params.nb} --profile {P} --workers {threads}"
