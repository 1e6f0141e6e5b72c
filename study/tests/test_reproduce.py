"""The reproduction pipeline: profile=quick end to end, caching, the report's shape."""

from __future__ import annotations

import csv
import json
import re
import subprocess
from pathlib import Path

import numpy as np
import pytest

from navfail.calibration import threshold_for_fpr, threshold_max_cw_f1
from navfail.checks import ConfigError
from navfail.training import runs, spec
from study.analyses import REGISTRY, verdicts
from study.report.reproduction import fmt_cell
from study.reproduce import analysis_key, select
from tests.conftest import ROOT, config_dir, script_in_process

NUMBER = re.compile(r"^[+-]?\d[\d,]*(\.\d+)?(e[+-]?\d+)?$")
SECTIONS = [(a.name, a.title) for a in REGISTRY]
#: The default profile's report: every section but the logs' (no logs given) and the
#: optional analyses it leaves out of ``all`` (the families, run by name)
PAPER_SECTIONS = [title for name, title in SECTIONS if name not in ("closed_loop", "logs",
                                                                    "families")]
#: Sections beyond the paper with no paper value to print beside ours.
NO_PAPER_VALUE = {title for name, title in SECTIONS if name in (
    "closed_loop", "unseen_maps", "guarantees", "deployment", "tuned_threshold", "families")}
#: Every section a run without episode logs writes (``logs`` needs data.logs.path).
RUN_SECTIONS = [title for name, title in SECTIONS if name != "logs"]


def reproduce(args, run_dir, env, python):
    cmd = [python, str(ROOT / "scripts" / "reproduce.py"), "profile=quick", *args,
           f"hydra.run.dir={run_dir}"]
    return subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=ROOT, timeout=900)


def reproduce_here(args, run_dir, env, capsys, monkeypatch):
    """``reproduce`` in this process (no second interpreter start)."""
    code, out, err = script_in_process(
        "reproduce", ["profile=quick", *args, f"hydra.run.dir={run_dir}"], capsys,
        monkeypatch, env)
    return subprocess.CompletedProcess([], code, out, err)


def sections(md: str) -> dict[str, str]:
    parts = re.split(r"^## ", md, flags=re.M)[1:]
    return {p.splitlines()[0].strip(): p for p in parts}


def check_cells_parse(body: str) -> int:
    """Every data cell of every table is a label or a number we can read back."""
    n = 0
    for line in body.splitlines():
        if not line.startswith("| ") or line.startswith("|---"):
            continue
        for c in line.strip("|").split("|"):
            c = c.strip()
            m = re.match(r"^(\S+)(?: ± (\S+))?(?: \(paper (\S+), Δ (\S+)\))?$", c)
            if m and NUMBER.match(m.group(1)):
                float(m.group(1).replace(",", ""))
                for g in m.groups()[1:]:
                    if g is not None and g != "n/a":
                        assert NUMBER.match(g), (c, g)
                if m.group(3) and m.group(4) != "n/a":
                    ours, ref, d = (float(m.group(i).replace(",", "")) for i in (1, 3, 4))
                    assert abs(ours - ref - d) <= 1.01 * 10 ** -_decimals(m.group(1)), c
                n += 1
    return n


def _decimals(s: str) -> int:
    return len(s.split(".")[1]) if "." in s else 0


def assert_report(md: str, expect: list[str]) -> None:
    got = sections(md)
    for title in expect:
        assert title in got, f"missing section {title!r}"
        body = got[title]
        if title.startswith("12."):  # figures only
            assert "![" in body, title
            continue
        assert check_cells_parse(body) > 0, title
        if title not in NO_PAPER_VALUE:
            assert "(paper " in body, f"{title}: no paper value"
    assert "Verdicts on the paper's claims" in got
    assert "Run time and memory" in got


def _quick_config(*overrides: str) -> dict:
    """The quick profile's reproduction config, resolved, with ``overrides``."""
    import os

    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    os.environ.setdefault("NAVFAIL_ROOT", str(ROOT))
    with initialize_config_dir(str(config_dir("reproduce")), version_base="1.3"):
        cfg = compose("reproduce", overrides=["profile=quick", *overrides])
    return OmegaConf.to_container(cfg, resolve=True)


def _store_copy(quick, tmp_path, script_env):
    """A private copy of the quick store (tests that edit it leave the shared one alone)."""
    import shutil

    shutil.copytree(quick["cache"], tmp_path / "cache")
    return script_env  # its NAVFAIL_CACHE_DIR is tmp_path / "cache"


