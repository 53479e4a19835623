"""Transferred policies as artifacts: round trips, and refusal of damaged, tampered or unsafe files."""
from __future__ import annotations

import pytest
import torch

from pts_torchrl.modules import GreedySourcePolicy, LinearQ, TabularEncoder, TileCoder
from pts_torchrl.modules.artifact import VERSION, ArtifactError, load_source_policy, save_source_policy

MC_RANGES = [(-1.2, 0.6), (-0.07, 0.07)]
EXECUTED: list[str] = []


def tile_policy(trials: int = 3, dtype: torch.dtype = torch.float32) -> GreedySourcePolicy:
    coder = TileCoder(4, 5, MC_RANGES, "asymmetric")
    q = LinearQ(trials, 3, coder.n_features, coder.n_tilings, dtype=dtype)
    q.weight.copy_(torch.randn(q.weight.shape, generator=torch.Generator().manual_seed(0)).round(decimals=1))  # ties too
    return GreedySourcePolicy(coder, q)


def states(n: int) -> torch.Tensor:
    u = torch.rand((n, 2), generator=torch.Generator().manual_seed(1), dtype=torch.float64)
    return torch.stack([u[:, 0] * 2.0 - 1.3, u[:, 1] * 0.16 - 0.08], -1)  # a little outside the ranges too


@pytest.fixture
def saved(tmp_path):
    path = tmp_path / "source.pt"
    policy = tile_policy()
    save_source_policy(path, policy, source_env="MountainCar2D", episodes=25, seed=11, extra={"alpha": 0.1 / 14})
    return path, policy


def rewrite(path, change) -> None:
    payload = torch.load(path, weights_only=True)
    change(payload)
    torch.save(payload, path)


def test_a_loaded_tile_policy_acts_identically(saved):
    path, policy = saved
    loaded, metadata = load_source_policy(path, expected_env="MountainCar2D")
    observation = states(3)
    assert torch.equal(loaded.action_weights(observation), policy.action_weights(observation))
    assert torch.equal(loaded.q.weight, policy.q.weight) and loaded.q.weight.dtype == torch.float32
    assert torch.equal(loaded.coder.offsets, policy.coder.offsets) and torch.equal(loaded.coder.scale, policy.coder.scale)
    u = torch.rand(3, generator=torch.Generator().manual_seed(2), dtype=torch.float64)
    assert torch.equal(loaded.sample(observation, u), policy.sample(observation, u))
    assert {k: metadata[k] for k in ("source_env", "episodes", "seed", "extra")} == {
        "source_env": "MountainCar2D", "episodes": 25, "seed": 11, "extra": {"alpha": 0.1 / 14}}
    assert {"created", "torch", "pts_torchrl"} <= set(metadata)


def test_many_random_states_act_identically(tmp_path):
    policy = tile_policy(trials=1, dtype=torch.float64)
    save_source_policy(tmp_path / "p.pt", policy, source_env="MC", episodes=1, seed=0)
    loaded, _ = load_source_policy(tmp_path / "p.pt")
    for chunk in states(3000).split(1):
        assert torch.equal(loaded.action_weights(chunk), policy.action_weights(chunk))


def test_a_tabular_policy_round_trips(tmp_path):
    encoder = TabularEncoder(40)
    q = LinearQ(2, 12, 40, 1)
    q.weight.copy_(torch.randint(3, q.weight.shape, generator=torch.Generator().manual_seed(3)).float())
    policy = GreedySourcePolicy(encoder, q)
    save_source_policy(tmp_path / "mario.pt", policy, source_env="Mario", episodes=10, seed=4)
    loaded, metadata = load_source_policy(tmp_path / "mario.pt", expected_env="Mario")
    state = torch.tensor([0, 39])
    assert isinstance(loaded.coder, TabularEncoder) and metadata["episodes"] == 10
    assert torch.equal(loaded.action_weights(state), policy.action_weights(state))


