"""Every code block of the README and docs/ stays pasteable.

Python blocks run as scripts (with the few names a block leaves to the reader, such as
``robot_steps()``, defined first). Each command line of a shell block that calls a
navfail job is composed by Hydra (``--cfg job``): a renamed setting, group or option
fails here. Commands that need a cluster, a placeholder path or longer than a minute
are composed, not run; ``make run`` and ``make test-all`` are what CI runs.
"""

from __future__ import annotations

import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

from tests.conftest import ROOT, script_in_process, train_in_process

DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
BLOCK = re.compile(r"^```(\w*)\n(.*?)^```", re.S | re.M)


def blocks(lang: str) -> list[tuple[str, int, str]]:
    """``(file, block number, text)`` of every ``lang`` block."""
    out = []
    for f in DOCS:
        found = [m for m in BLOCK.finditer(f.read_text()) if m.group(1) == lang]
        out += [(f.name, k, m.group(2)) for k, m in enumerate(found)]
    return out


def commands() -> list[tuple[str, str]]:
    """``(where, command line)`` of each shell line that runs a navfail job."""
    out = []
    for name, k, text in blocks("bash"):
        joined = text.replace("\\\n", " ")
        for line in joined.splitlines():
            line = line.split(" # ")[0].split("   #")[0].strip()
            if re.search(r"(scripts/\w+\.py|-m study\.\w+)", line):
                out.append((f"{name} block {k}", line))
    return out


def job_args(line: str) -> tuple[str, list[str]]:
    """The job (``scripts/<job>.py``) and the overrides of one command line; a sweep is
    composed as its first job (``-m`` dropped, each list's first value)."""
    words = shlex.split(line.replace("<", "PLACEHOLDER_").replace(">", ""))
    at = next(i for i, w in enumerate(words) if w.startswith(("scripts/", "study.")))
    job = re.sub(r"^(scripts/|study\.)|\.py$", "", words[at])
    # "[threshold=0.3]": an optional setting, written in brackets
    words = [w[1:-1] if w.startswith("[") and w.endswith("]") else w for w in words]
    args = [w for w in words[at + 1:] if w != "-m" and w != "..." and "=" in w]
    return job, [a.split("=", 1)[0] + "=" + a.split("=", 1)[1].split(",")[0] for a in args]


def _has(module: str) -> bool:
    import importlib.util

    return importlib.util.find_spec(module) is not None


NEEDS = {"submitit": "hydra_plugins.hydra_submitit_launcher"}


@pytest.mark.parametrize(("where", "line"), commands(), ids=lambda v: v[:70])
def test_every_documented_command_composes(where, line, capsys, monkeypatch):
    job, args = job_args(line)
    for word, module in NEEDS.items():
        if word in line and not _has(module):
            pytest.skip(f"{where}: {line!r} needs {module} (an optional extra)")
    code, out, err = script_in_process(job, [*args, "--cfg", "job"], capsys, monkeypatch)
    assert code == 0, f"{where}: {line}\n{err[-1500:]}"
    assert out.strip(), f"{where}: {line} composed nothing"


#: What a block leaves to the reader, defined before it runs (by its first line).
PRELUDE = {
    "from navfail.monitor.streaming import StreamingMonitor": """
from navfail.sim import SimConfig, simulate
from navfail.sim.env import NavigationEnv, Autopilot
env = NavigationEnv(SimConfig.from_dict({"n_episodes": 1}), seed=0)
env.reset()
def robot_steps():
    for _ in range(30):
        Autopilot(env).step()
        yield env.state_vector()
def slow_down():
    pass
""",
}


def _python_blocks() -> list:
    out = []
    for name, k, text in blocks("python"):
        slow = "L.Trainer" in text  # trains an MLP on the default dataset
        out.append(pytest.param(name, k, text, id=f"{name}-{k}",
                                marks=[pytest.mark.slow] if slow else []))
    return out


@pytest.mark.parametrize(("name", "k", "text"), _python_blocks())
def test_every_python_block_runs(name, k, text, tmp_path, small_monitor):
    prelude = PRELUDE.get(text.splitlines()[0], "")
    if "monitor.pt" in text:
        (tmp_path / "monitor.pt").write_bytes(small_monitor.read_bytes())
    script = tmp_path / "block.py"
    script.write_text(prelude + "\n" + text)
    r = subprocess.run([sys.executable, str(script)], cwd=tmp_path, capture_output=True,
                       text=True, timeout=900)
    assert r.returncode == 0, f"{name} python block {k}:\n{r.stderr[-2000:]}"
    for expected in re.findall(r"print\(.*\)\s+# ([\d.]+):", text):  # "# 0.5: ..."
        assert expected in r.stdout.split(), (name, k, r.stdout)


@pytest.fixture(scope="module")
def small_monitor(tmp_path_factory):
    """A small LR monitor, exported: what the README's ``monitor.pt`` stands for."""
    from navfail.training.export import export_monitor

    out = tmp_path_factory.mktemp("doc_monitor")
    res = train_in_process(["data.n_episodes=40", "data.windows.n_normal=800", "model=lr",
                            "model.max_epochs=3", "weighting=fixed", "fold=0"], out / "run")
    return Path(export_monitor(res["folds"][0]["checkpoint"], out / "monitor.pt"))