@pytest.mark.slow  # in .ci/run (make test-all), not make test
def test_quick_profile_end_to_end_and_resume(quick, tmp_path, script_env, capsys,
                                             monkeypatch):
    script_env = dict(script_env, NAVFAIL_CACHE_DIR=str(quick["cache"]))
    out = quick["out"]
    md = (out / "REPRODUCTION.md").read_text()
    assert_report(md, RUN_SECTIONS)
    # the quick profile says at the top that it is not for conclusions, and each verdict
    # printed names the profile it was judged on
    assert md.splitlines()[2].startswith("> **quick profile: for trying the pipeline, not "
                                         "for conclusions")
    assert "Judged on the `quick` profile" in md
    assert re.search(r"\[reproduce\] (holds|does not hold|holds partly|not tested|"
                     r"operating-point effect|varies by seed) \(quick profile\): ",
                     quick["stdout"])
    for fig in ("figure1", "figure2", "frontier", "lambda", "closed_loop", "guarantees"):
        assert (out / "figures" / f"{fig}.png").stat().st_size > 10_000
    # conformal risk control: the tidy table, and the guarantee on the quick data
    with open(out / "tables" / "guarantees__crc.csv") as f:
        crc = list(csv.DictReader(f))
    assert list(crc[0])[:8] == ["model", "weighting", "alpha", "realized_risk_mean",
                                "realized_risk_p90", "fpr_mean", "threshold_mean",
                                "n_calibration_episodes"]
    done = [r for r in crc if r["realized_risk_mean"]]
    assert done and all(float(r["realized_risk_mean"]) <= float(r["alpha"]) + 0.002
                        for r in done)
    assert {r["alpha"] for r in crc} - {r["alpha"] for r in done} == {"0.005"}  # n = 120
    tab = json.loads((out / "tables" / "ablation__table4.json").read_text())
    rows = {(t["row"], t["metric"]): t for t in tab}
    fx = rows[("condition=Fixed cons.", "hsr")]
    assert fx["paper"] == 0.985 and abs(fx["diff"] - (fx["ours"] - 0.985)) < 1e-12
    assert rows[("condition=trivial: all positive", "fpr")]["ours"] == 1.0
    assert "holds" in sections(md)["Verdicts on the paper's claims"]
    # a second run reuses every stored analysis and cross-validation
    r2 = reproduce_here([], tmp_path / "b", script_env, capsys, monkeypatch)
    assert r2.returncode == 0, r2.stderr[-3000:]
    assert "[reproduce] models ..." not in r2.stdout
    md2 = (tmp_path / "b" / "REPRODUCTION.md").read_text()
    assert md2.split("## Run time")[0].split("\n", 3)[3] == md.split("## Run time")[0].split(
        "\n", 3)[3]
    # one analysis with a changed setting is recomputed from the cached runs
    r3 = reproduce_here(["analysis=paired", "analyses.paired.n_boot=50"], tmp_path / "c",
                        script_env, capsys, monkeypatch)
    assert r3.returncode == 0, r3.stderr[-3000:]
    assert "[reproduce] paired ..." in r3.stdout and "fold 0:" not in r3.stdout + r3.stderr
    assert list(sections((tmp_path / "c" / "REPRODUCTION.md").read_text())) == [
        "Verdicts on the paper's claims", SECTIONS[6][1], "Run time and memory"]


@pytest.mark.slow  # in .ci/run (make test-all), not make test
def test_corrupt_or_edited_stored_result_is_recomputed(quick, tmp_path, script_env, capsys,
                                                       monkeypatch):
    script_env = _store_copy(quick, tmp_path, script_env)
    stored = list((tmp_path / "cache" / "reproduce" / "analyses").glob("robustness-*.json"))
    assert len(stored) == 1
    good = json.loads(stored[0].read_text())
    # a hand-edited number: the content hash catches it, the number is never published
    edited = json.loads(stored[0].read_text())
    edited["result"]["tables"]["table7"]["rows"][0]["cells"]["hsr"]["ours"] = 0.999999
    stored[0].write_text(json.dumps(edited))
    r = reproduce_here(["analysis=robustness"], tmp_path / "b", script_env, capsys,
                       monkeypatch)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "content differs from its sha256" in r.stdout
    assert "0.999999" not in (tmp_path / "b" / "results.json").read_text()
    again = json.loads(stored[0].read_text())["result"]
    assert again["tables"] == good["result"]["tables"]  # recomputed: the same numbers
    stored[0].write_text("{ truncated")
    r = reproduce_here(["analysis=robustness"], tmp_path / "c", script_env, capsys,
                       monkeypatch)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "discarding stored result" in r.stdout
    assert json.loads(stored[0].read_text())["result"]["tables"]["table7"]["rows"]


@pytest.mark.parametrize("arg,message", [
    ("analysis=tabel4", "analysis: unknown 'tabel4'; allowed: all, report, models"),
    ("analysis=[models,nope]", "analysis: unknown 'nope'"),
    ("analyses.models.models=[lr,svm]", "analyses.models.models: unknown model 'svm'; allowed:"),
    ("analyses.frontier.fprs=[0.1,1.5]", "analyses.frontier.fprs: must be a finite number in"),
    ("analyses.sensitivity.cost_ratios=[[1,2]]",
     "analyses.sensitivity.cost_ratios: must be three positive"),
    ("analyses.guarantees.losses=[worst]", "analyses.guarantees.losses: unknown 'worst'"),
    ("analyses.guarantees.runs=[{model: svm, weightings: [fixed]}]",
     "analyses.guarantees.runs: unknown model 'svm'"),
    ("+analyses.closed_loop.policies=[brake]",
     "analyses.closed_loop.policies: unknown 'brake'"),
    ("+analyses.closed_loop.weighting_params.fixd.lam=1",
     "analyses.closed_loop.weighting_params.fixd: unknown setting"),
    # any file is not a published report: refused before any work, saying why
    (f"confirm_against={Path(__file__).resolve().parents[2] / 'README.md'}",
     "is not a published report: it has no verdict table"),
])
def test_bad_settings_are_clear_errors_before_any_work(arg, message, tmp_path):
    """In-process: the checks ``scripts/reproduce.py`` runs before any work (its exit code
    and one-line message: ``test_script_refuses_bad_settings``)."""
    from study.reproduce import check_config

    c = _quick_config(arg, f"paths.output_dir={tmp_path}")
    with pytest.raises(ValueError, match=re.escape(message)):
        select(c["analysis"])
        check_config(c)


def test_script_refuses_bad_settings(tmp_path, script_env, capsys, monkeypatch):
    code, _, err = script_in_process("reproduce", ["profile=quick", "analysis=tabel4",
                                                   f"hydra.run.dir={tmp_path / 'a'}"],
                                     capsys, monkeypatch, script_env)
    assert code == 2, err[-2000:]
    assert "error: analysis: unknown 'tabel4'" in err and "Traceback" not in err
    assert not (tmp_path / "cache").exists()  # failed before simulating anything


