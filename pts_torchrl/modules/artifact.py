"""Transferred policies as artifacts: a learned source policy saved to, and loaded from, a safe file.

Brys et al. 2015 transfer the greedy policy of a source Q learned for N episodes (SPEC section 1:
"a transferred policy is an artifact: it can be saved, loaded and inspected"). The file holds the
weight tables ``theta`` ``[B, A, F]`` (one source Q per trial) with the feature configuration that
gives ``Q(s, a) = sum_k theta[a, feature_k(s)]``, so that the loaded
:class:`~pts_torchrl.modules.source_policy.GreedySourcePolicy` acts exactly as the saved one.

Format: ``torch.save`` of a dict of one tensor and plain types (str, int, float, bool, None, lists,
dicts), read back with ``torch.load(path, weights_only=True)``, which refuses to unpickle anything
else, so loading a file cannot run code. The dict has::

    format   "pts-torchrl.source-policy"     version  1
    encoder  {"kind": "tile_coder", "n_tilings", "tiles", "ranges", "offsets"} or {"kind": "tabular", "n_states"}
    metadata {"source_env", "episodes", "seed", "created", "torch", "pts_torchrl", "extra"}
    weight   float tensor [B, A, F]
    sha256   hex SHA-256 of canonical_json({format, version, encoder, metadata, weight dtype and shape})
             followed by the weight's bytes (C order)

Every problem on load (missing, corrupt or truncated file, unknown format or version, checksum
mismatch, malformed content, another source env than expected) raises :class:`ArtifactError`
naming the file.

Example:
    >>> import tempfile, torch
    >>> from pathlib import Path
    >>> from pts_torchrl.modules.linear_q import LinearQ
    >>> from pts_torchrl.modules.source_policy import GreedySourcePolicy
    >>> from pts_torchrl.modules.tile_coder import TileCoder
    >>> coder = TileCoder(14, 10, [(-1.2, 0.6), (-0.07, 0.07)])
    >>> q = LinearQ(2, n_actions=3, n_features=coder.n_features, n_active=14)
    >>> _ = q.weight.normal_(generator=torch.Generator().manual_seed(0))
    >>> policy = GreedySourcePolicy(coder, q)
    >>> path = Path(tempfile.mkdtemp()) / "mc2d.pt"
    >>> _ = save_source_policy(path, policy, source_env="MountainCar2D", episodes=25, seed=7)
    >>> loaded, metadata = load_source_policy(path, expected_env="MountainCar2D")
    >>> metadata["episodes"], metadata["seed"], loaded.q.weight.shape
    (25, 7, torch.Size([2, 3, 1694]))
    >>> states = torch.tensor([[-0.5, 0.0], [0.2, 0.03]])
    >>> bool(torch.equal(loaded.action_weights(states), policy.action_weights(states)))
    True
    >>> load_source_policy(path, expected_env="CartPole")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    pts_torchrl.modules.artifact.ArtifactError: .../mc2d.pt: the artifact holds a policy of source env 'MountainCar2D', expected 'CartPole'
"""
from __future__ import annotations

import hashlib
import io
import json
import os
import pickle
import platform
import zipfile
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import torch

import pts_torchrl
from pts_torchrl._atomic import write_atomic
from pts_torchrl.modules.linear_q import LinearQ
from pts_torchrl.modules.source_policy import GreedySourcePolicy
from pts_torchrl.modules.tabular import TabularEncoder
from pts_torchrl.modules.tile_coder import TileCoder, tiling_offsets

FORMAT = "pts-torchrl.source-policy"
VERSION = 1
_KEYS = ("format", "version", "encoder", "metadata", "weight", "sha256")
_WEIGHT_DTYPES = (torch.float16, torch.bfloat16, torch.float32, torch.float64)

PathLike = str | os.PathLike


class ArtifactError(ValueError):
    """A policy artifact that cannot be saved or loaded; the message names the file and the problem."""

    def __init__(self, path: PathLike, problem: str) -> None:
        super().__init__(f"{os.fspath(path)}: {problem}")
        self.path, self.problem = Path(path), problem


