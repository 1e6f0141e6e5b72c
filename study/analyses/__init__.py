"""The paper's analyses (sections 5.1-5.11, 6.4) and ours beyond it: one registry.

Each analysis is a function of a :class:`~study.analyses.context.Context`
returning a result dict: ``tables`` (name -> table, see
:mod:`study.analyses.tables`), optional ``figures`` (file names written into
``ctx.fig_dir``) and ``facts`` (plain numbers the verdicts read). Cross-validations go
through :func:`navfail.training.runs.cv_predictions` and are shared between analyses
through its store. :data:`REGISTRY` lists every analysis in report order with its title;
the runner (:mod:`study.reproduce`) and the report read it.

>>> [a.name for a in REGISTRY][:3]
['models', 'latency', 'sensitivity']
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from typing import Any, NamedTuple

from navfail.training.spec import RunSpec
from study.analyses import (
    ablation,
    deployment,
    families,
    figures,
    guarantees,
    logs,
    paired,
    performance,
    simulator,
    strata,
    tuned_threshold,
    uci,
)
from study.analyses import verdicts as V
from study.analyses.context import Context

log = logging.getLogger(__name__)
Claim = Callable[[dict[str, dict]], "dict[str, str] | None"]


class Analysis(NamedTuple):
    """One analysis: its name (``analysis=<name>``), report title and function, and the
    claims it judges, each with its rule (:mod:`~study.analyses.verdicts`:
    a function of the results returning the verdict, or None when untested). A
    ``standalone`` analysis reads no cross-validation from the store: a launcher runs it
    as one task beside the cross-validations (:mod:`study.launchers`). A
    ``long_tasks`` analysis fits models that take minutes in cross-validations no other
    analysis reads: it is planned right after the standalone ones, so that its tasks start
    early and the short tasks of the other analyses fill the end of the run (the engines
    start tasks in the order they are handed over)."""

    name: str
    title: str
    run: Callable[[Context], dict[str, Any]]
    claims: tuple[Claim, ...] = ()
    standalone: bool = False
    long_tasks: bool = False
    #: the cross-validations it reads, declared before it runs (none when None): the
    #: reproduction computes the missing ones on its engine first, and the analysis may
    #: read no other
    runs: Callable[[Context], list[RunSpec]] | None = None
    #: blocks of other documents it writes when published: ``(file under docs/, the
    #: block's Markdown from the result and the figures' folder under docs/)``, between
    #: :func:`~study.report.reproduction.generated_block`'s markers
    docs: tuple[tuple[str, Callable[[dict[str, Any], str], str]], ...] = ()


REGISTRY: tuple[Analysis, ...] = (
    Analysis("models", "1. Standard and cost-sensitive performance (Tables 1 and 2, "
             "sections 5.1-5.2)", performance.models, (V.claim_architecture, V.claim_rules),
             runs=performance.models_runs),
    Analysis("latency", "2. Inference latency (section 5.4)", performance.latency,
             runs=performance.latency_runs),
    Analysis("sensitivity", "3. Sensitivity to lambda and to the cost ratio (section 5.5)",
             performance.sensitivity, (V.claim_lambda, V.claim_ratio),
             runs=performance.sensitivity_runs),
    Analysis("uci", "4. UCI SCITOS G5 wall-following robot (Table 3, section 5.6)", uci.uci,
             (V.claim_uci,),
             runs=uci.uci_runs),
    Analysis("ablation", "5. Five-condition ablation (Table 4, section 5.7)",
             ablation.ablation, (V.claim_fixed, V.claim_adaptive),
             runs=ablation.ablation_runs),
    Analysis("matched_fpr", "6. Matched-FPR comparison and the frontier (Table 5, sections "
             "4.4, 5.7)", ablation.matched_fpr, (V.claim_matched,),
             runs=ablation.matched_fpr_runs),
    Analysis("paired", "7. Paired fold-level differences and their uncertainty (Table 6, "
             "section 5.8)", paired.paired, (V.claim_folds,),
             runs=paired.paired_runs),
    Analysis("robustness", "8. Coefficient robustness (Table 7, section 5.9)",
             paired.robustness, (V.claim_coef,),
             runs=paired.robustness_runs),
    Analysis("strata", "9. Risk-stratified terciles (Table 8, section 5.10)", strata.strata,
             (V.claim_strata,),
             runs=strata.strata_runs),
    Analysis("collision", "10. Collision-inclusive evaluation (Table 9, section 5.11)",
             strata.collision, (V.claim_collision,),
             runs=strata.collision_runs),
    Analysis("importance", "11. Feature importance (section 6.4)", strata.importance,
             (V.claim_importance,),
             runs=strata.importance_runs),
    Analysis("figures", "12. Figures (Figure 1, Figure 2, the safety frontier, the lambda "
             "curve)", figures.figures,
             runs=figures.figures_runs),
    Analysis("closed_loop", "13. Closed-loop frontier: monitors, rules and an oracle "
             "(beyond the paper)", simulator.closed_loop, (V.claim_closed_loop,),
             standalone=True),
    Analysis("scenarios", "14. How the conclusions depend on the simulator (beyond the "
             "paper)", simulator.scenarios, (V.claim_floors,),
             runs=simulator.scenarios_runs),
    Analysis("unseen_maps", "15. Unseen maps: folds grouped by layout (beyond the paper)",
             simulator.unseen_maps,
             runs=simulator.unseen_maps_runs),
    Analysis("guarantees", "16. Guaranteed safety: conformal control of the missed cost "
             "(beyond the paper)", guarantees.guarantees,
             (V.claim_guarantee, V.claim_guarantee_false_alarms, V.claim_ltt),
             runs=guarantees.guarantees_runs),
    Analysis("deployment", "17. Guarantees as deployed: every fold and training seed, "
             "every tick (beyond the paper)", deployment.deployment,
             (V.claim_deployed_crc, V.claim_deployed_ltt), standalone=True),
    Analysis("tuned_threshold", "18. The sceptic's baseline: log-loss training with a "
             "cost-tuned threshold (beyond the paper)", tuned_threshold.tuned_threshold,
             (V.claim_tuned_threshold,), long_tasks=True,
             runs=tuned_threshold.tuned_threshold_runs),
    Analysis("logs", "19. Your own episode logs: models, weightings and the guarantee "
             "(data.logs.path; beyond the paper)", logs.logs,
             runs=logs.logs_runs),
    Analysis("families", "20. Where a learned monitor pays: hazard families a rule "
             "cannot see (beyond the paper)", families.families,
             (V.claim_closed_loop_families,), standalone=True,
             docs=(("monitor.md", families.doc_block),)),
)
NAMES: tuple[str, ...] = tuple(a.name for a in REGISTRY)
ANALYSES: dict[str, Analysis] = {a.name: a for a in REGISTRY}


def verdicts(results: dict[str, dict]) -> list[dict[str, str]]:
    """One verdict per claim whose analyses are in ``results``, in report order.

    >>> verdicts({})
    []
    """
    return [{**v, "name": claim.__name__.removeprefix("claim_")} for a in REGISTRY
            for claim in a.claims if (v := claim(results)) is not None]


def sections() -> list[tuple[str, str]]:
    """``(name, title)`` of every analysis in report order, for the renderer."""
    return [(a.name, a.title) for a in REGISTRY]


def declared_runs(name: str, ctx: Context) -> list[RunSpec]:
    """The cross-validations analysis ``name`` reads, each once, in the order declared."""
    runs = ANALYSES[name].runs
    return list(dict.fromkeys(runs(ctx))) if runs else []


def run_analysis(name: str, ctx: Context) -> dict[str, Any]:
    """Run one analysis, timing it. It may read only the cross-validations it declares;
    one it declares and never reads is named in the log (a launcher fitted it for
    nothing)."""
    ctx.declared = frozenset(declared_runs(name, ctx))
    t0 = time.perf_counter()
    out = ANALYSES[name].run(ctx)
    if unread := ctx.declared - set(ctx.read):
        log.warning("%s declares %d cross-validations it never reads: %s", name,
                    len(unread), sorted(map(str, unread)))
    out["seconds"] = time.perf_counter() - t0
    out["cv_seconds"] = sum(ctx.cv_seconds.values())
    return out
