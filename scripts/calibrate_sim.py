"""The two written rules that set the simulator's defaults (docs/simulator.md, "Calibration").

    python scripts/calibrate_sim.py controller   # the controller grid and its pick
    python scripts/calibrate_sim.py layouts      # the number of shared maps

The rules are :mod:`study.sim_calibration`.
"""

import sys
from pathlib import Path

# the study ships in the repository beside the package and is not installed
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from navfail.cli import set_project_root
from study.sim_calibration import main

set_project_root(__file__)

if __name__ == "__main__":
    main()
