# No calibration: the reported metrics and the checkpoint use the top-level `threshold`.
method: none
