"""A job's objects, built from its config groups once, at the top of the job.

Each entry of :data:`BUILDERS` turns one config group (its path in the job's config)
into the object the job works with, checked: a bad field is one error naming
``<group>.<field>`` and the allowed values, before any work. Only these groups are built
(configs are code: nothing is instantiated from a ``_target_`` a config names).

>>> from omegaconf import OmegaConf
>>> cfg = OmegaConf.create({"labels": {"near_miss_m": 0.4}, "calibration": None})
>>> labels, cal = build(cfg, "labels", "calibration")
>>> labels.near_miss_m, cal["method"]
(0.4, 'none')
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from omegaconf import DictConfig, OmegaConf


def _labels(d: Any) -> Any:
    from navfail.data.logs import Labels

    return Labels.from_dict(d, "labels")


def _bag(d: Any) -> Any:
    from navfail.data.bags import BagImport

    return BagImport.from_dict(d, "bag")


def _calibration(d: Any) -> dict[str, Any]:
    from navfail.calibration import check_calibration

    return check_calibration(d)


def _weighting(d: Any) -> Any:
    from navfail.weighting import Weighting

    return Weighting.from_dict(d)


def _sim(d: Any) -> Any:
    from navfail.checks import ConfigError
    from navfail.sim import SimConfig

    if d.get("kind", "sim") != "sim":
        raise ConfigError(f"data.kind: {d.get('kind')!r} is recorded data, not simulated; "
                          "choose data=sim or data=sim_collision")
    return SimConfig.from_dict(d)


def _windows(d: Any) -> Any:
    from navfail.windows import WindowConfig

    return WindowConfig.from_dict(d)


#: config group path -> builder of the job's object from the group's resolved values
BUILDERS: dict[str, Callable[[Any], Any]] = {
    "labels": _labels, "bag": _bag, "calibration": _calibration, "weighting": _weighting,
    "data": _sim, "data.windows": _windows}


def build(cfg: DictConfig, *groups: str) -> tuple[Any, ...]:
    """The objects of ``groups`` (paths in ``cfg``, keys of :data:`BUILDERS`), in order;
    a group the config lacks is built from None (its defaults)."""
    out = []
    for path in groups:
        if path not in BUILDERS:
            raise KeyError(f"{path}: no builder (one of {', '.join(BUILDERS)})")
        node = OmegaConf.select(cfg, path)
        value = OmegaConf.to_container(node, resolve=True) if OmegaConf.is_config(node) \
            else node
        out.append(BUILDERS[path](value))
    return tuple(out)
