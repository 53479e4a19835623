"""The environments by their config name: where code above the envs finds their classes and facts.

Each env class states its facts, taken from its file in :mod:`pts_torchrl.facts`: ``N_ACTIONS``,
``OBSERVATION_DIMS`` (the length of the observation the features read; Mario's is one tabular state index),
``EPISODE_CAP`` (its default episode cap), its ``*Params`` dataclass and, for classic control, ``PHYSICS_ID``
(its compiled physics). This table names the envs, the fused kernel each runs on and the envs each inter-task
mapping connects; config validation, the memory estimate and the fused runs read it (the kernels read
:mod:`pts_torchrl.facts` only). Adding an env touches its own file and this one (and its kernel, if it has
one; the config's ``EnvName`` lists it, a test checks that against :data:`ENVS`).

>>> ENVS["mountain_car_3d"].N_ACTIONS, ENVS["mountain_car_3d"].EPISODE_CAP, FUSED_KERNELS["mountain_car_3d"]
(5, 4000, 'mc3d')
"""
from __future__ import annotations

from pts_torchrl.envs.cart_pole import CartPoleEnv
from pts_torchrl.envs.mario import MarioEnv
from pts_torchrl.envs.mountain_car import MountainCarEnv
from pts_torchrl.envs.mountain_car_3d import MountainCar3DEnv

ENVS: dict[str, type] = {"mountain_car_2d": MountainCarEnv, "mountain_car_3d": MountainCar3DEnv,
                         "cart_pole": CartPoleEnv, "mario": MarioEnv}
"""Every environment, by its config name (``env.name``)."""

FUSED_KERNELS: dict[str, str] = {"mountain_car_2d": "mc2d", "mountain_car_3d": "mc3d", "cart_pole": "cart_pole"}
"""The classic-control fused kernel's name of each env it runs (``kernels.fused.ENV_IDS``); Mario's fused
path is its own kernel (``kernels/mario_agent.py``)."""

MAPPING_ENVS: dict[str, tuple[str, str] | None] = {
    "mountain_car_3d_to_2d": ("mountain_car_2d", "mountain_car_3d"),
    "mario_drop_enemies": ("mario", "mario"),
    "identity": None,  # any pair of envs with the same name
}
"""(source env, target env) each inter-task mapping (``transfer.mapping``) connects."""
