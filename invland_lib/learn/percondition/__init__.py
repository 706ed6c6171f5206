"""The per-condition baselines (docs/reference.md §13)."""
