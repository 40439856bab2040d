"""``neuroarm reproduce STUDY``: every experiment of a study, 5 runs per setting, resumable,
with results.md / results.json / figures beside the published numbers."""
