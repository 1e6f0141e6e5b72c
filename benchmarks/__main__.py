"""Benchmarks: each figure printed beside its baseline, measured in the same run.

    python -m benchmarks sim          # compiled simulator vs the NumPy reference
    python -m benchmarks features     # windows + features vs a per-window loop
    python -m benchmarks train        # Lightning LR / MLP vs scikit-learn
    python -m benchmarks monitor      # exported monitor latency vs the in-Python pipeline
    python -m benchmarks closed_loop  # lockstep closed loop vs the step-by-step loop
    python -m benchmarks import       # a folder of bags, one per worker vs serial
    python -m benchmarks fit          # one fold of each model: 1 thread vs all, forest sizes
    python -m benchmarks calibration  # the conformal split check vs its boolean-mask form
    python -m benchmarks folds        # group folds kept by content vs split again
    python -m benchmarks all          # (make bench)

Run from the checkout's root. Results are also written as JSON to
``logs/bench/<name>.json``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from benchmarks import (
    bag_import,
    calibration,
    closed_loop,
    features,
    fit,
    folds,
    monitor,
    sim,
    train,
)
from benchmarks.common import ROOT

BENCHES = {"sim": sim.run, "features": features.run, "train": train.run,
           "monitor": monitor.run, "closed_loop": closed_loop.run, "import": bag_import.run,
           "fit": fit.run, "calibration": calibration.run, "folds": folds.run}


def _positive(text: str) -> int:
    """An argparse type: an integer >= 1 (argparse names the option in its error)."""
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer >= 1, got {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"must be an integer >= 1, got {v}")
    return v


def main(argv: list[str] | None = None) -> int:
    from navfail.checks import ConfigError, check_output_path
    from navfail.files import write_json

    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("which", nargs="?", default="all", choices=[*BENCHES, "all"])
    p.add_argument("--episodes", type=_positive, default=2000)
    p.add_argument("--reference-episodes", type=_positive, default=40)
    p.add_argument("--baseline-windows", type=_positive, default=3000)
    p.add_argument("--repeats", type=_positive, default=3)
    p.add_argument("--mlp-epochs", type=_positive, default=20)
    p.add_argument("--latency-calls", type=_positive, default=3000)
    p.add_argument("--closed-loop-episodes", type=_positive, default=300)
    p.add_argument("--reference-closed-loop-episodes", type=_positive, default=20)
    p.add_argument("--bags", type=_positive, default=8)
    p.add_argument("--bag-episodes", type=_positive, default=20)
    p.add_argument("--full-mlp", action=argparse.BooleanOptionalAction, default=True)
    p.add_argument("--out-dir", type=Path, default=ROOT / "logs" / "bench")
    args = p.parse_args(argv)
    names = list(BENCHES) if args.which == "all" else [args.which]
    for name in names:  # every output checked before any work: no figure measured in vain
        try:
            check_output_path("--out-dir", args.out_dir / f"{name}.json")
        except ConfigError as e:
            p.error(str(e))
    for name in names:
        write_json(args.out_dir / f"{name}.json", BENCHES[name](args))
    return 0


if __name__ == "__main__":
    sys.exit(main())
