"""The environments by their config name: where code above the envs finds their classes and facts.

Each env class states its facts, taken from its file in :mod:`pts_torchrl.facts`: ``N_ACTIONS``,
``OBSERVATION_DIMS`` (the length of the observation the features read; Mario's is one tabular state index),
``EPISODE_CAP`` (its default episode cap), its ``*Params`` dataclass and, for classic control, ``PHYSICS_ID``
(its compiled physics). This table names the envs, the fused kernel each runs on and the envs each inter-task
mapping connects; config validation (the env's ``START_MODES``, ``CONFIG_OPTIONS``, ``FEATURES``), the
factories (the env's ``from_config``), the memory estimate and the fused runs read it (the kernels read
:mod:`pts_torchrl.facts` only). A paper env is listed here (the config's ``EnvName`` names them, a test checks
that against :data:`ENVS`); any other is added with :func:`register_env`, from outside the package, and runs on
the torch path (docs/architecture.md, "How to extend").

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
"""Every environment, by its config name (``env.name``): the paper's and those :func:`register_env` added."""

FUSED_KERNELS: dict[str, str] = {"mountain_car_2d": "mc2d", "mountain_car_3d": "mc3d", "cart_pole": "cart_pole"}
"""The classic-control fused kernel's name of each env it runs (``kernels/classic_env.py``'s ``ENV_IDS``);
Mario's env kernel is ``kernels/mario_env.py``, run by the same loop."""

MAPPING_ENVS: dict[str, tuple[str, str] | None] = {
    "mountain_car_3d_to_2d": ("mountain_car_2d", "mountain_car_3d"),
    "mountain_car_3d_to_2d_x": ("mountain_car_2d", "mountain_car_3d"),
    "mountain_car_3d_to_2d_y": ("mountain_car_2d", "mountain_car_3d"),
    "mario_drop_enemies": ("mario", "mario"),
    "identity": None,  # any pair of envs with the same name
}
"""(source env, target env) each inter-task mapping (``transfer.mapping``) connects."""


def register_env(name: str, env_class: type) -> None:
    """Make ``env_class`` (a :class:`~pts_torchrl.envs.BatchedClassicControlEnv` subclass stating its facts) the
    env ``name`` of configs, on the torch path (``engine.backend: torch``; the fused engine runs the paper's envs).

    Configs then take ``env.name: <name>``, with the mapping ``identity`` between two tasks of that env.
    """
    if name in ENVS and ENVS[name] is not env_class:
        raise ValueError(f"env {name!r} is registered already ({ENVS[name].__name__}); choose another name")
    missing = [fact for fact in ("N_ACTIONS", "OBSERVATION_DIMS", "EPISODE_CAP", "START_MODES", "CONFIG_OPTIONS",
                                 "FEATURES", "from_config") if not hasattr(env_class, fact)]
    if missing:
        raise TypeError(f"{env_class.__name__} must state {', '.join(missing)} to be registered (subclass "
                        "BatchedClassicControlEnv and set N_ACTIONS, OBSERVATION_DIMS, EPISODE_CAP)")
    ENVS[name] = env_class
