"""The numba MT19937 of kernels/torch_draws.py against torch itself: every float64 ``uniform_`` equal bit for bit
(compared as uint64 words), for torch's seeds, the trials' 63-bit seeds, chunks ``[T, 2, 6]`` one after the
other, and generators carried across ``get_state`` / ``set_state`` in both directions."""
from __future__ import annotations

import numpy as np
import pytest
import torch

from pts_torchrl.envs.trial_generators import LEARNER_STREAM, TrialGenerators, trial_seed, trial_seeds
from pts_torchrl.kernels import torch_draws as td
from pts_torchrl.trainers.draws import DrawStream

SEEDS = [0, 1, 42, 5489, 2**31 - 1, 2**32 - 1, 2**32 + 7, 2**62 + 12345, 2**63 - 1, 2**64 - 1, -1, -(2**63),
         *(trial_seed(s, b, 0) for s in (0, 1, 7) for b in (0, 1, 99)), trial_seed(0, 3, 1)]


def torch_uniforms(generator: torch.Generator, n: int) -> np.ndarray:
    return torch.empty(n, dtype=torch.float64).uniform_(generator=generator).numpy()


def numba_uniforms(states: td.TorchStreams, b: int, n: int) -> np.ndarray:
    out = np.empty(n, np.float64)
    td.fill_uniform(states, b, out)
    return out


def assert_bits_equal(ours: np.ndarray, theirs: np.ndarray) -> None:
    ours, theirs = np.ascontiguousarray(ours, np.float64), np.ascontiguousarray(theirs, np.float64)
    assert ours.shape == theirs.shape
    mismatches = np.flatnonzero(ours.view(np.uint64) != theirs.view(np.uint64))
    assert mismatches.size == 0, f"{mismatches.size} differ, first at {mismatches[:5]}"


@pytest.mark.parametrize("seed", SEEDS)
def test_seeding_gives_torchs_state_bytes(seed):
    generator = torch.Generator().manual_seed(seed)
    assert np.array_equal(td.torch_bytes_from_states(td.seed_states([seed]), 0), generator.get_state().numpy())


@pytest.mark.parametrize("n", [1, 12, 1000, 12 * 4096])
@pytest.mark.parametrize("seed", SEEDS)
def test_fill_uniform_is_torchs_uniform_at_any_size(seed, n):
    """``uniform_`` fills serially whatever the size: 12 * 4096 spans 157 twists of the state."""
    generator, states = torch.Generator().manual_seed(seed), td.seed_states([seed])
    assert_bits_equal(numba_uniforms(states, 0, n), torch_uniforms(generator, n))
    assert_bits_equal(numba_uniforms(states, 0, 5), torch_uniforms(generator, 5))  # and the stream goes on


def test_one_uniform_at_a_time_is_the_same_stream():
    seed = trial_seed(2, 5, 0)
    generator, states = torch.Generator().manual_seed(seed), td.seed_states([0, seed])
    ours = np.array([td.uniform(states, 1) for _ in range(1500)])
    assert_bits_equal(ours, torch_uniforms(generator, 1500))
    assert states.left[0] == 1 and states.next[0] == 0  # the other trial did not move


def test_the_formula_is_53_bits_of_two_draws_high_first():
    """Uniform = ((hi << 32 | lo) & (2**53 - 1)) * 2**-53 of two consecutive 32-bit MT19937 outputs."""
    states = td.seed_states([5489])
    words = [td.next_uint32(states, 0) for _ in range(4)]
    assert words[:2] == [3499211612, 581869302]  # the reference MT19937 outputs of seed 5489
    expected = [(((h << 32) | lo) & ((1 << 53) - 1)) * 2.0**-53 for h, lo in (words[:2], words[2:])]
    assert_bits_equal(np.array(expected), torch_uniforms(torch.Generator().manual_seed(5489), 2))


def test_only_the_low_32_bits_of_a_seed_reach_the_stream():
    low, high = td.seed_states([12345]), td.seed_states([12345 + (7 << 32)])
    assert np.array_equal(low.mt, high.mt) and low.seed[0] != high.seed[0]
    assert_bits_equal(torch_uniforms(torch.Generator().manual_seed(12345 + (7 << 32)), 50),
                      torch_uniforms(torch.Generator().manual_seed(12345), 50))


@pytest.mark.parametrize("steps", [1, 7, 1024])
def test_chunks_of_trial_generators_one_after_the_other(steps):
    seeds = trial_seeds(3, 0, 5, LEARNER_STREAM)
    generators, states = TrialGenerators(seeds), td.seed_states(seeds)
    for _ in range(3):
        chunk = generators.rand((steps, 2, 6))
        ours = np.empty((len(seeds), steps * 12), np.float64)
        td.fill_uniform_rows(states, ours)
        assert_bits_equal(ours, chunk.reshape(len(seeds), -1).numpy())


def test_the_draw_stream_gives_torchs_draws_and_generator_states():
    """The learner's ``DrawStream`` (compiled streams) equals per-trial torch generators (``TrialGenerators``):
    ``[B, 6]`` first, then chunks ``[T, B, 2, 6]``, and its state is their ``get_state()`` bytes, both ways."""
    stream, torch_streams = DrawStream(seed=11, batch_size=4, chunk_steps=9), TrialGenerators(trial_seeds(11, 0, 4, 0))
    assert_bits_equal(stream.initial().numpy(), torch_streams.rand((6,)).numpy())
    for _ in range(2):
        assert_bits_equal(stream.next_chunk().numpy(), torch_streams.rand((9, 2, 6), dim=1).numpy())
        assert torch.equal(stream.state_dict()["generators"], torch_streams.get_state())
    resumed = DrawStream(seed=0, batch_size=4, chunk_steps=9)
    resumed.load_state_dict(stream.state_dict())
    assert_bits_equal(resumed.next_chunk().numpy(), torch_streams.rand((9, 2, 6), dim=1).numpy())
    torch_streams.set_state(resumed.state_dict()["generators"])
    assert_bits_equal(resumed.next_chunk().numpy(), torch_streams.rand((9, 2, 6), dim=1).numpy())


