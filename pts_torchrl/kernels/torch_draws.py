"""torch's CPU generator in numba: the float64 ``uniform_`` stream of ``torch.Generator().manual_seed(seed)``,
bit for bit, for ``B`` trials at once, so compiled code can draw a trial's uniforms itself.

torch's CPU generator is MT19937 (Matsumoto & Nishimura 1998, "Mersenne Twister: a 623-dimensionally
equidistributed uniform pseudo-random number generator", ACM TOMACS 8(1)), followed here from ATen's
``aten/src/ATen/core/MT19937RNGEngine.h`` (engine, seeding), ``aten/src/ATen/CPUGeneratorImpl.cpp``
(``random64``, the ``get_state`` byte layout), ``aten/src/ATen/core/DistributionsHelper.h`` /
``TransformationHelper.h`` (``uniform_real``) and ``aten/src/ATen/native/cpu/DistributionTemplates.h``
(``uniform_kernel``: ``cpu_serial_kernel``, so a contiguous tensor is filled in memory order, at any size):

- ``manual_seed(s)``: ``mt[0] = s & 0xffffffff``, ``mt[j] = 1812433253 * (mt[j-1] ^ (mt[j-1] >> 30)) + j``
  (mod 2**32), ``left = 1``, ``next = 0``; only the low 32 bits of the seed reach the stream (the whole seed
  is kept, as torch's ``initial_seed``);
- each 32-bit draw: ``if --left == 0: twist (left = 624, next = 0)``; ``y = mt[next++]``, then MT19937's
  tempering;
- a float64 uniform takes two draws, ``hi`` then ``lo``: ``((hi << 32 | lo) & (2**53 - 1)) * 2**-53``
  (``x * (to - from) + from`` with ``from = 0``, ``to = 1`` leaves it as it is).
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from pts_torchrl.kernels._jit import inlined_leaf, leaf

N, M = 624, 397
MATRIX_A, UPPER_MASK, LOWER_MASK = 0x9908B0DF, 0x80000000, 0x7FFFFFFF
HI_MASK = (1 << 21) - 1  # the 21 bits of the first draw below bit 53 of hi << 32 | lo
INV_2_53 = 1.0 / (1 << 53)

TORCH_STATE_BYTES = 5056
"""``sizeof(CPUGeneratorImplState)``: what ``torch.Generator.get_state()`` returns (x86-64 / aarch64 layout)."""
TORCH_LEGACY_STATE_BYTES = 5048
"""``sizeof(CPUGeneratorImplStateLegacy)``, which ``set_state`` also accepts; same layout up to ``normal_*``."""
TORCH_STATE = np.dtype([
    ("the_initial_seed", "<u8"), ("left", "<i4"), ("seeded", "<i4"), ("next", "<u8"), ("state", "<u8", (N,)),
    ("normal_x", "<f8"), ("normal_y", "<f8"), ("normal_rho", "<f8"), ("normal_is_valid", "<i4"), ("_pad", "V4"),
    ("next_float_normal_sample", "<f4"), ("is_next_float_normal_sample_valid", "u1"), ("_pad_end", "V3"),
])
"""``CPUGeneratorImplState``: the legacy POD (``state`` widened to uint64 words), then the float normal cache."""
assert TORCH_STATE.itemsize == TORCH_STATE_BYTES


class TorchStreams(NamedTuple):
    """``B`` MT19937 generators as torch's ``mt19937_data_pod`` holds them, one row per trial."""
    mt: np.ndarray  # [B, 624] uint32: the state words
    left: np.ndarray  # [B] int64: draws left before the next twist, plus one (torch's ``left_``)
    next: np.ndarray  # [B] int64: the index of the next word (torch's ``next_``)
    seed: np.ndarray  # [B] uint64: the seed given to manual_seed (torch's ``seed_``, its ``initial_seed()``)


def _as_uint64(seed) -> int:
    """A seed as ``torch.Generator.manual_seed`` reads it: an integer in [-2**63, 2**64), negatives wrapped."""
    value = int(seed)
    if not -(1 << 63) <= value < (1 << 64):
        raise ValueError(f"a torch seed is a 64-bit integer, got {value}")
    return value & ((1 << 64) - 1)


