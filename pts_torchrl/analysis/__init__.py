"""Analysis of a results directory: the episodes table, statistics, figures, claims and the report."""
from __future__ import annotations

from pts_torchrl.analysis.claims import CLAIMS, Check, Claim, ClaimContext, ClaimResult
from pts_torchrl.analysis.figures import FAMILIES, FIGURES, Family, FamilyInfo, family_of, figure_filename, \
    figure_number, figure_title
from pts_torchrl.analysis.plots import plot_curves, smooth, write_figures
from pts_torchrl.analysis.report import evaluate_claim, format_number, write_report
from pts_torchrl.analysis.results import COLUMNS, EpisodeRow, EpisodeTable, Metric, Phase, ResultsError, \
    append_episodes, curve_rows, read_episodes, read_results_episodes, write_episodes
from pts_torchrl.analysis.stats import EQUIVALENCE_MARGIN, STATS_COLUMNS, WINDOWS, Equivalence, StatRow, TTest, \
    Window, confidence_band, episode_mean, non_inferiority, one_sample_t, pairwise_stats, student_t, tost, \
    window_values, write_stats

__all__ = [
    "CLAIMS", "COLUMNS", "EQUIVALENCE_MARGIN", "FAMILIES", "FIGURES", "STATS_COLUMNS", "WINDOWS", "Check", "Claim",
    "ClaimContext", "ClaimResult", "EpisodeRow", "EpisodeTable", "Equivalence", "Family", "FamilyInfo", "Metric",
    "Phase", "ResultsError", "StatRow", "TTest", "Window", "append_episodes", "confidence_band", "curve_rows",
    "episode_mean", "evaluate_claim", "family_of", "figure_filename", "figure_number", "figure_title", "format_number",
    "non_inferiority", "one_sample_t", "pairwise_stats", "plot_curves", "read_episodes", "read_results_episodes",
    "smooth", "student_t", "tost", "window_values", "write_episodes", "write_figures", "write_report",
    "write_stats",
]
