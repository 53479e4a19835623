"""MarioEnv: B copies of the Mario-like platformer as one TorchRL EnvBase."""

from __future__ import annotations

import dataclasses
from typing import Literal, Sequence

import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from pts_torchrl.envs._batched_env import check_actions, check_batch_size
from pts_torchrl.envs.mario.level import MarioLevel, generate_level, level_tensors
from pts_torchrl.facts.mario import MarioParams
from pts_torchrl.envs.mario.physics import (
    N_ACTIONS,
    MarioState,
    mario_initial_state,
    mario_observe,
    mario_reset,
    mario_step,
)
from pts_torchrl.envs.mario.physics_numba import mario_step_inplace

_FLAGS = ("can_jump", "on_ground", "facing_right", "can_shoot")


class MarioEnv(EnvBase):
    """B copies of one Mario level advancing in lockstep, one decision per game tick.

    The game keeps what the Mario experiments of Brys et al. (2015) depend on: a level generated
    from (level_seed, difficulty, length, gaps) with ground, hills, pipes, bricks, question blocks
    (coins, mushroom / fire flower) and coins; goombas and koopas from their own random stream, so
    the terrain with ``enemies=False`` is the same; Mario walking, running, jumping higher while
    jump is held, in small / large / fire mode (starting in fire), shooting at most 2 fireballs,
    stomping enemies (goombas and koopas alike die; no shells), being hurt (one mode down, 32
    invulnerable ticks), dying (hurt while small, falling out), winning at the exit.

    Observation (per copy):

    ============== ============ =====================================================
    key            spec         meaning
    ============== ============ =====================================================
    can_jump       bool []      Mario was on the ground with jump released last tick
    on_ground      bool []      Mario stands on a tile
    facing_right   bool []      Mario faces right
    can_shoot      bool []      fire mode, speed key released, < 2 fireballs out
    enemy_offset   float32 [2]  closest live enemy minus Mario (dx, dy) in px, y down;
                                10000 in both when there is none
    mario_pos      float32 [2]  Mario's bottom centre (x, y) in px
    mode           int64 []     0 small, 1 large, 2 fire
    ============== ============ =====================================================

    Actions: ``Categorical(12)``: 0 none, 1 L, 2 R, 3 J, 4 L+J, 5 R+J, 6 S, 7 L+S, 8 R+S, 9 J+S,
    10 L+J+S, 11 R+J+S (L left, R right, J jump, S speed / fire).

    Reward: the change of the episode's points each tick: +10 stomp, +16 coin (also from a
    question block), +58 mushroom, +64 flower, +24 question block opened ("hidden block"), +1024
    win, -42 hurt, -512 death. Points start at -1 and that -1 is paid in the first tick's reward,
    so an episode's return equals its total points.

    Episode end: ``terminated`` on win or death; the time-out (``time_limit`` ticks, 3000 = 200
    game seconds) counts as death (-512) and is also ``terminated``; ``truncated`` is always
    False. Copies reset on their own through TorchRL's ``"_reset"`` mask.

    The game is deterministic: ``seed`` is accepted for the EnvBase contract and changes nothing.
    The full state lives in the env (``env.state``, a :class:`MarioState`). ``backend`` picks the
    step: ``"torch"`` the pure tensor step :func:`~pts_torchrl.envs.mario.physics.mario_step` (any
    device), ``"numba"`` the equal compiled kernel
    :func:`~pts_torchrl.envs.mario.physics_numba.mario_step_inplace` (CPU; several times faster),
    ``"auto"`` numba on CPU, torch elsewhere. ``level`` replaces the generated level (tests use
    small ASCII levels).

    Example:
        >>> import torch
        >>> from pts_torchrl.envs.mario import MarioEnv
        >>> env = MarioEnv(batch_size=4, enemies=False)
        >>> td = env.reset()
        >>> td = env.rand_step(td)
        >>> td["next", "reward"].shape, td["next", "done"].shape
        (torch.Size([4, 1]), torch.Size([4, 1]))
        >>> int(env.rollout(20, break_when_any_done=False)["next", "reward"].sum(1)[0, 0])
        -1
    """

    N_ACTIONS = N_ACTIONS
    OBSERVATION_DIMS = 1
    EPISODE_CAP = MarioParams.time_limit
    START_MODES = ("fixed",)
    CONFIG_OPTIONS = ("level",)
    FEATURES = "tabular"
    """Facts read by the config, the memory estimate and the fused engine (``envs/registry.py``); the
    observation the features read is one tabular state index; a config sets ``env.level``."""

    @classmethod
    def from_config(cls, cfg, *, batch_size: int, seed: int | Sequence[int] | None, dtype: torch.dtype | None = None,
                    device: torch.device | str = "cpu") -> MarioEnv:
        """The env of an env config (:class:`~pts_torchrl.config.schema.EnvConfig`): its ``level`` options, and
        ``max_episode_steps`` as the game's own time limit (a time-out is a death, a termination). ``dtype`` is
        not the game's to choose (float32 physics, as the original); per-copy seeds leave the env unseeded (the
        game draws nothing)."""
        level = cfg.level
        return cls(batch_size=batch_size, seed=seed if isinstance(seed, int) else None, device=device,
                   level_seed=level.seed, difficulty=level.difficulty, level_length=level.length,
                   enemies=level.enemies, gaps=level.gaps, time_limit=cfg.max_episode_steps)

    def __init__(
        self,
        *,
        batch_size: int | Sequence[int] = 1,
        seed: int | None = None,
        device: torch.device | str = "cpu",
        level_seed: int = 0,
        difficulty: int = 0,
        level_length: int = 256,
        enemies: bool = True,
        gaps: bool = False,
        time_limit: int = EPISODE_CAP,
        params: MarioParams | None = None,
        level: MarioLevel | None = None,
        backend: Literal["auto", "torch", "numba"] = "auto",
    ) -> None:
        size = torch.Size(check_batch_size(batch_size))
        if len(size) != 1:
            raise ValueError("MarioEnv holds a 1-D batch of copies")
        super().__init__(device=device, batch_size=size)
        self.params = dataclasses.replace(params or MarioParams(), time_limit=time_limit)
        self.level = level if level is not None else generate_level(level_seed, difficulty, level_length, gaps, enemies)
        self.level_tensors = level_tensors(self.level, self.params, self.device)
        self._initial = mario_initial_state(self.level_tensors, self.params, size[0])
        self.state: MarioState = self._fresh()
        if backend == "auto":
            backend = "numba" if self.device.type == "cpu" else "torch"
        if backend == "numba" and self.device.type != "cpu":
            raise ValueError("the numba backend runs on CPU only")
        self.backend = backend
        self._make_spec()
        if seed is not None:
            self.set_seed(seed)

    def _make_spec(self) -> None:
        b = self.batch_size
        flags = {k: Categorical(2, shape=b, dtype=torch.bool, device=self.device) for k in _FLAGS}
        self.observation_spec = Composite(
            **flags,
            enemy_offset=Unbounded((*b, 2), dtype=torch.float32, device=self.device),
            mario_pos=Unbounded((*b, 2), dtype=torch.float32, device=self.device),
            mode=Categorical(3, shape=b, dtype=torch.int64, device=self.device),
            shape=b,
        )
        self.action_spec = Categorical(N_ACTIONS, shape=b, dtype=torch.int64, device=self.device)
        self.reward_spec = Unbounded((*b, 1), dtype=torch.float32, device=self.device)
        done = Categorical(2, shape=(*b, 1), dtype=torch.bool, device=self.device)
        self.full_done_spec = Composite(
            done=done.clone(), terminated=done.clone(), truncated=done.clone(), shape=b
        )

    def _fresh(self) -> MarioState:
        return MarioState(*(t.clone() for t in self._initial))

    def _observation(self) -> dict[str, torch.Tensor]:
        return mario_observe(self.state, self.params)

    def _reset(self, tensordict: TensorDictBase | None, **kwargs) -> TensorDictBase:
        if tensordict is not None and "_reset" in tensordict.keys():
            mask = tensordict["_reset"].reshape(self.batch_size)
            self.state = mario_reset(self.state, self._initial, mask)
        else:
            self.state = self._fresh()
        no = torch.zeros((*self.batch_size, 1), dtype=torch.bool, device=self.device)
        return TensorDict(
            {**self._observation(), "done": no, "terminated": no.clone(), "truncated": no.clone()},
            batch_size=self.batch_size,
            device=self.device,
        )

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        action = tensordict["action"]
        check_actions(action, self.batch_size, N_ACTIONS, type(self).__name__)
        if self.backend == "numba":
            reward, terminated = mario_step_inplace(self.level_tensors, self.state, action, self.params)
        else:
            self.state, reward, terminated = mario_step(self.level_tensors, self.state, action, self.params)
        term = terminated[:, None]
        return TensorDict(
            {
                **self._observation(),
                "reward": reward[:, None],
                "done": term,
                "terminated": term.clone(),
                "truncated": torch.zeros_like(term),
            },
            batch_size=self.batch_size,
            device=self.device,
        )

    def _set_seed(self, seed: int | None) -> None:
        """The game has no randomness; levels are fixed by ``level_seed``."""
