"""The UCI Wall-Following Robot data (SCITOS G5, 24 ultrasound sensors), section 5.6.

The unmodified file ships in ``navfail/data/uci_wall_following/`` with its
attribution (CC BY 4.0; Freire, Veloso and Barreto, 2010, doi:10.24432/C57C8W).
:func:`load_readings` verifies its SHA-256 and format; pass ``path`` to use your
own copy (``verify=False`` for a file that differs on purpose).

Severity mapping: Move-Forward cost 0, Slight-Right-Turn and Slight-Left-Turn
cost 1 (routine corrections, like path deviation), Sharp-Right-Turn cost 5
(emergency avoidance, like a near-miss). Windows of 10 steps, stride 1, each
labelled with the worst severity in the *following* 5 steps: 5,442 samples
(the paper reports 5,441; see ``docs/deviations.md``). The recording has no
speed, so the context ``V`` is 0; ``U`` and ``P`` come from the ring.

The 20 features (:data:`UCI_FEATURE_NAMES`), sensor ``i`` at bearing ``-15 i``
degrees (sensor 1, index 0, at the front, then clockwise):

 1. ``ring_min``, 2. ``ring_mean``, 3. ``ring_std``, 4. ``ring_max``: statistics
    of the 24 readings at the window's last step;
 5. ``min_window_mean``, 6. ``min_window_min``: of the per-step closest reading
    over the window;
 7. ``min_slope``: least-squares slope of the closest reading (m per step);
 8. ``min_delta``: last minus first closest reading;
 9. ``temporal_variance``: variance over the window of each sensor, averaged;
10-13. ``front_min``, ``right_min``, ``back_min``, ``left_min``: sector minima at
    the last step (front +-45 deg: sensors 22-24 and 1-4; right: 5-9; back: 10-16;
    left: 17-21);
14. ``asym_left_right``: left_min - right_min; 15. ``asym_front_back``:
    front_min - back_min; 16. ``asym_front_diagonals``: mean of the front-left
    diagonal sensors (22-23) minus the front-right ones (3-4);
17. ``close_count_05``, 18. ``close_count_10``: sensors reading under 0.5 m and
    under 1.0 m;
19. ``front_reading``: sensor 1 at the last step; 20. ``front_slope``:
    least-squares slope of ``front_min`` over the window.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np

from navfail.checks import ConfigError
from navfail.data.table import FeatureTable
from navfail.labels import CostLevels

DATA_DIR = Path(__file__).resolve().parent / "uci_wall_following"
DEFAULT_PATH = DATA_DIR / "sensor_readings_24.data"
SHA256 = "6e9728dedef8b35e31ba0be11aea85aa53bd248ab33652777df81b95a4cc8c00"
N_SENSORS = 24
LABEL_COST = {"Move-Forward": 0.0, "Slight-Right-Turn": 1.0, "Slight-Left-Turn": 1.0,
              "Sharp-Right-Turn": 5.0}
UCI_FEATURE_NAMES = (
    "ring_min", "ring_mean", "ring_std", "ring_max", "min_window_mean", "min_window_min",
    "min_slope", "min_delta", "temporal_variance", "front_min", "right_min", "back_min",
    "left_min", "asym_left_right", "asym_front_back", "asym_front_diagonals",
    "close_count_05", "close_count_10", "front_reading", "front_slope",
)
SECTORS = {
    "front": [21, 22, 23, 0, 1, 2, 3],
    "right": [4, 5, 6, 7, 8],
    "back": [9, 10, 11, 12, 13, 14, 15],
    "left": [16, 17, 18, 19, 20],
}


class UCIDataError(ConfigError):
    """The UCI file is missing, differs from the published one, or is malformed."""


def load_readings(path: str | Path | None = None, verify: bool = True
                  ) -> tuple[np.ndarray, np.ndarray]:
    """``(readings (T, 24) float32, labels (T,) str)`` in time order."""
    path = Path(path) if path is not None else DEFAULT_PATH
    try:
        blob = path.read_bytes()
    except OSError as e:
        raise UCIDataError(f"{path}: cannot read the UCI file ({e})") from e
    if verify:
        digest = hashlib.sha256(blob).hexdigest()
        if digest != SHA256:
            raise UCIDataError(f"{path}: sha256 {digest} differs from the published file's "
                               f"{SHA256}; pass verify=False to use a modified copy")
    rows, names = [], []
    for i, line in enumerate(blob.decode("utf-8", errors="replace").splitlines(), start=1):
        if not line.strip():
            continue
        parts = line.strip().split(",")
        if len(parts) != N_SENSORS + 1:
            raise UCIDataError(f"{path}: line {i}: expected {N_SENSORS} readings and a "
                               f"label, got {len(parts)} fields")
        try:
            rows.append([float(x) for x in parts[:N_SENSORS]])
        except ValueError as e:
            raise UCIDataError(f"{path}: line {i}: non-numeric reading ({e})") from e
        if parts[-1] not in LABEL_COST:
            raise UCIDataError(f"{path}: line {i}: unknown label {parts[-1]!r}; allowed: "
                               f"{', '.join(LABEL_COST)}")
        names.append(parts[-1])
    if not rows:
        raise UCIDataError(f"{path}: no data rows")
    r = np.asarray(rows, dtype=np.float32)
    if not np.all(np.isfinite(r)) or np.any(r < 0):
        raise UCIDataError(f"{path}: readings must be finite and >= 0")
    return r, np.asarray(names)


def _slope(z: np.ndarray) -> np.ndarray:
    """Least-squares slope per step along axis 1 of ``z`` (N, w)."""
    t = np.arange(z.shape[1], dtype=np.float64)
    tc = t - t.mean()
    return ((z - z.mean(axis=1, keepdims=True)) * tc).sum(axis=1) / (tc**2).sum()


def uci_features(windows: np.ndarray) -> np.ndarray:
    """The 20 features of windows ``(N, w, 24)`` (vectorised NumPy)."""
    w = np.asarray(windows, dtype=np.float64)
    last = w[:, -1, :]
    closest = w.min(axis=2)
    sec = {k: last[:, v].min(axis=1) for k, v in SECTORS.items()}
    front_series = w[:, :, SECTORS["front"]].min(axis=2)
    f = [
        last.min(1), last.mean(1), last.std(1), last.max(1),
        closest.mean(1), closest.min(1), _slope(closest), closest[:, -1] - closest[:, 0],
        w.var(axis=1).mean(axis=1),
        sec["front"], sec["right"], sec["back"], sec["left"],
        sec["left"] - sec["right"], sec["front"] - sec["back"],
        last[:, [21, 22]].mean(1) - last[:, [2, 3]].mean(1),
        (last < 0.5).sum(1), (last < 1.0).sum(1), last[:, 0], _slope(front_series),
    ]
    return np.stack(f, axis=1).astype(np.float32)


def build_uci_table(path: str | Path | None = None, *, window: int = 10, horizon: int = 5,
                    verify: bool = True, protocol: str = "stratified") -> FeatureTable:
    """Windows (stride 1) of the recording with their worst severity ``horizon`` steps ahead."""
    if window < 2 or horizon < 1:
        raise ConfigError(f"window/horizon: need window >= 2 and horizon >= 1, got "
                         f"{window}, {horizon}")
    r, names = load_readings(path, verify)
    if len(r) < window + horizon:
        raise UCIDataError(f"{path or DEFAULT_PATH}: {len(r)} data rows; windows of {window} "
                           f"steps with a {horizon}-step horizon need at least "
                           f"{window + horizon} (data.window, data.horizon)")
    cost_t = np.array([LABEL_COST[n] for n in names], dtype=np.float32)
    levels = CostLevels()  # the primary scale: the turns' costs 1 and 5 are its levels 1, 2
    level_t = levels.level_of(cost_t)
    ends = np.arange(window - 1, len(r) - horizon)
    ahead = np.stack([level_t[ends + k] for k in range(1, horizon + 1)], axis=1).max(axis=1)
    wins = r[ends[:, None] - (window - 1) + np.arange(window)[None, :]]
    cost = levels.of(ahead)
    d = wins[:, -1].min(axis=1)
    dmax = float(r.max())
    return FeatureTable(
        features=uci_features(wins), raw=wins, target=(ahead > 0).astype(np.int8),
        cost=cost, severity=ahead.astype(np.int8),
        V=np.zeros(len(ends), dtype=np.float32),  # the recording carries no speed
        U_raw=wins[:, -1].std(axis=1).astype(np.float32),
        P=(1.0 - np.minimum(d, dmax) / dmax).astype(np.float32),
        group=np.arange(len(ends)), order=ends.astype(np.int64),
        feature_names=UCI_FEATURE_NAMES, levels=levels,
        info={"source": str(path or DEFAULT_PATH), "window": window, "horizon": horizon,
              "stride": 1, "samples": len(ends), "continuous": True, "protocol": protocol},
    )
