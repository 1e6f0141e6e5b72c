"""Cross-validation splits (paper sections 4.3, 4.4 and 5.6).

- :func:`group_kfold`: episode-level ``GroupKFold`` (scikit-learn), the paper's
  protocol; every sample of an episode is on one side only.
- :func:`split_by_group`: the nested split of section 4.4 (training episodes
  into fit 80 % / calibration 20 %), also used to hold out validation episodes.
- :func:`stratified_kfold`: the paper's UCI protocol (shuffled, stratified).
- :func:`blocked_kfold`: a leak-free protocol for one continuous recording:
  contiguous blocks of time, with training samples within ``gap`` steps of the
  test block dropped.

All are deterministic functions of their inputs and seed.

>>> import numpy as np
>>> folds = group_kfold(np.repeat(np.arange(10), 3), n_splits=5)
>>> [len(te) for _, te in folds]
[6, 6, 6, 6, 6]
"""

from __future__ import annotations

import hashlib
import itertools
from dataclasses import dataclass

import numpy as np
from sklearn.model_selection import GroupKFold, StratifiedKFold

from navfail.checks import ConfigError, check_int
from navfail.data.table import FeatureTable

Split = tuple[np.ndarray, np.ndarray]
#: Fold protocols of :func:`fold_indices`.
PROTOCOLS = ("group_kfold", "layout_kfold", "stratified", "blocked")


def _check_splits(n_splits: int, n_units: int, unit: str) -> None:
    check_int("n_folds", n_splits, low=2)
    if n_units < n_splits:
        raise ConfigError(f"n_folds: {n_splits} folds need at least {n_splits} {unit}, "
                         f"got {n_units}")


#: The folds of the group arrays split lately, by their content: an analysis asks for the
#: folds of the same table once per fold of every run it reads (hundreds of times per
#: reproduction; ``python -m benchmarks folds`` times a repeat against a new split). The
#: folds are read-only; the least recently used are dropped beyond 8 (the primary
#: table's five folds hold 2.2 MB of indices).
_FOLDS: dict[tuple, list[Split]] = {}
_KEEP_FOLDS = 8


def group_kfold(groups: np.ndarray, n_splits: int = 5, unit: str = "episodes"
                ) -> list[Split]:
    """Group-level folds (episodes, or layouts for unseen maps): ``[(train, test), ...]``
    (read-only arrays, computed once per content of ``groups`` and fold count)."""
    groups = np.ascontiguousarray(groups)
    if groups.dtype.hasobject:  # objects have no bytes to hash: split, not kept
        return _group_folds(groups, n_splits, unit)
    key = (groups.dtype.str, groups.shape, int(n_splits), unit,
           hashlib.blake2b(groups.view(np.uint8), digest_size=16).digest())
    folds = _FOLDS.pop(key, None)
    if folds is None:
        folds = _group_folds(groups, n_splits, unit)
        while len(_FOLDS) >= _KEEP_FOLDS:
            _FOLDS.pop(next(iter(_FOLDS)))
    _FOLDS[key] = folds  # the most recently used last
    return list(folds)


def _group_folds(groups: np.ndarray, n_splits: int, unit: str) -> list[Split]:
    _check_splits(n_splits, len(np.unique(groups)), unit)
    folds = [(np.sort(tr), np.sort(te)) for tr, te in
             GroupKFold(n_splits=n_splits).split(np.zeros(len(groups)), groups=groups)]
    for tr, te in folds:
        tr.setflags(write=False)
        te.setflags(write=False)
    return folds


def split_by_group(idx: np.ndarray, groups: np.ndarray, fraction: float, seed: int,
                   name: str = "cal_fraction") -> Split:
    """Split samples ``idx`` by their group into (1 - fraction, fraction) of the groups."""
    if not 0.0 < fraction < 1.0:
        raise ConfigError(f"{name}: must be in (0, 1), got {fraction}")
    idx = np.asarray(idx)
    g = np.asarray(groups)[idx]
    uniq = np.unique(g)
    if len(uniq) < 2:
        raise ConfigError(f"{name}: need at least two episodes to split, got {len(uniq)}")
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(0, 4)))
    n_held = min(max(1, round(fraction * len(uniq))), len(uniq) - 1)
    held = rng.permutation(uniq)[:n_held]
    mask = np.isin(g, held)
    return idx[~mask], idx[mask]


def stratified_kfold(y: np.ndarray, n_splits: int = 5, seed: int = 0) -> list[Split]:
    """The paper's UCI protocol: shuffled stratified folds over samples."""
    y = np.asarray(y)
    _check_splits(n_splits, int(min(np.bincount(y.astype(np.int64)))), "samples per class")
    skf = StratifiedKFold(n_splits=n_splits, shuffle=True, random_state=seed)
    return [(np.sort(tr), np.sort(te)) for tr, te in skf.split(np.zeros(len(y)), y)]


def blocked_kfold(n: int, n_splits: int = 5, gap: int = 15) -> list[Split]:
    """Contiguous test blocks in time order; training samples within ``gap`` of a block dropped.

    With windows of ``w`` steps labelled ``h`` steps ahead, ``gap >= w + h`` means
    no training window shares a timestep (input or label) with a test window.

    >>> [(len(tr), int(te[0]), int(te[-1])) for tr, te in blocked_kfold(100, 4, gap=5)][:2]
    [(70, 0, 24), (65, 25, 49)]
    """
    _check_splits(n_splits, n, "samples")
    if gap < 0:
        raise ConfigError(f"gap: must be >= 0, got {gap}")
    bounds = np.linspace(0, n, n_splits + 1).round().astype(np.int64)
    pos = np.arange(n)
    out = []
    for a, b in itertools.pairwise(bounds):
        test = pos[a:b]
        train = pos[(pos < a - gap) | (pos >= b + gap)]
        out.append((train, test))
    return out