@pytest.mark.parametrize("drawn", [0, 1, 311, 312, 313, 624, 5000])
def test_resuming_torchs_state_mid_stream(drawn):
    """``drawn`` uniforms in (2 words each: 312 ends a twist exactly, next = 624, left = 1), torch's
    ``get_state`` bytes carry on in numba, and numba's bytes carry on in torch."""
    seeds = [trial_seed(0, b, 0) for b in range(3)]
    generators = [torch.Generator().manual_seed(s) for s in seeds]
    for g in generators:
        torch_uniforms(g, drawn)
    states = td.states_from_torch_bytes([g.get_state().numpy() for g in generators])
    for b, g in enumerate(generators):
        assert_bits_equal(numba_uniforms(states, b, 700), torch_uniforms(g, 700))
        resumed = torch.Generator().manual_seed(99)
        resumed.set_state(torch.from_numpy(td.torch_bytes_from_states(states, b, g.get_state().numpy())))
        assert torch.equal(resumed.get_state(), g.get_state())
        assert_bits_equal(torch_uniforms(resumed, 333), numba_uniforms(states, b, 333))


@pytest.mark.parametrize("words", [1, 3, 623, 625, 1247])
def test_an_odd_number_of_32_bit_draws_before(words):
    """float32 ``uniform_`` takes one word a value, so a double's two words may straddle a twist (left == 2)."""
    g = torch.Generator().manual_seed(trial_seed(1, 2, 0))
    torch.empty(words, dtype=torch.float32).uniform_(generator=g)
    states = td.states_from_torch_bytes([g.get_state().numpy()])
    one_by_one = td.copy_states(states)
    theirs = torch_uniforms(g, 1000)
    assert_bits_equal(numba_uniforms(states, 0, 1000), theirs)
    assert_bits_equal(np.array([td.uniform(one_by_one, 0) for _ in range(1000)]), theirs)
    assert np.array_equal(td.torch_bytes_from_states(states, 0), g.get_state().numpy())


def test_after_set_state_torch_and_numba_agree():
    """``set_state`` of another generator's bytes (as ``TrialGenerators.set_state`` does from a checkpoint)."""
    seeds = trial_seeds(5, 0, 3, LEARNER_STREAM)
    generators = TrialGenerators(seeds)
    generators.rand((7, 2, 6))
    saved = generators.get_state()
    first = generators.rand((4, 2, 6))
    other = TrialGenerators([1, 2, 3])
    other.set_state(saved)
    states = td.states_from_torch_bytes(list(saved.numpy()))
    ours = np.empty((3, 4 * 12), np.float64)
    td.fill_uniform_rows(states, ours)
    assert_bits_equal(ours, first.reshape(3, -1).numpy())
    assert_bits_equal(ours, other.rand((4, 2, 6)).reshape(3, -1).numpy())
    assert np.array_equal(states.seed, np.array(seeds, np.uint64))  # initial_seed travels too


def test_the_template_carries_the_normal_cache():
    """A cached normal sample (``normal_`` of fewer than 16 doubles keeps the second Box-Muller value) is not part
    of the MT19937 stream: the template's bytes keep it, so ``normal_`` goes on as in torch."""
    g = torch.Generator().manual_seed(3)
    torch.empty(1, dtype=torch.float64).normal_(generator=g)
    torch.empty(3, dtype=torch.float32).normal_(generator=g)
    template = g.get_state().numpy()
    states = td.states_from_torch_bytes([template])
    resumed = torch.Generator().manual_seed(0)
    resumed.set_state(torch.from_numpy(td.torch_bytes_from_states(states, 0, template)))
    assert np.array_equal(resumed.get_state().numpy(), template)
    for dtype in (torch.float64, torch.float32):
        assert torch.equal(torch.empty(1, dtype=dtype).normal_(generator=resumed),
                           torch.empty(1, dtype=dtype).normal_(generator=g))


def test_legacy_state_bytes_are_read():
    g = torch.Generator().manual_seed(8)
    torch_uniforms(g, 100)
    states = td.states_from_torch_bytes([g.get_state().numpy()[:td.TORCH_LEGACY_STATE_BYTES]])
    assert_bits_equal(numba_uniforms(states, 0, 400), torch_uniforms(g, 400))


def test_states_torch_would_refuse_are_refused():
    good = torch.Generator().manual_seed(1).get_state().numpy()
    with pytest.raises(ValueError, match="bytes"):
        td.states_from_torch_bytes([good[:100]])
    for field, value in (("left", 0), ("left", 625), ("next", 625), ("seeded", 0)):
        bad = good.copy()
        bad.view(td.TORCH_STATE)[field] = value
        with pytest.raises(RuntimeError, match="Invalid mt19937 state"):
            torch.Generator().set_state(torch.from_numpy(bad))
        with pytest.raises(ValueError, match="Invalid mt19937 state"):
            td.states_from_torch_bytes([bad])
    for seed in (2**64, -(2**63) - 1):  # torch refuses them too
        with pytest.raises((RuntimeError, ValueError)):
            torch.Generator().manual_seed(seed)
        with pytest.raises(ValueError, match="64-bit"):
            td.seed_states([seed])
