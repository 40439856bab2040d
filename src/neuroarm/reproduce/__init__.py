"""``neuroarm reproduce STUDY``: every experiment of a study, 5 runs per setting, resumable,
with results.md / results.json / figures beside the published numbers.

Shared, lowest first: :mod:`~neuroarm.reproduce.stats` (mean ± std, rank-sum test),
:mod:`~neuroarm.reproduce.spec` (one run: spec, directory, execution),
:mod:`~neuroarm.reproduce.progress` (progress bar and ETA), :mod:`~neuroarm.reproduce.ray_runs`
(runs as Ray tasks), :mod:`~neuroarm.reproduce.runs` (a run list, the plan check, results files),
:mod:`~neuroarm.reproduce.markdown` and :mod:`~neuroarm.reproduce.figures`. Each study is a package
(``thesis``, ``report``, ``beyond``, ``pick_place``) of ``plan`` (its runs) <- ``measure`` (its
evaluations of finished runs) <- ``figures`` / ``results`` (its files) <- ``run`` (the command).
"""
