"""The pipeline, the top library layer under the CLI: the steps the Snakemake workflow in
``workflow/`` runs (``steps``, ``python -m invland_lib.pipeline.steps STEP``), the profiles they read
(``profiles``, ``profiles.yaml``), the notebooks' parameter models (``notebook_params``) and
``make demo`` (``demo``).

May import: every layer below it; never the CLI.
"""