def test_committed_report_has_every_section():
    md = (ROOT / "docs" / "REPRODUCTION.md").read_text()
    assert_report(md, PAPER_SECTIONS)
    assert "profile `default`" in md and "5 folds" in md
    for link in re.findall(r"\]\((figures/reproduction/[^)]+)\)", md):
        assert (ROOT / "docs" / link).exists(), link


def test_select_orders_and_validates():
    assert select("all") == ([n for n, _ in SECTIONS], True)
    assert select("all", ["families"]) == ([n for n, _ in SECTIONS if n != "families"], True)
    assert select("families", ["families"]) == (["families"], True)  # by name, it runs
    with pytest.raises(ValueError, match="optional_analyses: unknown 'x'"):
        select("all", ["x"])
    assert select("report")[1] is False
    assert select(["paired", "models"]) == (["models", "paired"], True)
    with pytest.raises(ValueError, match="analysis: unknown 'x'"):
        select("x")


def test_analysis_key_tracks_what_matters():
    cfg = {"data": {"sim": {"n": 1}}, "models": {}, "seed": 0, "n_folds": 5,
           "analyses": {"paired": {"n_boot": 10}, "closed_loop": {"eval_episodes": 3}}}
    k = analysis_key(cfg, "paired")
    other = json.loads(json.dumps(cfg))
    other["analyses"]["closed_loop"]["eval_episodes"] = 4
    assert analysis_key(other, "paired") == k
    assert analysis_key(other, "closed_loop") != analysis_key(cfg, "closed_loop")
    other["analyses"]["paired"]["n_boot"] = 11
    assert analysis_key(other, "paired") != k


@pytest.mark.parametrize("target", [0.0, 0.1, 0.333, 0.5, 1.0])
def test_threshold_for_fpr_never_exceeds_target(target):
    rng = np.random.default_rng(0)
    p = np.round(rng.random(500), 2)  # ties
    y = (rng.random(500) < 0.3).astype(int)
    t = threshold_for_fpr(p, y, target)
    fpr = ((p >= t) & (y == 0)).sum() / (y == 0).sum()
    assert fpr <= target + 1e-12
    lower = p[(y == 0) & (p < t)]
    if len(lower):  # the next lower negative score would exceed the target
        t2 = lower.max()
        assert ((p >= t2) & (y == 0)).sum() / (y == 0).sum() > target


def test_threshold_helpers_reject_bad_input():
    with pytest.raises(ValueError, match="target_fpr"):
        threshold_for_fpr(np.array([0.1]), np.array([0]), 1.5)
    with pytest.raises(ValueError, match="no negative"):
        threshold_for_fpr(np.array([0.1]), np.array([1]), 0.1)
    p = np.array([0.1, 0.2, 0.6, 0.7, 0.4])
    y = np.array([0, 0, 1, 1, 1])
    t = threshold_max_cw_f1(p, y, np.array([0.0, 0.0, 5.0, 25.0, 1.0]))
    assert 0.2 < t <= 0.4  # catches every positive, no negative


def test_a_cost_ratio_sweep_reads_the_severity_levels():
    """The weights of a cost-ratio sweep come straight from each window's severity level
    (no trip back from its label cost): the costs of the table's own scale do not
    matter, and a sweep at the table's own ratio changes nothing."""
    from navfail.labels import CostLevels
    from navfail.weighting import SchemeWeights

    paper = CostLevels()
    assert spec.sweep_costs((1, 2, 5), paper) == (0.0, 1.0, 2.0, 5.0)
    assert spec.sweep_costs((1, 5, 25), paper) is None and spec.sweep_costs(None, paper) is None
    lut = spec.sweep_costs((1, 5, 25), CostLevels((1, 3, 9)))  # a 1:3:9 table, by level
    w = SchemeWeights("fixed", (("lam", 1.0),), lut)
    sev = np.array([0, 3, 2, 1])
    got = w(np.array([0.0, 9.0, 3.0, 1.0]), None, (sev > 0).astype(int), severity=sev)
    np.testing.assert_array_equal(got / got[0], [1, 26, 6, 2])
    with pytest.raises(ValueError, match="severity: a cost-ratio sweep reads"):
        w(np.array([0.0]), None, np.array([0]))


def test_high_severity_follows_the_tables_cost_levels():
    """Changing the cost ratio of the labels does not redefine HSR or collision recall:
    both read the levels the costs were made with."""
    from navfail.labels import CostLevels
    from navfail.metrics.evaluation import evaluate

    levels = CostLevels((1.0, 3.0, 9.0))
    p = np.array([0.9, 0.1, 0.9, 0.1, 0.0])
    y = np.array([1, 1, 1, 1, 0])
    c = np.array([9.0, 9.0, 3.0, 1.0, 0.0])
    r = evaluate(p, y, c, levels=levels)
    assert r["hsr"] == pytest.approx(2 / 3) and r["collision_recall"] == 0.5
    assert np.isnan(evaluate(p, y, c)["collision_recall"])  # the paper's 25: no collision


def test_cv_predictions_are_cached(tmp_path, monkeypatch):
    from navfail.data.load import load_table
    from navfail.training import crossval
    from navfail.training.spec import RunSpec

    table = load_table({"kind": "uci"}, 0, None)
    cfg = {"_target_": "navfail.models.LightningEstimator", "arch": "lr", "C": 1.0,
           "max_epochs": 3, "batch_size": None, "patience": 0}
    spec = RunSpec.build(data="uci", table=table, model="lr", model_cfg=cfg, scheme="fixed",
                         params={"lam": 2.0}, cal_fraction=0.2, protocol="blocked",
                         n_folds=3)
    a = runs.cv_predictions(spec, table, store=tmp_path)
    assert all(len(f["cal_idx"]) and len(f["cal_proba"]) == len(f["cal_idx"]) for f in a.folds)
    assert all(not set(f["cal_idx"]) & set(f["test_idx"]) for f in a.folds)

    def boom(*_, **__):
        raise AssertionError("retrained although cached")

    monkeypatch.setattr(crossval, "run_fold", boom)
    b = runs.cv_predictions(spec, table, store=tmp_path)
    for fa, fb in zip(a.folds, b.folds, strict=True):
        np.testing.assert_array_equal(fa["proba"], fb["proba"])
    with pytest.raises(AssertionError, match="retrained"):  # another spec is not a hit
        runs.cv_predictions(spec.replace(params=(("lam", 1.0),)), table, store=tmp_path)
    with pytest.raises(AssertionError, match="retrained"):  # nor another gap
        runs.cv_predictions(spec.replace(gap=spec.gap + 1), table, store=tmp_path)


