"""The deployable runtime monitor: what a robot runs beside its navigation stack.

- :mod:`~navfail.monitor.inputs`: the input rules (no echo, motion limit, fail-safe);
- :mod:`~navfail.monitor.module`: the TorchScript monitor and its scoring core;
- :mod:`~navfail.monitor.meta`: the typed monitor record (:class:`MonitorMeta`);
- :mod:`~navfail.training.export`: a checkpoint to a monitor file;
- :mod:`~navfail.monitor.formats`: ONNX and ``torch.export`` (``.pt2``) monitors;
- :mod:`~navfail.monitor.streaming`, :mod:`~navfail.monitor.incremental` and
  :mod:`~navfail.monitor.numpy_networks`: one tick at a time, with running window
  statistics and the network as NumPy products of its weights.

It imports no simulator, data source or experiment (``tests/test_layers.py``).
"""
