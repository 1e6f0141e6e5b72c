"""Closed-loop frontier of monitors, rules and an oracle in the collision-inclusive simulator.

    python scripts/closed_loop.py
    python scripts/closed_loop.py policies=[stop_rotate] eval_episodes=100
"""

import sys
from pathlib import Path

# the study ships in the repository beside the package and is not installed
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from navfail.cli import set_project_root
from study.closed_loop.job import main

set_project_root(__file__)

if __name__ == "__main__":
    main()