def test_every_field_of_the_run_spec_changes_its_key():
    import dataclasses

    from navfail.training.spec import RunSpec

    base = RunSpec(data="sim", model="lr", model_cfg='{"arch": "lr"}', scheme="fixed",
                   params=(("lam", 2.0),), cost_ratio=None)
    other = {"data": "uci", "model": "mlp", "model_cfg": '{"arch": "mlp"}',
             "scheme": "adaptive", "params": (("lam", 3.0),), "protocol": "blocked",
             "gap": 16, "n_folds": 3, "val_fraction": 0.15, "cal_fraction": 0.2,
             "cost_ratio": (1.0, 2.0, 5.0), "threshold": 0.4, "seed": 1}
    fields = [f.name for f in dataclasses.fields(RunSpec)]
    assert sorted(other) == sorted(fields), "a new RunSpec field needs a value here"
    keys = {base.key("d")} | {base.replace(**{k: v}).key("d") for k, v in other.items()}
    assert len(keys) == len(fields) + 1
    assert base.key("d") != base.key("e")  # the data's content
    assert base.key("d") == RunSpec(**dataclasses.asdict(base)).key("d")


def test_run_spec_resolves_protocol_gap_and_validation_once():
    from navfail.data.load import load_table
    from navfail.training.spec import RunSpec

    lr = {"_target_": "navfail.models.LightningEstimator", "arch": "lr", "patience": 0,
          "use_validation": False}
    mlp = {"_target_": "navfail.models.LightningEstimator", "arch": "mlp", "patience": 10}
    t = load_table({"kind": "uci", "gap": 20, "val_fraction": 0.25}, 0, None)
    s = RunSpec.build(data="uci", table=t, model="lr", model_cfg=lr, scheme="fixed")
    assert (s.protocol, s.gap, s.val_fraction) == ("stratified", 20, 0.0)  # no early stop
    s = RunSpec.build(data="uci", table=t, model="mlp", model_cfg=mlp, scheme="fixed")
    assert s.val_fraction == 0.25  # the data's, for a model that stops early
    with pytest.raises(ValueError, match=r"gap: must be an integer >= 15"):
        RunSpec.build(data="uci", table=t, model="lr", model_cfg=lr, scheme="fixed", gap=14)
    with pytest.raises(ValueError, match="protocol: unknown 'random'"):
        RunSpec.build(data="uci", table=t, model="lr", model_cfg=lr, scheme="fixed",
                      protocol="random")
    from navfail.models.factory import estimator_factory

    with pytest.raises(ValueError, match=r"model\.val_fraction: unknown setting"):
        estimator_factory(mlp | {"val_fraction": 0.1})  # the validation share is data's
    with pytest.raises(ValueError, match=r"data.val_fraction: must be a finite number in"):
        load_table({"kind": "uci", "val_fraction": 1.0}, 0, None)



def test_run_spec_holds_a_config_given_in_parts_and_refuses_what_json_cannot():
    """A dict holding parts of a Hydra config (as ``{**dict(compose(...)), ...}`` gives)
    is the same spec as the plain config; ``python -m benchmarks closed_loop`` built one and
    trained on the string of its ``net`` section before the spec converted it."""
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    from navfail.data.load import load_table
    from navfail.training.spec import RunSpec

    with initialize_config_dir(str(ROOT / "configs" / "model"), version_base="1.3"):
        composed = compose("mlp")
    parts = {**dict(composed), "max_epochs": 2}
    plain = {**OmegaConf.to_container(composed, resolve=True), "max_epochs": 2}
    t = load_table({"kind": "uci"}, 0, None)
    a = RunSpec.build(data="uci", table=t, model="mlp", model_cfg=parts, scheme="fixed")
    b = RunSpec.build(data="uci", table=t, model="mlp", model_cfg=plain, scheme="fixed")
    assert a == b and a.model_config["net"] == {"hidden": [128, 64, 32], "dropout": 0.0}
    a.estimator_factory()()  # builds
    with pytest.raises(ValueError, match=r"model: every setting must be a number"):
        RunSpec.build(data="uci", table=t, model="mlp", model_cfg=plain | {"lr": object()},
                      scheme="fixed")


def test_fmt_cell_prints_ours_paper_and_difference():
    assert fmt_cell("hsr", {"ours": 0.9, "std": 0.01, "paper": 0.95}) == (
        "0.900 ± 0.010 (paper 0.950, Δ -0.050)")
    assert fmt_cell("missed_cost", {"ours": 1500.0, "std": None, "paper": 1940.0}) == (
        "1,500 (paper 1,940, Δ -440)")


def _paired(lo: float, hi: float) -> dict:
    """Paired-analysis facts with a bootstrap HSR interval [lo, hi]."""
    ci = {"lo": lo, "hi": hi}
    return {"deltas": {"hsr": [0.001] * 5, "missed_cost": [-1.0] * 5},
            "bootstrap": {"hsr": ci, "missed_cost": ci, "fpr": ci},
            **{m: {"mean": 0.001, "t_p": 0.5} for m in ("hsr", "missed_cost", "fpr")}}


