"""The reproduction report ``REPORT.md`` of one results directory (SPEC 4).

:func:`write_report` reads ``config.yaml`` and ``episodes.csv`` (and ``versions.json`` when
present), checks that the file is the finished run of the config, writes ``stats.csv`` and one PNG per figure, evaluates every claim of
:mod:`pts_torchrl.analysis.claims` whose data the run holds, and writes ``REPORT.md`` with the
settings, each claim's operationalisation, tests, verdict and embedded figure.

Example:
    >>> write_report("results/mountain_car_quick")  # doctest: +SKIP
    PosixPath('results/mountain_car_quick/REPORT.md')
"""
from __future__ import annotations

import json
import math
from pathlib import Path

from pts_torchrl._atomic import write_atomic
from pts_torchrl.analysis.claims import CLAIMS, Claim, ClaimContext, ClaimResult
from pts_torchrl.analysis.completeness import check_complete
from pts_torchrl.analysis.figures import FAMILIES, family_of, figure_title
from pts_torchrl.analysis.plots import write_figures
from pts_torchrl.analysis.results import EpisodeTable, read_episodes
from pts_torchrl.analysis.stats import EQUIVALENCE_MARGIN, pairwise_stats, write_stats
from pts_torchrl.config import ExperimentConfig, TaskConfig, load_config

__all__ = ["evaluate_claim", "write_report"]

_VERDICT = {True: "holds", False: "does not hold", None: "not evaluable"}


def format_number(x: float) -> str:
    """A statistic or p-value as REPORT.md prints it: four significant digits, ``-`` for NaN."""
    return "-" if math.isnan(x) else f"{x:.4g}"


def evaluate_claim(claim: Claim, table: EpisodeTable, cfg: ExperimentConfig, *, alpha: float = 0.05,
                   margin: float = EQUIVALENCE_MARGIN, allow_incomplete: bool = False) -> ClaimResult | str:
    """The claim's result on this run, or why it was not run (a string)."""
    family = family_of(cfg)
    if claim.family != family:
        return f"not run (this run is the {family} experiment)"
    present = {m for e, p, k, m in table.groups()
               if e == cfg.experiment and p == claim.phase and k == claim.source_episodes}
    where = "source phase" if claim.phase == "source" else f"transfer after {claim.source_episodes} episodes"
    if not present:
        return f"not run (no {where} in this run)"
    missing = [m for m in claim.methods if m not in present]
    if missing:
        return f"not run (the {where} lacks method(s) {', '.join(missing)})"
    info = FAMILIES[family]
    curves = {m: table.curves(claim.phase, m, claim.source_episodes, info.metric, experiment=cfg.experiment,
                              allow_incomplete=allow_incomplete) for m in claim.methods}
    task = cfg.source if claim.phase == "source" else cfg.target
    ctx = ClaimContext(info.higher_is_better, alpha, task.env.max_episode_steps, margin)
    return claim.check(curves, ctx)


def _task(task: TaskConfig) -> str:
    """One task's row: env (with the Cart Pole pole mass), episodes, learner, gamma, lambda, episode end."""
    env = task.env.name + ("" if task.env.pole_mass is None else f" (pole mass {task.env.pole_mass:g})")
    learner = task.learner
    return (f"{env}, {task.episodes} episodes, {learner.kind}, gamma {learner.gamma:g}, lambda {learner.lmbda:g}, "
            f"episode end {learner.episode_end}")


def _settings(cfg: ExperimentConfig, results_dir: Path) -> list[str]:
    t = cfg.transfer
    lines = ["## Settings", "", "From `config.yaml` (the resolved config of this run).", "",
             "| setting | value |", "|---|---|",
             f"| experiment | {cfg.experiment} |", f"| profile | {cfg.profile or '-'} |",
             f"| trials | {cfg.trials} |", f"| seed | {cfg.seed} |",
             f"| engine | {cfg.engine.backend} ({cfg.engine.dtype}, {cfg.engine.device}) |",
             f"| source | {_task(cfg.source)} |", f"| target | {_task(cfg.target)} |",
             f"| transfer after | {', '.join(map(str, t.source_episodes))} source episodes |",
             f"| methods | {', '.join(t.methods)} |", f"| mapping | {t.mapping} |",
             f"| PTS | beta {t.pts.beta:.4g}, static {t.pts.static}, corrected selection "
             f"{t.pts.corrected_selection} |",
             f"| PPR | psi {t.ppr.psi:g}, decay {t.ppr.decay:g} |"]
    versions = results_dir / "versions.json"
    if versions.is_file():
        for name, value in json.loads(versions.read_text()).items():
            lines.append(f"| version: {name} | {value} |")
    return lines + [""]


