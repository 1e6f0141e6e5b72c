"""Data: everything between a source and a model.

- :mod:`~navfail.data.table`: the one in-memory table and the windows-to-table pipeline;
- :mod:`~navfail.data.simulated`, :mod:`~navfail.data.uci`, :mod:`~navfail.data.logs`
  (episode logs), :mod:`~navfail.data.bags` (ROS bags) and
  :mod:`~navfail.data.sim_recordings` (the simulator's logs and bags): the sources;
- :mod:`~navfail.data.load`: a ``data`` config block to a table;
- :mod:`~navfail.data.cache`: verified dataset caches;
- :mod:`~navfail.data.splits`, :mod:`~navfail.data.datasets`,
  :mod:`~navfail.data.datamodules`: folds, tensors and Lightning data modules.
"""
