"""The per-episode results table ``episodes.csv``: schema, reading, writing, and curve extraction.

Long form, one row per (phase, source_episodes, method, trial, episode), columns exactly
:data:`COLUMNS`. ``phase`` is ``source`` or ``target``; ``source_episodes`` is the number of source
episodes before transfer (``0`` or empty for the source phase); ``trial`` is the 0-based batch
index; ``episode`` is 1-based; ``steps`` is the episode's length; ``return`` its environment return
(never the shaped reward). See docs/results.md.

Example:
    >>> import numpy as np
    >>> rows = curve_rows("mountain_car", "target", 25, "pts", np.full((2, 3), 400), -np.full((2, 3), 400.0))
    >>> table = EpisodeTable.from_rows(rows)
    >>> table.curves("target", "pts", 25).shape
    (2, 3)
"""
from __future__ import annotations

import csv
import functools
import gzip
import io
import shutil
import tempfile
import warnings
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from pts_torchrl._atomic import write_atomic

__all__ = ["COLUMNS", "EpisodeRow", "EpisodeTable", "Metric", "Phase", "ResultsError", "append_episodes",
           "curve_rows", "read_episodes", "write_episodes"]

Phase = Literal["source", "target"]
Metric = Literal["steps", "return"]

COLUMNS: tuple[str, ...] = ("experiment", "phase", "source_episodes", "method", "trial", "episode",
                            "steps", "return")
"""The header of ``episodes.csv``, in order."""


class ResultsError(ValueError):
    """A results file does not follow its schema, or the asked-for curves are not in it."""


@dataclass(frozen=True)
class EpisodeRow:
    """One episode of one trial (``return_`` is the CSV column ``return``)."""

    experiment: str
    phase: Phase
    source_episodes: int
    method: str
    trial: int
    episode: int
    steps: int
    return_: float

    def as_csv(self) -> list[str]:
        """The row's CSV fields, in :data:`COLUMNS` order."""
        return [self.experiment, self.phase, str(self.source_episodes), self.method, str(self.trial),
                str(self.episode), str(self.steps), f"{self.return_:.17g}"]


def curve_rows(experiment: str, phase: Phase, source_episodes: int, method: str, steps: np.ndarray,
               returns: np.ndarray, *, first_trial: int = 0, first_episode: int = 1) -> list[EpisodeRow]:
    """Rows from ``[trials, episodes]`` arrays of steps and returns (trial-major order)."""
    steps, returns = np.asarray(steps), np.asarray(returns)
    if steps.ndim != 2 or steps.shape != returns.shape:
        raise ValueError(f"steps {steps.shape} and returns {returns.shape} must be equal [trials, episodes]")
    return [EpisodeRow(experiment, phase, int(source_episodes), method, first_trial + b, first_episode + e,
                       int(steps[b, e]), float(returns[b, e]))
            for b in range(steps.shape[0]) for e in range(steps.shape[1])]


def _check_row(row: EpisodeRow, where: str) -> None:
    if row.phase not in ("source", "target"):
        raise ResultsError(f"{where}: column 'phase' must be 'source' or 'target', got {row.phase!r}")
    if row.phase == "source" and row.source_episodes != 0:
        raise ResultsError(f"{where}: column 'source_episodes' must be 0 or empty for phase source")
    if row.phase == "target" and row.source_episodes < 1:
        raise ResultsError(f"{where}: column 'source_episodes' must be >= 1 for phase target")
    if row.trial < 0 or row.episode < 1 or row.steps < 0:
        raise ResultsError(f"{where}: columns 'trial' >= 0, 'episode' >= 1 and 'steps' >= 0 required")


def _check_header(header: Sequence[str], path: Path) -> None:
    if tuple(header) == COLUMNS:
        return
    for i, name in enumerate(header):
        if i >= len(COLUMNS) or name != COLUMNS[i]:
            raise ResultsError(f"{path}: bad column {name!r} at position {i + 1}; "
                               f"expected columns {', '.join(COLUMNS)}")
    raise ResultsError(f"{path}: missing column {COLUMNS[len(header)]!r}; expected columns {', '.join(COLUMNS)}")


