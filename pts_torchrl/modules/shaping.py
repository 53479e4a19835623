"""Policy Transfer using reward Shaping (PTS; Brys, Harutyunyan, Taylor & Nowe 2015)."""
from __future__ import annotations

from typing import Callable, Iterable

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torch import nn

from pts_torchrl.facts.agent_options import EpisodeEnd, Traces
from pts_torchrl.learners.semi_gradient import SemiGradientTD
from pts_torchrl.learners.td_lambda import TDLambda
from pts_torchrl.modules.episode_start_potential import EpisodeStartPotential
from pts_torchrl.modules.linear_q import LinearQ
from pts_torchrl.modules.mappings import InterTaskMapping
from pts_torchrl.modules.source_policy import SourcePolicy
from pts_torchrl.modules.source_set import secondary_rewards
from pts_torchrl.modules.transition import Transition


class TransferShaping(TensorDictModuleBase):
    """PTS with any potential head Phi and its learner: the one implementation of F (Brys et al. 2015).

    The secondary reward is the source policy's agreement with the target action, averaged over the
    state-mapping alternatives (all of them, whatever PPR's sampling probabilities),
    ``R_pi(s, a) = mean_i pi_src(chi_S,i(s), chi_A(a))``. Phi is learned on-policy by SARSA on
    ``-R_pi`` and the learner receives (Harutyunyan et al. 2015)

        ``F = gamma Phi_{t+1}(s', a') - Phi_t(s, a)``  (``F = -Phi_t(s, a)`` at a terminal ``s'``),

    which equals ``R_pi`` in expectation once Phi has converged. Order of one step: read
    ``Phi_t(s, a)``; update Phi on ``(s, a, -R_pi, s', a')``; compute F with the updated Phi.
    ``static=True`` uses the fixed potential ``Phi = R_pi`` (the paper's Eq. 2). The online trainer
    (:meth:`shaping_reward`), the tensordict ``forward`` and :class:`~pts_torchrl.transforms.PTSTransform`
    all call :meth:`shaping`. ``eval()`` freezes Phi (no update; F from the fixed Phi), ``train()`` (the
    default) resumes its learning, as TorchRL's ``RNDTransform`` learns only ``if self.training``.

    Phi and its learner are passed in here (any head, any learner: e.g. a :class:`ModulePotential` with a
    :class:`~pts_torchrl.learners.SemiGradientTD` of your optimiser); :class:`PolicyTransferShaping` configures
    the paper's (``beta``, ``lmbda``, ``trace_threshold``), :class:`NeuralTransferShaping` takes ``optimizer``.

    Args:
        source_policy, mapping: pi_src and the inter-task mapping.
        phi: a head with ``values(x) -> [B, A]`` and ``value(x, a) -> [B]``.
        phi_learner: its update, with :class:`~pts_torchrl.learners.TDLambda`'s ``update`` signature.
        gamma: the discount. static: the fixed potential ``R_pi`` (``phi`` and ``phi_learner`` unused).
        phi_reads: what Phi reads, ``"features"`` (the learner's), ``"observation"`` or ``"encoder"``
            (``encoder.indices(observation)``).
        episode_end: ``standard``, or the authors' ``framework`` / ``mario_code`` (docs/authors_code.md;
            needs ``batch_size``): F bootstraps at a terminal too, ``F = gamma Phi_{t+1}(s', a') -
            Phi_t(s, a)`` with the framework reading ``Phi(s_0, a_0)`` of an episode's first step after
            Phi's update; Phi is never ended (no terminal mask, traces kept across episodes);
            :meth:`end_shaping` gives the end's ``F_end`` (:class:`EpisodeStartPotential`).
    """

    def __init__(self, source_policy: SourcePolicy, mapping: InterTaskMapping, phi: nn.Module | None,
                 phi_learner: nn.Module | None, gamma: float, static: bool = False, *, phi_reads: str = "features",
                 encoder: nn.Module | None = None, episode_end: EpisodeEnd = "standard",
                 batch_size: int | None = None, device: torch.device | str | None = None) -> None:
        super().__init__()
        if source_policy.n_actions != mapping.n_source_actions:
            raise ValueError(f"the source policy has {source_policy.n_actions} actions, the mapping {mapping.n_source_actions}")
        if phi_reads not in ("features", "observation", "encoder") or (phi_reads == "encoder") != (encoder is not None):
            raise ValueError(f"phi_reads must be 'features', 'observation' or 'encoder' (with an encoder), got {phi_reads!r}")
        self.source_policy, self.mapping, self.gamma, self.static = source_policy, mapping, gamma, static
        self.phi, self.learner, self.phi_reads, self.encoder = phi, phi_learner, phi_reads, encoder
        self.episode_end = episode_end
        if episode_end != "standard":
            if batch_size is None:
                raise ValueError(f"episode_end={episode_end!r} needs batch_size")
            self.start_potential = EpisodeStartPotential(batch_size, gamma, episode_end, device=device)
        features = [] if phi_reads != "features" or static else ["features", ("next", "features")]
        self.in_keys = [*features, "action", "observation", ("next", "action"), ("next", "observation"),
                        ("next", "terminated"), ("next", "done")]
        self.out_keys = [("next", "shaping")]

    def secondary_rewards(self, observation: torch.Tensor) -> torch.Tensor:
        """``R_pi(s, .)`` ``[B, A]`` for target observations ``[B, d]``."""
        return secondary_rewards(self.source_policy, self.mapping, observation)

    def secondary_reward(self, observation: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """``R_pi(s, a)`` ``[B]`` for target observations ``[B, d]`` and target actions ``[B]``."""
        return self.secondary_rewards(observation).gather(1, action[:, None]).squeeze(1)

    def phi_features(self, features: torch.Tensor | None, observation: torch.Tensor) -> torch.Tensor:
        """Phi's input: the learner's ``features``, the observation, or ``encoder.indices(observation)``."""
        if self.phi_reads == "encoder":
            return self.encoder.indices(observation)
        return observation if self.phi_reads == "observation" else features

    def potential(self, features: torch.Tensor | None, observation: torch.Tensor) -> torch.Tensor:
        """``Phi(s, .)`` ``[B, A]`` (what corrected selection adds to Q); ``R_pi(s, .)`` when static."""
        if self.static:
            return self.secondary_rewards(observation)
        return self.phi.values(self.phi_features(features, observation))

    def shaping(self, features: torch.Tensor | None, action: torch.Tensor, observation: torch.Tensor,
                next_features: torch.Tensor | None, next_action: torch.Tensor, next_observation: torch.Tensor,
                terminated: torch.Tensor, done: torch.Tensor, active: torch.Tensor | None = None) -> torch.Tensor:
        """The shaping reward F ``[B]`` of one transition; updates Phi (dynamic PTS)."""
        standard = self.episode_end == "standard"
        discount = self.gamma * (~terminated | (not standard)).to(torch.float64)
        if active is None:
            active = torch.ones_like(done)
        if self.static:
            potential = self.secondary_reward(observation, action)
            if not standard:
                self.start_potential.record(potential, active)
            return discount * self.secondary_reward(next_observation, next_action) - potential
        features = self.phi_features(features, observation)
        next_features = self.phi_features(next_features, next_observation)
        phi_sa = self.phi.value(features, action).to(torch.float64)
        if not standard:  # Phi is never ended: no terminal, no cut
            terminated = done = torch.zeros_like(done)
        if self.training:  # eval(): Phi frozen, F still computed
            self.learner.update(features, action, -self.secondary_reward(observation, action),
                                self.phi.values(next_features), next_action, torch.ones_like(done), terminated, done, active)
        if self.episode_end == "framework":
            phi_sa = torch.where(self.start_potential.unset, self.phi.value(features, action).to(torch.float64), phi_sa)
        if not standard:
            self.start_potential.record(phi_sa, active)
        return discount * self.phi.value(next_features, next_action).to(torch.float64) - phi_sa

    def end_shaping(self, features: torch.Tensor | None, action: torch.Tensor, observation: torch.Tensor,
                    ended: torch.Tensor) -> torch.Tensor:
        """``F_end`` ``[B]`` of the authors' episode end at ``(s_T, a_T)``: ``gamma Phi_0 - Phi(s_T, a_T)``
        (framework) or ``-Phi(s_T, a_T)`` (Mario code), ``Phi = R_pi`` when static; 0 where not ``ended``."""
        if self.static:
            potential = self.secondary_reward(observation, action)
        else:
            potential = self.phi.value(self.phi_features(features, observation), action)
        return self.start_potential.end_shaping(potential, ended)

    def shaping_reward(self, transition: Transition) -> torch.Tensor:
        """F ``[B]`` of a :class:`Transition` (the online loop's entry point)."""
        return self.shaping(*transition)

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        keys = ("features", "action", "observation", ("next", "features"), ("next", "action"), ("next", "observation"))
        values = [tensordict.get(key) if key in self.in_keys else None for key in keys]
        tensordict.set(("next", "shaping"), self.shaping(*values, tensordict.get(("next", "terminated")).reshape(-1),
                                                         tensordict.get(("next", "done")).reshape(-1)))
        return tensordict


class PolicyTransferShaping(TransferShaping):
    """The paper's PTS: Phi a :class:`LinearQ` (starting at 0) learned by SARSA(lambda) with step size ``beta``
    (``traces``: its trace rule, ``replacing`` or ``accumulating``, as the base learner's);
    with ``static=True`` the fixed potential ``Phi = R_pi`` (no Phi table or traces are allocated: ``phi`` and
    ``learner`` are ``None``).

    Tabular Q-learning on ``r + F`` converges towards the optimal values of ``r + R_pi``: acting on Q
    alone (the paper's choice, the default) follows the advice and is *not* policy invariant; acting on
    ``Q + Phi`` (``corrected_selection`` in the trainer) recovers the unshaped SARSA policy
    (tests/transfer/test_transfer_invariance.py; Behboudian et al. 2022). The Q head of the learner can
    be anything: only the features, actions and observations of the transition are read. With
    ``encoder`` (e.g. a :class:`TileCoder`) Phi reads its own features ``encoder.indices(observation)``
    and ignores the transition's: the way to put PTS beside a Q head without features, such as a neural Q.

    In a tensordict: reads ``"features"`` (without an encoder), ``"action"``, ``"observation"``,
    ``("next", "features")`` (without an encoder), ``("next", "action")``, ``("next", "observation")``,
    ``("next", "terminated")``, ``("next", "done")``; writes ``("next", "shaping")``.

    Example:
        >>> import torch
        >>> from pts_torchrl.modules import CallableSourcePolicy, identity_mapping
        >>> source = CallableSourcePolicy(lambda obs: torch.tensor([[0.0, 1.0]]).expand(obs.shape[0], 2), 2)
        >>> pts = PolicyTransferShaping(source, identity_mapping(2), batch_size=1, n_features=4, n_active=1,
        ...                             beta=0.5, gamma=1.0, lmbda=0.0)
        >>> x, obs, no = torch.tensor([[0]]), torch.zeros(1, 1), torch.tensor([False])
        >>> pts.shaping(x, torch.tensor([1]), obs, x, torch.tensor([1]), obs, no, no)  # R_pi = 1, Phi(s, 1) = -0.5
        tensor([-0.5000], dtype=torch.float64)
    """

    def __init__(self, source_policy: SourcePolicy, mapping: InterTaskMapping, batch_size: int, n_features: int,
                 n_active: int, beta: float, gamma: float, lmbda: float, trace_threshold: float = 1e-3,
                 static: bool = False, *, encoder: nn.Module | None = None, dtype: torch.dtype = torch.float32,
                 device: torch.device | str | None = None, episode_end: EpisodeEnd = "standard",
                 traces: Traces = "replacing") -> None:
        if encoder is not None and encoder.n_features != n_features:
            raise ValueError(f"the encoder has {encoder.n_features} features, Phi was given n_features={n_features}")
        phi = learner = None  # static: Phi = R_pi, no table and no traces
        if not static:
            phi = LinearQ(batch_size, mapping.n_target_actions, n_features, n_active, 0.0, dtype=dtype, device=device)
            learner = TDLambda(phi, "sarsa_lambda", alpha=beta, gamma=gamma, lmbda=lmbda,
                               trace_threshold=trace_threshold, traces=traces)
        super().__init__(source_policy, mapping, phi, learner, gamma, static,
                         phi_reads="features" if encoder is None else "encoder", encoder=encoder,
                         episode_end=episode_end, batch_size=batch_size, device=device)


class ModulePotential(nn.Module):
    """Phi as any torch module from observations ``[B, d]`` to values ``[B, A]`` (e.g. an MLP)."""

    def __init__(self, module: nn.Module) -> None:
        super().__init__()
        self.module = module

    def values(self, observation: torch.Tensor) -> torch.Tensor:
        return self.module(observation)

    def value(self, observation: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        return self.values(observation).gather(-1, action[:, None]).squeeze(-1)


class NeuralTransferShaping(TransferShaping):
    """PTS whose Phi is any torch module over observations, learned by one-step semi-gradient SARSA on ``-R_pi``.

    ``phi <- phi + beta delta grad Phi(s, a)``, ``delta = -R_pi + gamma Phi(s', a') - Phi(s, a)``
    (:class:`~pts_torchrl.learners.SemiGradientTD`; Sutton & Barto 2018, section 10.1): PTS for
    observations a tile coder cannot cover. One network serves every copy of the batch; F is
    :meth:`TransferShaping.shaping`'s. ``optimizer`` defaults to Adam at ``lr=1e-3``.

    Example:
        >>> import torch
        >>> from pts_torchrl.modules import CallableSourcePolicy, identity_mapping
        >>> source = CallableSourcePolicy(lambda obs: torch.tensor([[0.0, 1.0]]).expand(obs.shape[0], 2), 2)
        >>> pts = NeuralTransferShaping(source, identity_mapping(2), torch.nn.Linear(3, 2), gamma=0.9)
        >>> no = torch.tensor([False])
        >>> pts.shaping(None, torch.tensor([1]), torch.zeros(1, 3), None, torch.tensor([0]), torch.ones(1, 3), no, no).shape
        torch.Size([1])
    """

    def __init__(self, source_policy: SourcePolicy, mapping: InterTaskMapping, phi: nn.Module, gamma: float, *,
                 optimizer: Callable[[Iterable[nn.Parameter]], torch.optim.Optimizer] | None = None) -> None:
        head = ModulePotential(phi)
        super().__init__(source_policy, mapping, head, SemiGradientTD(head, "sarsa", gamma, optimizer), gamma,
                         phi_reads="observation")


class StatePotentialShaping(TensorDictModuleBase):
    """Static potential-based shaping ``F = gamma Phi(s') - Phi(s)`` (Ng, Harada & Russell 1999).

    ``Phi(s') = 0`` at a terminal ``s'``. With :func:`cart_pole_angle_potential` this is the Cart Pole
    source's shaping ``Phi(s) = 100 (pi - |theta|)`` (Brys et al. 2015 section 4.2). Under the authors'
    ``episode_end`` (needs ``batch_size``) a terminal ``s'`` keeps its potential and :meth:`end_shaping`
    gives ``F_end`` (:class:`EpisodeStartPotential`).

    Example:
        >>> import torch
        >>> shaping = StatePotentialShaping(cart_pole_angle_potential(100.0), gamma=1.0)
        >>> obs, next_obs = torch.zeros(1, 4), torch.tensor([[0.0, 0.0, 0.1, 0.0]])
        >>> round(shaping.shaping(obs, next_obs, torch.tensor([False])).item(), 6)
        -10.0
    """

    def __init__(self, potential, gamma: float, *, episode_end: EpisodeEnd = "standard", batch_size: int | None = None,
                 device: torch.device | str | None = None) -> None:
        super().__init__()
        self.potential, self.gamma, self.episode_end = potential, gamma, episode_end
        if episode_end != "standard":
            if batch_size is None:
                raise ValueError(f"episode_end={episode_end!r} needs batch_size")
            self.start_potential = EpisodeStartPotential(batch_size, gamma, episode_end, device=device)
        self.in_keys = ["observation", ("next", "observation"), ("next", "terminated")]
        self.out_keys = [("next", "shaping")]

    def shaping(self, observation: torch.Tensor, next_observation: torch.Tensor, terminated: torch.Tensor,
                active: torch.Tensor | None = None) -> torch.Tensor:
        standard = self.episode_end == "standard"
        discount = self.gamma * (~terminated | (not standard)).to(torch.float64)
        potential = self.potential(observation)
        if not standard:
            self.start_potential.record(potential, torch.ones_like(terminated) if active is None else active)
        return discount * self.potential(next_observation) - potential

    def shaping_reward(self, transition: Transition) -> torch.Tensor:
        """F ``[B]`` of a :class:`Transition` (the online loop's entry point)."""
        return self.shaping(transition.observation, transition.next_observation, transition.terminated,
                            transition.active)

    def end_shaping(self, features: torch.Tensor | None, action: torch.Tensor, observation: torch.Tensor,
                    ended: torch.Tensor) -> torch.Tensor:
        """``F_end`` ``[B]`` of the authors' episode end at ``s_T``: ``gamma Phi(s_0) - Phi(s_T)`` (framework)."""
        return self.start_potential.end_shaping(self.potential(observation), ended)

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        observation, next_observation, terminated = (tensordict.get(key) for key in self.in_keys)
        tensordict.set(("next", "shaping"), self.shaping(observation, next_observation, terminated.reshape(-1)))
        return tensordict


def cart_pole_angle_potential(scale: float = 100.0, angle_dim: int = 2):
    """``Phi(s) = scale (pi - |theta|)`` over Cart Pole observations ``(x, xdot, theta, thetadot)``."""

    def potential(observation: torch.Tensor) -> torch.Tensor:
        return scale * (torch.pi - observation[:, angle_dim].to(torch.float64).abs())

    return potential
