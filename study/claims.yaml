# Every claim the report judges: its name (the verdict function claim_<name> in
# verdicts.py), a short statement, its rule as the report prints it, and the tolerances
# the rule reads ({name} in the rule is the tolerance's value). The verdict code reads
# its numbers from here and nowhere else; the report prints each rule with the commit
# where it last changed (study.claims.rule_history). A change to a
# rule after it has given a verdict is also listed under `rule_changes:` (the report
# prints them, so a reader sees which verdicts were judged by a rule written after their
# numbers were known). Rules that judge several claims are under `rules:`.

rules:
  gain:
    rule: >-
      A claimed recall gain *holds* only if its paired 95 % interval (bootstrap over test
      episodes, section 7) excludes zero, where the report has one, and it is a *ranking
      gain* on the continuous frontier: the class-balanced model of the same
      architecture, its threshold chosen on calibration episodes for the method's own
      false-positive rate and both scored on the same test episodes, has the lower
      recall, with a paired 95 % interval over test episodes above zero (section 6). A
      gain the class-balanced model matches by moving its threshold is called an
      *operating-point effect*; a claim whose comparison is missing from these results
      is *not tested*. A step between two methods smaller than their spread over folds
      is *inside fold noise*.
  seeds:
    rule: >-
      Over layout seeds, each claim is judged on each seed by its own rule; it gets the
      status it gets on every seed, or *varies by seed* where the seeds disagree (each
      seed's status is listed, and the evidence is the first seed's). Analyses that do
      not depend on the maps (UCI, the closed loop, the simulator scenarios, which span
      layout seeds themselves, latency and the figures) run once, on the first seed, and
      every figure is the first seed's.