def check_disjoint(train: np.ndarray, test: np.ndarray, groups: np.ndarray | None = None
                   ) -> None:
    """Raise if a sample (or, with ``groups``, a group) is on both sides of a split."""
    if np.intersect1d(train, test).size:
        raise ConfigError("split: a sample is in both the training and the test set")
    if groups is not None and np.intersect1d(groups[train], groups[test]).size:
        raise ConfigError("split: an episode is in both the training and the test set")


@dataclass
class FoldIndices:
    fit: np.ndarray
    val: np.ndarray
    calibration: np.ndarray
    test: np.ndarray


def fold_indices(table: FeatureTable, fold: int, *, n_folds: int = 5,
                 protocol: str | None = None, gap: int = 15, val_fraction: float = 0.0,
                 cal_fraction: float = 0.0, seed: int = 0) -> FoldIndices:
    """Indices of one fold: fit / validation / calibration (inside training) and test.

    ``protocol=None`` takes the table's own (``table.info["protocol"]``; episode-level
    ``group_kfold`` for simulated data). On one continuous recording (UCI) the
    ``blocked`` protocol also carves validation and calibration as contiguous
    blocks of time, ``gap`` samples away from the fit partition.
    """
    protocol = protocol or table.info.get("protocol", "group_kfold")
    if protocol not in PROTOCOLS:
        raise ConfigError(f"protocol: unknown {protocol!r}; allowed: {', '.join(PROTOCOLS)}")
    continuous = bool(table.info.get("continuous", False))
    if protocol in ("group_kfold", "layout_kfold") and continuous:
        raise ConfigError(f"protocol: {protocol} needs episodes, but this table is one "
                         "continuous recording; use stratified (the paper's) or blocked")
    if protocol == "layout_kfold" and table.layout is None:
        raise ConfigError("protocol: layout_kfold needs layout ids, which this table lacks")
    check_int("fold", fold, low=0, high=n_folds - 1)
    if protocol == "group_kfold":
        folds = group_kfold(table.group, n_folds)
    elif protocol == "layout_kfold":
        folds = group_kfold(table.layout, n_folds, unit="layouts")
    elif protocol == "stratified":
        folds = stratified_kfold(table.target, n_folds, seed)
    else:
        order = np.argsort(table.order, kind="stable")
        folds = [(order[tr], order[te]) for tr, te in
                 blocked_kfold(len(table), n_folds, gap)]
    train, test = folds[fold]
    if len(test) == 0 or len(train) == 0:
        raise ConfigError(f"fold: fold {fold} has an empty training or test set")
    empty = np.zeros(0, dtype=np.int64)
    cal = val = empty
    fit = train
    for name, frac, s in (("cal_fraction", cal_fraction, seed),
                          ("val_fraction", val_fraction, seed + 1)):
        if frac <= 0:
            continue
        if protocol == "blocked":
            fit, held = _carve_block(fit, table.order, frac, gap, name)
        elif protocol == "stratified":
            fit, held = _carve_random(fit, table.target, frac, s, name)
        elif protocol == "layout_kfold" and len(np.unique(table.layout[fit])) >= 2:
            # held-out maps for validation and calibration too, when there are enough
            fit, held = split_by_group(fit, table.layout, frac, s, name)
        else:
            fit, held = split_by_group(fit, table.group, frac, s, name)
        if name == "cal_fraction":
            cal = held
        else:
            val = held
    if table.target[fit].sum() == 0:
        raise ConfigError(f"fold: fold {fold}'s training set has no positive sample")
    return FoldIndices(np.sort(fit), np.sort(val), np.sort(cal), np.sort(test))


def _carve_block(idx: np.ndarray, order: np.ndarray, fraction: float, gap: int,
                 name: str) -> tuple[np.ndarray, np.ndarray]:
    """Hold out the last ``fraction`` of ``idx`` in time, dropping ``gap`` samples before it."""
    if not 0.0 < fraction < 1.0:
        raise ConfigError(f"{name}: must be in (0, 1), got {fraction}")
    idx = idx[np.argsort(order[idx], kind="stable")]
    n_held = max(1, round(fraction * len(idx)))
    held = idx[-n_held:]
    start = order[held].min()
    keep = idx[:-n_held]
    keep = keep[order[keep] < start - gap]
    if len(keep) == 0:
        raise ConfigError(f"{name}: nothing left to fit after holding out {fraction} with "
                         f"gap {gap}")
    return keep, held


def _carve_random(idx: np.ndarray, target: np.ndarray, fraction: float, seed: int,
                  name: str) -> tuple[np.ndarray, np.ndarray]:
    """Stratified random hold-out (the paper's UCI convention: samples, not episodes)."""
    from sklearn.model_selection import train_test_split

    if not 0.0 < fraction < 1.0:
        raise ConfigError(f"{name}: must be in (0, 1), got {fraction}")
    fit, held = train_test_split(idx, test_size=fraction, random_state=seed,
                                 stratify=target[idx])
    return np.asarray(fit), np.asarray(held)
