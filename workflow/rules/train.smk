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


# The paper profile's choices become the repository's shipped policies (invland_lib/learn/pretrained/),
# so a change that retrains them ships them again.
rule ship:
    input:
        paper=f"{RUNS}/paper.chosen.json",
        authors=f"{RUNS}/authors_gazebo.chosen.json",
        manifest=f"{RUNS}/paper.trained.json",
    output:
        [f"invland_lib/learn/pretrained/{name}/provenance.json" for name in ("paper", "authors_gazebo", "no_dr")],
    params:
        code=code("ship"),
    shell:
        "{STEP} ship --paper-chosen {input.paper} --authors-chosen {input.authors} --paper-manifest {input.manifest}"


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