def test_verdicts_follow_the_numbers():
    def abl(cb_hsr, fx_hsr, fx_fpr, ad_hsr, ad_fpr, lo=0.01):
        gain = {"d_recall": {"diff": lo + 0.01, "lo": lo, "hi": lo + 0.02},
                "target_fpr": 0.4, "calibrated": True, "severity": "high_severity",
                "reference": {"recall": 0.9, "fpr": 0.4}, "method": {"recall": 0.9,
                                                                     "fpr": 0.4}}
        gain["kind"] = "ranking gain" if lo > 0 else "operating-point effect"
        return {"ablation": {"facts": {
            "class_balanced": {"hsr": cb_hsr, "missed_cost": 1900.0, "fpr": 0.14},
            "fixed": {"hsr": fx_hsr, "missed_cost": 300.0, "fpr": fx_fpr},
            "adaptive": {"hsr": ad_hsr, "missed_cost": 80.0, "fpr": ad_fpr}}},
            "matched_fpr": {"facts": {"at_method_fpr": {"fixed": gain, "adaptive": gain}}}}

    good = {v["claim"][:20]: v["status"] for v in verdicts(abl(0.85, 0.985, 0.33, 0.998, 0.5))}
    assert set(good.values()) == {"holds"}
    bad = {v["claim"][:20]: v["status"] for v in verdicts(abl(0.85, 0.80, 0.9, 0.99, 0.98))}
    assert bad["Fixed weighting rais"] == "does not hold"
    assert bad["The adaptive extensi"] == "holds partly"  # HSR - FPR near the trivial rule
    # the sceptic's rule: a gain the class-balanced model reaches at the same FPR is an
    # operating point
    got = {v["claim"][:20]: v["status"]
           for v in verdicts(abl(0.85, 0.985, 0.33, 0.998, 0.5, lo=-0.01))}
    assert got["Fixed weighting rais"] == got["The adaptive extensi"] == (
        "operating-point effect")
    r = abl(0.85, 0.985, 0.33, 0.998, 0.6) | {"paired": {"facts": _paired(-0.001, 0.004)}}
    got = {v["claim"][:20]: v["status"] for v in verdicts(r)}
    assert got["Fixed weighting rais"] == "holds"
    assert got["The adaptive extensi"] == "does not hold"  # CI includes zero


@pytest.mark.slow  # in .ci/run (make test-all), not make test
def test_parallel_analyses_then_report(quick, tmp_path, script_env, capsys,
                                       monkeypatch):
    script_env = _store_copy(quick, tmp_path, script_env)
    for f in (tmp_path / "cache" / "reproduce" / "analyses").glob("*"):
        if f.name.startswith(("robustness-", "paired-")):
            f.unlink()  # these two analyses are computed again, in parallel
    code, _, err = script_in_process(
        "reproduce", ["-m", "profile=quick", "analysis=robustness,paired",
                      "hydra/launcher=joblib", "hydra.launcher.n_jobs=2",
                      f"hydra.sweep.dir={tmp_path}/sweep"], capsys, monkeypatch, script_env)
    assert code == 0, err[-3000:]
    assert (tmp_path / "sweep" / "0" / "REPRODUCTION.md").exists()
    assert (tmp_path / "sweep" / "1" / "REPRODUCTION.md").exists()
    r = reproduce_here(["analysis=report"], tmp_path / "report", script_env, capsys,
                       monkeypatch)
    assert r.returncode == 0, r.stderr[-3000:]
    assert " ...\n" not in r.stdout  # nothing computed, only assembled
    got = list(sections((tmp_path / "report" / "REPRODUCTION.md").read_text()))
    # the two parallel results, assembled with everything else the store holds
    assert got == ["Verdicts on the paper's claims", *RUN_SECTIONS, "Run time and memory"]


@pytest.mark.slow  # in .ci/run (make test-all), not make test
def test_same_seed_same_tables_in_a_fresh_store(quick, tmp_path, script_env, capsys,
                                                monkeypatch):
    r = reproduce_here(["analysis=[ablation,strata]"], tmp_path / "b", script_env, capsys,
                       monkeypatch)
    assert r.returncode == 0, r.stderr[-3000:]
    fresh = {p.name: p.read_bytes() for p in (tmp_path / "b" / "tables").glob("*.csv")}
    assert len(fresh) == 2
    assert fresh == {n: (quick["out"] / "tables" / n).read_bytes() for n in fresh}


def test_simulator_variants_stay_out_of_the_shared_config(tmp_path):
    """A derived data config must not leak into the config other analyses are keyed by."""
    from study.analyses.context import Context
    from study.analyses.simulator import _variant

    cfg = {"seed": 0, "n_folds": 3, "data": {"sim": {"n_episodes": 10, "layouts": "shared"}},
           "paths": {"cache_dir": str(tmp_path)}, "analyses": {}}
    ctx = Context(cfg, tmp_path, tmp_path)
    key = _variant(ctx, "sensed", {"sensing": "sensed"})
    assert set(cfg["data"]) == {"sim"}
    assert ctx.derived_data[key] == {"n_episodes": 10, "layouts": "shared", "sensing": "sensed"}
    assert ctx.table(key).info["sensing"] == "sensed"


def test_verdicts_read_the_papers_numbers_from_paper_py():
    """No paper value is typed into a verdict: each comes from study.paper."""
    src = (ROOT / "study" / "analyses" / "verdicts.py").read_text()
    typed = re.findall(r"paper[:'s]* [-+]?\d[\d,.]*|\(\d\.\d{3}\)", src)
    assert not typed, typed


def _forge(path, res):
    """Store ``res`` at ``path`` with a valid content hash (a hostile or buggy writer)."""
    import hashlib

    from study.reproduce import _canonical

    path.write_text(json.dumps({"sha256": hashlib.sha256(_canonical(res).encode())
                                .hexdigest(), "result": res}))