def write_episodes(path: str | Path, rows: Iterable[EpisodeRow]) -> Path:
    """Write ``rows`` to a new ``episodes.csv`` (replacing any file there)."""
    path = Path(path)
    text = io.StringIO(newline="")
    writer = csv.writer(text)
    writer.writerow(COLUMNS)
    for row in rows:
        _check_row(row, str(path))
        writer.writerow(row.as_csv())
    return write_atomic(path, text.getvalue())


def append_episodes(path: str | Path, rows: Iterable[EpisodeRow]) -> Path:
    """Append ``rows`` to ``episodes.csv``, creating it with its header; an existing header is checked."""
    path = Path(path)
    if not path.exists() or path.stat().st_size == 0:
        return write_episodes(path, rows)
    with path.open(newline="") as f:
        _check_header(next(csv.reader(f), []), path)
    text = io.StringIO(newline="")
    writer = csv.writer(text)
    for row in rows:
        _check_row(row, str(path))
        writer.writerow(row.as_csv())
    return write_atomic(path, path.read_bytes() + text.getvalue().encode())


def _invalid_rows(table: EpisodeTable) -> np.ndarray:
    """Mask of rows that break :func:`_check_row` (vectorised)."""
    source = table.phase == "source"
    target = table.phase == "target"
    return ((~source & ~target) | (source & (table.source_episodes != 0)) | (target & (table.source_episodes < 1))
            | (table.trial < 0) | (table.episode < 1) | (table.steps < 0))


@dataclass(frozen=True, eq=False)
class EpisodeTable:
    """``episodes.csv`` held as numpy columns (no pandas); one entry per row."""

    experiment: np.ndarray
    phase: np.ndarray
    source_episodes: np.ndarray
    method: np.ndarray
    trial: np.ndarray
    episode: np.ndarray
    steps: np.ndarray
    return_: np.ndarray

    @classmethod
    def from_rows(cls, rows: Iterable[EpisodeRow]) -> EpisodeTable:
        """Columns from rows."""
        rows = list(rows)
        col = lambda name, dtype: np.array([getattr(r, name) for r in rows], dtype=dtype)  # noqa: E731
        return cls(col("experiment", object), col("phase", object), col("source_episodes", np.int64),
                   col("method", object), col("trial", np.int64), col("episode", np.int64),
                   col("steps", np.int64), col("return_", np.float64))

    def __len__(self) -> int:
        return len(self.trial)

    def row(self, i: int) -> EpisodeRow:
        """Row ``i`` as an :class:`EpisodeRow`."""
        return EpisodeRow(str(self.experiment[i]), self.phase[i], int(self.source_episodes[i]), str(self.method[i]),
                          int(self.trial[i]), int(self.episode[i]), int(self.steps[i]), float(self.return_[i]))

    @functools.cached_property
    def _groups(self) -> tuple[tuple[str, Phase, int, str], ...]:
        keys = zip(self.experiment, self.phase, self.source_episodes.tolist(), self.method)
        return tuple(sorted(set(keys)))

    def groups(self) -> list[tuple[str, Phase, int, str]]:
        """Distinct ``(experiment, phase, source_episodes, method)``, sorted."""
        return list(self._groups)

    def curves(self, phase: Phase, method: str, source_episodes: int = 0, metric: Metric = "steps", *,
               experiment: str | None = None, allow_incomplete: bool = False) -> np.ndarray:
        """The ``[trials, episodes]`` float array of ``metric`` for one curve, trials in id order.

        Args:
            allow_incomplete: keep only the episodes every trial has (a run still in progress);
                otherwise missing episodes raise :class:`ResultsError`.
        """
        mask = (self.phase == phase) & (self.method == method) & (self.source_episodes == source_episodes)
        if experiment is not None:
            mask &= self.experiment == experiment
        name = f"curve (phase={phase}, source_episodes={source_episodes}, method={method})"
        if not mask.any():
            raise ResultsError(f"{name}: no rows")
        trials, t_index = np.unique(self.trial[mask], return_inverse=True)
        episodes = self.episode[mask]
        values = (self.steps if metric == "steps" else self.return_)[mask].astype(np.float64)
        out = np.full((len(trials), int(episodes.max())), np.nan)
        counts = np.zeros(out.shape, dtype=np.int64)
        np.add.at(counts, (t_index, episodes - 1), 1)
        if (counts > 1).any():
            raise ResultsError(f"{name}: a (trial, episode) appears twice")
        out[t_index, episodes - 1] = values
        have = counts.astype(bool)
        complete = int(np.argmin(have.all(axis=0))) if not have.all() else out.shape[1]
        if complete < out.shape[1]:
            if not allow_incomplete:
                raise ResultsError(f"{name}: episode {complete + 1} is missing for some trial")
            out = out[:, :complete]
        return out


