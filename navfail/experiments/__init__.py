"""Experiments: cross-validation runs and what is built on them.

:mod:`~navfail.experiments.spec` (one run's settings), :mod:`~navfail.experiments.crossval`
(one fold), :mod:`~navfail.experiments.runs` (the stored runs),
:mod:`~navfail.experiments.monitors` (a fold's monitor), :mod:`~navfail.experiments.train`
(the train job), :mod:`~navfail.experiments.reproduce` and
:mod:`~navfail.experiments.analyses` (the paper's analyses and their verdicts),
:mod:`~navfail.experiments.closed_loop`, :mod:`~navfail.experiments.replay` and
:mod:`~navfail.experiments.sim_calibration`.
"""
