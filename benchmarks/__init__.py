"""navfail's benchmarks (``python -m benchmarks <name>``); see ``__main__``."""
