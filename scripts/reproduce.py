"""Reproduce every table and figure of the paper beside the paper's numbers.

    python scripts/reproduce.py                        # all analyses, the paper's sizes
    python scripts/reproduce.py analysis=ablation      # one analysis
    python scripts/reproduce.py profile=quick          # small, end to end in minutes
    python scripts/reproduce.py -m analysis=models,uci,ablation hydra/launcher=joblib
    python scripts/reproduce.py analysis=report        # assemble the stored results
    python scripts/reproduce.py publish=true           # also write docs/REPRODUCTION.md
"""

import sys
from pathlib import Path

# the study ships in the repository beside the package and is not installed
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from navfail.cli import set_project_root
from study.reproduce import main

set_project_root(__file__)

if __name__ == "__main__":
    main()
