"""Experiments: cross-validation, the train job, the closed loop and the paper's analyses."""
