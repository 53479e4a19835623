"""Shared TorchRL ``EnvBase`` machinery for the batched classic-control environments.

Each environment is *stateless* in TorchRL's sense: the whole state of copy ``b`` travels in the
tensordict, as ``"observation"`` (the physical state, which is fully observed) and ``"step_count"``
(the steps taken in the current episode). The physics lives in a pure function over tensors; this
module only wraps it: specs, input checks, the episode cap (a truncation), per-copy resets through the
``"_reset"`` mask, and seeding through a ``torch.Generator`` (one seed) or
:class:`~pts_torchrl.envs.trial_generators.TrialGenerators` (one seed per copy, so each copy's random
starts are its own stream whatever the batch).
"""
from __future__ import annotations

import abc
from collections.abc import Sequence
from typing import Literal, get_args

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from torch import Tensor
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from pts_torchrl.envs.trial_generators import TrialGenerators
from pts_torchrl.envs.truncation import cap_truncation
from pts_torchrl.kernels import Backend, check_backend, runs_compiled

StartMode = Literal["fixed", "uniform"]
"""How an episode starts: the paper's ``"fixed"`` start state, or ``"uniform"`` random starts."""

_START_MODES: tuple[str, ...] = get_args(StartMode)


def check_start(start: str) -> StartMode:
    """Returns ``start`` if it names a start mode, else raises a ``ValueError`` listing the allowed ones."""
    if start not in _START_MODES:
        raise ValueError(f"unknown start {start!r}: use one of {_START_MODES}")
    return start  # type: ignore[return-value]


def check_batch_size(batch_size: int | Sequence[int]) -> tuple[int, ...]:
    """``batch_size`` as a shape, or a ``ValueError`` naming it (every dimension must be >= 1)."""
    shape = (batch_size,) if isinstance(batch_size, int) else tuple(batch_size)
    if not all(isinstance(n, int) and not isinstance(n, bool) and n >= 1 for n in shape):
        raise ValueError(f"batch_size must be a positive int or a shape of positive ints (copies), got {batch_size!r}")
    return shape


def check_actions(action: Tensor, batch_size: torch.Size, n_actions: int, env: str) -> None:
    """Refuse, naming the problem, an action tensor of the wrong shape, dtype or range (one host sync)."""
    if action.shape != batch_size:
        raise ValueError(
            f"action has shape {tuple(action.shape)} but {env} expects one integer "
            f"action index per copy, shape {tuple(batch_size)} (not one-hot, no trailing dim)"
        )
    if action.dtype != torch.int64:
        raise TypeError(f"action must be an integer torch.int64 tensor, got {action.dtype} (convert it with .long())")
    if bool(((action < 0) | (action >= n_actions)).any()):
        bad = action[(action < 0) | (action >= n_actions)]
        raise ValueError(f"action out of range: got {bad.unique().tolist()}, {env} takes actions 0..{n_actions - 1}")


