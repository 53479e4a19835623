"""Inter-task mappings (Taylor, Stone & Liu 2007): chi_S, chi_A (target -> source) and rho_A (source -> target).

A mapping may be ambiguous: a list of alternatives with probabilities. PTS averages over the
state alternatives; PPR samples one alternative of each.
"""
from __future__ import annotations

from typing import Callable, Sequence

import numpy as np
import torch
from torch import nn

from pts_torchrl.facts.mappings import Mapping as MappingTables

StateMap = Callable[[torch.Tensor], torch.Tensor]


class SelectDims(nn.Module):
    """chi_S that keeps the observation dimensions ``dims`` (in that order); ``dims`` is a buffer."""

    def __init__(self, dims: Sequence[int], device: torch.device | str | None = None) -> None:
        super().__init__()
        self.register_buffer("dims", torch.as_tensor(list(dims), dtype=torch.int64, device=device), persistent=False)

    def forward(self, observation: torch.Tensor) -> torch.Tensor:
        return observation.index_select(-1, self.dims)


class IdentityState(nn.Module):
    """chi_S of tasks that share their observations."""

    def forward(self, observation: torch.Tensor) -> torch.Tensor:
        return observation


class MarioDropEnemies(nn.Module):
    """chi_S of Mario: the enemy part of the tabular state index set to "none"
    (:func:`~pts_torchrl.envs.mario.abstraction.mario_source_state`)."""

    def forward(self, observation: torch.Tensor) -> torch.Tensor:
        from pts_torchrl.envs.mario.abstraction import mario_source_state

        return mario_source_state(observation)


class CallableStateMap(nn.Module):
    """Any function of observations as chi_S (the torch path only: the fused path needs the classes above)."""

    def __init__(self, fn: StateMap) -> None:
        super().__init__()
        self.fn = fn

    def forward(self, observation: torch.Tensor) -> torch.Tensor:
        return self.fn(observation)


def select_dims(dims: Sequence[int], device: torch.device | str | None = None) -> SelectDims:
    """A state map that keeps the observation dimensions ``dims`` (in that order)."""
    return SelectDims(dims, device)


def pick_alternative(cumulative: torch.Tensor, u: torch.Tensor) -> torch.Tensor:
    """Index of the first alternative with ``u < cumulative[i]`` (``cumulative`` ``[..., n]``, last = 1)."""
    return (u[..., None] >= cumulative).sum(-1).clamp_(max=cumulative.shape[-1] - 1)


def _cumulative(probabilities: torch.Tensor, what: str) -> torch.Tensor:
    if bool((probabilities < 0).any()) or not torch.allclose(probabilities.sum(-1), probabilities.new_ones(())):
        raise ValueError(f"{what} probabilities must be >= 0 and sum to 1 per row, got {probabilities.tolist()}")
    cumulative = probabilities.cumsum(-1)
    cumulative[..., -1] = 1.0
    return cumulative


