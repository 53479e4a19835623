"""Each env states its facts once; config validation, the memory estimate and the kernels read them there."""
from __future__ import annotations

import typing

import pytest
import torch

from pts_torchrl.config import ConfigError, estimate_memory, load_config
from pts_torchrl.config.schema import EnvConfig, EnvName, MappingName, MarioLevelConfig
from pts_torchrl.envs import MountainCar3DEnv, MountainCarEnv, MountainCarParams
from pts_torchrl.envs.registry import ENVS, FUSED_KERNELS, MAPPING_ENVS
from pts_torchrl.kernels import AgentOptions, FusedAgent, make_tiles
from pts_torchrl.kernels.classic_env import ENV_IDS
from pts_torchrl.experiments.factories import make_env


@pytest.mark.parametrize("name", list(ENVS))
def test_the_stated_facts_are_the_env_s_own(name):
    cls = ENVS[name]
    level = {"level": MarioLevelConfig(seed=0, difficulty=0, length=40, enemies=False)} if name == "mario" else {}
    cfg = EnvConfig(name=name, max_episode_steps=7, pole_mass=0.1 if name == "cart_pole" else None, **level)
    env = make_env(cfg, 2, 0, torch.float64)
    assert isinstance(env, cls) and env.action_spec.space.n == cls.N_ACTIONS
    if name == "mario":
        assert cls(batch_size=1, level_length=40).params.time_limit == cls.EPISODE_CAP
    else:
        assert env.observation_spec["observation"].shape[-1] == cls.OBSERVATION_DIMS
        assert cls(batch_size=1).max_episode_steps == cls.EPISODE_CAP


def test_the_config_vocabulary_and_the_kernels_name_the_registry_s_envs():
    assert set(typing.get_args(EnvName)) <= set(ENVS)  # the paper's envs; register_env adds others
    assert set(typing.get_args(MappingName)) == set(MAPPING_ENVS)
    for name, kernel in FUSED_KERNELS.items():
        dims = ENVS[name].OBSERVATION_DIMS
        agent = FusedAgent.create(kernel, make_tiles(1, 2, [0.0] * dims, [1.0] * dims),
                                  AgentOptions("q_lambda", alpha=0.1, gamma=1.0, lmbda=0.9, epsilon=0.1),
                                  batch=1)
        assert kernel in ENV_IDS and agent.n_actions == ENVS[name].N_ACTIONS
        assert agent.env.cap == ENVS[name].EPISODE_CAP
    with pytest.raises(TypeError, match="Cart Pole physics takes CartPoleParams, not MountainCarParams"):
        FusedAgent.create("cart_pole", make_tiles(1, 2, [0.0] * 4, [1.0] * 4),
                          AgentOptions("q_lambda", alpha=0.1, gamma=1.0, lmbda=0.9, epsilon=0.1),
                          batch=1, params=MountainCarParams())


def test_config_validation_and_the_memory_estimate_read_the_env(monkeypatch):
    cfg = load_config("configs/mountain_car.yaml", "quick")
    estimate = estimate_memory(cfg)[0]
    monkeypatch.setattr(MountainCar3DEnv, "N_ACTIONS", 10)
    assert estimate_memory(cfg)[0] > estimate
    monkeypatch.setattr(MountainCarEnv, "OBSERVATION_DIMS", 3)
    with pytest.raises(ConfigError, match=r"source\.features\.ranges.*must hold 3 \[lo, hi\] pairs"):
        load_config("configs/mountain_car.yaml", "quick")
    monkeypatch.setitem(MAPPING_ENVS, "identity", ("cart_pole", "cart_pole"))
    with pytest.raises(ConfigError, match=r"transfer\.mapping.*cart_pole -> cart_pole"):
        load_config("configs/mario.yaml", "quick", ["transfer.mapping=identity", "engine.backend=torch"])
