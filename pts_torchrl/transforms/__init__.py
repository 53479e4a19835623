"""TorchRL transforms: PTS as a collector postproc."""
from __future__ import annotations

from pts_torchrl.transforms.pts import PTSTransform

__all__ = ["PTSTransform"]
