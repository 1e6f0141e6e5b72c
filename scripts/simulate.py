"""Simulate (or load from cache) a navigation dataset and print its summary.

    python scripts/simulate.py data=sim
    python scripts/simulate.py data=sim_collision
    python scripts/simulate.py data.n_episodes=200 seed=3
    python scripts/simulate.py export=sim.parquet   # also as an episode log (docs/logs.md)
    python scripts/simulate.py export_bag=demo_bag  # also as a ROS 2 bag (MCAP)
"""

from navfail.cli import set_project_root
from navfail.jobs.simulate import main

set_project_root(__file__)

if __name__ == "__main__":
    main()