def seed_states(seeds) -> TorchStreams:
    """The generators of ``torch.Generator().manual_seed(s)`` for each ``s`` of ``seeds`` (``init_with_uint32``)."""
    full = np.array([_as_uint64(s) for s in seeds], dtype=np.uint64).reshape(-1)
    if full.size == 0:
        raise ValueError("seed_states needs one seed per trial, got none")
    mt = np.empty((full.size, N), dtype=np.uint32)
    word = full & np.uint64(0xFFFFFFFF)
    mt[:, 0] = word
    for j in range(1, N):  # vectorised over the trials; products < 2**63, so uint64 holds them exactly
        word = (np.uint64(1812433253) * (word ^ (word >> np.uint64(30))) + np.uint64(j)) & np.uint64(0xFFFFFFFF)
        mt[:, j] = word
    ones, zeros = np.ones(full.size, np.int64), np.zeros(full.size, np.int64)
    return TorchStreams(mt, ones, zeros, full)


def copy_states(states: TorchStreams) -> TorchStreams:
    """An independent copy of ``states``."""
    return TorchStreams(*(field.copy() for field in states))


@inlined_leaf
def _twist(mt, b):
    """MT19937's state transition of row ``b`` (torch's ``next_state``)."""
    for i in range(N - M):
        y = (np.int64(mt[b, i]) & UPPER_MASK) | (np.int64(mt[b, i + 1]) & LOWER_MASK)
        mt[b, i] = np.int64(mt[b, i + M]) ^ (y >> 1) ^ (-(y & 1) & MATRIX_A)
    for i in range(N - M, N - 1):
        y = (np.int64(mt[b, i]) & UPPER_MASK) | (np.int64(mt[b, i + 1]) & LOWER_MASK)
        mt[b, i] = np.int64(mt[b, i + M - N]) ^ (y >> 1) ^ (-(y & 1) & MATRIX_A)
    y = (np.int64(mt[b, N - 1]) & UPPER_MASK) | (np.int64(mt[b, 0]) & LOWER_MASK)
    mt[b, N - 1] = np.int64(mt[b, M - 1]) ^ (y >> 1) ^ (-(y & 1) & MATRIX_A)


@inlined_leaf
def _temper(y):
    """MT19937's tempering of one state word (an int64 below 2**32)."""
    y ^= y >> 11
    y ^= (y << 7) & 0x9D2C5680
    y ^= (y << 15) & 0xEFC60000
    return y ^ (y >> 18)


@inlined_leaf
def next_uint32(states, b):
    """Trial ``b``'s next 32-bit draw (torch's ``CPUGeneratorImpl::random``), as an int64."""
    left = states.left[b] - 1
    nxt = states.next[b]
    if left == 0:
        _twist(states.mt, b)
        left, nxt = N, 0
    states.left[b], states.next[b] = left, nxt + 1
    return _temper(np.int64(states.mt[b, nxt]))


@inlined_leaf
def uniform(states, b):
    """Trial ``b``'s next float64 uniform in [0, 1), the next value ``Tensor.uniform_`` would write.

    Inlined into its callers (a call passing the four arrays costs more than the draw); one at a time it is
    several times slower than :func:`fill_uniform`'s loop, so fill a step's or a chunk's draws at once."""
    hi = next_uint32(states, b)
    lo = next_uint32(states, b)
    return (((hi & HI_MASK) << 32) | lo) * INV_2_53


