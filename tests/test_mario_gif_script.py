"""scripts/mario_gif.py learns a Mario target policy and writes an animated GIF of it."""
from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest
from PIL import Image

SCRIPT = Path(__file__).resolve().parent.parent / "scripts" / "mario_gif.py"


@pytest.mark.slow  # CI: about 1.5 min (learns a Mario policy)
def test_the_script_writes_an_animated_gif(tmp_path, capsys):
    spec = importlib.util.spec_from_file_location("mario_gif", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    out = tmp_path / "episode.gif"
    module.main(["--out", str(out), "--source-episodes", "2", "--target-episodes", "2", "--every", "5"])
    with Image.open(out) as gif:
        assert gif.n_frames > 2 and gif.size == (320, 240)
    assert "points" in capsys.readouterr().out
