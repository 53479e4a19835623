"""Epsilon-greedy exploration over batched action values, recording whether the action was greedy."""
from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from tensordict.utils import NestedKey
from torchrl.data import Categorical, Composite, OneHot
from torchrl.envs.utils import ExplorationType, exploration_type

from pts_torchrl.kernels import Backend, check_backend, runs_compiled
from pts_torchrl.facts.draw_slots import N_DRAWS, U_ACTION, U_EXPLORE, U_TIE


def pick(u: torch.Tensor, n: int) -> torch.Tensor:
    """``floor(u * n)`` as int64 in ``[0, n)`` for uniforms ``u`` in ``[0, 1)`` (truncation is floor for ``u * n >= 0``)."""
    return (u * n).to(torch.int64).clamp_(max=n - 1)


def greedy_action(action_value: torch.Tensor, u_tie: torch.Tensor) -> torch.Tensor:
    """The greedy action ``[B]``, ties broken uniformly: the ``floor(u_tie n_ties)``-th maximiser."""
    return _greedy_choice(action_value, u_tie)[0]


def _greedy_choice(action_value: torch.Tensor, u_tie: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """The tie-broken greedy action ``[B]`` and the maximisers ``[B, A]`` (bool).

    With ``c`` the running count of maximisers in index order, the ``r``-th maximiser (``r = floor(u n_ties)``,
    at most ``n_ties - 1``) is the first index with ``c > r``, i.e. the number of indices with ``c <= r``;
    for integer ``c``, ``c <= floor(y)`` is ``c <= y``, so no floor is needed (four reductions in all).
    """
    is_max = action_value == action_value.amax(-1, keepdim=True)
    count = is_max.cumsum(-1)
    rank = torch.minimum(u_tie[:, None] * count[:, -1:], count[:, -1:] - 1)
    return (count <= rank).sum(-1), is_max


def is_greedy(action_value: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
    """``Q(s, a) == max_b Q(s, b)`` per trial ``[B]`` (any leading shape; Watkins' cut condition is its negation)."""
    taken = action_value.gather(-1, action[..., None]).squeeze(-1)
    return taken == action_value.max(-1).values


def epsilon_greedy(action_value: torch.Tensor, draws: torch.Tensor, epsilon: float | torch.Tensor,
                   backend: Backend = "auto") -> tuple[torch.Tensor, torch.Tensor]:
    """Epsilon-greedy action and greedy flag from action values ``[B, A]`` and draws ``[B, N_DRAWS]``.

    With probability epsilon (``u_explore < epsilon``) the action is uniform, ``floor(u_action A)``;
    otherwise greedy with uniform tie-breaking (Sutton & Barto 2018, section 2.2). ``backend``
    (:mod:`pts_torchrl.kernels.backends`): ``"auto"`` runs CPU inputs (float32 or float64 values, float64 draws) as one
    compiled call, the fused engine's epsilon-greedy (:mod:`pts_torchrl.kernels.module_rows`); values holding NaN
    take the torch operations.
    """
    if backend != "torch" and runs_compiled("epsilon_greedy", check_backend("epsilon_greedy", backend),
                                            _fits(action_value, draws, epsilon), "float values and float64 draws on the CPU"):
        from pts_torchrl.kernels import epsilon_greedy_rows

        action = torch.empty(action_value.shape[0], dtype=torch.int64, device="cpu")
        greedy = torch.empty(action_value.shape[0], dtype=torch.bool, device="cpu")
        if not epsilon_greedy_rows(action_value.detach().to(torch.float64).numpy(), draws.numpy(),
                                   float(epsilon), action.numpy(), greedy.numpy()):
            return action, greedy
    n_actions = action_value.shape[-1]
    greedy, is_max = _greedy_choice(action_value, draws[:, U_TIE])
    action = torch.where(draws[:, U_EXPLORE] < epsilon, pick(draws[:, U_ACTION], n_actions), greedy)
    return action, is_max.gather(-1, action[:, None]).squeeze(-1)


def _fits(action_value: torch.Tensor, draws: torch.Tensor, epsilon: float | torch.Tensor) -> bool:
    """Whether the compiled epsilon-greedy takes these inputs: float32 or float64 ``[B, A]`` values (float32 widens
    exactly, order and ties kept) and float64 draws on the CPU, one epsilon."""
    return (action_value.dtype in (torch.float32, torch.float64) and draws.dtype == torch.float64
            and action_value.device.type == draws.device.type == "cpu" and action_value.ndim == 2 and draws.shape == (action_value.shape[0], N_DRAWS)
            and (not isinstance(epsilon, torch.Tensor) or (epsilon.numel() == 1 and epsilon.device.type == "cpu")))


def uniform_draws(n: int, generator: torch.Generator | None, device: torch.device) -> torch.Tensor:
    """Draws ``[n, N_DRAWS]`` float64 on ``device``, from ``generator`` (on its own device) when one is given."""
    if generator is None:
        return torch.rand((n, N_DRAWS), dtype=torch.float64, device=device)
    return torch.rand((n, N_DRAWS), generator=generator, dtype=torch.float64, device=generator.device).to(device)


class Exploration(TensorDictModuleBase):
    """What :class:`EpsilonGreedy` and :class:`~pts_torchrl.modules.PolicyReuse` share: ``EGreedyModule``'s conventions.

    ``forward`` reads ``action_value`` ``[*B, A]`` (any batch shape, unbatched included) and writes the
    action in ``spec``'s encoding (one-hot for ``OneHot``, an index otherwise; an index without a
    spec) and ``greedy``. Under ``set_exploration_type`` other than ``RANDOM`` the action is the argmax
    of Q (first maximiser), without exploration or reuse. Draws are read from ``draws_key`` when present
    (the paper path's shared draws) and otherwise made on the input's device. ``epsilon`` anneals
    linearly to ``eps_end`` over ``annealing_num_steps`` calls of :meth:`step`, as in ``EGreedyModule``.
    ``backend`` is :func:`epsilon_greedy`'s (compiled on the CPU, or torch operations). ``epsilon`` is a buffer of
    ``dtype``: by default float32 with a ``spec`` (``EGreedyModule``'s), float64 without (the paper path, whose
    float64 draws it is compared with).
    Subclasses define ``select(action_value [N, A], observation [N, ...], draws [N, N_DRAWS])``.
    """

    def __init__(self, epsilon: float, eps_end: float | None, annealing_num_steps: int, spec, keys: dict,
                 generator: torch.Generator | None, device, persistent: bool, backend: Backend = "auto",
                 dtype: torch.dtype | None = None) -> None:
        super().__init__()
        self.backend = check_backend(type(self).__name__, backend)
        for name, value in (("epsilon", epsilon), ("eps_end", epsilon if eps_end is None else eps_end)):
            if not 0.0 <= value <= 1.0:
                raise ValueError(f"{type(self).__name__} {name} must lie in [0, 1], got {value}")
        if annealing_num_steps < 1:
            raise ValueError(f"annealing_num_steps must be >= 1, got {annealing_num_steps}")
        if isinstance(spec, Composite):
            spec = spec[keys["action_key"]]
        if spec is not None and not isinstance(spec, (OneHot, Categorical)):
            raise TypeError(f"the action spec must be OneHot or Categorical (discrete actions), got {type(spec).__name__}")
        self.spec, self.keys, self.generator = spec, keys, generator
        self.eps_init, self.eps_end = epsilon, epsilon if eps_end is None else eps_end
        self.annealing_num_steps = annealing_num_steps
        dtype = (torch.float64 if spec is None else torch.float32) if dtype is None else dtype
        self.register_buffer("epsilon", torch.tensor(float(epsilon), dtype=dtype, device=device),
                             persistent=persistent)
        self.out_keys = [keys["action_key"], keys["greedy_key"]]

    def step(self, frames: int = 1) -> None:
        """``epsilon <- max(eps_end, epsilon - (eps_init - eps_end) / annealing_num_steps)``, ``frames`` times."""
        decrement = (self.eps_init - self.eps_end) / self.annealing_num_steps
        self.epsilon.copy_((self.epsilon - frames * decrement).clamp(min=self.eps_end))

    def encode(self, action: torch.Tensor) -> torch.Tensor:
        """Actions ``[*B]`` in the spec's encoding."""
        if isinstance(self.spec, OneHot):
            return torch.nn.functional.one_hot(action, self.spec.space.n).to(self.spec.dtype)
        return action if self.spec is None else action.to(self.spec.dtype)

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        keys = self.keys
        action_value = tensordict.get(keys["action_value_key"])
        batch, n_actions = action_value.shape[:-1], action_value.shape[-1]
        if self.spec is not None and self.spec.space.n != n_actions:
            raise ValueError(f"the action spec has {self.spec.space.n} actions, action_value has {n_actions}")
        flat = action_value.reshape(-1, n_actions)
        if exploration_type() in (ExplorationType.RANDOM, None):
            draws = tensordict.get(keys["draws_key"], None)
            draws = uniform_draws(flat.shape[0], self.generator, flat.device) if draws is None else draws.reshape(-1, N_DRAWS)
            observation = tensordict.get(keys["observation_key"]) if "observation_key" in keys else None
            if observation is not None:
                observation = observation.reshape(flat.shape[0], *observation.shape[len(batch):])
            action, greedy = self.select(flat, observation, draws)
        else:
            action = flat.argmax(-1)
            greedy = torch.ones_like(action, dtype=torch.bool)
        tensordict.set(keys["action_key"], self.encode(action.reshape(batch)))
        tensordict.set(keys["greedy_key"], greedy.reshape(batch))
        return tensordict


class EpsilonGreedy(Exploration):
    """Epsilon-greedy exploration, a drop-in for TorchRL's ``EGreedyModule`` that reads Q instead of an action.

    Reads ``"action_value"`` ``[*B, A]`` and writes ``"action"`` and ``"greedy"`` ``[*B]`` (whether the
    action maximises Q; Watkins' Q(lambda) cuts its traces when it does not). The paper path calls
    :meth:`select` with its shared draws; ``forward`` follows :class:`Exploration`.

    Args:
        epsilon: exploration probability (the start of the annealing), a registered buffer.

    Keyword Args:
        eps_end, annealing_num_steps: linear annealing by :meth:`step` (``eps_end=None``: constant).
        spec: the action spec (``OneHot`` or ``Categorical``, or a ``Composite`` holding ``action_key``).
        action_value_key, action_key, greedy_key, draws_key: tensordict keys.
        generator: the torch.Generator used when no draws are given. device: of the buffers.
        backend: :func:`epsilon_greedy`'s (``"auto"``, ``"torch"`` or ``"kernels"``).
        dtype: of ``epsilon`` (``None``: float32 with a spec, as ``EGreedyModule``'s; float64 without).

    Example:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> policy = EpsilonGreedy(0.0)
        >>> td = policy(TensorDict({"action_value": torch.tensor([[0.0, 2.0, 1.0]])}, batch_size=[1]))
        >>> td["action"], td["greedy"]
        (tensor([1]), tensor([True]))
    """

    def __init__(
        self,
        epsilon: float,
        *,
        eps_end: float | None = None,
        annealing_num_steps: int = 1000,
        spec=None,
        action_value_key: NestedKey = "action_value",
        action_key: NestedKey = "action",
        greedy_key: NestedKey = "greedy",
        draws_key: NestedKey = "draws",
        generator: torch.Generator | None = None,
        device: torch.device | str | None = None,
        backend: Backend = "auto",
        dtype: torch.dtype | None = None,
    ) -> None:
        keys = dict(action_value_key=action_value_key, action_key=action_key, greedy_key=greedy_key, draws_key=draws_key)
        super().__init__(epsilon, eps_end, annealing_num_steps, spec, keys, generator, device, persistent=True,
                         backend=backend, dtype=dtype)
        self.in_keys = [action_value_key]

    def select(self, action_value: torch.Tensor, observation: torch.Tensor | None,
               draws: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Action and greedy flag ``[B]`` (the behaviour interface shared with :class:`PolicyReuse`)."""
        return epsilon_greedy(action_value, draws, self.epsilon, self.backend)

    def end_episodes(self, mask: torch.Tensor) -> None:
        """Nothing to anneal at an episode's end (epsilon is constant in the paper)."""
