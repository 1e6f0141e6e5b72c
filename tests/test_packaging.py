"""What ``pip install .`` installs: the product alone. The wheel holds ``navfail`` (and
its Hydra launcher plugin) and no module of the study; every module of it imports where
the study cannot, and a user's path (simulate a log, train, export, replay) runs on it."""

from __future__ import annotations

import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from tests.conftest import ROOT

STUDY_WORDS = ("analyses", "claims", "reproduce", "launchers", "closed_loop", "study")


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> Path:
    """The wheel ``pip`` builds from the checkout, unpacked as ``pip install`` lays it
    out (site-packages: the top-level folders of the wheel)."""
    tmp = tmp_path_factory.mktemp("wheel")
    subprocess.run([sys.executable, "-m", "pip", "wheel", str(ROOT), "--no-deps",
                    "--no-build-isolation", "-q", "-w", str(tmp)], check=True,
                   capture_output=True, cwd=tmp)
    (wheel,) = tmp.glob("navfail-*.whl")
    site = tmp / "site"
    with zipfile.ZipFile(wheel) as z:
        z.extractall(site)
    return site


def _env(site: Path) -> dict[str, str]:
    """The unpacked wheel first on the path; the checkout's study out of reach."""
    return {**os.environ, "PYTHONPATH": str(site), "NAVFAIL_ROOT": str(ROOT)}


def test_the_wheel_holds_the_product_and_no_study_module(installed):
    tops = {p.name for p in installed.iterdir() if not p.name.endswith(".dist-info")}
    assert tops == {"navfail", "hydra_plugins"}
    files = [p.relative_to(installed).as_posix() for p in installed.rglob("*.py")]
    assert any(f == "navfail/metrics/__init__.py" for f in files)
    assert not [f for f in files if any(w in f for w in STUDY_WORDS)]


@pytest.mark.slow  # in .ci/run (make test-all), not make test
def test_every_installed_module_imports_without_the_study(installed, tmp_path):
    code = (
        "import importlib, pkgutil, sys\n"
        "import navfail\n"
        f"assert navfail.__file__.startswith({str(installed)!r}), navfail.__file__\n"
        "names = [m.name for m in pkgutil.walk_packages(navfail.__path__, 'navfail.')]\n"
        "for n in names:\n"
        "    importlib.import_module(n)\n"
        "assert not [m for m in sys.modules if m.split('.')[0] == 'study']\n"
        "try:\n"
        "    import study\n"
        "except ModuleNotFoundError:\n"
        "    print(len(names))\n"
        "else:\n"
        "    raise SystemExit('the study is importable: ' + str(study.__path__))\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       env=_env(installed), cwd=tmp_path)
    assert r.returncode == 0, r.stderr[-3000:]
    assert int(r.stdout) > 60


@pytest.mark.slow  # in .ci/run (make test-all), not make test
def test_a_users_path_runs_on_the_installed_product(installed, tmp_path):
    """simulate a log -> train -> export -> replay, each a script of the checkout run on
    the unpacked wheel (the scripts' folder, not the checkout, is on the path)."""
    env = _env(installed)

    def script(name: str, *args: str) -> str:
        r = subprocess.run([sys.executable, str(ROOT / "scripts" / f"{name}.py"), *args,
                            f"hydra.run.dir={tmp_path / name}",
                            f"paths.cache_dir={tmp_path / 'cache'}"],
                           capture_output=True, text=True, env=env, cwd=tmp_path, timeout=600)
        assert r.returncode == 0, f"{name}: {r.stderr[-3000:]}"
        return r.stdout

    script("simulate", "data.n_episodes=30", f"export={tmp_path / 'log.parquet'}")
    script("train", "model=lr", "weighting=adaptive", "data.n_episodes=40", "n_folds=2",
           "tensorboard=false", f"paths.checkpoint_dir={tmp_path / 'ck'}")
    (ckpt,) = (tmp_path / "ck").glob("train/*/fold_0/best.ckpt")
    script("export", f"ckpt={ckpt}", f"out={tmp_path / 'monitor.pt'}")
    out = script("replay", f"monitor={tmp_path / 'monitor.pt'}",
                 f"log={tmp_path / 'log.parquet'}", "max_figures=1")
    assert "ticks" in out and (tmp_path / "replay" / "alerts.csv").exists()
