"""One random stream per trial, so a trial's numbers do not depend on which trials share its batch.

Trial ``b`` of a run seeded ``s`` draws from ``torch.Generator().manual_seed(trial_seed(s, b, stream))``,
where ``trial_seed`` hashes ``(s, b, stream)`` with NumPy's ``SeedSequence`` (``stream`` 0: the learner's
draws, 1: the environment). Running trials 0-99 as one batch or in blocks gives every trial the same numbers.
"""
from __future__ import annotations

from collections.abc import Sequence
from contextlib import contextmanager

import numpy as np
import torch

LEARNER_STREAM, ENV_STREAM = 0, 1


def trial_seed(seed: int, trial: int, stream: int) -> int:
    """The 63-bit seed of stream ``stream`` of trial ``trial`` of a run seeded ``seed``."""
    words = np.random.SeedSequence(seed, spawn_key=(trial, stream)).generate_state(2, np.uint32)
    return (int(words[0]) << 31) ^ int(words[1])


def trial_seeds(seed: int, first_trial: int, n_trials: int, stream: int) -> list[int]:
    """``trial_seed`` of trials ``first_trial .. first_trial + n_trials - 1``."""
    return [trial_seed(seed, first_trial + b, stream) for b in range(n_trials)]


class TrialGenerators:
    """``B`` CPU generators, one per trial, drawing float64 uniforms ``[B, *shape]`` (moved to ``device``).

    While :meth:`only` holds a mask, only the masked trials draw (and advance their generator); the
    others get zeros. ``get_state``/``set_state`` carry every generator's state, like a ``torch.Generator``.

    Example:
        >>> both = TrialGenerators([1, 2]).rand((3,))
        >>> torch.equal(both[1], TrialGenerators([2]).rand((3,))[0])
        True
    """

    def __init__(self, seeds: Sequence[int], device: torch.device | str | None = "cpu") -> None:
        if len(seeds) == 0:
            raise ValueError("TrialGenerators needs one seed per trial, got none")
        self.generators = [torch.Generator(device="cpu").manual_seed(int(s)) for s in seeds]
        self.device, self.mask = torch.device("cpu" if device is None else device), None

    def __len__(self) -> int:
        return len(self.generators)

    def rand(self, shape: Sequence[int], dim: int = 0) -> torch.Tensor:
        """Uniforms in ``[0, 1)``, one ``shape`` block per trial, the trial axis at ``dim``.

        The trials' blocks are contiguous in memory (filled in place, no copy); ``dim > 0`` is a view.
        """
        out = torch.empty((len(self), *shape), dtype=torch.float64, device="cpu")
        for b, g in enumerate(self.generators):
            if self.mask is None or self.mask[b]:
                out[b].uniform_(generator=g)
            else:
                out[b].zero_()
        return out.movedim(0, dim).to(self.device)

    @contextmanager
    def only(self, mask: torch.Tensor | None):
        """Within the block, only the trials where ``mask`` ``[B]`` is set draw."""
        self.mask = None if mask is None else mask.reshape(len(self)).cpu()
        try:
            yield self
        finally:
            self.mask = None

    def get_state(self) -> torch.Tensor:
        return torch.stack([g.get_state() for g in self.generators])

    def set_state(self, state: torch.Tensor) -> None:
        if state.shape[0] != len(self):
            raise ValueError(f"a state of {state.shape[0]} generators cannot be loaded into {len(self)} trials")
        for g, s in zip(self.generators, state):
            g.set_state(s.clone())


def uniform(shape: Sequence[int], generator, device: torch.device | str | None) -> torch.Tensor:
    """``torch.rand(shape)`` in float64 from a ``torch.Generator``, or per trial (dim 0) from :class:`TrialGenerators`."""
    if isinstance(generator, TrialGenerators):
        if len(shape) == 0 or shape[0] != len(generator):
            raise ValueError(f"per-trial generators draw [B={len(generator)}, ...], asked for shape {tuple(shape)}")
        return generator.rand(shape[1:]).to(device)
    return torch.rand(tuple(shape), generator=generator, dtype=torch.float64, device=device)
