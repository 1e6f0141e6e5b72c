"""Figures the paper reports, for side-by-side comparison (never used as results).

The dataset and window figures are the product's (:mod:`navfail.paper_dataset`); the
results tables are the study's."""

from __future__ import annotations

from navfail.paper_dataset import (  # noqa: F401  (re-exported: the study reads them here)
    COLLISION_DATASET,
    COLLISION_WINDOWS,
    PRIMARY_DATASET,
    PRIMARY_WINDOWS,
    dataset_reference,
    implied_failure_windows,
    window_reference,
)

# --- results tables (sections 5.1-5.11, 6.4); "standard" is class-balanced training,
# "cost_sensitive" the fixed consequence weighting ---

#: Table 1 (means; the paper's std column is omitted) and Table 2.
TABLE1 = {
    ("lr", "standard"): {"f1": 0.853, "auroc": 0.943, "recall": 0.881, "precision": 0.827},
    ("lr", "cost_sensitive"): {"f1": 0.804, "auroc": 0.934, "recall": 0.971, "precision": 0.690},
    ("rf", "standard"): {"f1": 0.984, "auroc": 0.999, "recall": 0.995, "precision": 0.973},
    ("rf", "cost_sensitive"): {"f1": 0.974, "auroc": 0.997, "recall": 0.985, "precision": 0.964},
    ("xgb", "standard"): {"f1": 0.991, "auroc": 0.999, "recall": 0.999, "precision": 0.982},
    ("xgb", "cost_sensitive"): {"f1": 0.987, "auroc": 0.999, "recall": 0.999, "precision": 0.974},
    ("mlp", "standard"): {"f1": 0.982, "auroc": 0.998, "recall": 0.992, "precision": 0.971},
    ("mlp", "cost_sensitive"): {"f1": 0.984, "auroc": 0.998, "recall": 0.998, "precision": 0.973},
}
TABLE2 = {
    ("lr", "standard"): {"hsr": 0.851, "cdr": 0.860, "cw_f1": 0.905, "missed_cost": 1940},
    ("lr", "cost_sensitive"): {"hsr": 0.985, "cdr": 0.977, "cw_f1": 0.935, "missed_cost": 313},
    ("rf", "standard"): {"hsr": 0.994, "cdr": 0.995, "cw_f1": 0.994, "missed_cost": 72},
    ("rf", "cost_sensitive"): {"hsr": 0.999, "cdr": 0.999, "cw_f1": 0.993, "missed_cost": 10},
    ("xgb", "standard"): {"hsr": 0.998, "cdr": 0.998, "cw_f1": 0.996, "missed_cost": 24},
    ("xgb", "cost_sensitive"): {"hsr": 1.000, "cdr": 1.000, "cw_f1": 0.996, "missed_cost": 7},
    ("mlp", "standard"): {"hsr": 0.991, "cdr": 0.991, "cw_f1": 0.992, "missed_cost": 124},
    ("mlp", "cost_sensitive"): {"hsr": 0.997, "cdr": 0.996, "cw_f1": 0.994, "missed_cost": 56},
}

#: Section 5.4: mean inference time per sample (ms), "below" these values.
LATENCY_MS = {"lr": 0.001, "mlp": 0.003, "xgb": 0.005, "rf": 0.029}

#: Section 5.5: the lambda sweep's end points and the mildest cost ratio.
LAMBDA_SWEEP = {0.0: {"hsr": 0.823, "f1": 0.851}, 4.0: {"hsr": 0.995, "f1": 0.780}}
COST_RATIO = {(1, 2, 5): {"hsr": 0.960}}

#: Table 3 (UCI, stratified five-fold CV).
TABLE3 = {
    ("lr", "standard"): {"f1": 0.787, "hsr": 0.679, "cdr": 0.686, "cw_f1": 0.808},
    ("lr", "cost_sensitive"): {"f1": 0.815, "hsr": 1.000, "cdr": 1.000, "cw_f1": 0.954},
    ("rf", "standard"): {"f1": 0.927, "hsr": 0.852, "cdr": 0.861, "cw_f1": 0.926},
    ("rf", "cost_sensitive"): {"f1": 0.918, "hsr": 0.990, "cdr": 0.991, "cw_f1": 0.978},
    ("xgb", "standard"): {"f1": 0.955, "hsr": 0.929, "cdr": 0.932, "cw_f1": 0.963},
    ("xgb", "cost_sensitive"): {"f1": 0.949, "hsr": 0.989, "cdr": 0.989, "cw_f1": 0.984},
    ("mlp", "standard"): {"f1": 0.917, "hsr": 0.885, "cdr": 0.891, "cw_f1": 0.937},
    ("mlp", "cost_sensitive"): {"f1": 0.917, "hsr": 0.885, "cdr": 0.891, "cw_f1": 0.937},
}

