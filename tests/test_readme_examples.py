"""The README's Python examples run as written."""
from __future__ import annotations

import re
import warnings
from pathlib import Path

import torch

README = Path(__file__).resolve().parent.parent / "README.md"


def test_the_readme_python_blocks_run_and_learn():
    torch.set_num_threads(1)
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)
    assert len(blocks) == 4
    namespace: dict = {}
    for block in blocks[:2]:
        exec(compile(block, str(README), "exec"), namespace)
    assert namespace["rollout"]["action"].shape == (8, 100)
    steps = namespace["log"].steps
    assert steps.shape == (8, 10) and bool((steps > 0).all())
    exec(compile(blocks[2], str(README), "exec"), namespace)  # the neural Q beside PTS and PPR
    steps, net = namespace["log"].steps, namespace["net"]
    assert steps.shape == (8, 10) and bool((steps > 0).all())
    assert namespace["pts"].phi.weight.any() and all(p.grad is not None for p in net.parameters())
    with warnings.catch_warnings(record=True) as caught:  # PTS and PPR in a TorchRL pipeline, warning-free
        warnings.simplefilter("always")
        exec(compile(blocks[3], str(README), "exec"), namespace)
    shown = [w for w in caught if not issubclass(w.category, DeprecationWarning)]  # hidden by default: torchrl's
    assert not shown, [f"{w.category.__name__}: {w.message}" for w in shown]  # import-time notices
    batch, ppr = namespace["batch"], namespace["ppr"]
    assert batch.batch_size == (4, 16) and batch["next", "reward"].shape == (4, 16, 1)
    assert not torch.equal(batch["next", "reward"], batch["next", "unshaped_reward"]) and float(ppr.psi) < 1.0
