"""The paper's figures: which family, phase and transfer point each of Figs. 1-9 shows (SPEC 4).

Example:
    >>> figure_number("cart_pole", "target", 100)
    6
    >>> figure_title("mountain_car", "target", 25)
    'Fig. 2: MC3D after 25 source episodes'
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from pts_torchrl.analysis.results import Metric, Phase
from pts_torchrl.config.schema import ExperimentConfig

__all__ = ["FAMILIES", "FIGURES", "Family", "FamilyInfo", "family_of", "figure_filename",
           "figure_number", "figure_title"]

Family = Literal["mountain_car", "cart_pole", "mario"]


@dataclass(frozen=True)
class FamilyInfo:
    """How a family's curves are measured and drawn.

    Attributes:
        metric: the ``episodes.csv`` column on the y-axis.
        higher_is_better: Cart Pole (steps balanced) and Mario (points): True; Mountain Car: False.
        y_label: the paper's y-axis.
        source_name, target_name: short task names for titles.
    """

    metric: Metric
    higher_is_better: bool
    y_label: str
    source_name: str
    target_name: str


FAMILIES: dict[Family, FamilyInfo] = {
    "mountain_car": FamilyInfo("steps", False, "Steps per episode", "MC2D", "MC3D"),
    "cart_pole": FamilyInfo("steps", True, "Steps balanced", "Cart Pole", "Heavy Cart Pole"),
    "mario": FamilyInfo("return", True, "Total points", "Mario without enemies", "Mario"),
}

FIGURES: dict[tuple[Family, Phase, int], int] = {
    ("mountain_car", "source", 0): 1, ("mountain_car", "target", 25): 2, ("mountain_car", "target", 100): 3,
    ("cart_pole", "source", 0): 4, ("cart_pole", "target", 25): 5, ("cart_pole", "target", 100): 6,
    ("mario", "source", 0): 7, ("mario", "target", 10): 8, ("mario", "target", 100): 9,
}
"""(family, phase, source_episodes) -> the paper's figure number."""

_SOURCE_ENV_FAMILY: dict[str, Family] = {"mountain_car_2d": "mountain_car", "mountain_car_3d": "mountain_car",
                                         "cart_pole": "cart_pole", "mario": "mario"}


def family_of(cfg: ExperimentConfig) -> Family:
    """The family of an experiment, from its source environment (not its free-form name)."""
    return _SOURCE_ENV_FAMILY[cfg.source.env.name]


def figure_number(family: Family, phase: Phase, source_episodes: int) -> int | None:
    """The paper's figure for this curve set, or None when the paper has none (e.g. 50 episodes)."""
    return FIGURES.get((family, phase, 0 if phase == "source" else source_episodes))


def figure_title(family: Family, phase: Phase, source_episodes: int) -> str:
    """E.g. ``Fig. 1: MC2D (source task)`` or ``Fig. 5: Heavy Cart Pole after 25 source episodes``."""
    info = FAMILIES[family]
    number = figure_number(family, phase, source_episodes)
    what = (f"{info.source_name} (source task)" if phase == "source"
            else f"{info.target_name} after {source_episodes} source episodes")
    return f"Fig. {number}: {what}" if number is not None else what


def figure_filename(family: Family, phase: Phase, source_episodes: int) -> str:
    """``fig1_mountain_car_source.png``, ``fig2_mountain_car_target_25.png``; ``extra_...`` if no figure."""
    number = figure_number(family, phase, source_episodes)
    stem = f"{family}_source" if phase == "source" else f"{family}_target_{source_episodes}"
    return f"fig{number}_{stem}.png" if number is not None else f"extra_{stem}.png"
