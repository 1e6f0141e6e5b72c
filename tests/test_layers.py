"""The import graph flows one way: no cycles between navfail's modules, and no import
from a lower layer into a higher one."""

import ast

from tests.conftest import ROOT

PKG = ROOT / "navfail"
#: Lower layers must not import higher ones (the shared formats and metrics know nothing
#: of experiments, reports or scripts' helpers).
FORBIDDEN = {
    "navfail.metrics": ("navfail.experiments", "navfail.report", "navfail.sim",
                        "navfail.data", "navfail.cli"),
    "navfail.report": ("navfail.experiments", "navfail.cli"),
    "navfail.data.table": ("navfail.data.simulated", "navfail.data.uci", "navfail.sim"),
    "navfail.sim": ("navfail.data", "navfail.experiments", "navfail.report",
                    "navfail.monitor"),
    "navfail.checks": ("navfail.",),
    "navfail.files": ("navfail.",),
    "navfail.monitor.module": ("navfail.experiments", "navfail.report", "navfail.data"),
    # the monitor runtime is deployable alone: it drives no simulator and runs no experiment
    "navfail.monitor": ("navfail.sim", "navfail.experiments", "navfail.report",
                        "navfail.data", "navfail.cli"),
}


def _graph() -> dict[str, set[str]]:
    mods = {}
    for f in PKG.rglob("*.py"):
        name = ".".join(f.relative_to(ROOT).with_suffix("").parts).removesuffix(".__init__")
        deps = set()
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module and \
                    node.module.startswith("navfail"):
                deps |= {node.module} | {f"{node.module}.{a.name}" for a in node.names}
            elif isinstance(node, ast.Import):
                deps |= {a.name for a in node.names if a.name.startswith("navfail")}
        mods[name] = deps
    # a package and its own submodules (``from navfail.sim import kernels``) are one unit
    return {m: {d for d in ds if d in mods and d != m and not m.startswith(d + ".")
                and not d.startswith(m + ".")} for m, ds in mods.items()}


def test_no_import_cycles():
    g = _graph()
    state: dict[str, int] = {}

    def visit(m, path):
        state[m] = 1
        for d in sorted(g[m]):
            assert state.get(d) != 1, "import cycle: " + " -> ".join([*path, d])
            if d not in state:
                visit(d, [*path, d])
        state[m] = 2

    for m in sorted(g):
        if m not in state:
            visit(m, [m])


def test_lower_layers_do_not_import_higher_ones():
    bad = [(m, d) for m, ds in _graph().items() for low, highs in FORBIDDEN.items()
           if m == low or m.startswith(low + ".") for d in ds
           if d.startswith(highs) and not d.startswith(low)]
    assert not bad, bad


def test_only_the_jobs_import_the_jobs():
    """``navfail.jobs`` is the top: the Hydra entry points; nothing below imports it."""
    bad = [(m, d) for m, ds in _graph().items() if not m.startswith("navfail.jobs")
           for d in ds if d.startswith("navfail.jobs")]
    assert not bad, bad
