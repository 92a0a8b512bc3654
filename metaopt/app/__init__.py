"""The Hydra application behind ``python -m metaopt``: configuration in, a task's run files out.

One job per module: :mod:`~metaopt.app.cli` (the command line and Hydra's entry point),
:mod:`~metaopt.app.launch` (a run or a sweep with its configuration composed once),
:mod:`~metaopt.app.job` (a configuration turned into a job and run), :mod:`~metaopt.app.schema` (the
structured configs Hydra validates against), :mod:`~metaopt.app.plugins` (``METAOPT_PLUGINS``),
:mod:`~metaopt.app.expand` (the jobs a sweep will launch), :mod:`~metaopt.app.progress` (the sweep's
log and progress bar), :mod:`~metaopt.app.guard` (a job whose folder Hydra cannot set up fails alone),
:mod:`~metaopt.app.errors` (one-line messages), :mod:`~metaopt.app.tune` (the number a tuning
sweeper minimises), :mod:`~metaopt.app.tuner` (``hydra/sweeper=tune``, Optuna's ask-and-tell) and
:mod:`~metaopt.app.draw` (a sweep's figures, drawn on demand).

This package knows Hydra and the configuration's layout; it knows nothing of what a task computes (a
job asks its :class:`metaopt.task.Task`) nor of file formats (:mod:`metaopt.run_files`).
"""
