"""Replay a recorded log through an exported monitor, tick by tick.

    python scripts/replay.py monitor=checkpoints/.../best.monitor.pt log=runs.parquet
    python scripts/replay.py monitor=... log=my_bag/ bag.topics.odom=/robot/odom

Writes ``alerts.csv`` (episode, t, probability, alert, ready, the tick's label and
the monitor's target), ``replay.json`` and one figure per episode into the run
folder; ``docs/logs.md``.
"""

from navfail.cli import set_project_root
from navfail.jobs.replay import main

set_project_root(__file__)

if __name__ == "__main__":
    main()
