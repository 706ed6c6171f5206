# Notebook 13's table: the surfaces policy and the ceiling-only policy flown on surfaces from the
# wall to the ceiling over the profile's coarse grid (pipeline.surfaces). Both are shipped policies:
# pretrained:surfaces is committed; pretrained:paper too, except that the paper profile ships it
# again first (rule ship), so there this rule waits for that rule's record. Any other profile reads
# the committed zip (naming the record would make it run rule ship, and overwrite the shipped policies).
SURFACE_POLICY_INPUTS = ["invland_lib/learn/pretrained/surfaces/policy.zip"] + (
    ["invland_lib/learn/pretrained/paper/provenance.json"]
    if P == pipeline.SHIPPING_PROFILE
    else ["invland_lib/learn/pretrained/paper/policy.zip"]
)


rule surfaces:
    input:
        SURFACE_POLICY_INPUTS,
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