WRONG_SHAPES = [
    ({"tables": {"table6": [1, 2]}}, "table 'table6' is not a mapping"),
    ({"tables": {"table6": {"title": "t", "labels": ["fold"], "metrics": ["hsr"],
                            "rows": [{"labels": {}, "cells": {}}]}}},
     "table 'table6', row 0: a label missing"),
    ({"tables": {}, "figures": ["gone.png"]}, "its figure gone.png is missing"),
]


@pytest.mark.slow  # in .ci/run (make test-all), not make test
def test_stored_result_of_the_wrong_shape_is_named_when_report_skips_it(
        quick, tmp_path, script_env, capsys, monkeypatch):
    """Was: a stored result with a valid hash but the wrong shape ended in a traceback
    (or was dropped with only ``nothing stored for this config, skipped``)."""
    script_env = _store_copy(quick, tmp_path, script_env)
    analyses = tmp_path / "cache" / "reproduce" / "analyses"
    originals = sorted((quick["cache"] / "reproduce" / "analyses").glob("paired-*.json"))
    assert originals  # the quick profile's, and variants other tests stored
    for k, (res, why) in enumerate(WRONG_SHAPES):
        stored = [analyses / f.name for f in originals]
        for f in stored:
            _forge(f, res)
        r = reproduce_here(["analysis=report"], tmp_path / f"b{k}", script_env, capsys,
                           monkeypatch)
        assert r.returncode == 0, r.stderr[-3000:]
        assert re.search(r"\[reproduce\] paired: nothing usable stored for this config "
                         rf"\(paired-\w+\.json was unusable: {re.escape(why)}\), skipped",
                         r.stdout), r.stdout
        assert len(list(analyses.glob("paired-*.json"))) == len(stored) - 1


