"""Behaviour shared by the batched classic-control envs: specs, resets, seeding, dtypes, bad input."""
from __future__ import annotations

import doctest
import math

import pytest
import torch
from tensordict import TensorDict
from torchrl.envs import EnvBase
from torchrl.envs.utils import check_env_specs

from pts_torchrl.envs import (
    CartPoleEnv,
    MountainCar3DEnv,
    MountainCarEnv,
    cart_pole,
    cart_pole_start,
    mountain_car,
    mountain_car_3d,
    mountain_car_3d_start,
    mountain_car_start,
)

ENVS = {
    "mountain_car": (MountainCarEnv, {}),
    "mountain_car_3d": (MountainCar3DEnv, {}),
    "cart_pole": (CartPoleEnv, {}),
    "heavy_cart_pole": (CartPoleEnv, {"pole_mass": 1.0}),
}
N_ACTIONS = {"mountain_car": 3, "mountain_car_3d": 5, "cart_pole": 2, "heavy_cart_pole": 2}
DEFAULT_CAP = {"mountain_car": 5000, "mountain_car_3d": 4000, "cart_pole": 1000, "heavy_cart_pole": 1000}


def make(name: str, **kwargs):
    cls, defaults = ENVS[name]
    return cls(**defaults, **kwargs)


def random_actions(env, generator: torch.Generator) -> torch.Tensor:
    return torch.randint(0, env.n_actions, env.batch_size, generator=generator)


@pytest.mark.parametrize("name", ENVS)
@pytest.mark.parametrize("batch_size", [1, 7, 100])
@pytest.mark.parametrize("start", ["fixed", "uniform"])
def test_check_env_specs(name, batch_size, start):
    env = make(name, batch_size=batch_size, seed=0, start=start)
    assert env.batch_size == torch.Size([batch_size])
    check_env_specs(env)


@pytest.mark.parametrize("name", ENVS)
@pytest.mark.parametrize("batch_size", [(), (2, 3)])
def test_check_env_specs_other_batch_shapes(name, batch_size):
    check_env_specs(make(name, batch_size=batch_size, seed=0))


@pytest.mark.parametrize("name", ENVS)
def test_defaults_and_keys(name):
    env = make(name, batch_size=5, seed=0)
    assert env.max_episode_steps == DEFAULT_CAP[name]
    assert env.n_actions == N_ACTIONS[name] == env.action_spec.space.n
    assert env.start == "fixed"
    td = env.reset()
    td["action"] = torch.zeros(5, dtype=torch.int64)
    out = env.step(td)["next"]
    assert out["observation"].dtype == out["reward"].dtype == torch.float32
    assert out["reward"].shape == out["terminated"].shape == out["truncated"].shape == out["done"].shape == (5, 1)
    for key in ("terminated", "truncated", "done"):
        assert out[key].dtype == torch.bool
    assert out["step_count"].dtype == torch.int64
    assert (out["step_count"] == 1).all()


@pytest.mark.parametrize("name", ENVS)
def test_float64(name):
    env = make(name, batch_size=3, seed=0, dtype=torch.float64, start="uniform")
    check_env_specs(env)
    rollout = env.rollout(20, break_when_any_done=False)
    assert rollout["next", "observation"].dtype == rollout["next", "reward"].dtype == torch.float64


@pytest.mark.parametrize("name", ENVS)
def test_float32_follows_float64(name):
    # same seed, same actions: float32 stays within float32 rounding of float64 over a few steps
    g = torch.Generator().manual_seed(1)
    envs = [make(name, batch_size=16, seed=3, start="uniform", dtype=d) for d in (torch.float32, torch.float64)]
    tds = [env.reset() for env in envs]
    torch.testing.assert_close(tds[0]["observation"].double(), tds[1]["observation"], rtol=0, atol=1e-7)
    for _ in range(5):
        action = random_actions(envs[0], g)
        tds = [env.step(td.set("action", action))["next"] for env, td in zip(envs, tds)]
        torch.testing.assert_close(tds[0]["observation"].double(), tds[1]["observation"], rtol=0, atol=1e-5)


