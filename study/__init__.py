"""The study: the paper's analyses, their claims and verdicts, the reproduction and its
engines, the closed-loop experiment and the reports. It uses the ``navfail`` package as a
user would, ships in the repository and is not installed with ``pip install navfail``.

    python -m study.reproduce profile=quick
    python -m study.closed_loop monitors=[lr] train_seeds=[0] policies=[scale]
"""

from __future__ import annotations

import os
from pathlib import Path

#: The checkout the study lives in (its product configs are ``ROOT / "configs"``).
ROOT = Path(__file__).resolve().parents[1]


def configs_dir() -> Path:
    """The study's own configs (``study/configs/``); the product's groups (data, model,
    weighting, ...) come from the checkout's ``configs/`` through Hydra's search path."""
    os.environ.setdefault("NAVFAIL_ROOT", str(ROOT))
    return ROOT / "study" / "configs"
