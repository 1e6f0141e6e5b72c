"""The claims registry: one entry per judged claim, tolerances read from it, and the
commit where each rule last changed."""

from __future__ import annotations

import ast
import shutil
import subprocess
from pathlib import Path

import pytest
import yaml

from navfail.checks import ConfigError
from study import claims
from study.analyses import REGISTRY
from study.report.reproduction import render

#: The code that reads the tolerances: the analyses' verdicts and the closed loop's.
VERDICTS = (Path(claims.__file__).parent / "analyses" / "verdicts.py",
            Path(claims.__file__).parent / "closed_loop" / "verdict.py",
            Path(claims.__file__).parent / "closed_loop" / "families_verdict.py")


def test_every_judged_claim_has_one_entry_and_every_entry_a_claim():
    judged = {c.__name__.removeprefix("claim_") for a in REGISTRY for c in a.claims}
    assert judged == set(claims.registry()["claims"])


def test_every_rule_reads_as_text_and_every_tolerance_is_read_by_the_verdicts():
    literals = {n.value.replace("/", "_") for f in VERDICTS
                for n in ast.walk(ast.parse(f.read_text()))
                if isinstance(n, ast.Constant) and isinstance(n.value, str)}
    reg = claims.registry()
    for name in [*reg["rules"], *reg["claims"]]:
        text = claims.rule_text(name)
        assert text and "{" not in text and "}" not in text, name
        for key in (claims.entry(name).get("tolerances") or {}):
            assert key in literals, f"claims.{name}.tolerances.{key} is never read"


def test_a_changed_tolerance_changes_the_verdict(monkeypatch):
    from study.analyses.verdicts import claim_uci

    row = {"f1": 0.5, "hsr": 0.99, "cw_f1": 0.6, "fpr": 0.96}
    facts = {"uci": {"facts": {
        "lr/standard/stratified": {"f1": 0.4, "hsr": 0.9, "fpr": 0.3},
        "lr/cost_sensitive/stratified": row, "lr/cost_sensitive/blocked": row,
        "lr/standard/blocked": row,
        "all_positive/stratified": {"f1": 0.51, "hsr": 1.0, "cw_f1": 0.61}}}}
    assert claim_uci(facts)["status"] == "holds partly"  # 0.01 from the trivial rule
    reg = claims.registry()
    loose = {**reg, "claims": {**reg["claims"], "uci": {
        **reg["claims"]["uci"], "tolerances": {**reg["claims"]["uci"]["tolerances"],
                                               "trivial_tolerance": 0.02}}}}
    monkeypatch.setattr(claims, "registry", lambda: loose)
    assert claim_uci(facts)["status"] == "operating-point effect"


RC = {"rule_changes": []}


@pytest.mark.parametrize(("data", "message"), [
    ({"claims": {}}, "exactly 'rules', 'claims', 'rule_changes'"),
    ({"rules": {}, "claims": {"x": {"claim": "c", "rule": "r"}}, **RC},
     "claims.x lacks tolerances"),
    ({"rules": {}, "claims": {"x": {"claim": "c", "rule": "r", "tolerances": {"t": "big"}}},
      **RC}, "claims.x.tolerances.t must be a number"),
    ({"rules": {"g": {}}, "claims": {}, **RC}, "rules.g lacks rule"),
    # a tolerance its rule names, deleted by hand: named when the registry loads
    ({"rules": {}, "claims": {"x": {"claim": "c", "rule": "within {slack}",
                                    "tolerances": {}}}, **RC},
     "claims.x.rule reads the tolerance 'slack', which claims.x.tolerances does not hold"),
    ({"rules": {}, "claims": {}, "rule_changes": [{"date": "d", "claims": "c"}]},
     r"rule_changes\[0\] must say exactly date, claims, change, why"),
])
def test_a_malformed_registry_is_a_clear_error(data, message):
    with pytest.raises(ConfigError, match=message):
        claims._check(data, "claims.yaml")
    with pytest.raises(ConfigError, match="no claim or rule 'nope'"):
        claims.entry("nope")
    with pytest.raises(ConfigError, match="has no 'nope'"):
        claims.tolerance("uci", "nope")


def test_the_rule_changes_are_data_beside_the_rules():
    from study.analyses.verdicts import RULE_CHANGES

    assert RULE_CHANGES == claims.registry()["rule_changes"] and len(RULE_CHANGES) >= 5
    assert all(set(c) == set(claims.CHANGE_FIELDS) for c in RULE_CHANGES)