@leaf
def fill_uniform(states, b, out):
    """Fill the 1-D float64 ``out`` with trial ``b``'s next ``out.size`` uniforms, in order (``out.uniform_``).

    The same draws as :func:`uniform`, a twist's worth at a time: ``left - 1`` words remain before a twist."""
    mt = states.mt
    left, nxt = states.left[b], states.next[b]
    n, k = out.shape[0], 0
    while k < n:
        if left == 1:  # the next word needs a twist: then 624 words from index 0
            _twist(mt, b)
            left, nxt = N + 1, 0
        if left == 2:  # one word before the twist (after an odd number of 32-bit draws): a pair across it
            hi = _temper(np.int64(mt[b, nxt])) & HI_MASK
            _twist(mt, b)
            out[k] = ((hi << 32) | _temper(np.int64(mt[b, 0]))) * INV_2_53
            left, nxt, k = N, 1, k + 1
            continue
        pairs = min((left - 1) // 2, n - k)
        for j in range(pairs):  # unsigned indices: no negative-index wraparound, so LLVM vectorises the loop
            word = np.uint64(nxt + 2 * j)
            hi = _temper(np.int64(mt[b, word])) & HI_MASK
            out[np.uint64(k + j)] = ((hi << 32) | _temper(np.int64(mt[b, word + np.uint64(1)]))) * INV_2_53
        k, nxt, left = k + pairs, nxt + 2 * pairs, left - 2 * pairs
    states.left[b], states.next[b] = left, nxt


@leaf
def fill_uniform_rows(states, out):
    """Fill row ``b`` of the 2-D float64 ``out`` ``[B, n]`` with trial ``b``'s next ``n`` uniforms, every trial."""
    for b in range(out.shape[0]):
        fill_uniform(states, b, out[b])


def states_from_torch_bytes(blobs) -> TorchStreams:
    """The generators whose ``get_state()`` bytes are ``blobs`` (one uint8 array per trial, 5056 or legacy 5048
    bytes); the inverse of :func:`torch_bytes_from_states`. A state torch's ``set_state`` would refuse is refused."""
    rows = []
    for blob in blobs:
        raw = np.ascontiguousarray(blob, dtype=np.uint8).reshape(-1)
        if raw.size not in (TORCH_STATE_BYTES, TORCH_LEGACY_STATE_BYTES):
            raise ValueError(f"a torch CPU generator state has {TORCH_STATE_BYTES} (or legacy "
                             f"{TORCH_LEGACY_STATE_BYTES}) bytes, got {raw.size}")
        padded = np.zeros(TORCH_STATE_BYTES, np.uint8)
        padded[:raw.size] = raw
        rows.append(padded.view(TORCH_STATE)[0])
    if not rows:
        raise ValueError("states_from_torch_bytes needs one state per trial, got none")
    left = np.array([int(r["left"]) for r in rows], np.int64)
    nxt = np.array([int(r["next"]) & 0xFFFFFFFF for r in rows], np.int64)  # torch keeps next_ as uint32
    seeded = np.array([int(r["seeded"]) & 0xFF for r in rows])  # a C++ bool: its low byte
    if not (seeded.all() and (left > 0).all() and (left <= N).all() and (nxt <= N).all()):
        raise ValueError("Invalid mt19937 state (torch's is_valid: seeded, 0 < left <= 624, next <= 624)")
    mt = np.stack([r["state"].astype(np.uint32) for r in rows])  # torch's std::copy narrows each word
    seed = np.array([r["the_initial_seed"] for r in rows], np.uint64)
    return TorchStreams(mt, left, nxt, seed)


def torch_bytes_from_states(states: TorchStreams, b: int, template_bytes=None) -> np.ndarray:
    """Trial ``b``'s generator as ``get_state()`` bytes (uint8 ``[5056]``) for ``torch.Generator.set_state``.

    The MT19937 fields come from ``states``; the normal-sample caches (which ``uniform_`` neither reads nor
    writes) from ``template_bytes``, a ``get_state()`` of the same generator, or invalid (zeros) without one.
    """
    out = np.zeros(TORCH_STATE_BYTES, np.uint8)
    if template_bytes is not None:
        template = np.ascontiguousarray(template_bytes, dtype=np.uint8).reshape(-1)
        if template.size != TORCH_STATE_BYTES:
            raise ValueError(f"the template is a {TORCH_STATE_BYTES}-byte get_state(), got {template.size} bytes")
        out[:] = template
    row = out.view(TORCH_STATE)
    row["the_initial_seed"] = states.seed[b]
    row["left"], row["seeded"], row["next"] = states.left[b], 1, states.next[b]
    row["state"] = states.mt[b].astype(np.uint64)
    return out