@pytest.mark.slow  # in .ci/run (make test-all), not make test
def test_sigterm_mid_reproduction_keeps_complete_results_and_the_rerun_computes_the_rest(
        quick, tmp_path, script_env, python, capsys, monkeypatch):
    """SIGTERM while an analysis computes: a non-zero exit, only complete results in the
    store, and a re-run that computes just the analyses still missing (counted)."""
    import signal

    script_env = _store_copy(quick, tmp_path, script_env)
    store = tmp_path / "cache" / "reproduce" / "analyses"
    missing = ("paired", "robustness", "collision")
    for name in missing:
        for f in store.glob(f"{name}-*.json"):
            f.unlink()
    before = {f.name for f in store.glob("*.json")}
    # the signal lands while robustness computes, by construction: its analysis is held
    # (after a line saying so) until the signal ends the process
    held = ("import runpy, sys, time\n"
            "import study.reproduce as R\n"
            "real = R.run_analysis\n"
            "def run(name, ctx):\n"
            "    if name == 'robustness':\n"
            "        print('held', flush=True)\n"
            "        time.sleep(300)\n"
            "    return real(name, ctx)\n"
            "R.run_analysis = run\n"
            "sys.argv = sys.argv[1:]\n"
            "runpy.run_path(sys.argv[0], run_name='__main__')\n")
    p = subprocess.Popen([python, "-c", held, str(ROOT / "scripts" / "reproduce.py"),
                          "profile=quick", f"hydra.run.dir={tmp_path / 'a'}"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         env=script_env, cwd=ROOT)
    seen = []
    for line in p.stdout:
        seen.append(line)
        if line.strip() == "held":  # paired is done, robustness is under way
            p.send_signal(signal.SIGTERM)
            break
    rest, _ = p.communicate(timeout=300)
    assert p.returncode != 0, "".join(seen) + rest
    assert "report:" not in rest
    done = {f.name for f in store.glob("*.json")} - before
    assert [n.split("-")[0] for n in done] == ["paired"]
    from study.reproduce import _load_result

    for f in store.glob("*.json"):
        assert _load_result(f)[0] is not None, f  # every stored result is whole
    r = reproduce_here([], tmp_path / "b", script_env, capsys, monkeypatch)
    assert r.returncode == 0, r.stderr[-3000:]
    computed = re.findall(r"^\[reproduce\] (\w+) \.\.\.$", r.stdout, flags=re.M)
    assert computed == ["robustness", "collision"]


def _stored_runs(store) -> dict:
    """Every stored cross-validation's arrays, as bytes, by file name."""
    from navfail.data import cache

    return {f.name: {k: v.tobytes() for k, v in cache.load(f)[0].items()}
            for f in sorted((store / "reproduce" / "runs").glob("*.npz"))}


def _tables(run_dir, names) -> dict:
    res = json.loads((run_dir / "results.json").read_text())
    return {n: (res[n]["tables"], res[n].get("facts")) for n in names}


@pytest.mark.slow  # in .ci/run (make test-all), not make test
def test_a_rerun_computes_only_what_is_missing(quick, tmp_path, script_env, capsys,
                                               monkeypatch):
    """A cross-validation lost with its worker (its file gone) is the only one a re-run
    computes, and it comes back the same bytes."""
    script_env = _store_copy(quick, tmp_path, script_env)
    runs = tmp_path / "cache" / "reproduce" / "runs"
    before = _stored_runs(tmp_path / "cache")
    lost = {f.name for f in runs.glob("sim-lr-adaptive-*.npz")}
    for name in lost:
        (runs / name).unlink()
    for f in (tmp_path / "cache" / "reproduce" / "analyses").glob("ablation-*.json"):
        f.unlink()
    r = reproduce_here(["analysis=ablation"], tmp_path / "a", script_env, capsys, monkeypatch)
    assert r.returncode == 0, r.stderr[-3000:]
    after = _stored_runs(tmp_path / "cache")
    again = set(after) - (set(before) - lost)
    # only the lost runs the ablation reads were computed, each the same bytes as before
    assert again and again <= lost
    # every cross-validation fitted logs its folds, whichever process or engine fitted it
    computed = re.findall(r"\] - (\S+) fold 0: fit",
                          (tmp_path / "a" / "reproduce.log").read_text())
    assert len(computed) == len(again)
    assert all(c.startswith("sim/lr/adaptive") for c in computed)
    assert after == {k: before[k] for k in after}


@pytest.mark.slow  # in .ci/run (make test-all), not make test
def test_over_layout_seeds_tables_merge_and_verdicts_combine(quick, tmp_path, script_env,
                                                             capsys, monkeypatch):
    """``layout_seeds=[0,1]``: each seed's tables under seed_<s>/, the report's cells the
    mean over seeds with their sample std, each claim judged per seed."""
    import shutil
    import statistics

    script_env = _store_copy(quick, tmp_path, script_env)
    r = reproduce_here(["layout_seeds=[0,1]", "analysis=[ablation,strata]",
                        f"confirm_against={quick['out'] / 'REPRODUCTION.md'}"],
                       tmp_path / "seeds", script_env, capsys, monkeypatch)
    assert r.returncode == 0, r.stderr[-3000:]
    out = tmp_path / "seeds"
    md = (out / "REPRODUCTION_CONFIRM.md").read_text()
    # claim by claim against the single-seed report: its statuses, and whether they agree
    published = dict(re.findall(r"^\| (.+?) \| \*\*(.+?)\*\* \| ",
                                (quick["out"] / "REPRODUCTION.md").read_text(), flags=re.M))
    conf = sections(md)["Confirmation on untouched seeds"]
    rows = re.findall(r"^\| (.+?) \| (.+?) \| (.+?) \| (yes|no) \|$", conf, flags=re.M)
    assert len(rows) == 3  # fixed, adaptive, strata
    for claim, was, here, same in rows:
        assert was == published[claim] and (same == "yes") == (was == here)
    assert re.search(r"\[reproduce\] (same|DIFFERS): ", r.stdout)
    assert "std across layout seeds 0, 1 (ddof = 1)" in md and "Over layout seeds" in md
    per = [json.loads((out / f"seed_{s}" / "tables" / "ablation__table4.json").read_text())
           for s in (0, 1)]
    merged = json.loads((out / "tables" / "ablation__table4.json").read_text())
    # seed 0 is the quick store's own single-seed result
    assert per[0] == json.loads((quick["out"] / "tables" / "ablation__table4.json")
                                .read_text())
    key = ("condition=Fixed cons.", "hsr")
    vals = [next(t["ours"] for t in p if (t["row"], t["metric"]) == key) for p in per]
    got = next(t for t in merged if (t["row"], t["metric"]) == key)
    assert vals[0] != vals[1]  # the maps differ
    assert got["ours"] == pytest.approx(statistics.fmean(vals))
    assert got["std"] == pytest.approx(statistics.stdev(vals))
    verdict_rows = sections(md)["Verdicts on the paper's claims"]
    assert re.search(r"seed 0: [a-z -]+; seed 1: [a-z -]+\. Seed 0: ", verdict_rows)
    # every analysis of the full quick report merges, NaN cells included (a seed's
    # undefined value is undefined in the merge)
    from study.over_seeds import merge_results

    full = json.loads((quick["out"] / "results.json").read_text())
    merged = merge_results({0: full, 1: full})
    assert set(merged) == set(full)
    t4 = merged["ablation"]["tables"]["table4"]
    assert t4["rows"][0]["cells"]["hsr"]["std"] == 0.0  # the same value twice
    # on two workers, every seed's tasks on one engine: the same stored bytes and tables
    # as the run in this process
    serial_runs = _stored_runs(tmp_path / "cache")
    shutil.copytree(quick["cache"], tmp_path / "par_cache")
    par_env = dict(script_env, NAVFAIL_CACHE_DIR=str(tmp_path / "par_cache"))
    r = reproduce_here(["layout_seeds=[0,1]", "analysis=[ablation,strata]",
                        "launcher.workers=2"], tmp_path / "par", par_env, capsys, monkeypatch)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "tasks on local (2 worker processes" in r.stdout
    assert _stored_runs(tmp_path / "par_cache") == serial_runs
    assert _tables(tmp_path / "par", ["ablation", "strata"]) == _tables(
        out, ["ablation", "strata"])
    for s in (0, 1):
        for t in ("ablation__table4.json", "strata__table8.json"):
            assert (tmp_path / "par" / f"seed_{s}" / "tables" / t).read_bytes() == (
                out / f"seed_{s}" / "tables" / t).read_bytes()
    # a one-seed list runs on that seed: seed 1's tables, everything from the store
    r = reproduce_here(["layout_seeds=[1]", "analysis=ablation"], tmp_path / "one",
                       script_env, capsys, monkeypatch)
    assert r.returncode == 0, r.stderr[-3000:]
    assert (tmp_path / "one" / "tables" / "ablation__table4.json").read_bytes() == (
        out / "seed_1" / "tables" / "ablation__table4.json").read_bytes()
    r = reproduce_here(["layout_seeds=[1,1]"], tmp_path / "bad", script_env, capsys,
                       monkeypatch)
    assert r.returncode != 0 and "layout_seeds: [1, 1] repeats a seed" in r.stderr
    r = reproduce_here([f"confirm_against={tmp_path / 'none.md'}"], tmp_path / "bad2",
                       script_env, capsys, monkeypatch)
    assert r.returncode != 0 and "confirm_against: " in r.stderr and "is not a file" in r.stderr




@pytest.mark.slow  # in .ci/run (make test-all), not make test
def test_each_analysis_reads_exactly_the_runs_it_declares(quick, tmp_path, script_env):
    """The reproduction fits what each analysis declares before the analysis runs: every
    cross-validation it reads is declared (else run_analysis refuses), and every declared
    one is read (else a launcher fits it for nothing). On the quick store, where each run
    is stored, so nothing is fitted here."""
    from study.analyses import ANALYSES, declared_runs, run_analysis
    from study.analyses.context import Context

    env = _store_copy(quick, tmp_path, script_env)
    c = _quick_config(f"paths.cache_dir={env['NAVFAIL_CACHE_DIR']}",
                      f"paths.output_dir={tmp_path}")
    store = Path(env["NAVFAIL_CACHE_DIR"]) / "reproduce"
    checked = []
    for name, a in ANALYSES.items():
        if a.standalone or name == "logs":  # no cross-validation / no logs given
            continue
        ctx = Context(c, store, tmp_path / "figures" / name)
        declared = declared_runs(name, ctx)
        assert declared, name
        run_analysis(name, ctx)
        assert set(ctx.read) == set(declared), name
        assert all(runs.run_path(s, ctx.table(s.data), store / "runs").exists()
                   for s in declared), name  # the quick run fitted each before reading
        checked.append(name)
    assert len(checked) == 16


@pytest.mark.slow  # in .ci/run (make test-all), not make test
def test_an_undeclared_run_is_refused(quick, tmp_path, script_env, monkeypatch):
    from study.analyses import ANALYSES, run_analysis
    from study.analyses.context import Context

    env = _store_copy(quick, tmp_path, script_env)
    c = _quick_config(f"paths.cache_dir={env['NAVFAIL_CACHE_DIR']}",
                      f"paths.output_dir={tmp_path}")
    ctx = Context(c, Path(env["NAVFAIL_CACHE_DIR"]) / "reproduce", tmp_path)
    a = ANALYSES["paired"]
    monkeypatch.setitem(ANALYSES, "paired", a._replace(runs=lambda ctx: a.runs(ctx)[:1]))
    with pytest.raises(RuntimeError, match="does not declare in its runs"):
        run_analysis("paired", ctx)


def _families_result() -> dict:
    cells = dict.fromkeys(("learned_success", "rule_success", "success_diff", "success_lo",
                           "success_hi", "contact_diff", "contact_lo", "contact_hi",
                           "offline_hsr", "in_loop_fpr", "shadow_fpr", "power"), 0.5)
    cells |= {"mcnemar_b": 3.0, "mcnemar_c": 9.0, "p_holm": 0.0004}
    row = {"labels": {"family": "F1", "learned": "mlp fixed FPR 0.02",
                      "rule": "rule_ttc ttc=3 s", "outcome": "rule wins"},
           "cells": {k: {"ours": v} for k, v in cells.items()}}
    return {"tables": {"verdict": {"title": "The primary pair", "rows": [row]}},
            "facts": {"verdict": {"status": "does not hold", "text": "F1: rule wins."}}}


def test_publishing_one_analysis_rewrites_only_its_parts(tmp_path):
    """analysis=families publish=true: its section joins the published report in order,
    its verdict row joins the table, every other section stays; its block of
    docs/monitor.md is rewritten and the text around it kept."""
    from study.report.reproduction import generated_block
    from study.reproduce import publish

    begin, end = generated_block("families")
    docs = tmp_path / "docs"
    docs.mkdir()
    (docs / "REPRODUCTION.md").write_text(
        "# R\n\nGenerated by the full run.\n\n## Verdicts on the paper's claims\n\n"
        "| claim | verdict | evidence |\n|---|---|---|\n| A | **holds** | e |\n\n"
        "## 18. Eighteen\n\nkept\n\n## Run time and memory\n\n| analysis | wall s |\n"
        "|---|---|\n| models | 8.0 |\n\nThis invocation took 772 s.\n")
    (docs / "monitor.md").write_text(f"# Monitor\n\nprose\n\n{begin}\nold table\n{end}\n\n"
                                     "more prose\n")
    part = ("# R\n\nGenerated by the part.\n\n## Verdicts on the paper's claims\n\n"
            "| claim | verdict | evidence |\n|---|---|---|\n| F | **does not hold** | f |\n\n"
            "## 20. Twenty\n\nnew\n\n## Run time and memory\n\n| analysis | wall s |\n"
            "|---|---|\n| families | 1344.4 |\n\nThis invocation took 1400 s.\n")
    publish(docs, "REPRODUCTION.md", part, {"families": _families_result()},
            "figures/reproduction", part=True)
    md = (docs / "REPRODUCTION.md").read_text()
    assert "Generated by the full run." in md and "Generated by the part." not in md
    assert md.index("| A | **holds**") < md.index("| F | **does not hold**") < md.index(
        "## 18.") < md.index("## 20. Twenty\n\nnew") < md.index("## Run time")
    assert "| models | 8.0 |\n| families | 1344.4 |" in md
    assert "This invocation took 772 s." in md and "1400 s" not in md
    mon = (docs / "monitor.md").read_text()
    assert "old table" not in mon and mon.startswith("# Monitor\n\nprose\n\n")
    assert mon.endswith(f"{end}\n\nmore prose\n")
    assert "| F1 | mlp fixed FPR 0.02 | `rule_ttc ttc=3 s` | 0.500 / 0.500 |" in mon
    assert "3:9, p < 0.001" in mon and "**Verdict: does not hold.** F1: rule wins." in mon
    assert "(figures/reproduction/families.png)" in mon
    # a whole run replaces the report; a document without the block is named
    publish(docs, "REPRODUCTION.md", part, {}, "figures/reproduction", part=False)
    assert (docs / "REPRODUCTION.md").read_text() == part
    (docs / "monitor.md").write_text("# Monitor, the block deleted by hand\n")
    before = (docs / "REPRODUCTION.md").read_text()
    with pytest.raises(ConfigError, match=r"docs/monitor\.md: no block of families"):
        publish(docs, "REPRODUCTION.md", part, {"families": _families_result()},
                "figures/reproduction", part=True)
    assert (docs / "REPRODUCTION.md").read_text() == before  # nothing written
