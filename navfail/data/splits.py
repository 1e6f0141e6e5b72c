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

import itertools

import numpy as np
from sklearn.model_selection import GroupKFold, StratifiedKFold

from navfail.checks import ConfigError

Split = tuple[np.ndarray, np.ndarray]


def _check_splits(n_splits: int, n_units: int, unit: str) -> None:
    if isinstance(n_splits, bool) or not isinstance(n_splits, int | np.integer) or n_splits < 2:
        raise ConfigError(f"n_folds: must be an integer >= 2, got {n_splits!r}")
    if n_units < n_splits:
        raise ConfigError(f"n_folds: {n_splits} folds need at least {n_splits} {unit}, "
                         f"got {n_units}")


def group_kfold(groups: np.ndarray, n_splits: int = 5, unit: str = "episodes"
                ) -> list[Split]:
    """Group-level folds (episodes, or layouts for unseen maps): ``[(train, test), ...]``."""
    groups = np.asarray(groups)
    _check_splits(n_splits, len(np.unique(groups)), unit)
    gkf = GroupKFold(n_splits=n_splits)
    return [(np.sort(tr), np.sort(te))
            for tr, te in gkf.split(np.zeros(len(groups)), groups=groups)]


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
