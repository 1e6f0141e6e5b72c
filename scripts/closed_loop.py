"""Closed-loop frontier of monitors, rules and an oracle in the collision-inclusive simulator.

    python scripts/closed_loop.py
    python scripts/closed_loop.py policies=[stop_rotate] n_episodes=100
"""

from navfail.cli import set_project_root
from navfail.jobs.closed_loop import main

set_project_root(__file__)

if __name__ == "__main__":
    main()
