"""The import graph flows one way: the product (``navfail``) never imports the study
(``study``), no lower layer imports a higher one, and there is no import circle, module by
module or folder by folder."""

import ast

from tests.conftest import ROOT

PACKAGES = ("navfail", "study")
#: Lower layers must not import higher ones (the shared formats and metrics know nothing
#: of training, reports or scripts' helpers).
FORBIDDEN = {
    # the product is installable alone: nothing in it reads the study
    "navfail": ("study",),
    "navfail.metrics": ("navfail.training", "navfail.report", "navfail.sim",
                        "navfail.data", "navfail.cli", "navfail.models", "navfail.monitor"),
    "navfail.report": ("navfail.training", "navfail.cli", "navfail.models"),
    "navfail.data.table": ("navfail.data.simulated", "navfail.data.uci", "navfail.sim"),
    "navfail.sim": ("navfail.data", "navfail.training", "navfail.report",
                    "navfail.monitor", "navfail.models"),
    "navfail.checks": ("navfail.",),
    "navfail.files": ("navfail.",),
    "navfail.channels": ("navfail.",),
    "navfail.mission": ("navfail.",),
    # the monitor runtime is deployable alone: it drives no simulator, trains nothing and
    # reads no model code (a checkpoint becomes a monitor in navfail.training.export)
    "navfail.monitor": ("navfail.sim", "navfail.training", "navfail.report",
                        "navfail.data", "navfail.cli", "navfail.models"),
    # a model is fitted and scored; writing it as a monitor is training's
    "navfail.models": ("navfail.monitor", "navfail.training", "navfail.report"),
    "navfail.data": ("navfail.monitor", "navfail.models", "navfail.training"),
    "navfail.training": ("navfail.jobs",),
}


def _modules() -> dict[str, ast.Module]:
    out = {}
    for pkg in PACKAGES:
        for f in (ROOT / pkg).rglob("*.py"):
            name = ".".join(f.relative_to(ROOT).with_suffix("").parts).removesuffix(
                ".__init__")
            out[name] = ast.parse(f.read_text())
    return out


def _graph() -> dict[str, set[str]]:
    trees = _modules()
    mods = {}
    for name, tree in trees.items():
        deps = set()
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.module and \
                    node.module.startswith(PACKAGES):
                deps |= {node.module} | {f"{node.module}.{a.name}" for a in node.names}
            elif isinstance(node, ast.Import):
                deps |= {a.name for a in node.names if a.name.startswith(PACKAGES)}
        mods[name] = deps
    # a package and its own submodules (``from navfail.sim import kernels``) are one unit
    return {m: {d for d in ds if d in mods and d != m and not m.startswith(d + ".")
                and not d.startswith(m + ".")} for m, ds in mods.items()}


def _cycle(g: dict[str, set[str]]) -> list[str] | None:
    state: dict[str, int] = {}

    def visit(m, path):
        state[m] = 1
        for d in sorted(g.get(m, ())):
            if state.get(d) == 1:
                return [*path, d]
            if d not in state and (found := visit(d, [*path, d])):
                return found
        state[m] = 2
        return None

    for m in sorted(g):
        if m not in state and (found := visit(m, [m])):
            return found
    return None


def _folder(module: str) -> str:
    """The folder a module lives in (a package's ``__init__`` is its own folder)."""
    path = ROOT.joinpath(*module.split("."))
    return module if path.is_dir() else module.rpartition(".")[0]


def test_no_import_cycles_between_modules():
    cycle = _cycle(_graph())
    assert cycle is None, "import cycle: " + " -> ".join(cycle)


def test_no_import_cycles_between_folders():
    folders: dict[str, set[str]] = {}
    for m, ds in _graph().items():
        folders.setdefault(_folder(m), set()).update(
            _folder(d) for d in ds if _folder(d) != _folder(m))
    # a folder and the folders inside it are one unit, as a package and its modules are
    g = {f: {d for d in ds if not d.startswith(f + ".") and not f.startswith(d + ".")}
         for f, ds in folders.items()}
    cycle = _cycle(g)
    assert cycle is None, "folder import cycle: " + " -> ".join(cycle)


def test_lower_layers_do_not_import_higher_ones():
    bad = [(m, d) for m, ds in _graph().items() for low, highs in FORBIDDEN.items()
           if m == low or m.startswith(low + ".") for d in ds
           if d.startswith(highs) and not d.startswith(low + ".") and d != low]
    assert not bad, bad


def test_the_rule_catches_an_upward_import():
    """The check reads what it should: a made-up monitor module importing a model is
    caught."""
    g = _graph() | {"navfail.monitor.fake": {"navfail.models.networks"}}
    bad = [(m, d) for m, ds in g.items() if m.startswith("navfail.monitor")
           for d in ds if d.startswith(FORBIDDEN["navfail.monitor"])]
    assert bad == [("navfail.monitor.fake", "navfail.models.networks")]
    assert _cycle({"a": {"b"}, "b": {"a"}}) == ["a", "b", "a"]


def test_only_the_jobs_import_the_jobs():
    """``navfail.jobs`` is the product's top: the Hydra entry points; nothing in the
    product below imports it (the study's jobs build on its ``hydra_job``)."""
    bad = [(m, d) for m, ds in _graph().items()
           if m.startswith("navfail") and not m.startswith("navfail.jobs")
           for d in ds if d.startswith("navfail.jobs")]
    assert not bad, bad
