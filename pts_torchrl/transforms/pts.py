"""PTS (Brys et al. 2015) as a TorchRL ``Transform`` over collected trajectories: the online F, once, in order."""
from __future__ import annotations

import sys
from typing import Callable

import torch
from tensordict import TensorDictBase
from tensordict.utils import NestedKey
from torchrl.collectors import BaseCollector
from torchrl.envs.transforms import Transform
from torchrl.envs.utils import ExplorationType, set_exploration_type

from pts_torchrl.modules.mappings import InterTaskMapping
from pts_torchrl.modules.shaping import TransferShaping
from pts_torchrl.modules.source_policy import SourcePolicy


class PTSTransform(Transform):
    """Adds the PTS reward F of :class:`~pts_torchrl.modules.TransferShaping` to collected trajectories.

    Use it as the collector's postproc, ``Collector(env, policy, ..., postproc=PTSTransform(pts, policy=policy))``:
    each batch ``[*B, T]`` (last dimension time, any leading shape, unbatched included) is shaped in
    time order with ``pts.shaping`` -- the function the online trainer calls, so F is the online
    paper's, each transition once. F of step t needs ``a'``, the action of step t + 1, so the last
    step of every batch is held back and released, shaped, at the head of the next batch: the first
    batch comes out one step shorter (empty when ``T = 1``), later ones keep ``T``. With a per-copy Phi
    (a :class:`LinearQ`) the flattened leading shape is the number of copies.

    At a truncated step the collector never acts at ``s'``: ``a'`` is ``("next", action_key)`` when the
    batch has it, else the greedy action of ``policy`` (the collector's policy, run on the batch's ``s'``
    under ``ExplorationType.DETERMINISTIC``; a decision: it draws nothing, so shaped rewards and
    trajectories are the same for any ``frames_per_batch``). The collector calls its postproc outside its
    exploration context, where ``exploration_type()`` is ``None`` (exploring, for torchrl's modules); this
    transform draws nothing there. ``policy`` is the collector's, not a submodule: ``eval()``, ``.to()``
    and ``state_dict()`` leave it alone. Without ``policy`` the transform is refused unless ``truncates=False``
    (the env never truncates, or every batch holds ``("next", action_key)``).

    ``pts.eval()`` freezes Phi (F is still computed, from the fixed Phi), ``pts.train()`` resumes its learning.

    Writes ``reward_key`` = ``r + F`` in the reward's own shape and dtype, the unshaped reward under
    ``unshaped_key`` (log returns from it) and F (float64, the reward's shape) under ``shaping_key``.

    It cannot shape shuffled or re-sampled data (replay-buffer samples, F would be computed again and
    Phi updated twice): a batch whose ``("next", "observation")`` at a step that is not done differs
    from the next step's ``"observation"`` is refused (on the CPU with a message; elsewhere by a
    device-side assert, no host sync), and so is a ``TransformedEnv`` or replay-buffer container (the env
    transform never sees ``a'``), ``split_trajs=True`` and ``Collector(replay_buffer=...)`` (its buffer refuses
    batches of changing length: extend yours in the loop, skipping the empty first batch of ``T = 1`` with
    ``if batch.shape[-1] == 0: continue``; an empty TensorDict's ``numel()`` is 1).

    Example:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from pts_torchrl.modules import CallableSourcePolicy, PolicyTransferShaping, TileCoder, identity_mapping
        >>> coder = TileCoder(1, 2, [(0.0, 1.0)])
        >>> source = CallableSourcePolicy(lambda obs: torch.tensor([[0.0, 1.0]]).expand(obs.shape[0], 2), 2)
        >>> pts = PTSTransform(PolicyTransferShaping(source, identity_mapping(2), 1, coder.n_features, 1, 0.5, 1.0,
        ...                                          0.0, encoder=coder), truncates=False)
        >>> obs, no = torch.tensor([[0.2], [0.2], [0.7]]), torch.zeros(3, 1, dtype=torch.bool)
        >>> batch = TensorDict({"observation": obs, "action": torch.tensor([1, 1, 0]), "next": {"observation": obs.roll(-1, 0),
        ...                     "reward": torch.ones(3, 1), "terminated": no, "done": no}}, batch_size=[3])
        >>> out = pts(batch)  # the third step waits for the next batch's first action
        >>> out.batch_size, out["next", "reward"].squeeze(-1).tolist()
        (torch.Size([2]), [0.5, 1.5])
    """

    def __init__(self, shaping: TransferShaping, *, policy: Callable[[TensorDictBase], TensorDictBase] | None = None,
                 truncates: bool = True, observation_key: NestedKey = "observation", action_key: NestedKey = "action",
                 reward_key: NestedKey = ("next", "reward"), unshaped_key: NestedKey = ("next", "unshaped_reward"),
                 shaping_key: NestedKey = ("next", "shaping")) -> None:
        if policy is None and truncates:
            raise ValueError("PTSTransform needs policy=<the collector's policy>: at a truncated step a' at s' is "
                             "chosen by it (greedily); pass truncates=False if the env never truncates or every batch "
                             f"holds ('next', {action_key!r})")
        features = ["features", ("next", "features")] if "features" in shaping.in_keys else []
        in_keys = [observation_key, action_key, ("next", observation_key), reward_key, ("next", "terminated"),
                   ("next", "done"), *features]
        super().__init__(in_keys=in_keys, out_keys=[reward_key, unshaped_key, shaping_key])
        self.shaping = shaping
        object.__setattr__(self, "policy", policy)  # the collector's: not a submodule
        self.observation_key, self.action_key = observation_key, action_key
        self.reward_key, self.unshaped_key, self.shaping_key = reward_key, unshaped_key, shaping_key
        self.pending: TensorDictBase | None = None

    @classmethod
    def static(cls, source_policy: SourcePolicy, mapping: InterTaskMapping, gamma: float, **kwargs) -> PTSTransform:
        """Static PTS (the paper's Eq. 2): the fixed potential ``Phi = R_pi``, ``F = gamma R_pi(s', a') - R_pi(s, a)``
        (``0 - R_pi(s, a)`` at a terminal ``s'``); ``kwargs`` are the constructor's (``policy=``, keys)."""
        return cls(TransferShaping(source_policy, mapping, None, None, gamma, static=True, phi_reads="observation"),
                   **kwargs)

    def set_container(self, container) -> None:
        raise RuntimeError("PTSTransform shapes whole trajectories in time order and cannot sit in a TransformedEnv "
                           "or a replay buffer: pass it as the collector's postproc, Collector(..., postproc=pts)")

    def reset_trajectories(self) -> None:
        """Drop the held-back step (a new, unrelated stream of batches follows)."""
        self.pending = None

    def _check(self, tensordict: TensorDictBase) -> None:
        if self.pending is None:
            self._refuse_buffered_collector()
        if tensordict.batch_dims < 1:
            raise ValueError("PTSTransform needs a batch whose last dimension is time, [*B, T]")
        keys = tensordict.keys(include_nested=True)
        if ("collector", "mask") in keys:
            raise ValueError("PTSTransform shapes the collector's batches as they come: split_trajs=True pads and "
                             "regroups them; use Collector(..., split_trajs=False)")
        for key in self.in_keys:
            if key not in keys:
                raise KeyError(f"PTSTransform needs {key!r} in every step of the batch; it is missing")

    @staticmethod
    def _refuse_buffered_collector() -> None:
        """A collector that extends its own replay buffer with the postproc's batches (torchrl gives a postproc no
        handle on its collector: the calling frames are searched, at a stream's first batch)."""
        frame = sys._getframe(1)
        for _ in range(12):
            frame = frame.f_back
            if frame is None:
                return
            caller = frame.f_locals.get("self")
            if isinstance(caller, BaseCollector) and getattr(caller, "replay_buffer", None) is not None \
                    and not getattr(caller, "_ignore_rb", False):
                raise ValueError("PTSTransform cannot feed Collector(replay_buffer=...): its batches are one step "
                                 "shorter at first (empty when T = 1), which the collector's buffer refuses; iterate "
                                 "the collector and extend the buffer yourself: for batch in collector: if "
                                 "batch.shape[-1]: buffer.extend(batch.reshape(-1))")

    def _check_order(self, steps: TensorDictBase, done: torch.Tensor, joined: bool) -> None:
        """Refuse rows that are not trajectories in time order: ``s'`` of a step not done is the next step's ``s``."""
        observation, next_observation = steps.get(self.observation_key), steps.get(("next", self.observation_key))
        n, length = done.shape
        same = done[:, :0]  # one step: nothing to compare
        if length > 1:
            same = (next_observation[:, :-1] == observation[:, 1:]).reshape(n, length - 1, -1).all(-1)
        ordered = same | done[:, :-1]
        if done.device.type != "cpu":  # no host sync: a device-side assert
            torch._assert_async(ordered.all(), "PTSTransform: the batch is not trajectories in time order")
            return
        if bool(ordered.all()):
            return
        if joined and bool(ordered[:, 1:].all()):  # only the junction with the held-back step
            raise ValueError("PTSTransform: the batch does not continue the held-back step (s' of the last step of the "
                             "previous batch differs from this batch's first s): reset_at_each_iter=True, or one "
                             "transform fed by two collectors or streams; use one PTSTransform per stream of batches "
                             "and call pts.reset_trajectories() before an unrelated one")
        raise ValueError("PTSTransform: s' of a step that is not done differs from the next step's s: the rows are "
                         "not trajectories in time order (a replay-buffer sample, shuffled or re-sampled rows?); "
                         "shape the collector's batches")

    def _action_index(self, action: torch.Tensor, batch: torch.Size) -> torch.Tensor:
        """Actions as indices ``batch``: from indices, ``[..., 1]`` indices or one-hot ``[..., A]``."""
        n_actions = self.shaping.mapping.n_target_actions
        if action.shape == batch:
            return action.long()
        if action.shape == (*batch, 1) and n_actions != 1:
            return action.squeeze(-1).long()
        if action.shape == (*batch, n_actions):
            return action.argmax(-1)
        raise ValueError(f"actions must be indices {list(batch)} or one-hot {[*batch, n_actions]}, got {list(action.shape)}")

    def _next_actions(self, steps: TensorDictBase, action: torch.Tensor, done: torch.Tensor, terminated: torch.Tensor,
                      lead: torch.Size) -> torch.Tensor:
        """``a'`` ``[N, T - 1]``: the next step's action; at a truncation ``("next", action)`` or the policy's greedy one."""
        head = steps[:, :-1]
        if ("next", self.action_key) in steps.keys(include_nested=True):
            return self._action_index(head.get(("next", self.action_key)), head.batch_size)
        truncated = (done & ~terminated)[:, :-1]
        if self.policy is None:
            if truncated.device.type != "cpu":
                torch._assert_async(~truncated.any(), "PTSTransform: a truncated step needs policy=")
            elif bool(truncated.any()):
                raise KeyError(f"a step is truncated and a' at its s' is unknown (truncates=False was given): give the "
                               f"batch ('next', {self.action_key!r}) or PTSTransform(policy=<the collector's policy>)")
            return action[:, 1:]
        with set_exploration_type(ExplorationType.DETERMINISTIC):  # greedy: no draw, the same for any split
            chosen = self.policy(head.get("next").copy().reshape(*lead, head.batch_size[1]))
        chosen = self._action_index(chosen.get(self.action_key), chosen.batch_size).reshape(truncated.shape)
        return torch.where(truncated, chosen, action[:, 1:])

    @torch.no_grad()
    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        self._check(tensordict)
        lead, length = tensordict.batch_size[:-1], tensordict.batch_size[-1]
        steps = tensordict.reshape(-1, length)
        joined = self.pending is not None
        if joined:
            if self.pending.batch_size[0] != steps.batch_size[0]:
                raise ValueError(f"the batch has {steps.batch_size[0]} copies, the held-back step "
                                 f"{self.pending.batch_size[0]}: one PTSTransform per stream of batches")
            steps = torch.cat([self.pending, steps], dim=1)
        n, length = steps.batch_size
        done = steps.get(("next", "done")).reshape(n, length)
        terminated = steps.get(("next", "terminated")).reshape(n, length)
        self._check_order(steps, done, joined)
        observation, next_observation = steps.get(self.observation_key), steps.get(("next", self.observation_key))
        action = self._action_index(steps.get(self.action_key), steps.batch_size)
        next_action = self._next_actions(steps, action, done, terminated, lead)
        reads_features = "features" in self.in_keys
        features = steps.get("features") if reads_features else None
        next_features = steps.get(("next", "features")) if reads_features else None
        shaping = torch.zeros(n, length - 1, dtype=torch.float64, device=done.device)
        for t in range(length - 1):
            shaping[:, t] = self.shaping.shaping(
                None if features is None else features[:, t], action[:, t], observation[:, t],
                None if next_features is None else next_features[:, t], next_action[:, t], next_observation[:, t],
                terminated[:, t], done[:, t])
        self.pending = steps[:, -1:].clone()
        out = steps[:, :-1].clone()
        reward = out.get(self.reward_key)
        shaping = shaping.reshape(reward.shape)
        out.set(self.unshaped_key, reward)
        out.set(self.shaping_key, shaping)
        out.set(self.reward_key, (reward.to(torch.float64) + shaping).to(reward.dtype))
        return out.reshape(*lead, length - 1)