def _claim_section(claim: Claim, outcome: ClaimResult | str, figures: dict[tuple[str, int], Path]) -> list[str]:
    title = figure_title(claim.family, claim.phase, claim.source_episodes)
    lines = [f"## Claim {claim.number} (Fig. {claim.number})", "", f"*{claim.statement}*", ""]
    if isinstance(outcome, str):
        return lines + [f"**Verdict: {outcome}.**", ""]
    lines += [f"**Verdict: {_VERDICT[outcome.holds]}** (p = 0.05).", "",
              f"Operationalisation: {claim.operationalisation}.", "",
              "| check | test | statistic | p | plain Student's t p | passed |", "|---|---|---|---|---|---|"]
    for c in outcome.checks:
        passed = {True: "yes", False: "no", None: "not evaluable"}[c.passed]
        numbers = " | ".join(format_number(x) for x in (c.statistic, c.p, c.plain_p))
        lines.append(f"| {c.statement} | {c.test} | {numbers} | {passed} |")
    figure = figures.get((claim.phase, claim.source_episodes))
    if figure is not None:
        lines += ["", f"![{title}]({figure.name})"]
    return lines + [""]


def write_report(results_dir: str | Path, *, smoothing: int | None = None, alpha: float = 0.05,
                 margin: float = EQUIVALENCE_MARGIN, allow_incomplete: bool = False) -> Path:
    """Write ``stats.csv``, the figures and ``REPORT.md`` into ``results_dir``; return the report's path.

    Args:
        smoothing: moving-average window for the figures (statistics always use raw curves).
        alpha: significance level of every check.
        margin: equivalence margin of the sameness checks, a fraction of base's mean in the same window.
        allow_incomplete: analyse a run in progress (curves cut to the episodes every trial has);
            otherwise ``episodes.csv`` must hold every planned curve complete (:func:`check_complete`).

    Raises:
        ResultsError: ``episodes.csv`` does not match ``config.yaml``, ``runs.json`` or ``runs/``.
    """
    results_dir = Path(results_dir)
    cfg = load_config(results_dir / "config.yaml")
    table = read_episodes(results_dir / "episodes.csv")
    if not allow_incomplete:
        check_complete(table, cfg, results_dir)
    family = family_of(cfg)
    info = FAMILIES[family]
    write_stats(results_dir / "stats.csv", pairwise_stats(table, cfg.experiment, cfg.transfer.methods, info.metric,
                                                          margin=margin, allow_incomplete=allow_incomplete))
    figures = write_figures(table, cfg.experiment, family, cfg.transfer.methods, results_dir,
                            smoothing=smoothing, allow_incomplete=allow_incomplete)
    outcomes = {n: evaluate_claim(c, table, cfg, alpha=alpha, margin=margin, allow_incomplete=allow_incomplete)
                for n, c in CLAIMS.items()}
    lines = [f"# Reproduction report: {cfg.experiment}", "",
             "Brys et al. 2015, *Policy Transfer using Reward Shaping*: each claim of the paper (SPEC "
             "section 4) checked on this run. Tests are two-sided Student's t-tests with equal variances "
             f"over per-trial window values (mean of the first 10 episodes, of all episodes = area, of the "
             f"last 10%), at p = {alpha:g}; a directional check also needs the means in the stated order. "
             f"\"Better\" means {'more' if info.higher_is_better else 'fewer'} "
             f"{info.y_label.lower()}. A claim of sameness (\"no jumpstart\", \"starts like\", \"no "
             f"differences\") is tested for equivalence, not read from a non-significant difference: two "
             f"one-sided Welch t-tests (TOST) that the means differ by less than {margin:g} x the base learner's "
             f"mean in the same window, passing at p < {alpha:g}, with the plain Student's t p beside it; claim "
             f"6's \"matches\" is the one-sided half (not worse by that margin). Every pairwise test is in "
             f"`stats.csv`, with the margin and the TOST p.", "",
             "## Summary", "", "| claim | figure | verdict |", "|---|---|---|"]
    for n, outcome in outcomes.items():
        verdict = outcome if isinstance(outcome, str) else _VERDICT[outcome.holds]
        lines.append(f"| {n} | Fig. {n} | {verdict} |")
    lines += [""] + _settings(cfg, results_dir)
    for n, claim in CLAIMS.items():
        if claim.family == family:
            lines += _claim_section(claim, outcomes[n], figures)
    extra = [p for (phase, k), p in figures.items() if p.name.startswith("extra_")]
    if extra:
        lines += ["## Other curves", ""] + [f"![{p.stem}]({p.name})" for p in extra] + [""]
    return write_atomic(results_dir / "REPORT.md", "\n".join(lines))
