"""The learner's uniform random draws, shared by the torch path and the fused path."""
from __future__ import annotations

import math

import numpy as np
import torch

from pts_torchrl.envs.trial_generators import LEARNER_STREAM, trial_seeds
from pts_torchrl.facts.draw_slots import N_DRAWS
from pts_torchrl.kernels import fill_uniform_rows, seed_states, states_from_torch_bytes, torch_bytes_from_states


class DrawStream:
    """Uniforms, first ``[B, N_DRAWS]`` initial draws, then chunks ``[T, B, 2, N_DRAWS]``, one stream per trial.

    Row ``t`` of a chunk serves step ``t`` of every trial: slot ``[:, 0]`` chooses ``a'`` at ``s'``, slot
    ``[:, 1]`` the first action after a reset (docs/architecture.md, "Seeds"). Column ``b`` comes from
    trial ``first_trial + b``'s own generator (:func:`~pts_torchrl.envs.trial_generators.trial_seed`), so
    a trial's draws do not depend on the batch it runs in. Generation is in float64 on the CPU, whatever
    ``device`` the draws are delivered to, so a seed gives the same draws everywhere. The generators are
    ``torch.Generator().manual_seed(seed)``'s MT19937 streams, drawn by compiled code
    (:mod:`pts_torchrl.kernels.torch_draws`: the same bits as ``uniform_``, about 6x cheaper); their state is
    kept as torch's ``get_state()`` bytes.

    Example:
        >>> stream = DrawStream(seed=0, batch_size=4, chunk_steps=8)
        >>> stream.initial().shape, stream.next_step().shape
        (torch.Size([4, 6]), torch.Size([4, 2, 6]))
    """

    def __init__(self, seed: int, batch_size: int, chunk_steps: int = 1024,
                 device: torch.device | str = "cpu", first_trial: int = 0) -> None:
        if chunk_steps < 1:
            raise ValueError(f"chunk_steps must be >= 1, got {chunk_steps}")
        self.streams = seed_states(trial_seeds(seed, first_trial, batch_size, LEARNER_STREAM))
        self.batch_size, self.chunk_steps, self.device = batch_size, chunk_steps, torch.device(device)
        self._chunk = torch.empty(0, device=self.device)
        self._row = 0

    def _rand(self, shape: tuple[int, ...]) -> torch.Tensor:
        """Uniforms ``[B, *shape]``, each trial's block contiguous and drawn in order from its stream."""
        out = np.empty((self.batch_size, math.prod(shape)))
        fill_uniform_rows(self.streams, out)
        return torch.from_numpy(out).reshape(self.batch_size, *shape)

    def initial(self) -> torch.Tensor:
        """The draws ``[B, N_DRAWS]`` of the first action of a run (call once, first)."""
        return self._rand((N_DRAWS,)).to(self.device)

    def next_chunk(self) -> torch.Tensor:
        """A fresh chunk ``[T, B, 2, N_DRAWS]`` (a view: each trial's rows contiguous in memory)."""
        return self._rand((self.chunk_steps, 2, N_DRAWS)).movedim(0, 1).to(self.device)

    def next_step(self) -> torch.Tensor:
        """The draws ``[B, 2, N_DRAWS]`` of the next step, opening a new chunk when the current is used up."""
        if self._row == self._chunk.shape[0]:
            self._chunk, self._row = self.next_chunk(), 0
        row = self._chunk[self._row]
        self._row += 1
        return row

    def state_dict(self) -> dict:
        """The generators as ``torch.Generator.get_state()`` bytes ``[B, 5056]``, the open chunk and its row."""
        states = [torch_bytes_from_states(self.streams, b) for b in range(self.batch_size)]
        return {"generators": torch.from_numpy(np.stack(states)), "chunk": self._chunk, "row": self._row}

    def load_state_dict(self, state: dict) -> None:
        blobs = state["generators"]
        if blobs.shape[0] != self.batch_size:
            raise ValueError(f"a state of {blobs.shape[0]} generators cannot be loaded into {self.batch_size} trials")
        self.streams = states_from_torch_bytes([b.numpy() for b in blobs])
        self._chunk, self._row = state["chunk"].to(self.device), state["row"]