def canonical_json(value: Any) -> str:
    """Sorted keys, no spaces, ASCII, no NaN/inf: the same bytes for the same plain-type value."""
    return json.dumps(value, sort_keys=True, separators=(",", ":"), ensure_ascii=True, allow_nan=False)


def checksum(header: dict, weight: torch.Tensor) -> str:
    """SHA-256 (hex) of ``canonical_json(header)``, the weight's dtype and shape, then its raw bytes."""
    digest = hashlib.sha256()
    described = dict(header, weight={"dtype": str(weight.dtype), "shape": list(weight.shape)})
    digest.update(canonical_json(described).encode("ascii"))
    digest.update(weight.detach().cpu().contiguous().view(torch.uint8).numpy())  # its buffer: no copy
    return digest.hexdigest()


def encoder_config(encoder: TileCoder | TabularEncoder) -> dict:
    """The plain-type configuration that rebuilds ``encoder`` (:func:`build_encoder`)."""
    if isinstance(encoder, TabularEncoder):
        return {"kind": "tabular", "n_states": int(encoder.n_features)}
    if isinstance(encoder, TileCoder):
        for kind in ("uniform", "asymmetric"):
            if torch.equal(encoder.offsets.cpu(), tiling_offsets(encoder.n_tilings, encoder.n_dims, kind)):
                ranges = torch.stack([encoder.low, encoder.high], -1).cpu().tolist()
                return {"kind": "tile_coder", "n_tilings": int(encoder.n_tilings), "tiles": int(encoder.tiles),
                        "ranges": ranges, "offsets": kind}
        raise ValueError("the tile coder's offsets are neither 'uniform' nor 'asymmetric'; it cannot be saved")
    raise TypeError(f"cannot save a source policy over a {type(encoder).__name__}; use a TileCoder or TabularEncoder")


def build_encoder(config: dict) -> TileCoder | TabularEncoder:
    """The encoder of an :func:`encoder_config` (raises ``KeyError``/``TypeError``/``ValueError`` if malformed)."""
    if config["kind"] == "tabular":
        return TabularEncoder(_int(config["n_states"]))
    if config["kind"] == "tile_coder":
        ranges = [(float(low), float(high)) for low, high in config["ranges"]]
        return TileCoder(_int(config["n_tilings"]), _int(config["tiles"]), ranges, config["offsets"])
    raise ValueError(f"unknown encoder kind {config['kind']!r}")


def _int(value: Any) -> int:
    if not isinstance(value, int) or isinstance(value, bool):
        raise TypeError(f"expected an int, got {value!r}")
    return value


def save_source_policy(path: PathLike, policy: GreedySourcePolicy, *, source_env: str, episodes: int, seed: int,
                       extra: dict | None = None) -> Path:
    """Write ``policy`` (its source Q weights and encoder) with its metadata to ``path``; returns the path.

    ``extra`` holds any further plain-type (JSON) metadata, e.g. the source config. The file is written
    to a temporary name beside ``path`` and renamed, so a crash never leaves a half-written artifact.
    """
    path = Path(path)
    if not isinstance(policy, GreedySourcePolicy):
        raise TypeError(f"save_source_policy saves a GreedySourcePolicy, got {type(policy).__name__}")
    weight = policy.q.weight.detach().cpu().contiguous().clone()
    if weight.dtype not in _WEIGHT_DTYPES:
        raise ArtifactError(path, f"weights of dtype {weight.dtype} cannot be saved; use a floating dtype")
    metadata = {"source_env": str(source_env), "episodes": int(episodes), "seed": int(seed),
                "created": datetime.now(timezone.utc).isoformat(timespec="seconds"),
                "torch": torch.__version__, "pts_torchrl": pts_torchrl.__version__,
                "python": platform.python_version(), "extra": {} if extra is None else extra}
    try:
        header = json.loads(canonical_json({"format": FORMAT, "version": VERSION,
                                            "encoder": encoder_config(policy.coder), "metadata": metadata}))
    except (TypeError, ValueError) as error:
        raise ArtifactError(path, f"the metadata must be plain JSON types (str keys, finite numbers): {error}") from error
    payload = dict(header, weight=weight, sha256=checksum(header, weight))
    path.parent.mkdir(parents=True, exist_ok=True)
    buffer = io.BytesIO()
    torch.save(payload, buffer)
    return write_atomic(path, buffer.getbuffer())


