"""Experiments: cross-validation runs and what is built on them.

:mod:`~navfail.training.spec` (one run's settings), :mod:`~navfail.training.crossval`
(one fold), :mod:`~navfail.training.runs` (the stored runs),
:mod:`~navfail.training.monitors` (a fold's monitor), :mod:`~navfail.training.train`
(the train job), :mod:`~study.reproduce` and
:mod:`~study.analyses` (the paper's analyses and their verdicts),
:mod:`~study.closed_loop`, :mod:`~navfail.replay` and
:mod:`~study.sim_calibration`.
"""
