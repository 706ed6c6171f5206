# Baselines and landing-rate maps: the scripted policy's, each preset's chosen policy's, every seed's.


rule baselines:
    output:
        data(f"baselines_{P}.json"),
    params:
        config=cfg(PROFILE["baseline_episodes"]),
        code=code("baselines"),
    benchmark:
        f"{BENCH}/baselines.tsv"
    shell:
        "{STEP} baselines --profile {P} --out {output}"


rule sweep_scripted:
    output:
        rates=tables("landing_rates_scripted.parquet"),
        trials=tables("landing_trials_scripted.parquet"),
    params:
        config=cfg(PROFILE["sweep"]),
        code=code("sweep"),
    threads: workflow.cores
    benchmark:
        f"{BENCH}/sweep_scripted.tsv"
    shell:
        "{STEP} sweep --profile {P} --policy scripted --rates {output.rates} --trials {output.trials}"
        " --workers {threads} --step 'sweep scripted'"


# The authors_gazebo policy under its own preset (sampled actions, tau0 = 0.5 s; both landing classes).
rule sweep_authors:
    input:
        f"{RUNS}/authors_gazebo.chosen.json",
    output:
        rates=tables("landing_rates.parquet", "authors_gazebo"),
        trials=tables("landing_trials.parquet", "authors_gazebo"),
    params:
        config=cfg(PROFILE["sweep"]),
        code=code("sweep"),
        preset="authors_gazebo",
        step="sweep authors_gazebo",
    threads: workflow.cores
    benchmark:
        f"{BENCH}/sweep_authors.tsv"
    shell:
        "{STEP} sweep --profile {P} --policy {input} --rates {output.rates} --trials {output.trials}"
        " --workers {threads} --preset {params.preset} --step '{params.step}'"


# The paper preset's chosen policy: the map notebook 03 draws (it finds these tables and reuses them).
use rule sweep_authors as sweep_learned with:
    input:
        f"{RUNS}/paper.chosen.json",
    output:
        rates=tables("landing_rates.parquet"),
        trials=tables("landing_trials.parquet"),
    params:
        config=cfg(PROFILE["sweep"]),
        code=code("sweep"),
        preset="paper",
        step="sweep learned",
    benchmark:
        f"{BENCH}/sweep_learned.tsv"


rule seed_sweeps:
    input:
        manifest=f"{RUNS}/{{preset}}.trained.json",
        chosen=f"{RUNS}/{{preset}}.chosen.json",
    output:
        f"{RUNS}/{{preset}}.seed_sweeps.json",
    params:
        config=cfg(PROFILE["sweep"]),
        code=code("seed-sweeps"),
        rates=lambda w: tables("landing_rates.parquet", w.preset),
        trials=lambda w: tables("landing_trials.parquet", w.preset),
    threads: workflow.cores
    benchmark:
        f"{BENCH}/seed_sweeps_{{preset}}.tsv"
    shell:
        "{STEP} seed-sweeps --profile {P} --preset {wildcards.preset} --manifest {input.manifest}"
        " --chosen {input.chosen} --main-rates {params.rates} --main-trials {params.trials}"
        " --out {output} --workers {threads}"


rule seed_trends:
    input:
        entries=expand(f"{RUNS}/{{preset}}.seed_sweeps.json", preset=PRESETS),
        tables=[tables("landing_rates.parquet", p) for p in PRESETS],
    output:
        tables("seed_trends.parquet"),
    params:
        code=code("seed-trends"),
    benchmark:
        f"{BENCH}/seed_trends.tsv"
    shell:
        "{STEP} seed-trends --entry-lists {input.entries} --out {output} --profile {P}"
