"""Demonstrations as a source: the file's round trip and R_pi = pi_D against hand counts."""
from __future__ import annotations

import numpy as np
import pytest
import torch

from pts_torchrl.modules import TileCoder
from pts_torchrl.modules.demonstrations import (DemonstrationPolicy, Demonstrations, load_demonstrations,
                                                save_demonstrations)


def demos(observations, actions, n_actions=3):
    observations = np.asarray(observations, dtype=np.float64)
    return Demonstrations(observations, np.asarray(actions), np.zeros(len(actions), dtype=np.int64), np.zeros(1),
                          n_actions, "mountain_car_2d")


def test_r_pi_is_the_tile_coded_action_frequency_by_hand():
    # two tilings over [0, 1], 2 tiles each: tiling 0 cuts at 0.5, tiling 1 (offset 1/2 tile) at 0.25 and 0.75
    coder = TileCoder(2, 2, [(0.0, 1.0)])
    policy = DemonstrationPolicy(coder, torch.tensor([[0.1], [0.2], [0.3], [0.6], [0.9]]),
                                 torch.tensor([0, 0, 1, 2, 2]), n_actions=3)
    # s = 0.15: tiling 0 tile [0, .5) holds 0.1, 0.2, 0.3 -> actions 0, 0, 1: (2/3, 1/3, 0);
    #           tiling 1 tile [0, .25) holds 0.1, 0.2 -> (1, 0, 0); mean (5/6, 1/6, 0)
    # s = 0.8:  tiling 0 tile [.5, 1) holds 0.6, 0.9 -> (0, 0, 1); tiling 1 tile [.75, 1) holds 0.9 -> (0, 0, 1)
    # s = 0.4:  tiling 0 -> (2/3, 1/3, 0); tiling 1 tile [.25, .75) holds 0.3, 0.6 -> (0, 1/2, 1/2); mean (1/3, 5/12, 1/4)
    got = policy.action_weights(torch.tensor([[0.15], [0.8], [0.4]]))
    want = torch.tensor([[5 / 6, 1 / 6, 0.0], [0.0, 0.0, 1.0], [1 / 3, 5 / 12, 1 / 4]], dtype=torch.float64)
    assert torch.allclose(got, want, rtol=0, atol=1e-15)
    assert policy.sample(torch.tensor([[0.4]]), torch.tensor([0.0])).tolist() == [1]  # the most demonstrated


def test_a_state_without_demonstrations_gets_no_advice():
    policy = DemonstrationPolicy(TileCoder(1, 4, [(0.0, 1.0)]), torch.tensor([[0.1]]), torch.tensor([2]), 3)
    assert policy.action_weights(torch.tensor([[0.9]])).tolist() == [[0.0, 0.0, 0.0]]


def test_the_file_round_trips_and_is_checked(tmp_path):
    path = save_demonstrations(tmp_path / "d.npz", demos([[0.1, 0.0], [0.2, 0.01]], [0, 2]))
    back = load_demonstrations(path, expected_env="mountain_car_2d")
    assert back.env == "mountain_car_2d" and back.n_actions == 3 and back.actions.tolist() == [0, 2]
    with pytest.raises(ValueError, match="demonstrations of 'mountain_car_2d', the source task is 'cart_pole'"):
        load_demonstrations(path, expected_env="cart_pole")
    with pytest.raises(ValueError, match=r"actions must lie in \[0, 3\)"):
        demos([[0.1]], [3])
    np.savez(tmp_path / "other.npz", x=np.zeros(2))
    with pytest.raises(ValueError, match="not a demonstrations file"):
        load_demonstrations(tmp_path / "other.npz")
