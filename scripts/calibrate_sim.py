"""The two written rules that set the simulator's defaults (docs/simulator.md, "Calibration").

    python scripts/calibrate_sim.py controller   # the controller grid and its pick
    python scripts/calibrate_sim.py layouts      # the number of shared maps

The rules are :mod:`navfail.experiments.sim_calibration`.
"""

from navfail.cli import set_project_root
from navfail.experiments.sim_calibration import main

set_project_root(__file__)

if __name__ == "__main__":
    main()
