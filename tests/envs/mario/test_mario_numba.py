"""The numba kernel equals the torch step tick by tick, through resets, wins and deaths."""

from __future__ import annotations

import pytest
import torch

from pts_torchrl.envs.mario import MarioEnv
from pts_torchrl.envs.mario.physics import MarioState, mario_reset, mario_step
from pts_torchrl.envs.mario.physics_numba import mario_step_inplace


def same(a: MarioState, b: MarioState) -> list[str]:
    """Fields that differ; the last cell is the scratch slot that absorbs no-op writes."""
    return [
        f
        for f, x, y in zip(a._fields, a, b)
        if not (torch.equal(x[:, :-1], y[:, :-1]) if f == "cells" else torch.equal(x, y))
    ]


@pytest.mark.parametrize("enemies", [True, False])
def test_numba_step_equals_torch_step(enemies):
    batch, steps = 48, 800
    env = MarioEnv(batch_size=batch, time_limit=700, enemies=enemies, backend="torch")
    level, params, initial = env.level_tensors, env.params, env.state
    gen = torch.Generator().manual_seed(5)
    right = torch.tensor([2, 5, 8, 11, 11, 8, 9, 3])
    acts = right[torch.randint(0, 8, (steps, batch), generator=gen)]
    acts = torch.where(torch.rand(steps, batch, generator=gen) < 0.3, torch.randint(0, 12, (steps, batch), generator=gen), acts)
    st = initial
    sn = MarioState(*(t.clone() for t in initial))
    seen = set()
    for t, a in enumerate(acts):
        a[:8] = torch.where(st.tick[:8] % 14 < 12, 11, 8)  # the scripted runner reaches the exit
        st, r, term = mario_step(level, st, a, params)
        rn, termn = mario_step_inplace(level, sn, a, params)
        assert torch.equal(r, rn) and torch.equal(term, termn), t
        assert same(st, sn) == [], (t, same(st, sn))
        seen |= set(r.tolist())
        st = mario_reset(st, initial, term)
        sn = MarioState(*(x.clone() for x in mario_reset(sn, initial, termn)))
    # the run covered the scoring events: coins, blocks, deaths (time-outs); stomps and hurts; wins
    assert {16.0, 24.0}.issubset(seen) and any(v <= -512 for v in seen)
    if enemies:
        assert {10.0, -42.0}.issubset(seen)
    else:
        assert any(v >= 1000 for v in seen)