class BatchedClassicControlEnv(EnvBase):
    """Base class of the batched, torch-native classic-control environments.

    Subclasses set the specs through :meth:`_build_specs` and implement :meth:`_physics` (one step of
    the pure dynamics) and :meth:`_start_states` (start states for every copy).

    Args:
        params: the environment's frozen physics parameters, passed to :meth:`_physics`.
        n_actions: number of discrete actions.
        obs_low, obs_high: bounds of the observation, one per state dimension.
        batch_size: number of independent copies, an int or a shape; ``()`` for a single unbatched copy.
        seed: seed of the environment's ``torch.Generator``; ``None`` draws a fresh one; a sequence of
            ``B`` seeds (1-d batch) gives every copy its own generator.
        device: where the tensors live.
        dtype: floating dtype of observations and rewards.
        start: ``"fixed"`` or ``"uniform"``.
        max_episode_steps: episode cap (a truncation); ``None`` for no cap.

    :attr:`backend` (``"auto"`` by default) chooses how :meth:`physics` and ``step`` run the dynamics: the fused
    engine's compiled physics for float64 states on the CPU, or :meth:`_physics`'s torch operations.

    A subclass states its facts as class attributes (``N_ACTIONS``, ``OBSERVATION_DIMS``, ``EPISODE_CAP``,
    ``PHYSICS_ID`` where a compiled twin exists) and what a config may set (:attr:`START_MODES`,
    :attr:`CONFIG_OPTIONS`, :attr:`FEATURES`); registered by name (:func:`pts_torchrl.envs.registry.register_env`)
    it runs from a config on the torch path with no other file changed.
    """

    START_MODES: tuple[str, ...] = ("fixed",)
    """The ``env.start`` values a config may choose for this env."""
    CONFIG_OPTIONS: tuple[str, ...] = ()
    """The optional ``env`` config fields this env takes as keyword arguments (``pole_mass``, ``level``); the
    config must set exactly these."""
    FEATURES = "tile_coding"
    """The ``features.kind`` of this env's observation."""

    @classmethod
    def from_config(cls, cfg, *, batch_size: int, seed: int | Sequence[int] | None, dtype: torch.dtype,
                    device: torch.device | str = "cpu") -> BatchedClassicControlEnv:
        """This env as an env config says (:class:`~pts_torchrl.config.schema.EnvConfig`: its
        ``max_episode_steps``, ``start`` and the fields named in :attr:`CONFIG_OPTIONS`)."""
        options = {name: getattr(cfg, name) for name in cls.CONFIG_OPTIONS}
        return cls(batch_size=batch_size, seed=seed, dtype=dtype, device=device,
                   max_episode_steps=cfg.max_episode_steps, start=cfg.start, **options)

    def __init__(
        self,
        *,
        params: object,
        n_actions: int,
        obs_low: Sequence[float],
        obs_high: Sequence[float],
        batch_size: int | Sequence[int],
        seed: int | Sequence[int] | None,
        device: torch.device | str | None,
        dtype: torch.dtype,
        start: StartMode,
        max_episode_steps: int | None,
    ) -> None:
        self.start = check_start(start)
        if not dtype.is_floating_point:
            raise ValueError(f"dtype must be a floating dtype (torch.float32 or torch.float64), got {dtype}")
        if max_episode_steps is not None and max_episode_steps < 1:
            raise ValueError(f"max_episode_steps must be a positive int or None, got {max_episode_steps}")
        batch_size = check_batch_size(batch_size)
        super().__init__(device=device, batch_size=torch.Size(batch_size))
        self.params = params
        self._kernel_env = None  # (params, self._compiled_twin()) for the compiled physics
        self.backend = "auto"
        self.dtype = dtype
        self.n_actions = n_actions
        self.max_episode_steps = max_episode_steps
        self._build_specs(obs_low, obs_high)
        self._generator = torch.Generator(device=self.device)
        if isinstance(seed, Sequence):
            if len(self.batch_size) != 1 or len(seed) != self.batch_size[0]:
                raise ValueError(f"{len(seed)} per-copy seeds for batch_size {tuple(self.batch_size)}: pass one "
                                 "seed per copy of a 1-d batch, or a single int")
            self._set_seed(seed)
        else:
            self.set_seed(seed)

    def _build_specs(self, obs_low: Sequence[float], obs_high: Sequence[float]) -> None:
        shape = self.batch_size
        dim = len(obs_low)
        kw = {"device": self.device}
        self.observation_spec = Composite(
            observation=Bounded(
                low=torch.tensor(obs_low, dtype=self.dtype, device=self.device).expand(*shape, dim),
                high=torch.tensor(obs_high, dtype=self.dtype, device=self.device).expand(*shape, dim),
                shape=(*shape, dim),
                dtype=self.dtype,
                **kw,
            ),
            step_count=Unbounded(shape=(*shape, 1), dtype=torch.int64, **kw),
            shape=shape,
        )
        self.action_spec = Categorical(self.n_actions, shape=shape, dtype=torch.int64, **kw)
        self.reward_spec = Unbounded(shape=(*shape, 1), dtype=self.dtype, **kw)
        self.done_spec = Composite(
            done=Categorical(2, shape=(*shape, 1), dtype=torch.bool, **kw),
            terminated=Categorical(2, shape=(*shape, 1), dtype=torch.bool, **kw),
            truncated=Categorical(2, shape=(*shape, 1), dtype=torch.bool, **kw),
            shape=shape,
        )

    @abc.abstractmethod
    def _physics(self, state: Tensor, action: Tensor) -> tuple[Tensor, Tensor, Tensor]:
        """One step of the pure dynamics: ``(next_state [*B, d], reward [*B], terminated [*B])``."""

    @abc.abstractmethod
    def _start_states(self) -> Tensor:
        """Start states ``[*B, d]`` for every copy, drawn from ``self._generator`` if random."""

    def physics(self, state: Tensor, action: Tensor) -> tuple[Tensor, Tensor, Tensor]:
        """The pure dynamics without TensorDict overhead (for fast loops): ``(next_state, reward, terminated)``.

        With :attr:`backend` ``"auto"`` (the default) float64 states on the CPU step in one compiled call, the
        fused engine's physics (:mod:`pts_torchrl.kernels.module_rows`, the same bits); ``"torch"`` always runs
        :meth:`_physics`'s torch operations. A subclass with its own :meth:`_physics` runs that.
        """
        if self.backend != "torch":
            stepped = self._compiled_physics(state, action)
            if stepped is not None:
                return stepped
        return self._physics(state, action)

    @property
    def backend(self) -> Backend:
        """``"auto"``, ``"torch"`` or ``"kernels"`` (:mod:`pts_torchrl.kernels.backends`): how :meth:`physics` steps."""
        return self._backend

    @backend.setter
    def backend(self, value: Backend) -> None:
        self._backend = check_backend(type(self).__name__, value)

    def _compiled_twin(self) -> tuple[int, np.ndarray] | None:
        """The compiled physics id (``PHYSICS_ID``, :mod:`pts_torchrl.facts.envs`) and constants of this env, or
        ``None`` where the compiled physics is not this env's: no id, a subclass with its own :meth:`_physics`, or
        Mountain Car constants other than the compiled ones."""
        from pts_torchrl.kernels import env_params

        owner = next((cls for cls in type(self).__mro__ if "PHYSICS_ID" in vars(cls)), None)
        if owner is None or type(self)._physics is not owner._physics:
            return None
        try:
            return owner.PHYSICS_ID, env_params(owner.PHYSICS_ID, self.params)
        except (TypeError, ValueError):
            return None

    def _compiled_physics(self, state: Tensor, action: Tensor) -> tuple[Tensor, Tensor, Tensor] | None:
        """The compiled step of ``state`` ``[*B, d]``, or ``None`` where it does not apply (the torch operations
        run: another dtype or device, other constants, an action out of range, a state that is not finite)."""
        from pts_torchrl.kernels import env_rows

        if self._kernel_env is None or self._kernel_env[0] is not self.params:
            self._kernel_env = self.params, self._compiled_twin()
        compiled = self._kernel_env[1]
        fits = (compiled is not None and state.dtype == torch.float64 and state.device.type == "cpu"
                and action.dtype == torch.int64 and action.device.type == "cpu" and action.shape == state.shape[:-1])
        if not runs_compiled(type(self).__name__, self.backend, fits,
                             "float64 states and int64 actions on the CPU, and the compiled constants"):
            return None
        states, actions = state.detach().reshape(-1, state.shape[-1]).contiguous(), action.reshape(-1).contiguous()
        next_state = torch.empty_like(states)
        reward = torch.empty(actions.shape, dtype=torch.float64, device="cpu")
        terminated = torch.empty(actions.shape, dtype=torch.bool, device="cpu")
        if env_rows(compiled[0], compiled[1], self.n_actions, states.numpy(), actions.numpy(), next_state.numpy(),
                    reward.numpy(), terminated.numpy()):
            return None
        return next_state.reshape(state.shape), reward.reshape(action.shape), terminated.reshape(action.shape)

    def start_states(self, mask: Tensor | None = None) -> Tensor:
        """Fresh start states ``[*B, d]`` (random ones drawn from :attr:`generator`).

        With per-copy generators and a ``mask``, only the masked copies draw; the others' rows are unspecified.
        """
        if mask is None or not isinstance(self._generator, TrialGenerators):
            return self._start_states()
        with self._generator.only(mask):
            return self._start_states()

    @property
    def generator(self) -> torch.Generator | TrialGenerators:
        """The environment's random generator (seeded by ``seed``), or its per-copy generators."""
        return self._generator

    def _set_seed(self, seed: int | Sequence[int] | None) -> None:
        if isinstance(seed, Sequence):
            self._generator = TrialGenerators(seed, self.device)
            return
        if isinstance(self._generator, TrialGenerators):
            self._generator = torch.Generator(device=self.device)
        if seed is None:
            self._generator.seed()
        else:
            self._generator.manual_seed(seed)

    def _assert_tensordict_shape(self, tensordict: TensorDictBase) -> None:
        if tensordict.batch_size != self.batch_size:
            raise RuntimeError(
                f"{type(self).__name__} holds {tuple(self.batch_size)} copies but got a tensordict with "
                f"batch_size {tuple(tensordict.batch_size)}: pass a tensordict with "
                f"batch_size == env.batch_size (start from env.reset())"
            )

    def _check_action(self, action: Tensor) -> None:
        check_actions(action, self.batch_size, self.n_actions, type(self).__name__)

    def _check_observation(self, observation: Tensor) -> None:
        if not bool(torch.isfinite(observation).all()):
            raise ValueError(f"observation holds NaN or inf: {type(self).__name__} steps from finite states "
                             "(start from env.reset())")

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        action, observation = tensordict.get("action"), tensordict.get("observation")
        self._check_action(action)
        self._check_observation(observation)
        state, reward, terminated = self.physics(observation, action)
        step_count = tensordict.get("step_count") + 1
        terminated = terminated.unsqueeze(-1)
        truncated, done = cap_truncation(step_count, self.max_episode_steps, terminated)
        return TensorDict._new_unsafe(
            {
                "observation": state,
                "step_count": step_count,
                "reward": reward.unsqueeze(-1),
                "terminated": terminated,
                "truncated": truncated,
                "done": done,
            },
            batch_size=self.batch_size,
            device=self.device,
        )

    def maybe_reset(self, tensordict: TensorDictBase) -> TensorDictBase:
        """Resets, in place, the copies whose ``"done"`` is set; the others are left as they are.

        The same result as ``EnvBase.maybe_reset`` on the env's own keys (``"observation"``,
        ``"step_count"`` and the done flags) without its generic ``reset`` machinery, which costs more
        than the step itself when some copy ends its episode at almost every step (Cart Pole). Other
        keys are left untouched, where the generic path fills them with zeros for the reset copies.
        """
        done = tensordict.get("done")
        if not done.any():
            return tensordict
        tensordict.set("observation", torch.where(done, self.start_states(done), tensordict.get("observation")))
        tensordict.set("step_count", tensordict.get("step_count").masked_fill(done, 0))
        for key in ("terminated", "truncated", "done"):
            tensordict.set(key, torch.zeros_like(done))
        return tensordict

    def _reset(self, tensordict: TensorDictBase | None, **kwargs) -> TensorDictBase:
        # Start states for every copy; with a partial "_reset" mask EnvBase.reset keeps the old
        # values of the copies that are not reset.
        shape, device = (*self.batch_size, 1), self.device
        mask = None if tensordict is None else tensordict.get("_reset", None)
        return TensorDict._new_unsafe(
            {
                "observation": self.start_states(mask),
                "step_count": torch.zeros(shape, dtype=torch.int64, device=device),
                "terminated": torch.zeros(shape, dtype=torch.bool, device=device),
                "truncated": torch.zeros(shape, dtype=torch.bool, device=device),
                "done": torch.zeros(shape, dtype=torch.bool, device=device),
            },
            batch_size=self.batch_size,
            device=self.device,
        )