def test_a_mismatched_env_is_refused(saved):
    path, _ = saved
    with pytest.raises(ArtifactError, match=r"source\.pt: .*'MountainCar2D', expected 'CartPole'"):
        load_source_policy(path, expected_env="CartPole")


@pytest.mark.parametrize("change, problem", [
    (lambda p: p["weight"].view(-1)[17].add_(1e-3), "checksum mismatch"),
    (lambda p: p["metadata"].update(episodes=100), "checksum mismatch"),
    (lambda p: p["encoder"].update(offsets="uniform"), "checksum mismatch"),
    (lambda p: p.update(version=VERSION + 1), f"format version {VERSION + 1}, this build reads version {VERSION}"),
    (lambda p: p.update(format="something-else"), "not a pts-torchrl.source-policy artifact"),
    (lambda p: p.pop("sha256"), "malformed"),
], ids=["weight", "metadata", "encoder", "version", "format", "no-checksum"])
def test_a_changed_file_is_refused(saved, change, problem):
    path, _ = saved
    rewrite(path, change)
    with pytest.raises(ArtifactError, match=problem) as error:
        load_source_policy(path)
    assert str(path) in str(error.value)


def test_a_truncated_or_garbage_file_is_refused(saved, tmp_path):
    path, _ = saved
    data = path.read_bytes()
    for cut in (len(data) // 2, 100, 0):
        path.write_bytes(data[:cut])
        with pytest.raises(ArtifactError, match="corrupt or truncated"):
            load_source_policy(path)
    path.write_bytes(b"not a torch file at all")
    with pytest.raises(ArtifactError, match="corrupt or truncated"):
        load_source_policy(path)


def test_a_flipped_byte_anywhere_is_refused(saved):
    path, _ = saved
    data = path.read_bytes()
    for position in range(0, len(data), max(1, len(data) // 40)):
        damaged = bytearray(data)
        damaged[position] ^= 0x55
        path.write_bytes(bytes(damaged))
        try:
            load_source_policy(path)
        except ArtifactError as error:
            assert str(path) in str(error)
        else:  # a byte of zip padding or of an unused header field changes nothing that is loaded
            loaded, _ = load_source_policy(path)
            assert torch.equal(loaded.q.weight, saved[1].q.weight)


def test_a_missing_file_is_refused(tmp_path):
    with pytest.raises(ArtifactError, match=r"nothing\.pt: no such artifact file"):
        load_source_policy(tmp_path / "nothing.pt")
    with pytest.raises(ArtifactError, match="not a regular file"):
        load_source_policy(tmp_path)


def record_execution(note: str) -> str:
    EXECUTED.append(note)
    return note


class Exploit:
    def __reduce__(self):
        return record_execution, ("code ran on load",)


def test_loading_cannot_run_code(saved, monkeypatch):
    path, _ = saved
    rewrite(path, lambda p: p["metadata"].update(source_env=Exploit()))
    with pytest.raises(ArtifactError, match="weights_only"):
        load_source_policy(path)
    assert EXECUTED == []
    calls = []
    real_load = torch.load
    monkeypatch.setattr(torch, "load", lambda *args, **kwargs: calls.append(kwargs) or real_load(*args, **kwargs))
    with pytest.raises(ArtifactError):
        load_source_policy(path)
    assert calls and all(call.get("weights_only") is True for call in calls)


def test_saving_refuses_what_it_cannot_write_safely(tmp_path):
    with pytest.raises(ArtifactError, match="plain JSON"):
        save_source_policy(tmp_path / "x.pt", tile_policy(), source_env="MC", episodes=1, seed=0,
                           extra={"weights": torch.zeros(2)})
    with pytest.raises(TypeError, match="GreedySourcePolicy"):
        save_source_policy(tmp_path / "x.pt", object(), source_env="MC", episodes=1, seed=0)  # type: ignore[arg-type]
    assert not (tmp_path / "x.pt").exists() and list(tmp_path.iterdir()) == []
