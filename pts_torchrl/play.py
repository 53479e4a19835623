"""Make demonstrations (docs/several_sources.md): record any policy's episodes, or play in the terminal yourself.

:func:`record` runs a policy (a saved source policy, a scripted one, or a person at the keyboard: :class:`Keyboard`)
in one copy of a classic-control task and returns its (state, action) pairs as
:class:`~pts_torchrl.modules.demonstrations.Demonstrations`. The ``pts-torchrl record`` and ``pts-torchrl play``
commands write them to an npz file, the demonstration source of ``transfer.sources``.

The terminal player is turn-based: one key, one step (hold a key to repeat). Mountain Car: Left / Right arrows push,
Down or space coasts; Cart Pole: Left / Right arrows push. ``q`` stops, keeping the steps played.
"""
from __future__ import annotations

import math
import os
import sys
from typing import Callable

import numpy as np
import torch

from pts_torchrl.config.schema import TaskConfig
from pts_torchrl.experiments.factories import make_env
from pts_torchrl.modules import artifact_source_policy, greedy_action
from pts_torchrl.modules.demonstrations import Demonstrations
from pts_torchrl.trainers.task import ClassicControlTask

Policy = Callable[[torch.Tensor], int]


class StopRecording(Exception):
    """Raised by a policy (the player's ``q``) to end the recording, keeping the steps so far."""


SCRIPTED: dict[str, Policy] = {
    "mountain_car_2d": lambda obs: 2 if float(obs[0, 1]) >= 0.0 else 0,  # push along the velocity (energy pumping)
    "cart_pole": lambda obs: 1 if float(obs[0, 2] + 0.5 * obs[0, 3]) >= 0.0 else 0,  # push under the falling pole
}
"""A scripted policy per env: the demonstrator of the experiments."""


def source_policy(path: str, trial: int = 0, seed: int = 0) -> Policy:
    """The greedy policy of trial ``trial`` of a saved source policy (ties broken by a seeded stream)."""
    policy, generator = artifact_source_policy(path, trial), torch.Generator().manual_seed(seed)
    return lambda obs: int(greedy_action(policy.action_values(obs), torch.rand(1, generator=generator,
                                                                              dtype=torch.float64))[0])


def record(task_cfg: TaskConfig, policy: Policy, episodes: int, seed: int = 0,
           show: Callable[[torch.Tensor, int, float], None] | None = None) -> Demonstrations:
    """``episodes`` episodes of ``policy`` in ``task_cfg``'s env (one copy; ``show(obs, step, return)`` before
    every action); a :class:`StopRecording` ends it early."""
    env = make_env(task_cfg.env, 1, seed, torch.float64)
    task = ClassicControlTask(env)
    observations, actions, episode_of, returns = [], [], [], []
    state = task.initial()
    try:
        for episode in range(episodes):
            total, step, done = 0.0, 0, False
            while not done:
                obs = task.observation(state)
                if show is not None:
                    show(obs, step, total)
                action = policy(obs)
                observations.append(obs[0].tolist())
                actions.append(action)
                episode_of.append(episode)
                state, reward, terminated = task.step(state, torch.tensor([action]))
                total, step = total + float(reward[0]), step + 1
                cap = task.max_episode_steps
                done = bool(terminated[0]) or (cap is not None and step >= cap)
            returns.append(total)
            state = task.reset(state, torch.tensor([True]))
    except StopRecording:
        pass
    dims = env.observation_spec["observation"].shape[-1]
    return Demonstrations(np.asarray(observations, dtype=np.float64).reshape(-1, dims), np.asarray(actions, np.int64),
                          np.asarray(episode_of, np.int64), np.asarray(returns, np.float64), env.n_actions,
                          task_cfg.env.name)


KEYS = {"\x1b[D": "left", "\x1b[C": "right", "\x1b[B": "down", " ": "down", "q": "quit"}
ACTIONS = {"mountain_car_2d": {"left": 0, "down": 1, "right": 2}, "cart_pole": {"left": 0, "right": 1}}


def render(env_name: str, obs: torch.Tensor, step: int, total: float, width: int = 60) -> str:
    """A text picture of the state: the car on the track (Mountain Car) or the cart and its pole's lean."""
    o = obs[0].tolist()
    if env_name == "mountain_car_2d":
        at = round((o[0] + 1.2) / 1.8 * (width - 1))
        track = "".join("o" if i == at else ("|" if i == round(1.7 / 1.8 * (width - 1)) else "_") for i in range(width))
        return f"{track}\r\nx {o[0]:+.3f}  v {o[1]:+.4f}  step {step}  return {total:g}"
    at = round((o[0] + 2.4) / 4.8 * (width - 1))
    lean = "\\" if o[2] < -0.02 else ("/" if o[2] > 0.02 else "|")
    line = "".join(lean if i == at else " " for i in range(width))
    cart = "".join("#" if abs(i - at) <= 1 else "_" for i in range(width))
    return f"{line}\r\n{cart}\r\nangle {math.degrees(o[2]):+.1f} deg  step {step}  return {total:g}"


class Keyboard:
    """A person's policy from the terminal's keys (``read``/``write``: file descriptors, in raw mode)."""

    def __init__(self, env_name: str, read: int, write: int) -> None:
        if env_name not in ACTIONS:
            raise ValueError(f"the terminal player plays {', '.join(ACTIONS)}, not {env_name!r}")
        self.env_name, self.read, self.write = env_name, read, write

    def show(self, obs: torch.Tensor, step: int, total: float) -> None:
        os.write(self.write, ("\x1b[2J\x1b[H" + render(self.env_name, obs, step, total) + "\r\n").encode())

    def key(self) -> str:
        data = os.read(self.read, 1).decode(errors="replace")
        if data == "\x1b":
            data += os.read(self.read, 2).decode(errors="replace")
        return data

    def __call__(self, obs: torch.Tensor) -> int:
        while True:
            name = KEYS.get(self.key())
            if name == "quit":
                raise StopRecording
            if name in ACTIONS[self.env_name]:
                return ACTIONS[self.env_name][name]


def play(task_cfg: TaskConfig, episodes: int, seed: int = 0) -> Demonstrations:
    """Record a person's ``episodes`` episodes from this terminal (raw mode for the duration)."""
    import termios
    import tty

    read, write = sys.stdin.fileno(), sys.stdout.fileno()
    keyboard = Keyboard(task_cfg.env.name, read, write)
    saved = termios.tcgetattr(read)
    try:
        tty.setraw(read)
        return record(task_cfg, keyboard, episodes, seed, show=keyboard.show)
    finally:
        termios.tcsetattr(read, termios.TCSADRAIN, saved)