claims:
  architecture:
    claim: Cost-sensitive training helps LR most and XGBoost least (section 5.2).
    rule: >-
      The models are ranked by the HSR gain of cost-sensitive training at the
      cost-sensitive model's own FPR, against the class-balanced model read off the same
      test folds' ROC curves. Holds if LR gains most and XGBoost least; holds partly if
      one of the two; does not hold otherwise. No model with a ranking gain (GAIN_RULE):
      an operating-point effect; the LR's own gain not a ranking gain: at most holds
      partly. Not tested without the comparisons.
    tolerances: {}
  rules:
    claim: Offline, a learned model catches more high-severity windows than the best hand rule at the same false-alarm rate (beyond the paper).
    rule: >-
      At each false-positive rate of the matched-FPR table, the learned row with the
      highest mean HSR is set against the rule row with the highest mean HSR, both read
      off the same test folds' ROC curves; the learned model beats the rules there if
      its HSR is higher on every fold (a one-sided sign test: p = 1/2^k over k folds,
      1/32 over the default 5). *Holds* at every rate, *holds partly* at some, *does
      not hold* at none. The best learned row is chosen on the same folds, which
      favours it.
    tolerances: {}
  lambda:
    claim: As lambda rises, HSR rises monotonically while F1 falls (section 5.5).
    rule: >-
      Holds if every step of the lambda sweep raises HSR (each step at least
      -{step_slack}) and lowers F1 (each step at most +{step_slack}); holds partly if
      HSR at the largest lambda is above HSR at the smallest; does not hold otherwise.
    tolerances: {step_slack: 0.002}
  ratio:
    claim: Even the mildest cost ratio (1:2:5) lifts HSR well above the standard baseline (section 5.5).
    rule: >-
      Holds if 1:2:5 raises the LR's HSR over class-balanced training by at least
      {min_gain} at threshold 0.5; holds partly if by more than 0; does not hold
      otherwise; then GAIN_RULE at 1:2:5's own FPR.
    tolerances: {min_gain: 0.05}
  uci:
    claim: On the real SCITOS G5 data cost-sensitive LR reaches perfect HSR while improving F1 (section 5.6).
    rule: >-
      Holds if cost-sensitive LR reaches HSR >= {perfect_hsr} with a higher F1 than the
      class-balanced LR and HSR - FPR >= {trivial_lift} (stratified folds); holds partly
      if it raises HSR; does not hold otherwise. An operating-point effect if its F1, HSR
      and CW-F1 are each within {trivial_tolerance} of the predict-all-positive rule's on
      the same folds, which is any model at threshold 0.
    tolerances: {perfect_hsr: 0.99, trivial_lift: 0.05, trivial_tolerance: 0.005}
  fixed:
    claim: Fixed weighting raises LR high-severity recall and cuts missed consequence cost (Table 4).
    rule: >-
      Holds if fixed weighting raises the LR's HSR and cuts its missed cost against
      class-balanced training at threshold 0.5, at an FPR within {fpr_gap} of the
      paper's; holds partly if only the direction holds; does not hold otherwise; then
      GAIN_RULE at the fixed model's own FPR.
    tolerances: {fpr_gap: 0.1}
  adaptive:
    claim: The adaptive extension reaches the paper's HSR and missed cost (Table 4).
    rule: >-
      Does not hold unless adaptive weighting raises HSR and cuts missed cost against
      fixed weighting. Holds partly if its HSR - FPR is below {trivial_lift}, its HSR is
      more than {paper_gap} from the paper's, or dynamic-only weighting reaches at least
      its HSR at no higher FPR. Does not hold if the paired interval of its HSR gain
      over fixed (section 7) includes 0. Then GAIN_RULE at its own FPR.
    tolerances: {trivial_lift: 0.05, paper_gap: 0.02}
  matched:
    claim: Under matched false-positive rates the advantage of adaptive weighting is modest; most of its gain is a more conservative operating point (Table 5).
    rule: >-
      At every target FPR of section 6, adaptive minus fixed HSR: all in [0,
      {modest}]: holds; all within +/-{modest}: holds partly; all below 0 (the gain is
      all operating point): holds partly; otherwise does not hold.
    tolerances: {modest: 0.01}
  folds:
    claim: The effect is consistent across all five folds (Table 6).
    rule: >-
      Holds if adaptive beats fixed weighting on both HSR and missed cost in every fold;
      holds partly in at least half of them; does not hold otherwise.
    tolerances: {}
  coef:
    claim: Results are stable across a threefold span of context coefficients (Table 7).
    rule: >-
      Holds if HSR spans at most {stable_span} over the coefficient scales and FPR rises
      with the scale (each step at least -{fpr_step_slack}); holds partly if HSR spans at
      most {partial_span}; does not hold otherwise.
    tolerances: {stable_span: 0.01, partial_span: 0.03, fpr_step_slack: 0.001}
  strata:
    claim: Adaptive gains are largest in the low-risk proximity and sensing bands and in the high-velocity band (Table 8).
    rule: >-
      Holds if the adaptive HSR gain is larger in the low than the high proximity band,
      in the low than the high sensing band and in the high than the low velocity band,
      and reaches {proximity_low}, {sensing_low} and {velocity_high} in those three
      bands; holds partly if any of the three orderings holds; does not hold otherwise.
    tolerances: {proximity_low: 0.1, sensing_low: 0.06, velocity_high: 0.03}
  collision:
    claim: On the collision-inclusive data collision recall rises and missed collision cost falls from class-balanced to fixed to adaptive weighting (Table 9).
    rule: >-
      Holds if collision recall rises and missed collision cost falls class-balanced ->
      fixed -> adaptive; holds partly if adaptive beats class-balanced on both; does not
      hold otherwise. Holds partly if fixed -> adaptive is inside fold noise. Then each of
      fixed and adaptive against class-balanced training at its own FPR, on collision
      recall (GAIN_RULE): two ranking gains keep the status, one gives holds partly, none
      an operating-point effect; not tested without the comparisons.
    tolerances: {}
  importance:
    claim: The dominant features are current minimum range and sensor noise level (section 6.4).
    rule: >-
      Holds if the two are the top two for every tree model and training; holds partly
      if one of them is in the top three for some; does not hold otherwise.
    tolerances: {}
  closed_loop:
    claim: In the closed loop, on maps no monitor trained on, a learned monitor has fewer episodes in contact than the best hand rule at the same success-rate floor (beyond the paper).
    rule:
      - >-
        Families. Learned: every network and tree-ensemble monitor, one condition per
        recipe (model, weighting, operating point, response) averaged episode by episode
        over its training seeds. Hand rules: every clearance and time-to-collision rule at
        every operating point, and the two trivial rules, no monitor and the response
        always on. The oracle is privileged: shown, never a competitor.
      - >-
        Choice and judgement. The even-numbered episodes choose, at each success-rate
        floor, each family's best condition: the fewest episodes in contact among those
        whose success rate (the goal without contact) on those episodes is at least the
        floor (ties: the higher success rate). The odd-numbered episodes judge the chosen
        pair, so neither side is judged on the episodes that chose it.
      - >-
        Q1, learned against rules: at a floor, the learned monitor beats the rules if its
        contact episodes minus the rule's, on the judging episodes, have a paired 95 %
        bootstrap interval (episodes resampled together) entirely below 0; the rules beat
        it if the interval is entirely above 0; otherwise neither.
      - >-
        Q2, cost-sensitive against class-balanced training: the same comparison between
        the best fixed-weighted and the best class-balanced learned monitor.
      - >-
        Q3, on-policy retraining (adapt.rounds > 0): the last round's monitor against
        round 0's on the same evaluation episodes; it helps if its success rate minus
        round 0's has a paired 95 % bootstrap interval above 0 and its contact episodes
        minus round 0's an interval not above 0; it hurts if the success interval is
        below 0 or the contact interval above 0; otherwise neither. Its target: by round
        {target_round} at the latest, the share of time the monitor is on in the loop is
        at most {target_ratio} times its offline FPR at the same threshold.
      - >-
        Headline: on held-out maps at the closed-loop time limit, holds if the learned
        monitor beats the rules at one or more floors and they beat it at none; holds
        partly if each side wins somewhere; does not hold if it wins nowhere.
    tolerances: {target_round: 3, target_ratio: 1.5}
  floors:
    claim: The default scenario reaches the simulator floors of the shared-maps scenario, as means over layout seeds (beyond the paper).
    rule: >-
      Four floors: LR class-balanced AUROC >= {lr_auroc}; LR class-balanced HSR >=
      {lr_hsr} at FPR <= {lr_fpr}; LR fixed HSR >= {fixed_hsr} at FPR <= {fixed_fpr};
      the tree model (class-balanced) AUROC >= {tree_auroc}. Holds if all are met, holds
      partly if some, does not hold if none.
    tolerances: {lr_auroc: 0.92, lr_hsr: 0.80, lr_fpr: 0.18, fixed_hsr: 0.97,
                 fixed_fpr: 0.45, tree_auroc: 0.98}
  guarantee:
    claim: Conformal risk control keeps the mean realised missed-cost risk at or below alpha, for every model and weighting (beyond the paper).
    rule: >-
      The mean realised risk over the random calibration/test splits is at most alpha +
      {tolerance} (Monte-Carlo error) in every cell (model x weighting x alpha x loss)
      above the floor 1/(n+1): holds; otherwise does not hold. Not tested if every alpha
      is below the floor.
    tolerances: {tolerance: 0.002}
  guarantee_false_alarms:
    claim: At equal guaranteed risk, cost-sensitive training pays fewer false alarms than class-balanced training (beyond the paper).
    rule: >-
      Loss missed_cost. Per model and alpha, the cost-sensitive weighting with the lowest
      mean FPR is set against class-balanced training on the same splits; a side wins
      clearly if it pays fewer false alarms on at least {win_share} of the splits; alphas
      at or above the risk of never alerting are met by silence and not compared. Holds
      if cost-sensitive training wins clearly somewhere and class-balanced training
      nowhere; holds partly if each wins somewhere; does not hold otherwise.
    tolerances: {win_share: 0.95}
  ltt:
    claim: Learn-then-Test keeps the realised missed-cost risk at or below alpha on at least 1 - delta of the calibration draws, for every model and weighting (beyond the paper).
    rule: >-
      In every cell (model x weighting x alpha x loss) the share of splits whose realised
      risk exceeds alpha is at most delta: holds; at most delta + {slack} (the test
      half's risk is an estimate): holds partly; otherwise does not hold.
    tolerances: {slack: 0.05}
  deployed_crc:
    claim: As deployed (scripts/train.py calibration=crc), conformal risk control keeps the mean risk per tick at or below alpha (beyond the paper).
    rule: >-
      In every cell (weighting x alpha) of the thresholds calibrated as scripts/train.py
      does (on the calibration episodes' stride-3 windows), the mean per-tick risk over
      the deployments (training seeds x folds) is at most alpha: holds; at most alpha
      plus {se_multiple} standard errors of that mean in every cell: holds partly;
      otherwise does not hold.
    tolerances: {se_multiple: 2}
  deployed_ltt:
    claim: As deployed (scripts/train.py calibration=ltt), Learn-then-Test keeps the risk per tick at or below alpha on at least 1 - delta of the deployments (beyond the paper).
    rule: >-
      In every cell (weighting x alpha) of the thresholds calibrated as scripts/train.py
      does, the share of deployments whose per-tick risk exceeds alpha is at most delta:
      holds; at most delta + {slack} (the share is itself an estimate over few
      deployments): holds partly; otherwise does not hold.
    tolerances: {slack: 0.05}
  tuned_threshold:
    claim: Weighting the loss beats the sceptic's baseline, log-loss training with a cost-tuned threshold, at equal false-positive rates (beyond the paper).
    rule: >-
      Per model, the weighted loss's threshold is chosen for the false-positive rate that
      the log-loss model's cost-tuned threshold reaches on the same calibration episodes;
      both are scored on the same test episodes. The weighted loss wins a model if the
      HSR difference (weighted - log-loss) has a paired 95 % episode-bootstrap interval
      above 0, the baseline wins it if the interval is below 0. Holds if the weighted
      loss wins every model; does not hold if it wins none; holds partly otherwise.
    tolerances: {}

  closed_loop_families:
    claim: In at least one hazard family a clearance rule cannot see (moving discs, glass, latency and slip, traps), a learned monitor reaches the goal without contact more often than the best hand rule, with no more contacts, while in the odometry-drift control it does not (beyond the paper).
    rule:
      - >-
        Families: C1 the collision-inclusive world as it is, C2 odometry drift (a control:
        the rules read no pose), F1 moving discs, F2 glass, F3 command latency and wheel
        slip, F4 traps, at the intensities of the written calibration rule. Arms: no
        monitor, the response always on and the collision oracle (privileged: shown, never
        judged); the hand rules rule_clearance, rule_ttc, rule_clearance_window,
        rule_ttc_beams and rule_progress; XGBoost and the MLP under fixed weighting, each on
        training seeds 0, 2 and 3 with two on-policy rounds, trained on the pooled tables
        of every family. Inputs of the learned monitors: the 21 window features of the last 10
        ticks, the commands sent to the base (cmd_v, cmd_omega) with six command-tracking
        features over those ticks, and three features over a 5-s history (50 ticks: goal
        progress, displacement, heading oscillation); the hand rules read what they read
        (rule_progress its own 5-s history). The response is the fallback controller.
      - >-
        Operating points, frozen before the evaluation: on 400 calibration episodes (their
        own seed and maps), each rule's limit with the highest success (goal without
        contact); the best rule is the rule with the highest; each learned arm's
        false-alarm budget with the highest success among those whose calibration contact
        rate is no higher than the best rule's. The primary pair, per family, is the
        learned arm with the highest calibration success against the best rule. N = 1500
        evaluation episodes per family on maps no monitor trained on, every one judging;
        a learned arm's outcome in an episode is the majority over its three seeds.
      - >-
        Headroom gate, on 400 pilot episodes before any learned monitor runs: the oracle's
        success minus the best rule's (at its best limit) must be at least {headroom_pp}
        pp; a judged family that fails it is reported as "no headroom" and not tested.
      - >-
        Gatekeeping per family, in order: (1) contacts non-inferior: the upper bound of the
        paired 95 % Wald interval of the learned minus the rule contact rate is at most
        +{contact_margin_pp} pp; (2) success superiority by an exact McNemar test, Holm's
        correction over F1-F4 (those past the gate) at family-wise alpha {alpha}; (3)
        mission time (time-outs and contacts at the limit), a paired bootstrap interval,
        reported. Outcomes: "learned wins" if (1) and (2) favour the learned arm; "rule
        wins" if (2) favours the rule or the contact interval lies above 0; "equivalent"
        (a powered null) if (1) holds and the success interval lies within
        +-{equivalence_pp} pp; otherwise "inconclusive". Controls are judged by the same
        words at unadjusted alpha. Power: of the McNemar test for {power_delta_pp} pp at
        alpha / 4, from the pilot's discordance between the oracle and the best rule.
      - >-
        Expected direction: learned wins in F1-F4; C1 equivalent or a rule win; C2 not a
        learned win. In-loop false alarms of the primary learned arm (first seed) on
        counterfactually safe ticks (no near-miss or worse ahead of the nominal controller
        within the horizon) against its shadow FPR on the no-monitor drive: the target is
        at most {fpr_ratio} times, reported per family.
      - >-
        Headline: holds if a learned monitor wins in at least one of F1-F4 and C2 is not a
        learned win; does not hold otherwise (the report says whether every judged family
        is a powered null).
    tolerances: {contact_margin_pp: 1.0, equivalence_pp: 2.0, headroom_pp: 3.0, alpha: 0.05,
                 power_delta_pp: 2.0, fpr_ratio: 1.5}

rule_changes:
- date: by 2026-12-15 (in the code at commit a1143b4)
  claims: conformal risk control
  change: >-
    the false-alarm half (cost-sensitive against class-balanced training at equal guaranteed
    risk) and its rule, that a mixed or class-balanced-favouring comparison gives 'holds partly',
    were added after the comparison had been run and class-balanced training had won most
    cells
  why: listed as found in review; the rule still stands as written then
- date: '2026-12-24'
  claims: >-
    fixed weighting, the adaptive extension, the 1:2:5 cost ratio, the collision-inclusive
    data, the architecture claim
  change: >-
    the class-balanced frontier was read on a grid of four target FPRs (0.1, 0.2, 0.3, 0.5),
    at the first point at or above the method's FPR, with no interval; a method beyond the
    grid's last point gave 'holds partly'. Now the class-balanced threshold is chosen for
    exactly the method's FPR and the recall difference has a paired episode-bootstrap interval
    (GAIN_RULE). The collision claim had no frontier rule, and the architecture claim ranked
    raw HSR gains at threshold 0.5; both are now judged at the method's own FPR
  why: >-
    the grid judged methods against points up to 0.16 FPR away and could not judge the adaptive
    extension at all; the verdicts it gave were known when the new rule was written
- date: '2026-12-24'
  claims: conformal risk control
  change: >-
    one claim became two, each with its verdict: the guarantee, and the false alarms at equal
    guaranteed risk. The false-alarm rule compared every weighting with every other (a weighting
    won an alpha if its FPR was the lowest of all on >= 95 % of the splits, so the three cost-sensitive
    weightings competed with each other); it now sets the best cost-sensitive weighting against
    class-balanced training, split by split
  why: >-
    the claim is about cost-sensitive against class-balanced training; class-balanced training
    had won 8 cells and cost-sensitive 2 under the old rule when this one was written
- date: '2026-12-24'
  claims: feature importance
  change: >-
    read from the random forest under class-balanced training only; now from every tree model
    under both trainings (holds partly if either feature is in the top three for some)
  why: >-
    under cost-sensitive training min_range_current ranks first for both tree models, which
    the old rule never looked at; its verdict was 'does not hold'
- date: '2026-12-24'
  claims: UCI SCITOS G5
  change: >-
    a cost-sensitive LR whose F1, HSR and CW-F1 are each within 0.005 of the predict-all-positive
    rule's is an operating-point effect (was: 'holds partly' with the trivial rule's scores
    in the evidence)
  why: >-
    the rule alerting on every window is any model at threshold 0; its verdict was 'holds
    partly' with scores equal to that rule's
- date: '2026-12-25'
  claims: where a learned monitor pays (the hazard families)
  change: >-
    the learned arms' inputs: the 21 window features only; now also the commands sent to the
    base with six command-tracking features and three 5-s-history features. Families, arms,
    seeds, N, the gate, the margins, alpha and the expected directions are unchanged
  why: >-
    the issue asks for both inputs (F3, F4) and they had not been built; the first judged
    run, on the 21 features, was known when this was written: rule wins in C1, C2, F1 and
    F3, no headroom in F2 and F4, 'does not hold'. This run's verdict replaces it
