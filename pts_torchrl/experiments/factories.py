"""Factories: environments, encoders, mappings and source policies from the typed config."""
from __future__ import annotations

import torch

from pts_torchrl.config.schema import EnvConfig, FeaturesConfig
from pts_torchrl.envs.registry import ENVS
from pts_torchrl.modules import InterTaskMapping, LinearQ, TabularEncoder, TileCoder, identity_mapping, mountain_car_3d_to_2d
from pts_torchrl.modules.mappings import mario_drop_enemies, mountain_car_3d_to_2d_single
from pts_torchrl.modules.source_policy import GreedySourcePolicy

DTYPES = {"float32": torch.float32, "float64": torch.float64}


def make_env(cfg: EnvConfig, batch: int, seed: int | list[int], dtype: torch.dtype, device: str = "cpu"):
    """The batched TorchRL environment of an :class:`EnvConfig` with ``batch`` copies (``seed``: one, or one per copy):
    the registered env class's ``from_config`` (:mod:`pts_torchrl.envs.registry`).

    Mario: ``max_episode_steps`` is the game's own time limit (a time-out is a death, a termination).
    """
    if cfg.name not in ENVS:
        raise ValueError(f"environment {cfg.name!r} is not registered; known: {', '.join(ENVS)} "
                         "(pts_torchrl.envs.registry.register_env adds one)")
    return ENVS[cfg.name].from_config(cfg, batch_size=batch, seed=seed, dtype=dtype, device=device)


def make_task(env, encoder):
    """The online loop's :class:`~pts_torchrl.trainers.task.Task` over ``env`` and its feature encoder."""
    from pts_torchrl.envs.mario import MarioEnv

    if isinstance(env, MarioEnv):
        from pts_torchrl.trainers.mario_task import MarioTask

        return MarioTask(env, encoder)
    from pts_torchrl.trainers.task import ClassicControlTask

    return ClassicControlTask(env, encoder)


def make_encoder(cfg: FeaturesConfig, device: torch.device | str = "cpu") -> TileCoder | TabularEncoder:
    """The feature encoder of a :class:`FeaturesConfig`."""
    if cfg.kind == "tabular":
        return TabularEncoder(cfg.n_states)
    return TileCoder(cfg.n_tilings, cfg.tiles_per_dim, cfg.ranges, cfg.offsets, device=device)


def make_mapping(name: str, n_target_actions: int, device: torch.device | str = "cpu") -> InterTaskMapping:
    """The inter-task mapping named in the config."""
    if name == "mountain_car_3d_to_2d":
        return mountain_car_3d_to_2d(device)
    if name in ("mountain_car_3d_to_2d_x", "mountain_car_3d_to_2d_y"):
        return mountain_car_3d_to_2d_single(name[-1], device)
    if name == "identity":
        return identity_mapping(n_target_actions, device)
    if name == "mario_drop_enemies":
        return mario_drop_enemies(n_target_actions, device)
    raise ValueError(f"mapping {name!r} has no factory yet; known: mountain_car_3d_to_2d(_x, _y), identity, mario_drop_enemies")


def make_source_policy(features: FeaturesConfig, weights: torch.Tensor) -> GreedySourcePolicy:
    """The greedy policy of learned source weights ``[B, A, F]`` over the source features (on their device)."""
    encoder = make_encoder(features, weights.device)
    return GreedySourcePolicy(encoder, LinearQ.from_weight(weights, features.n_active))
