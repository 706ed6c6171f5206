# Notebook 13's table: the surfaces policy and the ceiling-only policy flown on surfaces from the
# wall to the ceiling over the profile's coarse grid (pipeline.surfaces). Both are shipped policies
# (the paper profile ships pretrained:paper first; pretrained:surfaces is committed).


rule surfaces:
    input:
        [f"invland_lib/learn/pretrained/{n}/provenance.json" for n in ("surfaces", "paper")],
    output:
        tables("surfaces.parquet"),
    params:
        config=cfg(PROFILE["surfaces"]),
        code=code("surfaces"),
    threads: workflow.cores
    benchmark:
        f"{BENCH}/surfaces.tsv"
    shell:
        "{STEP} surfaces --profile {P} --out {output} --workers {threads}"
