"""The learner's uniform random draws, shared by the torch path and the fused path."""
from __future__ import annotations

import torch

from pts_torchrl.modules.draw_slots import N_DRAWS


class DrawStream:
    """Uniforms from one ``torch.Generator``: first ``[B, N_DRAWS]`` initial draws, then chunks ``[T, B, 2, N_DRAWS]``.

    Row ``t`` of a chunk serves step ``t`` of every trial: slot ``[:, 0]`` chooses ``a'`` at ``s'``, slot
    ``[:, 1]`` the first action after a reset (docs/architecture.md, "Seeds"). Generation is in float64
    on the CPU, whatever ``device`` the draws are delivered to, so a seed gives the same draws everywhere.

    Example:
        >>> stream = DrawStream(seed=0, batch_size=4, chunk_steps=8)
        >>> stream.initial().shape, stream.next_step().shape
        (torch.Size([4, 6]), torch.Size([4, 2, 6]))
    """

    def __init__(self, seed: int, batch_size: int, chunk_steps: int = 1024,
                 device: torch.device | str = "cpu") -> None:
        if chunk_steps < 1:
            raise ValueError(f"chunk_steps must be >= 1, got {chunk_steps}")
        self.generator = torch.Generator(device="cpu").manual_seed(seed)
        self.batch_size, self.chunk_steps, self.device = batch_size, chunk_steps, torch.device(device)
        self._chunk = torch.empty(0, device=self.device)
        self._row = 0

    def _rand(self, shape: tuple[int, ...]) -> torch.Tensor:
        return torch.rand(shape, generator=self.generator, dtype=torch.float64, device="cpu").to(self.device)

    def initial(self) -> torch.Tensor:
        """The draws ``[B, N_DRAWS]`` of the first action of a run (call once, first)."""
        return self._rand((self.batch_size, N_DRAWS))

    def next_chunk(self) -> torch.Tensor:
        """A fresh chunk ``[T, B, 2, N_DRAWS]``."""
        return self._rand((self.chunk_steps, self.batch_size, 2, N_DRAWS))

    def next_step(self) -> torch.Tensor:
        """The draws ``[B, 2, N_DRAWS]`` of the next step, opening a new chunk when the current is used up."""
        if self._row == self._chunk.shape[0]:
            self._chunk, self._row = self.next_chunk(), 0
        row = self._chunk[self._row]
        self._row += 1
        return row

    def state_dict(self) -> dict:
        return {"generator": self.generator.get_state(), "chunk": self._chunk, "row": self._row}

    def load_state_dict(self, state: dict) -> None:
        self.generator.set_state(state["generator"])
        self._chunk, self._row = state["chunk"].to(self.device), state["row"]
