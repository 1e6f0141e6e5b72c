"""The closed loop: monitors steering the simulated robot, judged on what happens.

- :mod:`~navfail.experiments.closed_loop.experiment`: the frontier of monitors,
  rules and an oracle under every response policy (its verdict's rule is
  :func:`navfail.experiments.analyses.verdicts.frontier_verdict`);
- :mod:`~navfail.experiments.closed_loop.lockstep`: every episode of a condition
  advances one tick per call, scored by one batched monitor call;
- :mod:`~navfail.experiments.closed_loop.step_loop`: the one-episode, one-call
  reference the lockstep loop is tested and benchmarked against.
"""

from navfail.experiments.closed_loop.experiment import (
    check_config,
    closed_loop_experiment,
    train_monitor,
)

__all__ = ["check_config", "closed_loop_experiment", "train_monitor"]