def _commit(repo: Path, data: dict, message: str) -> str:
    (repo / "claims.yaml").write_text("# a comment: " + message + "\n" + yaml.safe_dump(data))
    subprocess.run(["git", "-C", str(repo), "add", "claims.yaml"], check=True)
    subprocess.run(["git", "-C", str(repo), "-c", "user.name=t", "-c", "user.email=t@t",
                    "commit", "-qm", message], check=True)
    return subprocess.run(["git", "-C", str(repo), "rev-parse", "--short", "HEAD"],
                          check=True, capture_output=True, text=True).stdout.strip()


@pytest.mark.skipif(shutil.which("git") is None, reason="needs git")
def test_the_history_names_the_commit_where_each_rule_last_changed(tmp_path):
    subprocess.run(["git", "init", "-q", str(tmp_path)], check=True)

    def reg(b_tol: float, a_rule: str = "rule a") -> dict:
        return {"rules": {"g": {"rule": "shared"}}, "claims": {
            "a": {"claim": "A", "rule": a_rule, "tolerances": {}},
            "b": {"claim": "B", "rule": "rule b {t}", "tolerances": {"t": b_tol}}}}

    first = _commit(tmp_path, reg(0.1), "first")
    second = _commit(tmp_path, reg(0.2), "b's tolerance")
    _commit(tmp_path, reg(0.2), "a comment only")
    got = claims.rule_history(tmp_path / "claims.yaml")
    assert got["a"]["commit"] == first and got["g"]["commit"] == first
    assert got["b"]["commit"] == second and len(got["b"]["date"]) == 10
    (tmp_path / "claims.yaml").write_text(yaml.safe_dump(reg(0.2, "rule a, changed")))
    got = claims.rule_history(tmp_path / "claims.yaml")
    assert got["a"] == {"commit": "uncommitted"} and got["b"]["commit"] == second
    # outside any repository there is no history, and the report says so
    plain = tmp_path.parent / f"{tmp_path.name}-plain"
    plain.mkdir()
    (plain / "claims.yaml").write_text(yaml.safe_dump(reg(0.1)))
    assert claims.rule_history(plain / "claims.yaml") == {}
    (tmp_path / "untracked.yaml").write_text(yaml.safe_dump(reg(0.1)))  # in the repo
    assert claims.rule_history(tmp_path / "untracked.yaml") == {}
    shallow = tmp_path.parent / f"{tmp_path.name}-shallow"
    subprocess.run(["git", "clone", "-q", "--depth", "1", f"file://{tmp_path}",
                    str(shallow)], check=True)
    assert claims.rule_history(shallow / "claims.yaml") == {}


def test_the_report_prints_each_rule_with_its_last_change():
    meta = {"command": "c", "profile": "p", "seed": 0, "n_folds": 5, "wall_s": 1.0,
            "peak_rss_mb": 1.0, "machine": "m"}
    v = [{"claim": "A claim.", "status": "holds", "evidence": "e", "name": "uci"}]
    rows = claims.rules_shown(["gain", "uci"])
    rows[1]["last_changed"] = {"commit": "abc1234", "date": "2026-12-24"}
    text = render({}, v, [], meta, "figures", "gain rule", [], rows)
    assert "### Rules" in text and "`abc1234` (2026-12-24)" in text
    assert "trivial_tolerance = 0.005" in text and claims.rule_text("uci") in text
    rows = [{**r, "last_changed": None} for r in rows]
    assert "No git history was available" in render({}, v, [], meta, "figures", "g", [], rows)


def test_a_claim_renamed_by_hand_is_named_before_any_work(monkeypatch):
    """A claim renamed in ``claims.yaml`` (or its verdict renamed in the code) is one
    error at the reproduction's settings check, naming both sides; no KeyError later."""
    from study.reproduce import check_registry

    check_registry()  # the shipped registry matches the verdicts
    reg = claims.registry()
    renamed = {**reg, "claims": {("uci_renamed" if k == "uci" else k): v
                                 for k, v in reg["claims"].items()}}
    monkeypatch.setattr("study.reproduce.registry", lambda: renamed)
    with pytest.raises(ConfigError, match=r"no entry for the judged claim.s. uci .*"
                                          r"entries it has that no verdict judges: uci_renamed"):
        check_registry()
