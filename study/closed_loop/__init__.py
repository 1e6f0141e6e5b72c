"""The closed loop: monitors steering the simulated robot, judged on what happens.

- :mod:`~study.closed_loop.experiment`: learned monitors against the
  hand rules, the trivial responses and an oracle, under every response policy (its
  verdict's rules: :func:`study.analyses.verdicts.closed_loop_verdict`);
- :mod:`~study.closed_loop.lockstep`: every episode of every condition
  advances one tick per call, each monitor scoring its rows in one batched call;
- :mod:`~tests.oracles.closed_loop_step`: the one-episode, one-call
  reference the lockstep loop is tested and benchmarked against.
"""

from study.closed_loop.experiment import (
    check_config,
    closed_loop_experiment,
    train_monitor,
)

__all__ = ["check_config", "closed_loop_experiment", "train_monitor"]