def read_artifact(path: PathLike) -> dict:
    """The verified content of an artifact file (format, version, encoder, metadata, weight, sha256)."""
    path = Path(path)
    if not path.is_file():
        raise ArtifactError(path, "no such artifact file" if not path.exists() else "not a regular file")
    try:
        if not zipfile.is_zipfile(path):
            raise ArtifactError(path, "corrupt or truncated file (not the zip archive that torch.save writes)")
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except ArtifactError:
        raise
    except pickle.UnpicklingError as error:
        if "weights only" in str(error).lower():
            raise ArtifactError(path, "refusing to unpickle (weights_only): the file holds objects other than tensors "
                                      f"and plain types, or is damaged: {error}") from error
        raise ArtifactError(path, f"corrupt or truncated file ({type(error).__name__}: {error})") from error
    except Exception as error:  # torch.load raises RuntimeError, EOFError, zipfile errors... on damaged files
        raise ArtifactError(path, f"corrupt or truncated file ({type(error).__name__}: {error})") from error
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        found = payload.get("format") if isinstance(payload, dict) else type(payload).__name__
        raise ArtifactError(path, f"not a {FORMAT} artifact (format {found!r})")
    if payload.get("version") != VERSION:
        raise ArtifactError(path, f"format version {payload.get('version')!r}, this build reads version {VERSION}")
    if set(payload) != set(_KEYS):
        raise ArtifactError(path, f"malformed artifact: keys {sorted(payload)}, expected {sorted(_KEYS)}")
    weight = payload["weight"]
    if not isinstance(weight, torch.Tensor) or weight.ndim != 3 or weight.dtype not in _WEIGHT_DTYPES:
        raise ArtifactError(path, "malformed artifact: the weight must be a floating tensor [B, A, F]")
    header = {key: payload[key] for key in ("format", "version", "encoder", "metadata")}
    try:
        expected = checksum(header, weight)
    except (TypeError, ValueError) as error:
        raise ArtifactError(path, f"malformed artifact: the header is not plain JSON ({error})") from error
    if payload["sha256"] != expected:
        raise ArtifactError(path, f"checksum mismatch: the file says {payload['sha256']!r}, its content hashes to "
                                  f"{expected!r} (changed or damaged after it was saved)")
    return payload


def load_source_policy(path: PathLike, *, expected_env: str | None = None) -> tuple[GreedySourcePolicy, dict]:
    """The saved :class:`GreedySourcePolicy` and its metadata; checks ``expected_env`` if given.

    The policy's Q has the saved weights, dtype and per-trial layout; the metadata dict is the one
    written by :func:`save_source_policy` (source_env, episodes, seed, created, versions, extra).
    """
    payload = read_artifact(path)
    metadata = payload["metadata"]
    if not isinstance(metadata, dict) or not isinstance(metadata.get("source_env"), str):
        raise ArtifactError(path, "malformed artifact: the metadata has no source_env")
    if expected_env is not None and metadata["source_env"] != expected_env:
        raise ArtifactError(path, f"the artifact holds a policy of source env {metadata['source_env']!r}, "
                                  f"expected {expected_env!r}")
    try:
        encoder = build_encoder(payload["encoder"])
    except (KeyError, TypeError, ValueError) as error:
        raise ArtifactError(path, f"malformed encoder configuration {payload['encoder']!r}: {error}") from error
    weight = payload["weight"]
    _, _, n_features = weight.shape
    if n_features != encoder.n_features:
        raise ArtifactError(path, f"the weight has {n_features} features, the encoder {encoder.n_features}")
    return GreedySourcePolicy(encoder, LinearQ.from_weight(weight.contiguous(), encoder.n_tilings)), metadata
