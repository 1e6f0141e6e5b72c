"""The deployable runtime monitor: TorchScript export, streaming, closed-loop runs."""
