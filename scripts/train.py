"""Cross-validate a model under a weighting scheme; log, checkpoint, report.

    python scripts/train.py model=mlp weighting=adaptive
    python scripts/train.py model=lr weighting=fixed fold=2
    python scripts/train.py -m weighting=none,fixed,adaptive model=lr,mlp
    python scripts/train.py -m hydra/launcher=joblib model=lr,mlp       # parallel
"""

from navfail.cli import set_project_root
from navfail.jobs.train import main

set_project_root(__file__)

if __name__ == "__main__":
    main()