@pytest.mark.parametrize("name", ENVS)
def test_partial_reset_only_touches_masked_copies(name):
    env = make(name, batch_size=6, seed=0, start="uniform")
    td = env.reset()
    g = torch.Generator().manual_seed(0)
    for _ in range(3):
        td = env.step(td.set("action", random_actions(env, g)))["next"]
    before = td.clone()
    mask = torch.tensor([True, False, True, False, False, True]).unsqueeze(-1)
    td = env.reset(td.set("_reset", mask))
    keep = ~mask.squeeze(-1)
    assert torch.equal(td["observation"][keep], before["observation"][keep])
    assert (td["step_count"][keep] == 3).all()
    assert (td["step_count"][~keep] == 0).all()
    assert not torch.equal(td["observation"][~keep], before["observation"][~keep])
    assert not td["done"].any()


@pytest.mark.parametrize("name", ENVS)
def test_step_and_maybe_reset_resets_done_copies_only(name):
    cap = 4
    env = make(name, batch_size=3, seed=0, max_episode_steps=cap)
    td_ = env.reset()
    start = td_["observation"].clone()
    action = torch.ones(3, dtype=torch.int64)
    for _ in range(2):
        _, td_ = env.step_and_maybe_reset(td_.set("action", action))
    # restart copy 1 alone: from now on its episode ends two steps after the others'
    td_ = env.reset(td_.set("_reset", torch.tensor([[False], [True], [False]])))
    for t in range(3, 12):
        td, td_ = env.step_and_maybe_reset(td_.set("action", action))
        assert not td["next", "terminated"].any()
        expected = [t % cap == 0, (t - 2) % cap == 0, t % cap == 0]
        assert td["next", "done"].squeeze(-1).tolist() == expected
        done = torch.tensor(expected)
        assert torch.equal(td_["observation"][done], start[done])
        assert (td_["step_count"][done] == 0).all()
        assert torch.equal(td_["observation"][~done], td["next", "observation"][~done])
        assert not td_["done"].any()


@pytest.mark.parametrize("name", ENVS)
def test_maybe_reset_equals_the_generic_envbase_path(name):
    envs = [make(name, batch_size=6, seed=5, start="uniform", max_episode_steps=3) for _ in range(2)]
    tds = [env.reset() for env in envs]
    for env, td in zip(envs, tds):
        # desynchronise the copies: restart three of them after one step
        td = env.step(td.set("action", torch.ones(6, dtype=torch.int64)))["next"]
        tds[envs.index(env)] = env.reset(td.set("_reset", torch.tensor([True, False] * 3).unsqueeze(-1)))
    keys = ["observation", "step_count", "terminated", "truncated", "done"]
    steps_with_resets = 0
    for _ in range(7):
        action = torch.ones(6, dtype=torch.int64)
        nxt = [env.step(td.set("action", action)).get("next").clone() for env, td in zip(envs, tds)]
        steps_with_resets += int(nxt[0]["done"].any())
        fast = envs[0].maybe_reset(nxt[0])
        generic = EnvBase.maybe_reset(envs[1], nxt[1])
        assert (fast.select(*keys) == generic.select(*keys)).all()
        tds = [fast, generic]
    assert steps_with_resets >= 4


@pytest.mark.parametrize("name", ENVS)
def test_truncation_at_cap_is_not_termination(name):
    env = make(name, batch_size=4, seed=0, max_episode_steps=3)
    rollout = env.rollout(7, break_when_any_done=False)
    truncated = rollout["next", "truncated"].squeeze(-1)
    terminated = rollout["next", "terminated"].squeeze(-1)
    assert not terminated.any()
    assert truncated[:, [2, 5]].all() and truncated.sum() == 8
    assert torch.equal(rollout["next", "done"].squeeze(-1), truncated)
    assert rollout["step_count"][:, 3].eq(0).all()


@pytest.mark.parametrize("name", ENVS)
def test_no_cap(name):
    env = make(name, batch_size=2, seed=0, max_episode_steps=None, start="uniform")
    td = env.reset().set("step_count", torch.full((2, 1), 10**9))
    td["action"] = torch.zeros(2, dtype=torch.int64)
    out = env.step(td)["next"]
    assert not out["truncated"].any()
    assert (out["step_count"] == 10**9 + 1).all()


def test_termination_at_cap_step_is_termination():
    env = MountainCarEnv(batch_size=1, max_episode_steps=10)
    td = env.reset()
    td["observation"] = torch.tensor([[0.49, 0.07]])
    td["step_count"] = torch.tensor([[9]])
    td["action"] = torch.tensor([2])
    out = env.step(td)["next"]
    assert out["terminated"].item() and not out["truncated"].item() and out["done"].item()