class InterTaskMapping(nn.Module):
    """Mappings between a target task and a source task, as an explicit module: ``.to(device)`` moves them.

    Args:
        state_maps: chi_S alternatives, each mapping target observations ``[B, d_t]`` to source
            observations ``[B, d_s]`` (:class:`SelectDims`, :class:`IdentityState`,
            :class:`MarioDropEnemies`; another callable is wrapped in :class:`CallableStateMap`);
            ``state_probabilities`` their probabilities.
        action_map: chi_A, ``[n_target_actions]`` int64: the source action of each target action.
        reuse_actions: rho_A, ``[n_source_actions, n_alt]``: target alternatives of each source action,
            with ``reuse_probabilities`` of the same shape (rows sum to 1).

    The index and probability tensors are (non-persistent) buffers, so a checkpoint does not hold them.

    Example:
        >>> m = mountain_car_3d_to_2d()
        >>> m.action_map.tolist()
        [1, 0, 2, 0, 2]
        >>> len(m.state_maps), m.reuse_actions[0].tolist()
        (2, [1, 3])
    """

    def __init__(self, *, state_maps: Sequence[StateMap], state_probabilities: torch.Tensor, action_map: torch.Tensor,
                 reuse_actions: torch.Tensor, reuse_probabilities: torch.Tensor) -> None:
        super().__init__()
        if len(state_maps) != state_probabilities.shape[-1]:
            raise ValueError("one probability per state-mapping alternative is needed")
        if reuse_actions.shape != reuse_probabilities.shape:
            raise ValueError("reuse_actions and reuse_probabilities must have the same shape [n_source_actions, n_alt]")
        self.state_maps = nn.ModuleList(m if isinstance(m, nn.Module) else CallableStateMap(m) for m in state_maps)
        buffers = {"state_probabilities": state_probabilities, "action_map": action_map, "reuse_actions": reuse_actions,
                   "reuse_probabilities": reuse_probabilities,
                   "state_cumulative": _cumulative(state_probabilities, "state-mapping"),
                   "reuse_cumulative": _cumulative(reuse_probabilities, "rho_A")}
        for name, value in buffers.items():
            self.register_buffer(name, value, persistent=False)

    @property
    def n_target_actions(self) -> int:
        return self.action_map.shape[0]

    @property
    def n_source_actions(self) -> int:
        return self.reuse_actions.shape[0]

    def sample_state(self, observation: torch.Tensor, u: torch.Tensor) -> torch.Tensor:
        """One chi_S alternative per trial, chosen with uniforms ``u`` ``[B]``."""
        choice = pick_alternative(self.state_cumulative, u)
        mapped = torch.stack([state_map(observation) for state_map in self.state_maps])
        return mapped[choice, torch.arange(observation.shape[0], device=observation.device)]

    def reuse_action(self, source_action: torch.Tensor, u: torch.Tensor) -> torch.Tensor:
        """rho_A of source actions ``[B]``, ambiguous ones sampled with uniforms ``u`` ``[B]``."""
        choice = pick_alternative(self.reuse_cumulative[source_action], u)
        return self.reuse_actions[source_action, choice]


def _tensor(values, dtype, device) -> torch.Tensor:
    return torch.as_tensor(values, dtype=dtype, device=device)


def identity_mapping(n_actions: int, device: torch.device | str | None = None) -> InterTaskMapping:
    """Source and target share states and actions (Cart Pole -> Heavy Cart Pole)."""
    return InterTaskMapping(
        state_maps=(IdentityState(),),
        state_probabilities=_tensor([1.0], torch.float64, device),
        action_map=torch.arange(n_actions, device=device),
        reuse_actions=torch.arange(n_actions, device=device)[:, None],
        reuse_probabilities=torch.ones(n_actions, 1, dtype=torch.float64, device=device),
    )


def mountain_car_3d_to_2d(device: torch.device | str | None = None) -> InterTaskMapping:
    """Mountain Car 3D (target) -> 2D (source), Brys et al. 2015 section 4.1.

    chi_S: ``(x, v_x, y, v_y) -> (x, v_x)`` or ``(y, v_y)``, 1/2 each. chi_A: Neutral -> Neutral,
    West, South -> Left, East, North -> Right. rho_A: Left -> West or South, Right -> East or North
    (1/2 each), Neutral -> Neutral. (2D actions: 0 Left, 1 Neutral, 2 Right; 3D: 0 Neutral, 1 West,
    2 East, 3 South, 4 North.)
    """
    return InterTaskMapping(
        state_maps=(SelectDims([0, 1], device), SelectDims([2, 3], device)),
        state_probabilities=_tensor([0.5, 0.5], torch.float64, device),
        action_map=_tensor([1, 0, 2, 0, 2], torch.int64, device),
        reuse_actions=_tensor([[1, 3], [0, 0], [2, 4]], torch.int64, device),
        reuse_probabilities=_tensor([[0.5, 0.5], [1.0, 0.0], [0.5, 0.5]], torch.float64, device),
    )


