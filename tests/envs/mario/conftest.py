"""Hand-made Mario scenes: tiny ASCII levels where every point delta is known in advance."""

from __future__ import annotations

import pytest
import torch

from pts_torchrl.envs.mario import MarioEnv, MarioLevel


class Scene:
    """A one-copy MarioEnv on an ASCII level, stepped with a list of actions."""

    def __init__(self, rows, **kwargs):
        self.env = MarioEnv(batch_size=kwargs.pop("batch_size", 1), level=MarioLevel.from_ascii(rows), **kwargs)
        self.td = self.env.reset()

    def set(self, **fields):
        """Overwrites state fields, e.g. ``mode=torch.tensor([0])``."""
        self.env.state = self.env.state._replace(**fields)

    def run(self, actions):
        """Steps once per action; returns (rewards [T], terminated [T]) of copy 0, stops when done."""
        rewards, terms = [], []
        for a in actions:
            self.td["action"] = torch.full(self.env.batch_size, a, dtype=torch.int64)
            self.td = self.env.step(self.td)
            rewards.append(float(self.td["next", "reward"][0]))
            terms.append(bool(self.td["next", "terminated"][0]))
            self.td = self.td["next"]
            if terms[-1]:
                break
        return rewards, terms


@pytest.fixture(params=["torch", "numba"])
def scene(request):
    """Scenes run on both backends."""
    return lambda rows, **kwargs: Scene(rows, backend=request.param, **kwargs)
