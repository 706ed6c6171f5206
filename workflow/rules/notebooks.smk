# The notebooks, executed with papermill into reports/<profile>/ and rendered to HTML (pipeline.notebook).
# They are views: each one's inputs are the tables it reads (the rules of rules/tables.smk write those
# of pipeline.NOTEBOOK_TABLES), its outputs the executed notebook and its HTML, no table.
NOTEBOOK_INPUTS = {
    "01_reward_convergence": [f"{RUNS}/paper.trained.json", data(f"baselines_{P}.json")],
    # notebook 03 sweeps (one library call) only when these are missing: the workflow has made them
    "03_landing_rates": [
        f"{RUNS}/paper.chosen.json",
        tables("landing_rates.parquet"),
        tables("landing_trials.parquet"),
        tables("landing_rates.parquet", "authors_gazebo"),
    ],
    "04_experiment_comparison": [tables("landing_rates.parquet")],
    "10_per_condition_baseline": [f"{RUNS}/paper.trained.json", tables("landing_rates.parquet")],
    "11_leg_designs": [PROFILE["legs"]["results"]],
    "09_fidelity": [tables("seed_trends.parquet")],
    "13_surfaces": [
        tables("surfaces.parquet"),
        PROFILE["surfaces"]["leg_search"],
        str(Path(PROFILE["surfaces"]["leg_search"]).with_name("sweep_rates.parquet")),
    ],
    "07_summary": [tables("seed_trends.parquet")],
}
# The parts of the profile each notebook's parameters come from.
NOTEBOOK_CONFIG = {"03_landing_rates": "sweep", "13_surfaces": "surfaces"}

for _nb, _title, _desc in pipeline.NOTEBOOKS:

    rule:
        name:
            f"notebook_{_nb}"
        input:
            f"notebooks/{_nb}.ipynb",
            NOTEBOOK_INPUTS.get(_nb, []),
            [tables(t) for t in pipeline.NOTEBOOK_TABLES[_nb]],
        output:
            f"{REPORTS}/{_nb}.ipynb",
            f"{REPORTS}/{_nb}.html",
        params:
            nb=_nb,
            config=cfg(PROFILE.get(NOTEBOOK_CONFIG.get(_nb))),
            code=code("notebook", f"notebooks/{_nb}.ipynb"),
        # a view draws on one core; notebook 03 sweeps on all of them when its tables are missing
        threads: workflow.cores if _nb == "03_landing_rates" else 1
        benchmark:
            f"{BENCH}/notebook_{_nb}.tsv"
        shell:
            "{STEP} notebook --name {params.nb} --profile {P} --workers {threads}"