def mountain_car_3d_to_2d_single(axis: str, device: torch.device | str | None = None) -> InterTaskMapping:
    """One of the two unambiguous halves of :func:`mountain_car_3d_to_2d` (its footnote 3's ensemble members).

    ``axis="x"``: chi_S ``(x, v_x, y, v_y) -> (x, v_x)``, chi_A Neutral, South, North -> Neutral, West -> Left,
    East -> Right, rho_A Left -> West, Neutral -> Neutral, Right -> East. ``axis="y"``: the same with ``(y, v_y)``,
    South and North (West and East -> Neutral).

    Example:
        >>> mountain_car_3d_to_2d_single("y").action_map.tolist()
        [1, 1, 1, 0, 2]
    """
    if axis not in ("x", "y"):
        raise ValueError(f"axis must be 'x' or 'y', got {axis!r}")
    dims, chi_a, rho_a = ([0, 1], [1, 0, 2, 1, 1], [1, 0, 2]) if axis == "x" else ([2, 3], [1, 1, 1, 0, 2], [3, 0, 4])
    return InterTaskMapping(
        state_maps=(SelectDims(dims, device),),
        state_probabilities=_tensor([1.0], torch.float64, device),
        action_map=_tensor(chi_a, torch.int64, device),
        reuse_actions=_tensor(rho_a, torch.int64, device)[:, None],
        reuse_probabilities=torch.ones(3, 1, dtype=torch.float64, device=device),
    )


def mario_drop_enemies(n_actions: int = 12, device: torch.device | str | None = None) -> InterTaskMapping:
    """Mario with enemies (target) -> Mario without enemies (source), Brys et al. 2015 section 4.3.

    chi_S keeps the four booleans of the tabular state index ``[B, 1]`` and sets the enemy part to
    "none" (:func:`~pts_torchrl.envs.mario.abstraction.mario_source_state`); the 12 actions map to
    themselves (chi_A and rho_A are the identity).

    Example:
        >>> import torch
        >>> m = mario_drop_enemies()
        >>> m.state_maps[0](torch.tensor([[442 * 5 + 17]])).tolist(), m.n_target_actions
        ([[2651]], 12)
    """
    return InterTaskMapping(
        state_maps=(MarioDropEnemies(),),
        state_probabilities=_tensor([1.0], torch.float64, device),
        action_map=torch.arange(n_actions, device=device),
        reuse_actions=torch.arange(n_actions, device=device)[:, None],
        reuse_probabilities=torch.ones(n_actions, 1, dtype=torch.float64, device=device),
    )


def kernel_mapping(mapping: InterTaskMapping, n_dims: int) -> MappingTables:
    """The fused engine's tables (:mod:`pts_torchrl.facts.mappings`) of ``mapping`` for source states of ``n_dims`` dimensions.

    :class:`~pts_torchrl.modules.mappings.SelectDims` gives its ``dims``, an
    :class:`~pts_torchrl.modules.mappings.IdentityState` all ``n_dims``; any other state map is refused.
    """
    dims = []
    for state_map in mapping.state_maps:
        if isinstance(state_map, SelectDims):
            dims.append(state_map.dims.tolist())
        elif isinstance(state_map, IdentityState):
            dims.append(list(range(n_dims)))
        else:
            raise ValueError("the fused path maps states by SelectDims or IdentityState, not "
                             f"{type(state_map).__name__}; use engine.backend=torch")
    return MappingTables(np.ascontiguousarray(dims, dtype=np.int64),
                   np.ascontiguousarray(mapping.state_cumulative.cpu().numpy(), dtype=np.float64),
                   np.ascontiguousarray(mapping.action_map.cpu().numpy(), dtype=np.int64),
                   np.ascontiguousarray(mapping.reuse_actions.cpu().numpy(), dtype=np.int64),
                   np.ascontiguousarray(mapping.reuse_cumulative.cpu().numpy(), dtype=np.float64))
