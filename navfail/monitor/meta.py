"""What a monitor is, besides its network: one typed record, made once per fold.

:class:`MonitorMeta` describes the monitor (its input channels and units, window,
horizon, features, model, weighting, data, fold, threshold and how the threshold was
chosen). :class:`FoldScalers` holds the training fold's standardisation. A fold's
checkpoint stores both under its ``navfail`` key; the exported monitor file carries the
description as JSON (``metadata``). Export, the streaming monitor, replay and the
closed loop read them through :meth:`MonitorMeta.from_dict`, which takes every field
as written and refuses a record that lacks one, naming it: no field has a default to
fall back on.

>>> meta = MonitorMeta(channels=("x", "r0"), channel_units=("m", "m"), window=10,
...     horizon=50, feature_names=("f",), feature_config={"window": 10}, model="mlp",
...     arch="mlp", weighting={"scheme": "fixed"}, data="sim", data_fingerprint=None,
...     fold=0, seed=0, n_folds=5, protocol="group_kfold", threshold=0.5,
...     sensing="paper", layouts=None, beam_angles_deg=(0.0,), metrics=None,
...     calibration=None)
>>> MonitorMeta.from_dict(meta.to_dict()) == meta
True
>>> MonitorMeta.from_dict({"window": 10}, "old.ckpt")  # doctest: +ELLIPSIS
Traceback (most recent call last):
...
navfail.checks.ConfigError: old.ckpt: the monitor record lacks ['arch', ... (20 items); ...
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from importlib.metadata import PackageNotFoundError, version
from typing import Any

from navfail.checks import ConfigError, brief


def _tuple(v: Any) -> tuple | None:
    return None if v is None else tuple(v)


#: Record fields a monitor written before they existed may lack (read as None).
OPTIONAL_FIELDS = ("bag_import",)


@dataclass(frozen=True)
class MonitorMeta:
    """The monitor's description (every field required; ``None`` where it does not
    apply: no data fingerprint for logs, no maps, no test metrics yet, no calibration;
    no channels, feature configuration or sensing for data that cannot feed a monitor,
    the UCI recording)."""

    channels: tuple[str, ...] | None
    channel_units: tuple[str, ...] | None
    window: int
    horizon: int
    feature_names: tuple[str, ...]
    feature_config: dict[str, Any] | None  # navfail.features.FeatureExtractor's arguments
    model: str  # the config's name (lr, mlp, conv1d)
    arch: str  # the network (navfail.models.networks)
    weighting: dict[str, Any]  # the scheme and its parameters
    data: str | None
    data_fingerprint: str | None
    fold: int
    seed: int
    n_folds: int
    protocol: str
    threshold: float
    sensing: str | None
    layouts: dict[str, Any] | None
    beam_angles_deg: tuple[float, ...] | None
    metrics: dict[str, float] | None  # the fold's test metrics
    calibration: dict[str, Any] | None  # how the threshold was chosen
    #: the bag import's settings of the training log (None: not from bags, or older)
    bag_import: dict[str, Any] | None = None

    def __post_init__(self) -> None:
        for name in ("channels", "channel_units", "feature_names", "beam_angles_deg"):
            object.__setattr__(self, name, _tuple(getattr(self, name)))

    def to_dict(self) -> dict[str, Any]:
        """Plain types (lists for tuples), for a checkpoint or a monitor file's JSON."""
        return {k: list(v) if isinstance(v, tuple) else v
                for k, v in dataclasses.asdict(self).items()}

    @classmethod
    def from_dict(cls, d: Any, where: str = "the monitor") -> MonitorMeta:
        """The record of a checkpoint's ``navfail`` key or a monitor file's metadata;
        other keys (the scalers, the file's own notes) are left to their readers."""
        if not isinstance(d, dict):
            raise ConfigError(f"{where}: the monitor record must be a mapping, got "
                              f"{type(d).__name__}")
        names = [f.name for f in dataclasses.fields(cls)]
        missing = [n for n in names if n not in d and n not in OPTIONAL_FIELDS]
        if missing:
            raise ConfigError(f"{where}: the monitor record lacks {brief(sorted(missing))}; "
                              "it was written by an older navfail: train the fold (and "
                              "export it) again")
        return cls(**{n: d[n] for n in names if n in d})

    def replace(self, **changes: Any) -> MonitorMeta:
        """A copy with ``changes`` (e.g. the test metrics, a calibrated threshold)."""
        return dataclasses.replace(self, **changes)


@dataclass(frozen=True)
class FoldScalers:
    """The training fold's standardisation: feature and raw-channel means and standard
    deviations, and the uncertainty range of the context."""

    feature_mean: tuple[float, ...]
    feature_std: tuple[float, ...]
    raw_mean: tuple[float, ...]
    raw_std: tuple[float, ...]
    u_range: tuple[float, float]

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            object.__setattr__(self, f.name, tuple(float(v) for v in getattr(self, f.name)))

    def to_dict(self) -> dict[str, list[float]]:
        return {k: list(v) for k, v in dataclasses.asdict(self).items()}

    @classmethod
    def from_dict(cls, d: Any, where: str = "the checkpoint") -> FoldScalers:
        names = [f.name for f in dataclasses.fields(cls)]
        if not isinstance(d, dict) or any(n not in d for n in names):
            raise ConfigError(f"{where}: no fold scalers ({', '.join(names)}); it was "
                              "written by an older navfail: train the fold again")
        return cls(**{n: d[n] for n in names})


def navfail_version() -> str:
    try:
        return version("navfail")
    except PackageNotFoundError:  # pragma: no cover - running from a bare checkout
        return "unknown"


def monitor_info(meta: MonitorMeta) -> dict[str, Any]:
    """A monitor file's metadata: its record, the navfail version and what its inputs and
    outputs mean (every format, neural or tree)."""
    return {
        **meta.to_dict(),
        "navfail_version": navfail_version(),
        "outputs": "forward(raw (B, w, C)) -> (probability (B,), alert (B,)); "
                   "push(step (C,)) -> (probability, alert, ready)",
        "dropped_reading": "a NaN or +inf range is taken as no echo (maximum range)",
        "clearance": ("channel 'clearance': distance (m) from the robot centre to the nearest "
                      "obstacle surface in any direction (a 360-degree scan or a costmap), "
                      "capped at the maximum range; NaN or +inf: nothing within range")
        if "clearance" in meta.channels else None,
    }


def check_can_alert(threshold: float, where: str, allow_silent: bool = False) -> None:
    """Refuse a monitor that can never alert: at a threshold of 1 or above no probability
    of a scored window reaches it (only the fail-safe's 1.0 of refused input does), so
    the monitor fails open. A calibration whose alpha is at or above the risk of never
    alerting chooses such a threshold; ``allow_silent=True`` exports it all the same."""
    if threshold >= 1.0 and not allow_silent:
        raise ConfigError(
            f"threshold: {where}'s threshold is {threshold:g}: no window's probability "
            "reaches it, so this monitor would never alert (it fails open). Its "
            "calibration's alpha is at or above the risk of never alerting: train with a "
            "lower calibration.alpha (or calibration=target_fpr), give threshold=<t> "
            "here, or pass allow_silent=true to export it anyway")