@pytest.mark.parametrize("name", ENVS)
def test_seeding(name):
    def run(seed, env=None):
        env = env if env is not None else make(name, batch_size=5, seed=seed, start="uniform")
        env.set_seed(seed)
        g = torch.Generator().manual_seed(0)
        td, out = env.reset(), []
        for _ in range(30):
            td, td_ = env.step_and_maybe_reset(td.set("action", random_actions(env, g)))
            out.append(td["next", "observation"])
            td = td_
        return torch.stack(out)

    a, b, c = run(1), run(1), run(2)
    assert torch.equal(a, b)
    assert not torch.equal(a, c)
    env = make(name, batch_size=5, seed=7, start="uniform")
    assert torch.equal(run(1, env), a)  # set_seed re-seeds an existing env


@pytest.mark.parametrize("name", ENVS)
def test_action_out_of_range(name):
    env = make(name, batch_size=3, seed=0)
    td = env.reset()
    for bad in (-1, N_ACTIONS[name]):
        td["action"] = torch.tensor([0, bad, 0])
        with pytest.raises(ValueError, match=rf"out of range.*\[{bad}\].*0\.\.{N_ACTIONS[name] - 1}"):
            env.step(td)


@pytest.mark.parametrize("name", ENVS)
def test_wrong_action_shape_or_dtype(name):
    env = make(name, batch_size=3, seed=0)
    td = env.reset()
    td["action"] = torch.zeros(3, 1, dtype=torch.int64)
    with pytest.raises(ValueError, match=r"shape \(3, 1\).*shape \(3,\)"):
        env.step(td)
    td["action"] = torch.zeros(3)
    with pytest.raises(TypeError, match="integer"):
        env.step(td)


@pytest.mark.parametrize("name", ENVS)
def test_wrong_tensordict_batch_size(name):
    env = make(name, batch_size=3, seed=0)
    td = env.reset()[:2]
    td["action"] = torch.zeros(2, dtype=torch.int64)
    with pytest.raises(RuntimeError, match=r"holds \(3,\) copies.*batch_size \(2,\).*env.reset\(\)"):
        env.step(td)
    with pytest.raises(RuntimeError, match="batch_size"):
        env.reset(TensorDict(batch_size=[4]))


@pytest.mark.parametrize("name", ENVS)
def test_unknown_start(name):
    with pytest.raises(ValueError, match=r"unknown start 'random'.*'fixed', 'uniform'"):
        make(name, start="random")


def test_start_functions_reject_unknown_start():
    with pytest.raises(ValueError, match="unknown start"):
        mountain_car_start((2,), mountain_car.MountainCarParams(), start="gaussian")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="unknown start"):
        cart_pole_start((2,), cart_pole.CartPoleParams(), start="gaussian")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="unknown start"):
        mountain_car_3d_start(torch.zeros(2), mountain_car_3d.MountainCar3DParams(), start="gaussian")  # type: ignore[arg-type]


def test_bad_dtype_and_cap():
    with pytest.raises(ValueError, match="floating dtype"):
        MountainCarEnv(dtype=torch.int64)
    with pytest.raises(ValueError, match="max_episode_steps"):
        CartPoleEnv(max_episode_steps=0)


@pytest.mark.parametrize("name", ["mountain_car", "cart_pole"])
def test_uniform_start_ranges(name):
    env = make(name, batch_size=2000, seed=0, start="uniform")
    obs = env.reset()["observation"].double()
    if name == "mountain_car":
        assert obs[:, 0].min() >= -0.6 and obs[:, 0].max() <= -0.4 and (obs[:, 1] == 0).all()
        assert obs[:, 0].max() - obs[:, 0].min() > 0.19
    else:
        assert obs.abs().max() <= 0.05 and obs.abs().max() > 0.049
        assert math.isclose(obs.mean().item(), 0.0, abs_tol=3e-3)


@pytest.mark.parametrize("module", [mountain_car, mountain_car_3d, cart_pole])
def test_docstring_examples(module):
    result = doctest.testmod(module, raise_on_error=False)
    assert result.attempted > 0 and result.failed == 0
