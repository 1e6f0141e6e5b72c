"""Hostile input, round two: every list-valued setting, the new surfaces (bag import,
replay, export, launchers, the closed loop) and faults in the middle of work. Each test
would fail on the code before this round."""

from __future__ import annotations

import os

import pytest
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from tests.conftest import ROOT, script_in_process

JOBS = ("train", "closed_loop", "reproduce", "simulate", "import_bag", "replay")


def _list_settings() -> list[tuple[str, str]]:
    """Every list-valued setting of every job's default config (found, not typed in, so a
    new list setting is covered the day it is added)."""
    os.environ.setdefault("NAVFAIL_ROOT", str(ROOT))

    def walk(c, pre=""):
        for k, v in c.items():
            if isinstance(v, list):
                yield f"{pre}{k}"
            elif isinstance(v, dict):
                yield from walk(v, f"{pre}{k}.")

    out = []
    for job in JOBS:
        with initialize_config_dir(str(ROOT / "configs"), version_base="1.3"):
            cfg = compose(job)
        c = OmegaConf.to_container(cfg, resolve=False)
        c.pop("hydra", None)
        out += [(job, k) for k in walk(c)]
    return out


LIST_SETTINGS = _list_settings()


def test_every_job_has_list_settings_to_check():
    jobs = {j for j, _ in LIST_SETTINGS}
    assert jobs == set(JOBS) and len(LIST_SETTINGS) >= 40


@pytest.mark.parametrize(("job", "key"), LIST_SETTINGS, ids=[f"{j}:{k}" for j, k in
                                                             LIST_SETTINGS])
def test_a_string_where_a_list_belongs_is_refused_by_name(job, key, tmp_path, capsys,
                                                           monkeypatch):
    """``policies=scale`` was read letter by letter (``unknown 's'``); every list setting
    of every job now refuses a string before any work, naming the setting."""
    args = [f"{key}=scale", f"hydra.run.dir={tmp_path}"]
    if job in ("import_bag", "replay"):  # the settings are read after these are given
        args += ["bags=x" if job == "import_bag" else "monitor=x", "out=x.parquet"
                 if job == "import_bag" else "log=x"]
    code, _, err = script_in_process(job, args, capsys, monkeypatch,
                                     {"NAVFAIL_CACHE_DIR": str(tmp_path / "cache")})
    assert code == 2, err[-2000:]
    line = err.strip().splitlines()[-1]
    assert line.startswith("error: ") and "must be a list" in line, line
    assert key.rsplit(".", 1)[-1] in line, line