def _column(path: Path, name: str, texts: np.ndarray, kind: type) -> np.ndarray:
    """One CSV column converted to ``kind``; the first bad field is reported with its line."""
    if kind is str:
        return texts.astype(object)
    if name == "source_episodes":
        texts = np.where(texts == "", "0", texts)
    try:
        return texts.astype(np.int64 if kind is int else np.float64)
    except ValueError:
        for line, text in enumerate(texts.tolist(), start=2):
            try:
                kind(text)
            except ValueError:
                raise ResultsError(f"{path}:{line}: column {name!r} must be {kind.__name__}, "
                                   f"got {text!r}") from None
        raise


def read_episodes(path: str | Path) -> EpisodeTable:
    """Read and validate ``episodes.csv``; errors name the file, line and column."""
    path = Path(path)
    if not path.is_file():
        raise ResultsError(f"{path}: results file not found")
    with path.open(newline="") as f:
        _check_header(next(csv.reader(f), []), path)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # a header-only file: "input contained no data"
            texts = np.loadtxt(path, dtype=str, delimiter=",", skiprows=1, ndmin=2, quotechar='"',
                               comments=None)
    except ValueError as exc:
        raise ResultsError(f"{path}: {str(exc).split(';')[0]} (data rows, after the header)") from None
    if texts.size == 0:
        texts = np.empty((0, len(COLUMNS)), dtype=str)
    elif texts.shape[1] != len(COLUMNS):
        raise ResultsError(f"{path}: expected {len(COLUMNS)} fields per row, got {texts.shape[1]}")
    kinds = (str, str, int, str, int, int, int, float)
    table = EpisodeTable(*(_column(path, n, texts[:, i], k) for i, (n, k) in enumerate(zip(COLUMNS, kinds))))
    bad = _invalid_rows(table)
    if bad.any():
        line = int(np.argmax(bad))
        _check_row(table.row(line), f"{path}:{line + 2}")
    return table


def read_results_episodes(directory: str | Path) -> EpisodeTable:
    """:func:`read_episodes` of a results directory's ``episodes.csv``, or of its gzipped ``episodes.csv.gz`` (as
    docs/experiments keeps it)."""
    directory = Path(directory)
    plain, packed = directory / "episodes.csv", directory / "episodes.csv.gz"
    if not plain.is_file() and not packed.is_file():
        raise ResultsError(f"{directory}: neither episodes.csv nor episodes.csv.gz (not a finished results directory?)")
    if plain.is_file():
        return read_episodes(plain)
    with tempfile.TemporaryDirectory() as tmp:
        unpacked = Path(tmp) / "episodes.csv"
        with gzip.open(packed, "rb") as src, unpacked.open("wb") as dst:
            shutil.copyfileobj(src, dst)
        return read_episodes(unpacked)
