# The tables the notebooks draw, one step of invland_lib/pipeline/steps.py each (pipeline.STEP_OUTPUTS):
# the notebooks read them and write none (rules/notebooks.smk).


use rule convergence_authors as convergence_paper with:
    input:
        f"{RUNS}/paper.trained.json",
    output:
        tables("reward_convergence.parquet"),
    benchmark:
        f"{BENCH}/convergence_paper.tsv"


rule experiment_comparison:
    input:
        tables("landing_rates.parquet"),
    output:
        tables("experiment_comparison.parquet"),
    params:
        code=code("experiment-comparison"),
    shell:
        "{STEP} experiment-comparison --rates {input} --out {output} --profile {P}"


# The chosen policy on the simulated hardware twin (invland_lib.experiments.twin), at each latency.
rule twin:
    input:
        chosen=f"{RUNS}/paper.chosen.json",
        rates=tables("landing_rates.parquet"),
    output:
        trials=tables("twin_trials.csv"),
        comparison=tables("twin_comparison.parquet"),
        latency=tables("twin_latency.parquet"),
    params:
        config=cfg(PROFILE["twin"]),
        code=code("twin"),
    benchmark:
        f"{BENCH}/twin.tsv"
    shell:
        "{STEP} twin --profile {P} --chosen {input.chosen} --rates {input.rates} --trials {output.trials}"
        " --comparison {output.comparison} --latency {output.latency}"


rule policy_region:
    input:
        f"{RUNS}/paper.chosen.json",
    output:
        region=tables("policy_region.parquet"),
        trajectories=tables("policy_region_trajectories.parquet"),
    params:
        config=cfg(pipeline.POLICY_REGION),
        code=code("policy-region"),
    benchmark:
        f"{BENCH}/policy_region.tsv"
    shell:
        "{STEP} policy-region --profile {P} --chosen {input} --region {output.region}"
        " --trajectories {output.trajectories}"


# Every seed of both arms (with and without domain randomization): the paper preset's train manifest.
rule robustness:
    input:
        f"{RUNS}/paper.trained.json",
    output:
        rates=tables("robustness.parquet"),
        trials=tables("robustness_trials.parquet"),
        effects=tables("robustness_effects.parquet"),
    params:
        config=cfg(PROFILE["robustness"]),
        code=code("robustness"),
    threads: workflow.cores
    benchmark:
        f"{BENCH}/robustness.tsv"
    shell:
        "{STEP} robustness --profile {P} --manifest {input} --rates {output.rates} --trials {output.trials}"
        " --effects {output.effects} --workers {threads}"


rule per_condition:
    input:
        [f"{RUNS}/paper.trained.json"] + ([PROFILE["per_condition"]["results"]] if PROFILE["per_condition"]["results"] else []),
    output:
        table=tables("per_condition.parquet"),
        efficiency=tables("efficiency.parquet"),
    params:
        config=cfg(PROFILE["per_condition"]),
        code=code("per-condition"),
    threads: workflow.cores
    benchmark:
        f"{BENCH}/per_condition.tsv"
    shell:
        "{STEP} per-condition --profile {P} --manifest {input[0]} --table {output.table}"
        " --efficiency {output.efficiency} --workers {threads}"


rule leg_designs:
    input:
        PROFILE["legs"]["results"],
    output:
        tables("leg_designs.parquet"),
    params:
        config=cfg(PROFILE["legs"]),
        code=code("leg-designs"),
    shell:
        "{STEP} leg-designs --profile {P} --out {output}"


# Every variant of the fidelity ablation, flown by each preset's chosen policy, and the reach limit.
rule ablation:
    input:
        chosen=f"{RUNS}/paper.chosen.json",
        authors=f"{RUNS}/authors_gazebo.chosen.json",
    output:
        cells=tables("ablation.parquet"),
        trends=tables("ablation_trends.parquet"),
        effects=tables("ablation_effects.parquet"),
        sensitivity=tables("ablation_sensitivity.parquet"),
        reach=tables("reach_limit.parquet"),
    params:
        config=cfg({**PROFILE["ablation"], "reach_my_nmm": pipeline.REACH_MY_NMM}),
        code=code("ablation"),
    threads: workflow.cores
    benchmark:
        f"{BENCH}/ablation.tsv"
    shell:
        "{STEP} ablation --profile {P} --chosen {input.chosen} --chosen-authors {input.authors}"
        " --cells {output.cells} --trends {output.trends} --effects {output.effects}"
        " --sensitivity {output.sensitivity} --reach {output.reach} --workers {threads}"


rule approach_offsets:
    output:
        tables("approach_offsets.parquet"),
    params:
        code=code("approach-offsets"),
    threads: workflow.cores
    benchmark:
        f"{BENCH}/approach_offsets.tsv"
    shell:
        "{STEP} approach-offsets --profile {P} --out {output} --workers {threads}"


rule landing_classes:
    input:
        tables("landing_trials.parquet", "authors_gazebo"),
    output:
        tables("landing_classes.parquet"),
    params:
        code=code("landing-classes"),
    shell:
        "{STEP} landing-classes --trials {input} --out {output} --profile {P}"


# The claims from the tables invland_lib.report.summary.measure_from_data reads, of each preset.
rule claims:
    input:
        [tables(f"{n}.parquet") for n in pipeline.CLAIM_INPUTS]
        + [tables(f"{n}.parquet", "authors_gazebo") for n in ("reward_convergence", "landing_rates", "landing_trials")],
        seeds=tables("seed_trends.parquet"),
    output:
        claims=tables("claims.parquet"),
        authors=tables("claims_authors_gazebo.parquet"),
        cells=tables("seed_cells.parquet"),
    params:
        code=code("claims"),
    shell:
        "{STEP} claims --profile {P} --seed-trends {input.seeds} --out {output.claims}"
        " --out-authors {output.authors} --seed-cells {output.cells}"


# Scripted flips and the shipped authors_gazebo policy in each engine (pipeline.engines): under the
# paper profile after rule ship has shipped that profile's choice; elsewhere the committed zip.
rule engines:
    input:
        "invland_lib/learn/pretrained/authors_gazebo/provenance.json"
        if P == pipeline.SHIPPING_PROFILE
        else "invland_lib/learn/pretrained/authors_gazebo/policy.zip",
    output:
        summary=tables("engines_summary.parquet"),
        traces=tables("engines_traces.parquet"),
        events=tables("engines_events.parquet"),
    params:
        config=cfg(PROFILE["engines"]),
        code=code("engines"),
    threads: workflow.cores
    benchmark:
        f"{BENCH}/engines.tsv"
    shell:
        "{STEP} engines --profile {P} --out {output.summary} --traces {output.traces} --events {output.events}"
        " --workers {threads}"
