# Tables made from tables, the landing clip, the wall times and reports/<profile>/index.html.


rule fidelity:
    input:
        effects=tables("ablation_effects.parquet"),
        rates=tables("landing_rates.parquet", "authors_gazebo"),
        seeds=tables("seed_trends.parquet"),
    output:
        tables("fidelity.parquet"),
    params:
        code=code("fidelity"),
    benchmark:
        f"{BENCH}/fidelity.tsv"
    shell:
        "{STEP} fidelity --effects {input.effects} --rates {input.rates} --seeds {input.seeds}"
        " --out {output} --profile {P}"


rule clip:
    output:
        "figures/landing.gif",
    params:
        code=code("clip"),
    benchmark:
        f"{BENCH}/clip.tsv"
    shell:
        "{STEP} clip --out {output}"


# Every job's product but the summary's and the index's: the wall times are rewritten whenever one
# of them was (a run that reused everything keeps the last run's times).
rule timings:
    input:
        [f"{REPORTS}/{nb}.html" for nb, _, _ in pipeline.NOTEBOOKS],
        tables("fidelity.parquet"),
        tables("reward_convergence.parquet", "authors_gazebo"),
        tables("landing_rates_scripted.parquet"),
        "figures/landing.gif",
    output:
        data(f"reproduce_timings_{P}.json"),
    params:
        code=code("timings"),
    shell:
        "{STEP} timings --profile {P} --bench-dir {BENCH} --out {output}"


# invland_lib/report/summary.py's summary_inputs are its inputs (summary_key in the table's provenance).
rule summary:
    input:
        "invland_lib/report/summary.py",
        tables("reward_convergence.parquet"),
        tables("landing_rates.parquet"),
        tables("landing_trials.parquet"),
        tables("landing_rates_scripted.parquet"),
        tables("landing_rates.parquet", "authors_gazebo"),
        tables("seed_trends.parquet"),
        tables("twin_comparison.parquet"),
        tables("twin_trials.csv"),
        tables("twin_latency.parquet"),
        tables("robustness_effects.parquet"),
        data(f"reproduce_timings_{P}.json"),
    output:
        tables("summary.parquet"),
    shell:
        "{PY} -m invland_lib.report.readme --summary {P}"


rule index:
    input:
        [f"{REPORTS}/{nb}.html" for nb, _, _ in pipeline.NOTEBOOKS],
        tables("claims.parquet"),
        tables("fidelity.parquet"),
        timings=data(f"reproduce_timings_{P}.json"),
        clip="figures/landing.gif",
    output:
        f"{REPORTS}/index.html",
    params:
        code=code("index"),
    shell:
        "{STEP} index --profile {P} --timings-json {input.timings}"
