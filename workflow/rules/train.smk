# Training (resumed from checkpoints inside the library), and the policy to evaluate per preset.


rule train:
    output:
        f"{RUNS}/{{preset}}.trained.json",
    params:
        config=lambda w: cfg(
            {
                "train": TRAIN.replace(preset=w.preset).to_dict(),
                "no_dr": PROFILE["no_dr"] if w.preset == TRAIN.preset else None,
            }
        ),
        code=code("train"),
    priority: 10  # first: everything but the baselines, the scripted map and the clip waits for it
    benchmark:
        f"{BENCH}/train_{{preset}}.tsv"
    shell:
        "{STEP} train --profile {P} --preset {wildcards.preset} --out {output}"


rule choose:
    input:
        f"{RUNS}/{{preset}}.trained.json",
    output:
        f"{RUNS}/{{preset}}.chosen.json",
    params:
        code=code("choose"),
    benchmark:
        f"{BENCH}/choose_{{preset}}.tsv"
    shell:
        "{STEP} choose --manifest {input} --out {output}"


rule convergence_authors:
    input:
        f"{RUNS}/authors_gazebo.trained.json",
    output:
        tables("reward_convergence.parquet", "authors_gazebo"),
    params:
        code=code("convergence"),
    benchmark:
        f"{BENCH}/convergence_authors.tsv"
    shell:
        "{STEP} convergence --manifest {input} --out {output} --profile {P}"
