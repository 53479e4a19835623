"""A neural action-value head: one small MLP per trial (or one shared), evaluated as batched matmuls."""
from __future__ import annotations

import math
from typing import Sequence

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from tensordict.utils import NestedKey
from torch import nn


class BatchedMLPQ(TensorDictModuleBase):
    """``Q_b(s, .) = W_L h_{L-1} + c_L``, ``h_l = tanh(W_l h_{l-1} + c_l)``, ``h_0 = scale(s)``, for trials b = 1..B.

    Trial ``b`` owns the slice ``[b]`` of every parameter (``weights[l]`` is ``[B, n_in, n_out]``,
    ``biases[l]`` ``[B, n_out]``), so B trials are B independent networks learned by autograd in one
    ``torch.baddbmm`` per layer. Parameters start as ``nn.Linear``'s do, ``U(-1/sqrt(n_in), 1/sqrt(n_in))``,
    drawn per trial from ``generator``. With ``ranges`` the observation is first mapped to ``[-1, 1]``
    per dimension. It has :class:`LinearQ`'s ``values`` / ``value`` interface over observations instead
    of features, so the online loop, PPR and PTS (with its own encoder) serve it unchanged.

    Batches: with ``B > 1`` the observation's leading dimension is the trial, ``[B, *rest, n_inputs]``
    (the paper path's ``[B, n_inputs]``, a collector batch ``[B, T, n_inputs]`` of B env copies), and
    trial b's network evaluates row b. With ``B = 1`` the one network is shared over any batch
    ``[*batch, n_inputs]`` (none, a replay-buffer sample ``[N]``, a collector batch ``[B, T]``). As a
    TensorDict module it writes ``out_key`` (TorchRL's ``"action_value"``), so it is a value network for
    ``QValueActor`` and ``DQNLoss(delay_value=True)`` with ``SoftUpdate`` (docs/torchrl_pipeline.md).

    Args:
        batch_size: trials B. n_inputs: observation size. n_actions: actions.
        hidden: hidden layer widths. ranges: optional ``(low, high)`` per observation dimension.

    Keyword Args:
        in_key: observation key. out_key: ``"action_value"``. dtype, device: of the parameters.
        generator: the initialisation's random numbers (CPU).

    Example:
        >>> import torch
        >>> q = BatchedMLPQ(4, n_inputs=2, n_actions=3, hidden=(16,), ranges=[(-1.2, 0.6), (-0.07, 0.07)])
        >>> q.values(torch.zeros(4, 2)).shape, q.value(torch.zeros(4, 2), torch.tensor([0, 1, 2, 0])).shape
        (torch.Size([4, 3]), torch.Size([4]))
        >>> BatchedMLPQ(1, n_inputs=2, n_actions=3).values(torch.zeros(5, 7, 2)).shape  # one network, any batch
        torch.Size([5, 7, 3])
    """

    def __init__(
        self,
        batch_size: int,
        n_inputs: int,
        n_actions: int,
        hidden: Sequence[int] = (64,),
        ranges: Sequence[tuple[float, float]] | None = None,
        *,
        in_key: NestedKey = "observation",
        out_key: NestedKey = "action_value",
        dtype: torch.dtype = torch.float32,
        device: torch.device | str | None = None,
        generator: torch.Generator | None = None,
    ) -> None:
        super().__init__()
        if ranges is not None and len(ranges) != n_inputs:
            raise ValueError(f"ranges must hold one (low, high) pair per input, {n_inputs}, got {len(ranges)}")
        self.in_keys, self.out_keys = [in_key], [out_key]
        self.batch_size, self.n_inputs, self.n_actions = batch_size, n_inputs, n_actions
        widths = [n_inputs, *hidden, n_actions]
        self.weights, self.biases = nn.ParameterList(), nn.ParameterList()
        for n_in, n_out in zip(widths[:-1], widths[1:]):
            bound = 1.0 / math.sqrt(n_in)
            for shape, params in (((batch_size, n_in, n_out), self.weights), ((batch_size, n_out), self.biases)):
                u = torch.rand(shape, generator=generator, dtype=torch.float64, device="cpu")
                params.append(nn.Parameter(((2 * u - 1) * bound).to(dtype=dtype, device=device)))
        low, high = zip(*ranges) if ranges is not None else ([-1.0] * n_inputs, [1.0] * n_inputs)
        self.register_buffer("low", torch.tensor(low, dtype=dtype, device=device))
        self.register_buffer("high", torch.tensor(high, dtype=dtype, device=device))

    def values(self, observation: torch.Tensor) -> torch.Tensor:
        """All action values ``[*batch, n_actions]`` of observations ``[*batch, n_inputs]`` (trial first if B > 1)."""
        shape, trials = observation.shape, self.batch_size
        if shape[-1:] != (self.n_inputs,) or (trials > 1 and shape[:1] != (trials,)):
            lead = f"{trials}, *rest" if trials > 1 else "*batch"
            raise ValueError(f"BatchedMLPQ holds {trials} trials of {self.n_inputs} inputs, the trial leading; "
                             f"observations must be [{lead}, {self.n_inputs}], got {list(shape)} (for one network "
                             "shared over any batch, such as a replay-buffer sample, build it with batch_size=1)")
        h = 2 * (observation.to(self.low.dtype) - self.low) / (self.high - self.low) - 1
        h = h.reshape(trials, math.prod(shape[:-1]) // trials, self.n_inputs)
        last = len(self.weights) - 1
        for layer, (weight, bias) in enumerate(zip(self.weights, self.biases)):
            h = torch.baddbmm(bias[:, None, :], h, weight)
            if layer < last:
                h = torch.tanh(h)
        return h.reshape(*shape[:-1], self.n_actions)

    def value(self, observation: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """``Q(s, a)`` ``[*batch]``."""
        return self.values(observation).gather(-1, action[..., None]).squeeze(-1)

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        tensordict.set(self.out_keys[0], self.values(tensordict.get(self.in_keys[0])))
        return tensordict
