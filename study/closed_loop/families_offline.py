"""The families' learned models offline beside the hand rules at the same false-alarm rate.

    python -m study.closed_loop.families_offline

Fold 0 of training seed 0's pooled family tables (before the on-policy rounds): XGBoost
and the MLP under the experiment's weighting at threshold 0.5, and each product hand
rule at the largest threshold whose FPR on the same test windows is at most the model's
(a rule whose scores tie may not reach it: its FPR is printed beside it).
"""

from __future__ import annotations

import dataclasses
import os

import numpy as np
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from navfail.calibration import threshold_for_fpr
from navfail.data.load import load_table
from navfail.metrics.functional import high_severity_recall
from navfail.training.spec import RunSpec
from study import ROOT, configs_dir
from study.closed_loop.families import check_config, pool_tables, settings_of

RULES = ("rule_clearance", "rule_ttc", "rule_clearance_window")


def main() -> None:
    os.environ.setdefault("NAVFAIL_ROOT", str(ROOT))
    with initialize_config_dir(str(configs_dir()), version_base="1.3"):
        cfg = compose("closed_loop_families")
    _, hazards, params = check_config(cfg)
    s = settings_of(cfg)
    data = OmegaConf.to_container(cfg.data, resolve=True)
    models = OmegaConf.to_container(cfg.models, resolve=True)
    seed = s.train_seeds[0]
    table = pool_tables([load_table(data | {"hazards": dataclasses.asdict(hazards[f]),
                                            "n_episodes": s.train_episodes}, seed,
                                    cfg.paths.cache_dir) for f in s.families])

    def fold(name: str, scheme: str):
        spec = RunSpec.build(data="sim", table=table, model=name, model_cfg=models[name],
                             scheme=scheme, params=params if scheme != "none" else {},
                             cal_fraction=0.2, threshold=s.threshold, seed=seed)
        return spec.run_fold(table, 0)

    rules = {n: fold(n, "none") for n in RULES}
    for name in s.learned:
        r = fold(name, s.weighting)
        fpr = float(np.mean(r.proba[r.target == 0] >= s.threshold))
        hsr = float(high_severity_recall(r.proba >= s.threshold, r.target,
                                         table.cost[r.test_idx]))
        parts = [f"{name} {s.weighting}: HSR {hsr:.3f} at FPR {fpr:.3f}"]
        for rn, rr in rules.items():
            thr = threshold_for_fpr(rr.proba, rr.target, fpr)
            got = rr.proba >= thr
            rule_hsr = float(high_severity_recall(got, rr.target, table.cost[rr.test_idx]))
            parts.append(f"{rn} HSR {rule_hsr:.3f} (FPR {float(np.mean(got[rr.target == 0])):.3f})")
        print("; ".join(parts), flush=True)


if __name__ == "__main__":
    main()
