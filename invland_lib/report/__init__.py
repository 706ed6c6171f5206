"""Report: the summary of a profile's tables (``summary``), the paper's claims judged against it
(``claims``), the fidelity table against the authors' data (``fidelity``), the figures
(``figures``), the HTML index (``index``, Jinja2 templates in ``templates/``).

May import: ``invland_lib.experiments`` and every layer below it; never the pipeline or the CLI.
"""
