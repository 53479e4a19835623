"""episodes.csv: schema validation, read/write/append and curve extraction."""
from __future__ import annotations

import numpy as np
import pytest

from pts_torchrl.analysis.results import (
    COLUMNS,
    EpisodeRow,
    EpisodeTable,
    ResultsError,
    append_episodes,
    curve_rows,
    read_episodes,
    write_episodes,
)


def _rows():
    steps = np.arange(6).reshape(2, 3) + 100
    return (curve_rows("mc", "source", 0, "base", steps, -steps.astype(float))
            + curve_rows("mc", "target", 25, "pts", steps * 2, -2.0 * steps))


def test_columns_are_exactly_the_schema():
    assert COLUMNS == ("experiment", "phase", "source_episodes", "method", "trial", "episode", "steps", "return")


def test_write_read_round_trip(tmp_path):
    path = write_episodes(tmp_path / "episodes.csv", _rows())
    assert path.read_text().splitlines()[0] == ",".join(COLUMNS)
    table = read_episodes(path)
    assert len(table) == 12
    assert table.groups() == [("mc", "source", 0, "base"), ("mc", "target", 25, "pts")]
    np.testing.assert_array_equal(table.curves("source", "base"), [[100, 101, 102], [103, 104, 105]])
    np.testing.assert_array_equal(table.curves("target", "pts", 25, "return"), -2.0 * (np.arange(6).reshape(2, 3) + 100))


def test_append_creates_then_appends(tmp_path):
    path = tmp_path / "episodes.csv"
    rows = _rows()
    append_episodes(path, rows[:5])
    append_episodes(path, rows[5:])
    assert read_episodes(path).groups() == EpisodeTable.from_rows(rows).groups()
    assert path.read_text().count("experiment") == 1


def test_bad_column_is_refused(tmp_path):
    path = tmp_path / "episodes.csv"
    path.write_text("experiment,phase,source_episodes,method,trial,episode,steps,retrun\n")
    with pytest.raises(ResultsError, match=r"episodes.csv: bad column 'retrun' at position 8"):
        read_episodes(path)
    with pytest.raises(ResultsError, match="bad column 'retrun'"):
        append_episodes(path, _rows())
    path.write_text("experiment,phase,source_episodes,method,trial,episode,steps\n")
    with pytest.raises(ResultsError, match="missing column 'return'"):
        read_episodes(path)


def test_bad_value_names_line_and_column(tmp_path):
    path = tmp_path / "episodes.csv"
    path.write_text(",".join(COLUMNS) + "\nmc,source,,base,0,1,10,-10\nmc,target,25,pts,0,x,10,-10\n")
    with pytest.raises(ResultsError, match=r"episodes.csv:3: column 'episode' must be int"):
        read_episodes(path)
    path.write_text(",".join(COLUMNS) + "\nmc,sauce,,base,0,1,10,-10\n")
    with pytest.raises(ResultsError, match="column 'phase'"):
        read_episodes(path)
    path.write_text(",".join(COLUMNS) + "\nmc,target,,base,0,1,10,-10\n")
    with pytest.raises(ResultsError, match="'source_episodes' must be >= 1"):
        read_episodes(path)


def test_wrong_field_count_and_header_only(tmp_path):
    path = tmp_path / "episodes.csv"
    path.write_text(",".join(COLUMNS) + "\nmc,source,,base,0,1,10,-10\nmc,source,,base,0,2,10\n")
    with pytest.raises(ResultsError, match="episodes.csv: the number of columns changed from 8 to 7"):
        read_episodes(path)
    path.write_text(",".join(COLUMNS) + "\n")
    assert len(read_episodes(path)) == 0


def test_empty_source_episodes_reads_as_zero(tmp_path):
    path = tmp_path / "episodes.csv"
    path.write_text(",".join(COLUMNS) + "\nmc,source,,base,0,1,10,-10\n")
    assert read_episodes(path).curves("source", "base").tolist() == [[10.0]]


def test_incomplete_and_duplicate_curves():
    rows = [EpisodeRow("mc", "target", 25, "pts", 0, e, 10, -10.0) for e in (1, 2, 3)]
    rows += [EpisodeRow("mc", "target", 25, "pts", 1, e, 20, -20.0) for e in (1, 2)]
    table = EpisodeTable.from_rows(rows)
    with pytest.raises(ResultsError, match="episode 3 is missing"):
        table.curves("target", "pts", 25)
    assert table.curves("target", "pts", 25, allow_incomplete=True).tolist() == [[10, 10], [20, 20]]
    with pytest.raises(ResultsError, match="appears twice"):
        EpisodeTable.from_rows(rows + rows[:1]).curves("target", "pts", 25)
    with pytest.raises(ResultsError, match="no rows"):
        table.curves("target", "ppr", 25)