#: Table 4 (logistic regression ablation).
TABLE4 = {
    "class_balanced": {"f1": 0.852, "hsr": 0.851, "cdr": 0.860, "cw_f1": 0.905, "fpr": 0.143,
                       "missed_cost": 1940},
    "threshold_moving": {"f1": 0.834, "hsr": 0.918, "cdr": 0.924, "cw_f1": 0.925,
                         "fpr": 0.237, "missed_cost": 1044},
    "fixed": {"f1": 0.804, "hsr": 0.985, "cdr": 0.977, "cw_f1": 0.935, "fpr": 0.333,
              "missed_cost": 313},
    "dynamic": {"f1": 0.780, "hsr": 0.995, "cdr": 0.988, "cw_f1": 0.931, "fpr": 0.404,
                "missed_cost": 160},
    "adaptive": {"f1": 0.748, "hsr": 0.998, "cdr": 0.994, "cw_f1": 0.921, "fpr": 0.499,
                 "missed_cost": 82},
}

#: Table 5 (matched FPR, nested calibration).
TABLE5 = {
    "fixed": {"hsr": 0.984, "cw_f1": 0.935, "missed_cost": 318, "fpr": 0.333},
    "adaptive": {"hsr": 0.986, "cw_f1": 0.935, "missed_cost": 306, "fpr": 0.334},
}

#: Table 6 (adaptive - fixed, per fold).
TABLE6 = {
    0: {"hsr": 0.015, "cdr": 0.019, "missed_cost": -252, "fpr": 0.179},
    1: {"hsr": 0.012, "cdr": 0.018, "missed_cost": -212, "fpr": 0.162},
    2: {"hsr": 0.016, "cdr": 0.017, "missed_cost": -264, "fpr": 0.161},
    3: {"hsr": 0.011, "cdr": 0.013, "missed_cost": -175, "fpr": 0.174},
    4: {"hsr": 0.014, "cdr": 0.018, "missed_cost": -248, "fpr": 0.150},
}

#: Table 7 (adaptive, context coefficients scaled).
TABLE7 = {
    0.5: {"hsr": 0.995, "cdr": 0.989, "missed_cost": 142, "fpr": 0.427, "f1": 0.772},
    1.0: {"hsr": 0.998, "cdr": 0.994, "missed_cost": 82, "fpr": 0.499, "f1": 0.748},
    1.5: {"hsr": 0.999, "cdr": 0.995, "missed_cost": 67, "fpr": 0.548, "f1": 0.732},
}

#: Table 8 (terciles; variable, band) -> fixed HSR, adaptive HSR, their difference as the
#: paper prints it (from unrounded values: sensing/low is +0.122, not 0.984 - 0.861),
#: delta missed cost.
TABLE8 = {
    ("proximity", "low"): {"hsr_fixed": 0.768, "hsr_adaptive": 0.973, "d_hsr": 0.205,
                           "d_missed": -152},
    ("proximity", "high"): {"hsr_fixed": 0.998, "hsr_adaptive": 1.000, "d_hsr": 0.002,
                           "d_missed": -36},
    ("velocity", "low"): {"hsr_fixed": 0.993, "hsr_adaptive": 0.996, "d_hsr": 0.003,
                           "d_missed": -57},
    ("velocity", "high"): {"hsr_fixed": 0.933, "hsr_adaptive": 0.998, "d_hsr": 0.065,
                           "d_missed": -111},
    ("sensing", "low"): {"hsr_fixed": 0.861, "hsr_adaptive": 0.984, "d_hsr": 0.122,
                           "d_missed": -158},
    ("sensing", "high"): {"hsr_fixed": 0.999, "hsr_adaptive": 1.000, "d_hsr": 0.001,
                           "d_missed": -19},
}

#: Table 9 (collision-inclusive dataset).
TABLE9 = {
    "class_balanced": {"hsr": 0.667, "collision_recall": 0.850, "cdr": 0.765,
                       "missed_cost": 2745, "missed_collision_cost": 1000, "fpr": 0.235},
    "fixed": {"hsr": 0.821, "collision_recall": 0.966, "cdr": 0.888, "missed_cost": 1312,
              "missed_collision_cost": 225, "fpr": 0.413},
    "adaptive": {"hsr": 0.978, "collision_recall": 0.984, "cdr": 0.982, "missed_cost": 215,
                 "missed_collision_cost": 105, "fpr": 0.799},
}

#: Section 6.4: the two dominant features.
FEATURE_IMPORTANCE = {"min_range_current": 0.412, "sensor_noise": 0.262}
