"""Group folds of the primary dataset: a repeat call of ``group_kfold`` (the folds kept by
the groups' content) against splitting them again, as every call did before."""

from __future__ import annotations

import argparse

from benchmarks.common import ROOT, best_time


def run(args: argparse.Namespace) -> dict:
    import numpy as np

    from navfail.cli import data_config
    from navfail.data import splits
    from navfail.data.load import load_table

    groups = load_table(data_config("sim"), 0, ROOT / ".cache").group
    calls = 20
    split = best_time(lambda: [splits._group_folds(groups, 5, "episodes")
                               for _ in range(calls)], args.repeats) / calls
    kept_folds = splits.group_kfold(groups, 5)
    kept = best_time(lambda: [splits.group_kfold(groups, 5) for _ in range(calls)],
                     args.repeats) / calls
    same = all(np.array_equal(a, b) for fa, fb in
               zip(kept_folds, splits._group_folds(groups, 5, "episodes"), strict=True)
               for a, b in zip(fa, fb, strict=True))
    mb = sum(tr.nbytes + te.nbytes for tr, te in kept_folds) / 2**20
    print(f"folds  group_kfold, 5 folds of {len(groups):,} windows "
          f"({len(np.unique(groups)):,} episodes; best of {args.repeats} x {calls} calls)")
    print(f"  repeat call {kept * 1e3:.2f} ms | split again {split * 1e3:.2f} ms | ratio "
          f"{split / kept:.1f}x | the same folds: {same} | kept: {mb:.1f} MB")
    return {"windows": len(groups), "repeat_ms": kept * 1e3, "split_ms": split * 1e3,
            "speedup": split / kept, "same_folds": same, "kept_mb": mb}
